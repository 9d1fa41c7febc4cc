//! The stepping engine: fixed-step RK4 with touchdown, lift-off, stick/slip and apex events
//! located inside the step on the step's dense output, then on the RK4 map itself.

use crate::model::{
    derivative, derivative_and_forces, hip, idx, leg_force, rest_config, rest_foot, rest_foot_at, Contact,
    Leg, LegForce, Mode, RestConfig, Rhs, StateVec, NUM_LEGS,
};
use crate::params::{check, Feedforward, ModelParams, ParamError, SlipParams};
use crate::terrain::{RiserContact, Terrain};
use nalgebra::Vector2;
use std::f64::consts::TAU;

/// The body's state: COM position, pitch and their rates (SPEC §1).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyState {
    /// x (forward).
    pub x: f64,
    /// z (up).
    pub z: f64,
    /// θ_b, clockwise positive (nose down).
    pub th: f64,
    /// ẋ.
    pub xd: f64,
    /// ż.
    pub zd: f64,
    /// θ̇_b.
    pub thd: f64,
}

impl BodyState {
    /// Body mechanical energy E = ½ m (ẋ² + ż²) + ½ J θ̇_b² + m g z (m = g = 1; SPEC §7).
    pub fn energy(&self, j: f64) -> f64 {
        0.5 * (self.xd * self.xd + self.zd * self.zd) + 0.5 * j * self.thd * self.thd + self.z
    }
}

/// A force impulse on the body's COM: `magnitude` along `direction` (rad, counter-clockwise
/// from +x, so π/2 pushes up) during `[start, start + duration)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impulse {
    /// Force magnitude (÷ m g).
    pub magnitude: f64,
    /// Direction (rad, from +x towards +z).
    pub direction: f64,
    /// Start time.
    pub start: f64,
    /// Duration (> 0).
    pub duration: f64,
}

impl Impulse {
    fn force(&self) -> Vector2<f64> {
        self.magnitude * Vector2::new(self.direction.cos(), self.direction.sin())
    }
}

/// When the body counts as fallen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FailureBounds {
    /// Lowest COM height above the terrain under it. Default 0.2.
    pub min_height: f64,
    /// Highest COM height above the terrain under it. Default 10.
    pub max_height: f64,
    /// Largest |θ_b| (rad). Default 1.2 (about 69°).
    pub max_pitch: f64,
}

impl Default for FailureBounds {
    fn default() -> Self {
        FailureBounds { min_height: 0.2, max_height: 10.0, max_pitch: 1.2 }
    }
}

/// Integration settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimConfig {
    /// h: the fixed RK4 step (time units). Default 0.025, 40 steps per half stride of the paper
    /// gait: SPEC §9's fixed points within 1e-6 of their h → 0 limit (`tests/convergence.rs`).
    pub h: f64,
    /// Fall detection.
    pub bounds: FailureBounds,
    /// What a swing foot does at the vertical face of a step. Default [`RiserContact::Face`]:
    /// it touches down on the face.
    pub riser: RiserContact,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig { h: 0.025, bounds: FailureBounds::default(), riser: RiserContact::Face }
    }
}

/// The kinds of events the engine locates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EventKind {
    /// A swing foot reached the terrain (from above).
    Touchdown,
    /// A stance leg's vertical force fell to zero (from above).
    Liftoff,
    /// A sticking foot's force left the friction cone: it starts to slide.
    SlipStart,
    /// A sliding foot came to rest inside the cone: it sticks again.
    SlipStop,
    /// A sliding foot came to rest with its force still outside the cone: it slides back.
    SlipReverse,
    /// ż crossed zero from above (the apex of a half stride); no mode change.
    Apex,
}

/// One located event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    /// Time of the event.
    pub t: f64,
    /// What happened.
    pub kind: EventKind,
    /// The leg concerned (None for `Apex`).
    pub leg: Option<Leg>,
}

/// Why a simulation stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Failure {
    /// A hip went below the terrain.
    HipBelowGround(Leg),
    /// The COM left `[min_height, max_height]` above the terrain.
    HeightOutOfBounds,
    /// |θ_b| exceeded `max_pitch`.
    PitchOutOfBounds,
    /// A state stopped being finite.
    NonFinite,
    /// More events in one step than the engine accepts (a chattering contact).
    EventStorm,
}

impl Failure {
    /// Short machine-readable reason.
    pub fn reason(&self) -> &'static str {
        match self {
            Failure::HipBelowGround(_) => "hip_below_ground",
            Failure::HeightOutOfBounds => "height_out_of_bounds",
            Failure::PitchOutOfBounds => "pitch_out_of_bounds",
            Failure::NonFinite => "non_finite",
            Failure::EventStorm => "event_storm",
        }
    }
}

/// Everything that evolves: save it with [`Simulator::snapshot`], put it back with
/// [`Simulator::restore`].
#[derive(Clone, Debug, PartialEq)]
pub struct SimState {
    /// Time.
    pub t: f64,
    /// The integrated state (see [`crate::model::idx`]).
    pub y: StateVec,
    /// Contact mode per leg.
    pub contact: [Contact; NUM_LEGS],
    /// Height of each stance foot (set at touchdown).
    pub foot_z: [f64; NUM_LEGS],
    /// The feedforward pattern in force.
    pub feedforward: Feedforward,
    /// Energy released by leg springs at lift-off (the massless leg snaps back to rest).
    pub liftoff_loss: f64,
    /// Kinetic energy of slipping foot masses lost at lift-off.
    pub foot_ke_loss: f64,
    /// Whether any foot has slipped since the last reset.
    pub slipped: bool,
    /// Set once the body has fallen or the state stopped being finite.
    pub failure: Option<Failure>,
}

/// Upper bound on events in one call of [`Simulator::step`] before it reports `EventStorm`.
const MAX_EVENTS_PER_STEP: usize = 256;
/// Event times are located to this tolerance (time units), on the integrator's own solution.
pub const EVENT_TOL: f64 = 1e-9;
/// Largest Newton correction δ applied to an RK4 probe as a first-order move y + δ ẏ: its error,
/// O(δ²) in the state and (slope error) · δ ≲ 1e-10 in time, stays below `EVENT_TOL`.
const CORRECTION_MAX: f64 = 1e-6;

/// Guards: one touchdown-or-lift-off guard per leg, one slip guard per leg, the apex guard.
const NG: usize = 2 * NUM_LEGS + 1;
const APEX: usize = 2 * NUM_LEGS;
type Guards = [f64; NG];

/// The hexapod simulator.
#[derive(Clone, Debug)]
pub struct Simulator {
    params: ModelParams,
    terrain: Terrain,
    config: SimConfig,
    impulses: Vec<Impulse>,
    rhs: Rhs,
    state: SimState,
    events: Vec<Event>,
    /// f(y) at the current state in the current mode (first stage of the next step).
    k1: Option<StateVec>,
    /// Guards at the current state.
    g0: Option<Guards>,
    /// Events recorded between steps (touchdowns caused by a feedforward change) that the next
    /// step reports instead of clearing.
    keep_events: bool,
    /// max |r_h| over the legs (for the quick hip-below-ground check).
    max_hip_offset: f64,
}

impl Simulator {
    /// A simulator on flat ground with the default step.
    pub fn new(params: ModelParams) -> Result<Self, ParamError> {
        Self::with_config(params, Terrain::Flat, SimConfig::default())
    }

    /// A simulator with terrain and integration settings. The body starts at rest at the
    /// nominal height; call [`Simulator::reset`] to set a state.
    pub fn with_config(params: ModelParams, terrain: Terrain, config: SimConfig) -> Result<Self, ParamError> {
        params.validate()?;
        terrain.validate()?;
        check(|| "h".into(), config.h, config.h > 0.0 && config.h <= 0.1, "(0, 0.1]")?;
        let b = config.bounds;
        check(|| "bounds.min_height".into(), b.min_height, b.min_height >= 0.0, "[0, max_height)")?;
        check(|| "bounds.max_height".into(), b.max_height, b.max_height > b.min_height, "(min_height, inf)")?;
        check(|| "bounds.max_pitch".into(), b.max_pitch, b.max_pitch > 0.0, "(0, inf)")?;
        let state = SimState {
            t: 0.0,
            y: StateVec::zeros(),
            contact: [Contact::Swing; NUM_LEGS],
            foot_z: [0.0; NUM_LEGS],
            feedforward: params.feedforward(),
            liftoff_loss: 0.0,
            foot_ke_loss: 0.0,
            slipped: false,
            failure: None,
        };
        let mut sim = Simulator {
            rhs: Rhs::new(&params),
            params,
            terrain,
            config,
            impulses: Vec::new(),
            state,
            events: Vec::with_capacity(MAX_EVENTS_PER_STEP + 1),
            k1: None,
            g0: None,
            keep_events: false,
            max_hip_offset: params.legs.iter().map(|l| l.r_h.abs()).fold(0.0, f64::max),
        };
        sim.reset(BodyState { z: 1.0, ..Default::default() }, 0.0);
        Ok(sim)
    }

    /// The parameters, with the feedforward pattern currently in force.
    pub fn params(&self) -> &ModelParams {
        &self.params
    }
    /// The terrain.
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }
    /// The integration settings.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }
    /// The whole evolving state.
    pub fn state(&self) -> &SimState {
        &self.state
    }
    /// Time.
    pub fn time(&self) -> f64 {
        self.state.t
    }
    /// The actuation phase φ, wrapped into [0, 2π).
    pub fn phase(&self) -> f64 {
        self.state.y[idx::PHI]
    }
    /// Contact mode of each leg.
    pub fn contacts(&self) -> [Contact; NUM_LEGS] {
        self.state.contact
    }
    /// Failure, if the body has fallen.
    pub fn failure(&self) -> Option<Failure> {
        self.state.failure
    }
    /// Events of the last [`Simulator::step`] call, in time order.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// The body state.
    pub fn body(&self) -> BodyState {
        let y = &self.state.y;
        BodyState {
            x: y[idx::X],
            z: y[idx::Z],
            th: y[idx::TH],
            xd: y[idx::XD],
            zd: y[idx::ZD],
            thd: y[idx::THD],
        }
    }

    /// Sets the body state and phase at t = 0 and clears the work integrals. Legs whose rest foot
    /// is at or below the terrain start in stance where the rest leg meets the terrain (SPEC §5).
    pub fn reset(&mut self, body: BodyState, phase: f64) {
        let s = &mut self.state;
        s.t = 0.0;
        s.y = StateVec::zeros();
        s.y[idx::X] = body.x;
        s.y[idx::Z] = body.z;
        s.y[idx::TH] = body.th;
        s.y[idx::XD] = body.xd;
        s.y[idx::ZD] = body.zd;
        s.y[idx::THD] = body.thd;
        s.y[idx::PHI] = phase.rem_euclid(TAU);
        s.liftoff_loss = 0.0;
        s.foot_ke_loss = 0.0;
        s.slipped = false;
        s.failure = None;
        for i in 0..NUM_LEGS {
            if !self.plant_if_below_ground(i) {
                let s = &mut self.state;
                let (sp, cp) = s.y[idx::PHI].sin_cos();
                let foot = rest_foot(
                    &s.y,
                    &self.rhs.legs[i],
                    &rest_config(&self.rhs.legs[i], self.rhs.omega, sp, cp),
                );
                s.contact[i] = Contact::Swing;
                s.y[idx::FOOT_X + i] = foot.x;
                s.foot_z[i] = foot.y;
            }
        }
        self.events.clear();
        self.keep_events = false;
        self.invalidate();
        self.check_failure();
    }

    /// Height of leg i's rest foot above the terrain under it.
    fn rest_foot_clearance(&self, i: usize) -> f64 {
        let y = &self.state.y;
        let (sp, cp) = y[idx::PHI].sin_cos();
        clearance(&self.terrain, rest_foot(y, &self.rhs.legs[i], &self.rest_of(i, sp, cp)))
    }

    /// If leg i's rest foot is at or below the terrain, puts the leg in stance with its foot where
    /// the rest leg meets the terrain (SPEC §5's start rule) and returns true.
    fn plant_if_below_ground(&mut self, i: usize) -> bool {
        if self.rest_foot_clearance(i) > 0.0 {
            return false;
        }
        let s = &mut self.state;
        let c = &self.rhs.legs[i];
        let (sp, cp) = s.y[idx::PHI].sin_cos();
        let rest = rest_config(c, self.rhs.omega, sp, cp);
        let (st, ct) = s.y[idx::TH].sin_cos();
        let (hp, _) = hip(&s.y, c.r_h, st, ct);
        let a = rest.th0 + s.y[idx::TH];
        let (down, along) = (a.sin(), a.cos());
        // Along the rest leg from the hip to the terrain; on uneven ground, a few fixed-point
        // passes for the height under the moving foot.
        let mut p = hp + rest.l0 * Vector2::new(along, -down);
        for _ in 0..8 {
            let zg = self.terrain.height(p.x);
            let l = if down > 1e-9 { ((hp.y - zg) / down).clamp(0.0, rest.l0) } else { rest.l0 };
            p = hp + l * Vector2::new(along, -down);
        }
        s.contact[i] = Contact::Stick;
        s.y[idx::FOOT_X + i] = p.x;
        s.y[idx::FOOT_VX + i] = 0.0;
        s.foot_z[i] = p.y;
        true
    }

    /// Saves the evolving state.
    pub fn snapshot(&self) -> SimState {
        self.state.clone()
    }

    /// Restores a saved state (including its feedforward pattern). A state that is out of the
    /// failure bounds is reported as failed at once.
    pub fn restore(&mut self, state: &SimState) {
        self.params.set_feedforward(&state.feedforward);
        self.rhs = Rhs::new(&self.params);
        self.state.clone_from(state);
        self.events.clear();
        self.keep_events = false;
        self.invalidate();
        if self.state.failure.is_none() {
            self.check_failure();
        }
    }

    /// Changes the feedforward pattern between steps. The phase is a state, so it stays
    /// continuous; the rest configurations follow the new pattern at once. A swing foot that the
    /// change carries from above the terrain to or below it has crossed the ground from above:
    /// it touches down now, where its new rest leg meets the terrain (as at the start), and the
    /// touchdown is reported among the next step's events. A swing foot that was already below
    /// the ground (after a lift-off) stays in swing, as in SPEC §5.
    pub fn set_feedforward(&mut self, ff: Feedforward) -> Result<(), ParamError> {
        ff.validate()?;
        if ff == self.state.feedforward {
            return Ok(());
        }
        // The touchdown guards of swing legs are their rest feet's clearances: before the change
        // (cached from the last step, as a rule) and after it (cached for the next step).
        let y = self.state.y;
        let ext = self.ext_force(self.state.t);
        let before = match self.g0 {
            Some(g) => g,
            None => self.eval_with_guards(&y, ext).1,
        };
        let old_phi0 = self.params.phi0;
        self.params.set_feedforward(&ff);
        self.state.feedforward = ff;
        self.rhs.set_feedforward(&ff, old_phi0);
        let (k1, now) = self.eval_with_guards(&y, ext);
        self.k1 = Some(k1);
        self.g0 = Some(now);
        if !self.keep_events {
            self.events.clear();
            self.keep_events = true;
        }
        for i in 0..NUM_LEGS {
            let swing = !self.state.contact[i].in_stance();
            if swing && before[i] > 0.0 && now[i] <= 0.0 && self.plant_if_below_ground(i) {
                self.invalidate();
                self.events.push(Event {
                    t: self.state.t,
                    kind: EventKind::Touchdown,
                    leg: Some(Leg::from_index(i)),
                });
            }
        }
        Ok(())
    }

    /// Replaces the terrain.
    pub fn set_terrain(&mut self, terrain: Terrain) -> Result<(), ParamError> {
        terrain.validate()?;
        self.terrain = terrain;
        self.invalidate();
        Ok(())
    }

    /// Schedules a force impulse (times are absolute simulation times).
    pub fn add_impulse(&mut self, impulse: Impulse) -> Result<(), ParamError> {
        let i = impulse;
        check(|| "impulse.magnitude".into(), i.magnitude, i.magnitude.abs() <= 100.0, "[-100, 100]")?;
        check(|| "impulse.direction".into(), i.direction, true, "finite")?;
        check(|| "impulse.start".into(), i.start, true, "finite")?;
        check(|| "impulse.duration".into(), i.duration, i.duration > 0.0, "(0, inf)")?;
        self.impulses.push(impulse);
        self.invalidate();
        Ok(())
    }

    /// Removes all scheduled impulses.
    pub fn clear_impulses(&mut self) {
        self.impulses.clear();
        self.invalidate();
    }

    fn invalidate(&mut self) {
        self.k1 = None;
        self.g0 = None;
    }

    /// Advances by `dt` (a control interval) in fixed RK4 steps of at most `h`, locating events
    /// inside each step. Returns the failure if the body fell; the events are in
    /// [`Simulator::events`].
    pub fn step(&mut self, dt: f64) -> Option<Failure> {
        if !std::mem::take(&mut self.keep_events) {
            self.events.clear();
        }
        if dt > 0.0 {
            self.advance(self.state.t + dt, false);
        }
        self.state.failure
    }

    /// Runs until the next apex (ż crossing zero from above) or `t_max`; returns whether an apex
    /// was reached. The state is then exactly at the apex.
    pub fn run_to_apex(&mut self, t_max: f64) -> bool {
        if !std::mem::take(&mut self.keep_events) {
            self.events.clear();
        }
        self.advance(t_max, true)
    }

    fn ext_force(&self, t: f64) -> Vector2<f64> {
        let mut f = Vector2::zeros();
        for imp in &self.impulses {
            if t >= imp.start && t < imp.start + imp.duration {
                f += imp.force();
            }
        }
        f
    }

    /// The next impulse boundary after t (the vector field is discontinuous in time there).
    fn next_time_boundary(&self, t: f64) -> f64 {
        let mut b = f64::INFINITY;
        for imp in &self.impulses {
            for e in [imp.start, imp.start + imp.duration] {
                if e > t && e < b {
                    b = e;
                }
            }
        }
        b
    }

    #[inline]
    fn f(&self, y: &StateVec, ext: Vector2<f64>) -> StateVec {
        let mode = Mode { contact: &self.state.contact, foot_z: &self.state.foot_z, ext_force: ext };
        derivative(&self.rhs, &mode, y)
    }

    #[inline]
    fn rk4(&self, y: &StateVec, k1: &StateVec, s: f64, ext: Vector2<f64>) -> StateVec {
        self.rk4_with_phase(y, k1, s, ext).0
    }

    /// One RK4 step; also returns sin φ, cos φ at its end (shared with the last stage).
    #[inline]
    fn rk4_with_phase(
        &self,
        y: &StateVec,
        k1: &StateVec,
        s: f64,
        ext: Vector2<f64>,
    ) -> (StateVec, (f64, f64)) {
        let mode = Mode { contact: &self.state.contact, foot_z: &self.state.foot_z, ext_force: ext };
        // φ̇ = ω is constant, so the two midpoint stages have the same φ, bit for bit, and so do
        // the last stage and the step's end, where φ is set to its exact value φ + ω s.
        let y2 = y + k1 * (0.5 * s);
        let mid = y2[idx::PHI].sin_cos();
        let (k2, _) = derivative_and_forces(&self.rhs, &mode, &y2, None, mid);
        let (k3, _) = derivative_and_forces(&self.rhs, &mode, &(y + k2 * (0.5 * s)), None, mid);
        let y4 = y + k3 * s;
        let end = y4[idx::PHI].sin_cos();
        let (k4, _) = derivative_and_forces(&self.rhs, &mode, &y4, None, end);
        let mut y1 = y + (k1 + (k2 + k3) * 2.0 + k4) * (s / 6.0);
        y1[idx::PHI] = y4[idx::PHI];
        (y1, end)
    }

    /// The stance force of leg i at y.
    #[inline]
    fn stance_force(&self, y: &StateVec, i: usize, st: f64, ct: f64, sp: f64, cp: f64) -> LegForce {
        let c = &self.rhs.legs[i];
        let rest = rest_config(c, self.rhs.omega, sp, cp);
        let foot = Vector2::new(y[idx::FOOT_X + i], self.state.foot_z[i]);
        leg_force(y, i, c, &rest, foot, st, ct)
    }

    fn rest_of(&self, i: usize, sp: f64, cp: f64) -> RestConfig {
        rest_config(&self.rhs.legs[i], self.rhs.omega, sp, cp)
    }

    /// Guard j at y. Each crosses zero from above at its event; `INFINITY` means "not armed".
    /// The same values as [`Simulator::eval_with_guards`], for one guard (root finding).
    fn guard(&self, y: &StateVec, j: usize) -> f64 {
        if j == APEX {
            return y[idx::ZD];
        }
        let (st, ct) = y[idx::TH].sin_cos();
        let (sp, cp) = y[idx::PHI].sin_cos();
        let i = j % NUM_LEGS;
        let contact = self.state.contact[i];
        match (j < NUM_LEGS, contact) {
            (true, Contact::Swing) => {
                clearance(&self.terrain, rest_foot_at(y, &self.rhs.legs[i], &self.rest_of(i, sp, cp), st, ct))
            }
            (false, Contact::Swing) => f64::INFINITY,
            (true, _) => self.stance_force(y, i, st, ct, sp, cp).f.y,
            (false, Contact::Slip { .. }) => {
                slip_guard(contact, &self.params.slip, Vector2::zeros(), y[idx::FOOT_VX + i])
            }
            (false, Contact::Stick) if !self.params.slip.enabled => f64::INFINITY,
            (false, Contact::Stick) => {
                let f = self.stance_force(y, i, st, ct, sp, cp).f;
                slip_guard(contact, &self.params.slip, f, 0.0)
            }
        }
    }

    /// f(y) and all guards at y in one pass: the stance legs' forces are computed once.
    fn eval_with_guards(&self, y: &StateVec, ext: Vector2<f64>) -> (StateVec, Guards) {
        self.eval_with_guards_phase(y, ext, y[idx::PHI].sin_cos())
    }

    /// [`Simulator::eval_with_guards`] with sin φ, cos φ at y given.
    fn eval_with_guards_phase(
        &self,
        y: &StateVec,
        ext: Vector2<f64>,
        phase: (f64, f64),
    ) -> (StateVec, Guards) {
        let mode = Mode { contact: &self.state.contact, foot_z: &self.state.foot_z, ext_force: ext };
        let mut grf = [Vector2::zeros(); NUM_LEGS];
        let (dy, trig) = derivative_and_forces(&self.rhs, &mode, y, Some(&mut grf), phase);
        let mut g = [f64::INFINITY; NG];
        let crate::model::Trig { st, ct, sp, cp } = trig;
        let slip = &self.params.slip;
        for i in 0..NUM_LEGS {
            match self.state.contact[i] {
                Contact::Swing => {
                    let foot = rest_foot_at(y, &self.rhs.legs[i], &self.rest_of(i, sp, cp), st, ct);
                    g[i] = clearance(&self.terrain, foot);
                }
                contact => {
                    g[i] = grf[i].y;
                    g[NUM_LEGS + i] = slip_guard(contact, slip, grf[i], y[idx::FOOT_VX + i]);
                }
            }
        }
        g[APEX] = y[idx::ZD];
        (dy, g)
    }

    /// Integrates to `t_end`. With `stop_at_apex`, stops at the first apex and returns true.
    fn advance(&mut self, t_end: f64, stop_at_apex: bool) -> bool {
        let h = self.config.h;
        // Step boundaries stay on the grid t0 + k h of this call, also after events.
        let mut grid_next = (self.state.t + h).min(t_end);
        while self.state.t < t_end && self.state.failure.is_none() {
            let t = self.state.t;
            let tb = self.next_time_boundary(t);
            let t_next = grid_next.min(tb).min(t_end);
            let s = t_next - t;
            if s <= 0.0 {
                grid_next = (grid_next + h).min(t_end);
                continue;
            }
            let ext = self.ext_force(t);
            let y0 = self.state.y;
            let (k1, g0) = match (self.k1, self.g0) {
                (Some(k), Some(g)) => (k, g),
                _ => self.eval_with_guards(&y0, ext),
            };
            let (y1, end_phase) = self.rk4_with_phase(&y0, &k1, s, ext);
            let (f1, g1) = self.eval_with_guards_phase(&y1, ext, end_phase);
            let crossed = |j: usize| g0[j] > 0.0 && g1[j] <= 0.0;
            if !(0..NG).any(crossed) {
                self.accept(y1, f1, t_next, g1, tb);
                if t_next >= grid_next {
                    grid_next = (grid_next + h).min(t_end);
                }
                if !self.finite_and_healthy() {
                    break;
                }
                continue;
            }
            // Dense output: cubic Hermite through (y0, k1) and (y1, f1).
            let herm = |tau: f64| -> StateVec {
                let th = tau / s;
                let th2 = th * th;
                let th3 = th2 * th;
                y0 * (2.0 * th3 - 3.0 * th2 + 1.0)
                    + k1 * (s * (th3 - 2.0 * th2 + th))
                    + y1 * (3.0 * th2 - 2.0 * th3)
                    + f1 * (s * (th3 - th2))
            };
            // The earliest root among the crossing guards, on the dense output (itself accurate to
            // O(h^4) ~ 1e-8 in time: the refinement below does the rest).
            let mut first: Option<(usize, f64)> = None;
            for j in (0..NG).filter(|&j| crossed(j)) {
                let tau = illinois(|tau| self.guard(&herm(tau), j), 0.0, s, g0[j], g1[j], 10.0 * EVENT_TOL);
                if first.is_none_or(|(_, t0)| tau < t0) {
                    first = Some((j, tau));
                }
            }
            let (j, tau_h) = first.expect("a crossing guard has a root");
            // The guard's local slope on the dense output.
            let slope = {
                let e = 1e-7 * s;
                let (a, b) = ((tau_h - e).max(0.0), (tau_h + e).min(s));
                (self.guard(&herm(b), j) - self.guard(&herm(a), j)) / (b - a)
            };
            // Refine on the RK4 map itself, so the event state is the integrator's own.
            let (tau, ye) = self.refine(&y0, &k1, s, ext, j, tau_h, slope, &y1);
            self.state.y = ye;
            self.state.t = t + tau;
            self.invalidate();
            if self.passes_riser(j) {
                continue;
            }
            let leg = if j == APEX { None } else { Some(Leg::from_index(j % NUM_LEGS)) };
            let kind = self.apply_event(j);
            if kind == EventKind::Apex {
                // ż sits at the root, a rounding error from either side: it may not fire again
                // before it has been positive.
                let (f, mut g) = self.eval_with_guards(&self.state.y, self.ext_force(self.state.t));
                g[APEX] = g[APEX].min(0.0);
                self.k1 = Some(f);
                self.g0 = Some(g);
            }
            self.events.push(Event { t: self.state.t, kind, leg });
            if !self.finite_and_healthy() {
                break;
            }
            if self.events.len() > MAX_EVENTS_PER_STEP {
                self.state.failure = Some(Failure::EventStorm);
                break;
            }
            if stop_at_apex && kind == EventKind::Apex {
                self.wrap_phase();
                return true;
            }
        }
        self.wrap_phase();
        false
    }

    fn accept(&mut self, y1: StateVec, f1: StateVec, t_next: f64, g1: Guards, tb: f64) {
        self.state.y = y1;
        self.state.t = t_next;
        if t_next >= tb {
            // The external force changes here: the cached stage is stale.
            self.invalidate();
        } else {
            self.k1 = Some(f1);
            self.g0 = Some(g1);
        }
    }

    /// Locates the root of guard j on the RK4 map τ ↦ RK4(y0, τ). It starts at the dense-output
    /// root; once a Newton correction δ (with the dense-output slope, then secants of the probes)
    /// is below `CORRECTION_MAX`, the event state is the RK4 state at τ moved by δ along ẏ. Usually
    /// one probe does it. The map from state to event stays smooth (the analysis differentiates
    /// it). Guards that jump (a foot meeting a riser) fall back to bisection of the bracket.
    #[allow(clippy::too_many_arguments)]
    fn refine(
        &self,
        y0: &StateVec,
        k1: &StateVec,
        s: f64,
        ext: Vector2<f64>,
        j: usize,
        tau_h: f64,
        slope: f64,
        y1: &StateVec,
    ) -> (f64, StateVec) {
        let (mut lo, mut hi) = (0.0, s);
        let (mut best_tau, mut best_y) = (s, *y1);
        let newton_ok = slope.is_finite() && slope < 0.0;
        let mut slope = slope;
        let mut prev: Option<(f64, f64)> = None;
        let mut tau = tau_h;
        for iter in 0..64 {
            let y = self.rk4(y0, k1, tau, ext);
            let g = self.guard(&y, j);
            if let Some((tp, gp)) = prev {
                // Secant on the integrator's own guard values, once there are two.
                let sec = (g - gp) / (tau - tp);
                if sec.is_finite() && sec < 0.0 {
                    slope = sec;
                }
            }
            prev = Some((tau, g));
            if g <= 0.0 {
                hi = tau;
                best_tau = tau;
                best_y = y;
            } else {
                lo = tau;
            }
            if newton_ok && iter < 6 {
                // A hair past the root, so that the apex (no mode change) lands on the crossed side.
                let delta = -g / slope + 1e-3 * EVENT_TOL;
                let next = tau + delta;
                if delta.abs() <= CORRECTION_MAX && next >= 0.0 && next <= s + EVENT_TOL {
                    let dy = self.f(&y, ext);
                    return (next, y + dy * delta);
                }
                tau = if next > lo && next < hi { next } else { 0.5 * (lo + hi) };
            } else {
                if hi - lo <= EVENT_TOL {
                    break;
                }
                tau = 0.5 * (lo + hi);
            }
        }
        (best_tau, best_y)
    }

    /// With [`RiserContact::PassThrough`], a swing foot whose touchdown guard j fell through zero
    /// because it crossed onto the face of a step is no touchdown: the leg stays in swing, its
    /// guard now negative (the foot inside the step) until the foot has come up above the tread.
    /// As for the apex, the guard sits at a jump and may not fire again before it has been
    /// positive. Returns whether that was the case (nothing else changes).
    fn passes_riser(&mut self, j: usize) -> bool {
        if self.config.riser != RiserContact::PassThrough
            || j >= NUM_LEGS
            || self.state.contact[j].in_stance()
        {
            return false;
        }
        let y = self.state.y;
        let (sp, cp) = y[idx::PHI].sin_cos();
        let foot = rest_foot(&y, &self.rhs.legs[j], &self.rest_of(j, sp, cp));
        if !self.terrain.on_riser(foot.x, foot.y) {
            return false;
        }
        let (f, mut g) = self.eval_with_guards(&y, self.ext_force(self.state.t));
        g[j] = g[j].min(0.0);
        self.k1 = Some(f);
        self.g0 = Some(g);
        true
    }

    /// The reset map of event j at the current state.
    fn apply_event(&mut self, j: usize) -> EventKind {
        if j == APEX {
            return EventKind::Apex;
        }
        let i = j % NUM_LEGS;
        let y = self.state.y;
        let (st, ct) = y[idx::TH].sin_cos();
        let (sp, cp) = y[idx::PHI].sin_cos();
        let contact = self.state.contact[i];
        let kind = match (j < NUM_LEGS, contact) {
            (true, Contact::Swing) => {
                // Touchdown: the foot is fixed where the rest leg puts it (Δl = Δθ = 0).
                let foot = rest_foot(&y, &self.rhs.legs[i], &self.rest_of(i, sp, cp));
                self.state.y[idx::FOOT_X + i] = foot.x;
                self.state.y[idx::FOOT_VX + i] = 0.0;
                self.state.foot_z[i] = foot.y;
                self.state.contact[i] = Contact::Stick;
                EventKind::Touchdown
            }
            (true, _) => {
                // Lift-off: the massless leg snaps back to rest; its spring energy is released.
                let lf = self.stance_force(&y, i, st, ct, sp, cp);
                let c = &self.rhs.legs[i];
                self.state.liftoff_loss += 0.5 * c.k_l * lf.dl * lf.dl + 0.5 * c.k_h * lf.dth * lf.dth;
                let v = y[idx::FOOT_VX + i];
                self.state.foot_ke_loss += 0.5 * self.rhs.foot_mass * v * v;
                self.state.y[idx::FOOT_VX + i] = 0.0;
                self.state.contact[i] = Contact::Swing;
                EventKind::Liftoff
            }
            (false, Contact::Stick) => {
                let f = self.stance_force(&y, i, st, ct, sp, cp).f;
                self.state.contact[i] = Contact::Slip { dir: if f.x > 0.0 { -1 } else { 1 } };
                self.state.slipped = true;
                EventKind::SlipStart
            }
            (false, Contact::Slip { .. }) => {
                let f = self.stance_force(&y, i, st, ct, sp, cp).f;
                self.state.y[idx::FOOT_VX + i] = 0.0;
                if f.x.abs() <= self.params.slip.mu_static * f.y {
                    self.state.contact[i] = Contact::Stick;
                    EventKind::SlipStop
                } else {
                    self.state.contact[i] = Contact::Slip { dir: if f.x > 0.0 { -1 } else { 1 } };
                    EventKind::SlipReverse
                }
            }
            (false, Contact::Swing) => unreachable!("slip guards of swing legs are never armed"),
        };
        kind
    }

    fn wrap_phase(&mut self) {
        let phi = &mut self.state.y[idx::PHI];
        if *phi >= TAU || *phi < 0.0 {
            *phi = phi.rem_euclid(TAU);
            self.invalidate();
        }
    }

    fn finite_and_healthy(&mut self) -> bool {
        self.check_failure();
        self.state.failure.is_none()
    }

    fn check_failure(&mut self) {
        let y = &self.state.y;
        // The body, phase and feet: every other state is an integral of these.
        if !y.fixed_rows::<{ idx::W_LEG }>(0).iter().all(|v| v.is_finite()) {
            self.state.failure = Some(Failure::NonFinite);
            return;
        }
        let b = self.config.bounds;
        let above = y[idx::Z] - self.terrain.height(y[idx::X]);
        if above < b.min_height || above > b.max_height {
            self.state.failure = Some(Failure::HeightOutOfBounds);
            return;
        }
        if y[idx::TH].abs() > b.max_pitch {
            self.state.failure = Some(Failure::PitchOutOfBounds);
            return;
        }
        // On flat ground, no hip is below it while z > max |r_h| |θ_b| ≥ max |r_h sin θ_b|.
        if matches!(self.terrain, Terrain::Flat) && y[idx::Z] > self.max_hip_offset * y[idx::TH].abs() {
            return;
        }
        let (st, ct) = y[idx::TH].sin_cos();
        for leg in Leg::ALL {
            let (hp, _) = hip(y, self.rhs.legs[leg.index()].r_h, st, ct);
            if hp.y < self.terrain.height(hp.x) {
                self.state.failure = Some(Failure::HipBelowGround(leg));
                return;
            }
        }
    }

    // ---- Read-outs -------------------------------------------------------------------------

    /// The force of every leg on the body (zero in swing), with its spring and power terms.
    pub fn leg_forces(&self) -> [LegForce; NUM_LEGS] {
        let y = &self.state.y;
        let (st, ct) = y[idx::TH].sin_cos();
        let (sp, cp) = y[idx::PHI].sin_cos();
        let mut out = [LegForce::default(); NUM_LEGS];
        for (i, o) in out.iter_mut().enumerate() {
            if self.state.contact[i].in_stance() {
                *o = self.stance_force(y, i, st, ct, sp, cp);
            }
        }
        out
    }

    /// Foot positions (stance: the contact point; swing: the rest-configuration foot).
    pub fn foot_positions(&self) -> [Vector2<f64>; NUM_LEGS] {
        let y = &self.state.y;
        let (sp, cp) = y[idx::PHI].sin_cos();
        let mut out = [Vector2::zeros(); NUM_LEGS];
        for (i, o) in out.iter_mut().enumerate() {
            *o = if self.state.contact[i].in_stance() {
                Vector2::new(y[idx::FOOT_X + i], self.state.foot_z[i])
            } else {
                rest_foot(y, &self.rhs.legs[i], &self.rest_of(i, sp, cp))
            };
        }
        out
    }

    /// Hip positions.
    pub fn hip_positions(&self) -> [Vector2<f64>; NUM_LEGS] {
        let y = &self.state.y;
        let (st, ct) = y[idx::TH].sin_cos();
        let mut out = [Vector2::zeros(); NUM_LEGS];
        for (i, o) in out.iter_mut().enumerate() {
            *o = hip(y, self.rhs.legs[i].r_h, st, ct).0;
        }
        out
    }

    /// The current energy account (SPEC §7).
    pub fn energy(&self) -> EnergyAccount {
        let y = &self.state.y;
        let mut spring = 0.0;
        let mut foot_ke = 0.0;
        for (i, lf) in self.leg_forces().iter().enumerate() {
            if self.state.contact[i].in_stance() {
                let c = &self.rhs.legs[i];
                spring += 0.5 * c.k_l * lf.dl * lf.dl + 0.5 * c.k_h * lf.dth * lf.dth;
                let v = y[idx::FOOT_VX + i];
                foot_ke += 0.5 * self.rhs.foot_mass * v * v;
            }
        }
        let sum = |k: usize| (0..NUM_LEGS).map(|i| y[k + i]).sum::<f64>();
        EnergyAccount {
            body: self.body().energy(self.rhs.j),
            spring,
            foot_kinetic: foot_ke,
            leg_work: sum(idx::W_LEG),
            hip_work: sum(idx::W_HIP),
            positive_work: sum(idx::W_LEG_POS) + sum(idx::W_HIP_POS),
            damper_loss: y[idx::DAMP],
            friction_loss: y[idx::FRICTION],
            liftoff_loss: self.state.liftoff_loss + self.state.foot_ke_loss,
            external_work: y[idx::EXT_WORK],
        }
    }

    /// Positive actuator work of all legs and hips since reset (the numerator of eq. 9).
    pub fn positive_work(&self) -> f64 {
        let y = &self.state.y;
        (0..NUM_LEGS).map(|i| y[idx::W_LEG_POS + i] + y[idx::W_HIP_POS + i]).sum()
    }

    /// Per-leg actuator work since reset: (leg, hip, positive leg, positive hip).
    pub fn leg_work(&self) -> [[f64; 4]; NUM_LEGS] {
        let y = &self.state.y;
        let mut out = [[0.0; 4]; NUM_LEGS];
        for (i, o) in out.iter_mut().enumerate() {
            *o = [y[idx::W_LEG + i], y[idx::W_HIP + i], y[idx::W_LEG_POS + i], y[idx::W_HIP_POS + i]];
        }
        out
    }
}

/// The energy account of SPEC §7: `body + spring + foot_kinetic − leg_work − hip_work
/// + damper_loss + friction_loss + liftoff_loss − external_work` is constant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnergyAccount {
    /// Body mechanical energy E.
    pub body: f64,
    /// Energy in the stance legs' and hips' springs.
    pub spring: f64,
    /// Kinetic energy of slipping foot masses.
    pub foot_kinetic: f64,
    /// Leg actuator work since reset.
    pub leg_work: f64,
    /// Hip actuator work since reset.
    pub hip_work: f64,
    /// Positive actuator work (the COT numerator, eq. 9).
    pub positive_work: f64,
    /// Damper dissipation.
    pub damper_loss: f64,
    /// Friction dissipation of slipping feet.
    pub friction_loss: f64,
    /// Spring energy (and slipping-foot kinetic energy) released at lift-offs.
    pub liftoff_loss: f64,
    /// Work of external impulses.
    pub external_work: f64,
}

impl EnergyAccount {
    /// The conserved total: constant to integrator accuracy.
    pub fn total(&self) -> f64 {
        self.body + self.spring + self.foot_kinetic - self.leg_work - self.hip_work
            + self.damper_loss
            + self.friction_loss
            + self.liftoff_loss
            - self.external_work
    }
}

/// The touchdown guard: a swing foot's height above the terrain under it.
#[inline]
fn clearance(terrain: &Terrain, foot: Vector2<f64>) -> f64 {
    foot.y - terrain.height(foot.x)
}

/// The slip guard of a stance leg with ground reaction `f` and foot velocity `v`: a sticking foot
/// leaves the friction cone (μ_s f_z − |f_x| falls through zero), a sliding foot stops (dir · v
/// falls through zero); not armed with the slip model off.
#[inline]
fn slip_guard(contact: Contact, slip: &SlipParams, f: Vector2<f64>, v: f64) -> f64 {
    match contact {
        Contact::Slip { dir } => f64::from(dir) * v,
        Contact::Stick if slip.enabled => slip.mu_static * f.y - f.x.abs(),
        _ => f64::INFINITY,
    }
}

/// Regula falsi with the Illinois modification on a bracket with f(a) > 0 ≥ f(b); returns a point
/// on the f ≤ 0 side within `tol` of the root.
fn illinois(
    mut f: impl FnMut(f64) -> f64,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
    tol: f64,
) -> f64 {
    let mut side = 0;
    for _ in 0..100 {
        if b - a <= tol {
            break;
        }
        let mut c = if fa.is_finite() && fb.is_finite() && fa != fb {
            (a * fb - b * fa) / (fb - fa)
        } else {
            f64::NAN
        };
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if fc <= 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
        if fc == 0.0 {
            break;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn illinois_finds_root_on_crossed_side() {
        let r = illinois(|t| 0.3 - t, 0.0, 1.0, 0.3, -0.7, 1e-14);
        assert!((r - 0.3).abs() < 1e-13 && 0.3 - r <= 0.0);
        // A discontinuous guard: converges to the jump.
        let r = illinois(|t| if t < 0.42 { 1.0 } else { -1.0 }, 0.0, 1.0, 1.0, -1.0, 1e-12);
        assert!((r - 0.42).abs() < 1e-11);
    }

    #[test]
    fn starts_with_feet_below_ground_in_stance() {
        let mut sim = Simulator::new(ModelParams::default()).unwrap();
        // At φ = 0 the left tripod's rest feet touch the ground at z = 1 (SPEC §3).
        sim.reset(BodyState { z: 0.9, ..Default::default() }, 0.0);
        assert!(sim.contacts()[..3].iter().all(|c| c.in_stance()));
        for leg in [Leg::LF, Leg::RM, Leg::LH] {
            let i = leg.index();
            assert!(sim.state().foot_z[i].abs() < 1e-12);
            assert!(sim.leg_forces()[i].dl < 0.0, "compressed at the start");
        }
        sim.reset(BodyState { z: 1.5, ..Default::default() }, 0.0);
        assert!(sim.contacts().iter().all(|c| !c.in_stance()));
    }

    #[test]
    fn free_fall_is_exact_and_touchdown_is_located() {
        let mut sim = Simulator::new(ModelParams::default()).unwrap();
        sim.reset(BodyState { z: 1.5, ..Default::default() }, 0.0);
        sim.step(0.05);
        // Parabola: RK4 is exact for it.
        assert!((sim.body().z - (1.5 - 0.5 * 0.05 * 0.05)).abs() < 1e-14);
        let mut td = None;
        for _ in 0..20000 {
            sim.step(1e-4);
            if let Some(e) = sim.events().iter().find(|e| e.kind == EventKind::Touchdown) {
                td = Some(*e);
                break;
            }
        }
        let td = td.expect("a touchdown");
        // At touchdown the foot is on the ground and the leg at rest: within 1e-4 of it, the
        // springs are barely deflected.
        let leg = td.leg.unwrap().index();
        let lf = sim.leg_forces()[leg];
        assert!(sim.state().foot_z[leg].abs() < 1e-9, "foot z {}", sim.state().foot_z[leg]);
        assert!(lf.dl.abs() < 1e-3 && lf.dth.abs() < 1e-3, "{lf:?}");
        assert!(td.t > sim.time() - 1e-4 - 1e-12 && td.t <= sim.time());
    }

    #[test]
    fn snapshot_restore_is_exact() {
        let mut sim = Simulator::new(ModelParams::with(0.5, 0.175 * std::f64::consts::PI, 0.0)).unwrap();
        sim.reset(BodyState { z: 1.05, xd: 0.9, ..Default::default() }, 2.5);
        sim.step(1.3);
        let snap = sim.snapshot();
        sim.step(2.0);
        let a = sim.snapshot();
        sim.restore(&snap);
        sim.step(2.0);
        assert_eq!(sim.snapshot(), a);
    }

    #[test]
    fn rejects_bad_config() {
        let cfg = SimConfig { h: -1.0, ..Default::default() };
        let e = Simulator::with_config(ModelParams::default(), Terrain::Flat, cfg).unwrap_err();
        assert_eq!(e.field, "h");
    }
}
