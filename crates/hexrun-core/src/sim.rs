//! The stepping engine: fixed-step RK4 with touchdown, lift-off, stick/slip and apex events
//! located inside the step on the step's dense output, then on the RK4 map itself.

pub use crate::events::{Event, EventKind, EVENT_TOL};
use crate::events::{Guard, Guards};
use crate::isa::dispatched;
use crate::model::sin_cos1;
use crate::model::{
    derivative, eval_lanes, head, hip, idx, leg_force, phase_offset_trig, rest_config, rest_foot, rest_lanes,
    Contact, Head, Leg, LegForce, Mode, RestConfig, RestLanes, Rhs, StateVec, Trig, NUM_LEGS,
};
use crate::params::{check, Feedforward, ModelParams, ParamError};
use crate::terrain::{RiserContact, Terrain, TerrainHint};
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
    /// Where an event's time and state come from. Default [`EventLocation::Rk4Map`].
    pub events: EventLocation,
}

/// How the engine locates an event inside an RK4 step. Both start from the earliest root of the
/// crossing guards on the step's dense output (the cubic Hermite through the step's ends and
/// slopes), found by regula falsi (Illinois).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum EventLocation {
    /// The root is refined on the RK4 map τ ↦ RK4(y0, τ) to [`EVENT_TOL`], so that the event
    /// state is the integrator's own (usually one extra RK4 evaluation, a probe, per event), and
    /// the steps after the event stay on the grid t0 + k h of the call (the rest of the cut step
    /// is a step of its own). The research default.
    #[default]
    Rk4Map,
    /// The root is bracketed on the dense output to 1e-6 in time and taken at the bracket's chord
    /// (within ~1e-12 of the root, and smooth in the step's start); the event state is the dense
    /// output there (its error O(h⁴), the order of the integrator's own), and the next step is a
    /// full step of h from the event: no probe, and about half a step less per event. The RL
    /// envs' choice.
    DenseOutput,
}

impl EventLocation {
    /// The setting's name: "rk4_map" or "dense_output".
    pub fn name(self) -> &'static str {
        match self {
            EventLocation::Rk4Map => "rk4_map",
            EventLocation::DenseOutput => "dense_output",
        }
    }
}

/// The events at which [`Simulator::run_to_event`] stops early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StopAt {
    /// At an apex (ż crossing zero from above).
    pub apex: bool,
    /// At the touchdown of a tripod: a leg touches down (and stays down: not a touch and go)
    /// while no other leg of its tripod is in stance, i.e. the tripod's first foot lands.
    pub tripod_touchdown: bool,
    /// Whether the phase is wrapped into [0, 2π) at the stop (as [`Simulator::run_to_apex`]
    /// does; [`Simulator::run_to_event`] never does).
    pub wrap: bool,
}

impl StopAt {
    /// No early stop.
    pub const NONE: StopAt = StopAt { apex: false, tripod_touchdown: false, wrap: true };
    /// At the next apex (as [`Simulator::run_to_apex`]).
    pub const APEX: StopAt = StopAt { apex: true, ..StopAt::NONE };
    /// At the next apex or tripod touchdown, whichever comes first.
    pub const APEX_OR_TOUCHDOWN: StopAt = StopAt { apex: true, tripod_touchdown: true, wrap: false };

    /// Whether an event of `kind` of `leg`, with the contacts after it, ends the call.
    #[inline]
    fn stops_at(&self, kind: EventKind, leg: Option<Leg>, contact: &[Contact; NUM_LEGS]) -> bool {
        match (kind, leg) {
            (EventKind::Apex, _) => self.apex,
            (EventKind::Touchdown, Some(leg)) if self.tripod_touchdown => Leg::ALL
                .iter()
                .all(|&l| l == leg || l.tripod() != leg.tripod() || !contact[l.index()].in_stance()),
            _ => false,
        }
    }
}

/// The smallest RK4 step accepted: 10,000 steps per half stride of the paper gait, far below what
/// any accuracy asks (SPEC §9's fixed points are within 1e-9 of their h → 0 limit at h ≈ 0.01);
/// a smaller step only makes every call slower (a fixed-point search at 1e-4 takes about a second).
pub const H_MIN: f64 = 1e-4;
/// The largest RK4 step accepted (4 steps per stance phase of the fastest gaits).
pub const H_MAX: f64 = 0.1;
/// [`H_MIN`] and [`H_MAX`] as the error message writes them (a test holds them together).
const H_ALLOWED: &str = "[1e-4, 0.1]";

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            h: 0.025,
            bounds: FailureBounds::default(),
            riser: RiserContact::Face,
            events: EventLocation::Rk4Map,
        }
    }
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
    /// More events in one RK4 step than the engine accepts (a chattering contact: Zeno).
    EventStorm,
    /// The time is so large that a step of `h` no longer changes it (t + h == t).
    TimeOutOfRange,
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
            Failure::TimeOutOfRange => "time_out_of_range",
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

/// A state recorded at a frame time (see [`Simulator::record_frames`]), with the external force
/// acting then (for drawing pushes).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// The state at the frame time, in the contact mode in force then.
    pub state: SimState,
    /// The external force on the COM (÷ m g) at that time.
    pub ext_force: Vector2<f64>,
}

/// Frame recording: the grid `start + k every` and the frames taken since the last take.
#[derive(Clone, Debug)]
struct FrameGrid {
    every: f64,
    start: f64,
    next: u64,
    frames: Vec<Frame>,
}

/// Most events located within one RK4 step of `h` before the engine reports `EventStorm`: 13
/// guards, each of which fires about once in a healthy step; more is a contact chattering (Zeno).
const MAX_EVENTS_PER_RK4_STEP: usize = 64;

/// Work counters of a simulator since it was built (for benchmarks and profiles; not part of
/// the state: [`Simulator::restore`] leaves them alone).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorkCounters {
    /// RK4 steps taken (full or cut short by an event).
    pub rk4_steps: u64,
    /// Extra RK4 evaluations made to locate events on the integrator's map.
    pub event_probes: u64,
    /// Events located (including apexes).
    pub events: u64,
}

/// An RK4 step's end: the state, ẏ and the guards there, sin/cos of θ_b and φ there.
pub(crate) struct Stepped {
    y1: StateVec,
    f1: StateVec,
    g1: Guards,
    trig1: Trig,
}

/// The hexapod simulator.
#[derive(Clone, Debug)]
pub struct Simulator {
    counters: WorkCounters,
    terrain_hint: TerrainHint,
    pub(crate) params: ModelParams,
    terrain: Terrain,
    config: SimConfig,
    impulses: Vec<Impulse>,
    pub(crate) rhs: Rhs,
    pub(crate) state: SimState,
    events: Vec<Event>,
    /// f(y) at the current state in the current mode (first stage of the next step).
    pub(crate) k1: Option<StateVec>,
    /// Guards at the current state.
    pub(crate) g0: Option<Guards>,
    /// Events recorded between steps (touchdowns caused by a feedforward change) that the next
    /// step reports instead of clearing.
    keep_events: bool,
    /// max |r_h| over the legs (for the quick hip-below-ground check).
    max_hip_offset: f64,
    /// Frame recording, when on.
    frames: Option<Box<FrameGrid>>,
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
        check(|| "h".into(), config.h, (H_MIN..=H_MAX).contains(&config.h), H_ALLOWED)?;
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
            counters: WorkCounters::default(),
            terrain_hint: TerrainHint::default(),
            rhs: Rhs::new(&params),
            params,
            terrain,
            config,
            impulses: Vec::new(),
            state,
            events: Vec::with_capacity(4 * MAX_EVENTS_PER_RK4_STEP),
            k1: None,
            g0: None,
            keep_events: false,
            max_hip_offset: params.legs.iter().map(|l| l.r_h.abs()).fold(0.0, f64::max),
            frames: None,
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
    /// Work done since the simulator was built.
    pub fn counters(&self) -> WorkCounters {
        self.counters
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
                let (sp, cp) = sin_cos1(s.y[idx::PHI]);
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
        self.restart_frames();
    }

    /// Height of leg i's rest foot above the terrain under it.
    fn rest_foot_clearance(&self, i: usize) -> f64 {
        let y = &self.state.y;
        let (sp, cp) = sin_cos1(y[idx::PHI]);
        let foot = rest_foot(y, &self.rhs.legs[i], &self.rest_of(i, sp, cp));
        foot.y - self.terrain_height(foot.x)
    }

    /// If leg i's rest foot is at or below the terrain, puts the leg in stance with its foot where
    /// the rest leg meets the terrain (SPEC §5's start rule) and returns true.
    fn plant_if_below_ground(&mut self, i: usize) -> bool {
        if self.rest_foot_clearance(i) > 0.0 {
            return false;
        }
        let s = &mut self.state;
        let c = &self.rhs.legs[i];
        let (sp, cp) = sin_cos1(s.y[idx::PHI]);
        let rest = rest_config(c, self.rhs.omega, sp, cp);
        let (st, ct) = sin_cos1(s.y[idx::TH]);
        let (hp, _) = hip(&s.y, c.r_h, st, ct);
        let a = rest.th0 + s.y[idx::TH];
        let (down, along) = sin_cos1(a);
        // Along the rest leg from the hip to the terrain; on uneven ground, a few fixed-point
        // passes for the height under the moving foot (a pass that leaves the foot where it was
        // is a fixed point: the passes left would not move it either).
        let mut p = hp + rest.l0 * Vector2::new(along, -down);
        for _ in 0..8 {
            let zg = self.terrain.height(p.x);
            let l = if down > 1e-9 { ((hp.y - zg) / down).clamp(0.0, rest.l0) } else { rest.l0 };
            let next = hp + l * Vector2::new(along, -down);
            if next == p {
                break;
            }
            p = next;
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
        self.restart_frames();
    }

    /// Changes the feedforward pattern between steps. The phase is a state, so it stays
    /// continuous; the rest configurations follow the new pattern at once, and so do the legs'
    /// forces. The change can carry a contact guard across zero from above (SPEC §5), which is
    /// then an event now, reported among the next step's events:
    /// - a swing foot carried from above the terrain to or below it touches down, where its new
    ///   rest leg meets the terrain (as at the start); one that was already below the ground
    ///   (after a lift-off) stays in swing, as in SPEC §5;
    /// - a stance leg whose vertical force the change carries from pushing (f_z > 0) to zero or
    ///   pulling (f_z ≤ 0) lifts off: the ground cannot pull a foot. A leg already at f_z ≤ 0
    ///   before the change (a damped leg just after its touchdown) stays, as without a change.
    pub fn set_feedforward(&mut self, ff: Feedforward) -> Result<(), ParamError> {
        ff.validate()?;
        if ff != self.state.feedforward {
            self.change_feedforward(ff);
        }
        Ok(())
    }

    dispatched! {
        /// [`Simulator::change_feedforward_impl`], compiled for the CPU (a controller changes the
        /// pattern at every step).
        fn change_feedforward(&mut self, ff: Feedforward) -> () => change_feedforward_impl
    }

    /// Changes the feedforward pattern to `ff` (valid, and not the one in force).
    #[inline(always)]
    fn change_feedforward_impl(&mut self, ff: Feedforward) {
        // The touchdown guards of swing legs are their rest feet's clearances: before the change
        // (cached from the last step, as a rule) and after it (cached for the next step).
        let ext = self.ext_force(self.state.t);
        let before = match self.g0 {
            Some(g) => g,
            None => self.eval_with_guards_impl(&self.state.y, ext).1,
        };
        // The stance legs' rest configurations before the change (and, at the same phase, after it).
        let (sp, cp) = sin_cos1(self.state.y[idx::PHI]);
        let old_rest = rest_lanes(&self.rhs, sp, cp);
        let old_phi0 = self.params.phi0;
        self.params.set_feedforward(&ff);
        self.state.feedforward = ff;
        let offsets = (ff.phi0 != old_phi0).then(|| phase_offset_trig(ff.phi0));
        self.rhs.set_feedforward(&ff, offsets);
        let new_rest = rest_lanes(&self.rhs, sp, cp);
        let (k1, now, _, shape) =
            self.eval_with_guards_phase(&self.state.y, &self.mode(ext), (sp, cp), &new_rest);
        // The actuators move the rest points at once under the stance legs, whose lengths and
        // angles the change leaves alone: the work they do is the springs' change of energy
        // (SPEC §7's balance keeps closing, and the COT counts it).
        for i in 0..NUM_LEGS {
            if !self.state.contact[i].in_stance() {
                continue;
            }
            let c = &self.rhs.legs[i];
            let (l, th) = (shape.l[i], shape.theta[i]);
            let leg = rest_jump_work(c.k_l, l - old_rest.l0[i], l - new_rest.l0[i]);
            let hip = rest_jump_work(c.k_h, th - old_rest.th0[i], th - new_rest.th0[i]);
            self.book_rest_jump(i, leg, hip);
        }
        self.k1 = Some(k1);
        self.g0 = Some(now);
        if !self.keep_events {
            self.events.clear();
            self.keep_events = true;
        }
        // Each leg's contact guard depends on the body state and that leg alone, so `now` stays
        // valid for the others while one leg changes its contact.
        for leg in Leg::ALL {
            let g = Guard::Contact(leg);
            if !Self::crossed(&before, &now, g) {
                continue;
            }
            let i = leg.index();
            let kind = if self.state.contact[i].in_stance() {
                self.apply_event(g)
            } else if self.plant_if_below_ground(i) {
                // The rest leg reached the ground during the change, and the rest of the change
                // compressed the spring: that is actuator work too.
                let trig = Trig::of(self.state.y[idx::TH], self.state.y[idx::PHI]);
                let lf = self.stance_force(&self.state.y, i, &trig);
                let c = &self.rhs.legs[i];
                self.book_rest_jump(i, rest_jump_work(c.k_l, 0.0, lf.dl), rest_jump_work(c.k_h, 0.0, lf.dth));
                EventKind::Touchdown
            } else {
                continue;
            };
            self.invalidate();
            let foot = Some(self.foot_of(leg.index()));
            self.events.push(Event { t: self.state.t, kind, leg: Some(leg), foot });
        }
    }

    /// Adds leg i's actuator work of a change of the rest configuration: (work, positive part)
    /// of its leg and of its hip.
    fn book_rest_jump(&mut self, i: usize, (w_leg, pos_leg): (f64, f64), (w_hip, pos_hip): (f64, f64)) {
        let y = &mut self.state.y;
        y[idx::W_LEG + i] += w_leg;
        y[idx::W_LEG_POS + i] += pos_leg;
        y[idx::W_HIP + i] += w_hip;
        y[idx::W_HIP_POS + i] += pos_hip;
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

    /// The scheduled force impulses.
    pub fn impulses(&self) -> &[Impulse] {
        &self.impulses
    }

    /// Removes all scheduled impulses.
    pub fn clear_impulses(&mut self) {
        self.impulses.clear();
        self.invalidate();
    }

    /// Records the state every `every` time units from now on (`None` stops): the current state
    /// is the first frame, then one at each `t + k every` the integration passes, taken from the
    /// dense output of the steps the engine takes anyway (never by splitting a step), so a
    /// rollout is bit for bit the same with recording on. [`Simulator::reset`] and
    /// [`Simulator::restore`] drop the frames not taken yet and restart the grid there.
    pub fn record_frames(&mut self, every: Option<f64>) -> Result<(), ParamError> {
        self.frames = match every {
            None => None,
            Some(e) => {
                check(|| "frame interval".into(), e, e > 0.0 && e.is_finite(), "(0, inf)")?;
                Some(Box::new(FrameGrid { every: e, start: 0.0, next: 0, frames: Vec::new() }))
            }
        };
        self.restart_frames();
        Ok(())
    }

    /// The frames recorded since the last call, in time order.
    pub fn take_frames(&mut self) -> Vec<Frame> {
        self.frames.as_deref_mut().map(|g| std::mem::take(&mut g.frames)).unwrap_or_default()
    }

    /// The current state as a frame.
    pub fn frame(&self) -> Frame {
        Frame { state: self.state.clone(), ext_force: self.ext_force(self.state.t) }
    }

    fn restart_frames(&mut self) {
        let frame = self.frames.is_some().then(|| self.frame());
        if let (Some(g), Some(f)) = (self.frames.as_deref_mut(), frame) {
            g.frames.clear();
            g.start = f.state.t;
            g.next = 1;
            g.frames.push(f);
        }
    }

    /// Records the frames due in (t0, upto] of a step of length s from the current state and
    /// first stage to `st`, on its dense output, in the contact mode in force.
    fn sample_frames(&mut self, t0: f64, s: f64, st: &Stepped, upto: f64, ext: Vector2<f64>) {
        let (Some(g), Some(k1)) = (self.frames.as_deref_mut(), self.k1.as_ref()) else { return };
        loop {
            let tk = g.start + g.next as f64 * g.every;
            if tk > upto {
                break;
            }
            let mut state = self.state.clone();
            state.t = tk;
            state.y = hermite(&self.state.y, k1, &st.y1, &st.f1, s, tk - t0);
            g.frames.push(Frame { state, ext_force: ext });
            g.next += 1;
        }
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
            self.advance(self.state.t + dt, StopAt::NONE, u64::MAX);
        }
        self.state.failure
    }

    /// Integrates towards `t_end` (absolute time) as one [`Simulator::step`] call to `t_end` would,
    /// but stops at the first event that `stop` names and returns true (the event is the last of
    /// [`Simulator::events`]). The phase is not wrapped at such a stop (it is when `t_end` is
    /// reached, as [`Simulator::step`] does): with [`EventLocation::DenseOutput`], whose RK4 grid
    /// restarts at every event anyway, a call from the stop on continues bit for bit as the run
    /// without the stop would have.
    pub fn run_to_event(&mut self, t_end: f64, stop: StopAt) -> bool {
        if !std::mem::take(&mut self.keep_events) {
            self.events.clear();
        }
        self.advance(t_end, StopAt { wrap: false, ..stop }, u64::MAX)
    }

    /// Integrates towards `t_end` (absolute time) as one [`Simulator::step`] call to `t_end` would,
    /// but returns early, at a point of the step grid, once `max_steps` grid steps are done,
    /// without wrapping the phase: calling it again from there continues bit for bit as the one
    /// call would have (so a long run can be split into bounded calls). With `stop_at_apex` it
    /// also stops at the first apex (as [`Simulator::run_to_apex`]) and returns true.
    pub fn advance_steps(&mut self, t_end: f64, max_steps: u64, stop_at_apex: bool) -> bool {
        if !std::mem::take(&mut self.keep_events) {
            self.events.clear();
        }
        self.advance(t_end, StopAt { apex: stop_at_apex, ..StopAt::NONE }, max_steps.max(1))
    }

    /// The interval of frame recording, if on ([`Simulator::record_frames`]).
    pub fn frame_interval(&self) -> Option<f64> {
        self.frames.as_deref().map(|g| g.every)
    }

    /// Runs until the next apex (ż crossing zero from above) or `t_max`; returns whether an apex
    /// was reached. The state is then exactly at the apex.
    pub fn run_to_apex(&mut self, t_max: f64) -> bool {
        if !std::mem::take(&mut self.keep_events) {
            self.events.clear();
        }
        self.advance(t_max, StopAt::APEX, u64::MAX)
    }

    pub(crate) fn ext_force(&self, t: f64) -> Vector2<f64> {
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

    #[inline(always)]
    pub(crate) fn f(&self, y: &StateVec, ext: Vector2<f64>) -> StateVec {
        derivative(&self.rhs, &self.mode(ext), head(y))
    }

    /// The contact modes and stance feet in force, as lanes, with the external force `ext`.
    #[inline(always)]
    pub(crate) fn mode(&self, ext: Vector2<f64>) -> Mode {
        Mode::new(&self.state.contact, &self.state.foot_z, ext)
    }

    #[inline(always)]
    pub(crate) fn rk4(&self, y: &StateVec, k1: &StateVec, s: f64, ext: Vector2<f64>) -> StateVec {
        self.rk4_with_phase(y, k1, s, &self.mode(ext)).0
    }

    /// One RK4 step; also returns sin φ, cos φ and the rest configurations at its end (shared with
    /// the last stage). The stages are built from the states ẏ reads ([`Head`]); the work
    /// integrals only sum up.
    #[inline(always)]
    fn rk4_with_phase(
        &self,
        y: &StateVec,
        k1: &StateVec,
        s: f64,
        mode: &Mode,
    ) -> (StateVec, (f64, f64), RestLanes) {
        let rhs = &self.rhs;
        let y0 = head(y);
        let stage = |k: &StateVec, c: f64| -> Head {
            let mut o = [0.0; idx::W_LEG];
            for i in 0..idx::W_LEG {
                o[i] = y0[i] + k[i] * c;
            }
            o
        };
        // φ̇ = ω is constant, so the two midpoint stages have the same φ, bit for bit, and so do
        // the last stage and the step's end, where φ is set to its exact value φ + ω s.
        let y2 = stage(k1, 0.5 * s);
        let tr2 = Trig::of(y2[idx::TH], y2[idx::PHI]);
        let rest_mid = rest_lanes(rhs, tr2.sp, tr2.cp);
        let (k2, _) = eval_lanes(rhs, mode, &y2, &tr2, &rest_mid);
        let y3 = stage(&k2, 0.5 * s);
        let (st3, ct3) = sin_cos1(y3[idx::TH]);
        let (k3, _) = eval_lanes(rhs, mode, &y3, &Trig { st: st3, ct: ct3, ..tr2 }, &rest_mid);
        let y4 = stage(&k3, s);
        let tr4 = Trig::of(y4[idx::TH], y4[idx::PHI]);
        let rest_end = rest_lanes(rhs, tr4.sp, tr4.cp);
        let (k4, _) = eval_lanes(rhs, mode, &y4, &tr4, &rest_end);
        let mut y1 = StateVec::zeros();
        let w = s / 6.0;
        for i in 0..idx::N {
            y1[i] = y[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * w;
        }
        y1[idx::PHI] = y4[idx::PHI];
        (y1, (tr4.sp, tr4.cp), rest_end)
    }

    /// An RK4 step of s from (y0, k1) in `mode` (the modes in force: [`Simulator::mode`]), its
    /// last stage and the guards at its end.
    #[inline(always)]
    fn step_and_guards_impl(&self, y0: &StateVec, k1: &StateVec, s: f64, mode: &Mode) -> Stepped {
        let (y1, end_phase, rest_end) = self.rk4_with_phase(y0, k1, s, mode);
        let (f1, g1, trig1, _) = self.eval_with_guards_phase(&y1, mode, end_phase, &rest_end);
        Stepped { y1, f1, g1, trig1 }
    }

    dispatched! {
        /// [`Simulator::step_and_guards_impl`], compiled for the CPU.
        fn step_and_guards(&self, y0: &StateVec, k1: &StateVec, s: f64, mode: &Mode) -> Stepped
            => step_and_guards_impl
    }

    /// The stance force of leg i at y.
    #[inline]
    pub(crate) fn stance_force(&self, y: &StateVec, i: usize, trig: &Trig) -> LegForce {
        let c = &self.rhs.legs[i];
        let rest = rest_config(c, self.rhs.omega, trig.sp, trig.cp);
        let foot = Vector2::new(y[idx::FOOT_X + i], self.state.foot_z[i]);
        leg_force(y, i, c, &rest, foot, trig.st, trig.ct)
    }

    /// The ground height at x.
    #[inline]
    pub(crate) fn terrain_height(&self, x: f64) -> f64 {
        self.terrain.height_near(x, &self.terrain_hint)
    }

    pub(crate) fn rest_of(&self, i: usize, sp: f64, cp: f64) -> RestConfig {
        rest_config(&self.rhs.legs[i], self.rhs.omega, sp, cp)
    }

    dispatched! {
        /// Integrates to `t_end`. Stops at the first event `stop` names and returns true.
        /// Returns early, at a grid point and with the phase unwrapped, after `max_steps` grid
        /// steps ([`Simulator::advance_steps`]).
        /// Compiled for the CPU: the loop's own checks (crossings, failure bounds) vectorise too.
        fn advance(&mut self, t_end: f64, stop: StopAt, max_steps: u64) -> bool => advance_impl
    }

    #[inline(always)]
    fn advance_impl(&mut self, t_end: f64, stop: StopAt, max_steps: u64) -> bool {
        let h = self.config.h;
        // Step boundaries stay on the grid t0 + k h of this call, also after events (with
        // EventLocation::DenseOutput, the grid restarts at each event).
        let mut grid_next = (self.state.t + h).min(t_end);
        // Events located since the last grid point: Zeno behaviour is many events in one RK4
        // step, not many in one (possibly long) call.
        let mut events_in_step = 0;
        let mut grid_steps: u64 = 0;
        loop {
            let t = self.state.t;
            if self.state.failure.is_some() {
                break;
            }
            if t + h <= t || t.is_nan() {
                // A step no longer advances the clock (|t| ≳ 1e14 h, or t not a number): stop
                // instead of looping.
                self.state.failure = Some(Failure::TimeOutOfRange);
                break;
            }
            if t >= t_end {
                break;
            }
            let tb = self.next_time_boundary(t);
            let t_next = grid_next.min(tb).min(t_end);
            let s = t_next - t;
            if s <= 0.0 {
                grid_next = (grid_next + h).min(t_end);
                events_in_step = 0;
                continue;
            }
            let ext = self.ext_force(t);
            // The step's first stage and guards, cached from the last step as a rule (the step
            // reads them in place: no copies of the state per step but the result's).
            let (k1, g0) = match (self.k1, self.g0) {
                (Some(_), Some(g)) => (None, g),
                _ => {
                    let (k, g) = self.eval_with_guards(&self.state.y, ext);
                    (Some(k), g)
                }
            };
            if let Some(k) = k1 {
                self.k1 = Some(k);
                self.g0 = Some(g0);
            }
            if let Some(leg) = self.stuck_outside_cone(&g0) {
                // Not a crossing to locate: the foot is outside the cone now, so it slides now.
                let kind = self.apply_event(Guard::Slip(leg));
                self.invalidate();
                if !self.record_event(kind, Some(leg), &mut events_in_step) {
                    break;
                }
                continue;
            }
            let Some(k1) = self.k1.as_ref() else { unreachable!("the first stage is set above") };
            let st = self.step_and_guards(&self.state.y, k1, s, &self.mode(ext));
            self.counters.rk4_steps += 1;
            if !Self::any_crossed(&g0, &st.g1) {
                self.sample_frames(t, s, &st, t_next, ext);
                self.accept(&st, t_next, tb);
                let on_grid = t_next >= grid_next;
                if on_grid {
                    grid_next = (grid_next + h).min(t_end);
                    events_in_step = 0;
                    grid_steps += 1;
                }
                self.check_failure_with(Some((st.trig1.st, st.trig1.ct)));
                if self.state.failure.is_some() {
                    break;
                }
                if on_grid && grid_steps >= max_steps && self.state.t < t_end {
                    // Split here: the next call's grid starts at t + h, as this one's goes on
                    // (and the phase is left unwrapped, as this call would leave it).
                    return false;
                }
                continue;
            }
            let ev = self.locate(&self.state.y, k1, &st.y1, &st.f1, s, ext, &g0, &st.g1);
            self.counters.event_probes += ev.probes;
            self.sample_frames(t, s, &st, t + ev.tau, ext);
            self.state.y = ev.y;
            self.state.t = t + ev.tau;
            self.invalidate();
            if self.config.events == EventLocation::DenseOutput {
                // A full step from the event on.
                grid_next = (self.state.t + h).min(t_end);
            }
            if self.passes_riser(ev.guard) {
                continue;
            }
            let mut kind = self.apply_event(ev.guard);
            if let (EventKind::Touchdown, Guard::Contact(leg)) = (kind, ev.guard) {
                if self.pulls_at_touchdown(leg.index()) {
                    // A touch and go: SPEC §5's lift-off (f_z = 0, ḟ_z < 0) at the touchdown.
                    if !self.record_event(kind, Some(leg), &mut events_in_step) {
                        break;
                    }
                    kind = self.apply_event(ev.guard);
                    // The rest foot is back where it touched: its guard may not fire before the
                    // foot has come up (SPEC §5: no chatter).
                    self.hold_at_root(ev.guard);
                }
            }
            if kind == EventKind::Apex {
                // ż sits at the root, a rounding error from either side: the state takes ż ≤ 0,
                // so the guard cannot fire again before ż has been positive, whatever the state
                // is used for next (a feedforward change, a restored copy, a wrapped phase).
                let zd = &mut self.state.y[idx::ZD];
                *zd = zd.min(0.0);
                let (f, g) = self.eval_with_guards(&self.state.y, self.ext_force(self.state.t));
                self.k1 = Some(f);
                self.g0 = Some(g);
            }
            if !self.record_event(kind, ev.guard.leg(), &mut events_in_step) {
                break;
            }
            if stop.stops_at(kind, ev.guard.leg(), &self.state.contact) {
                if stop.wrap {
                    self.wrap_phase();
                }
                return true;
            }
        }
        self.wrap_phase();
        false
    }

    /// Whether leg i, just touched down without dampers, would pull at once: its force is zero at
    /// the touchdown (the leg at rest, Δl = Δθ = 0) and falls, ḟ_z < 0. With dampers the force is
    /// not zero there, and the lift-off guard's crossing decides.
    fn pulls_at_touchdown(&self, i: usize) -> bool {
        let c = &self.rhs.legs[i];
        if c.d_l != 0.0 || c.d_h != 0.0 {
            return false;
        }
        let y = &self.state.y;
        let trig = Trig::of(y[idx::TH], y[idx::PHI]);
        let lf = self.stance_force(y, i, &trig);
        let (hp, _) = hip(y, c.r_h, trig.st, trig.ct);
        let er = (hp - Vector2::new(y[idx::FOOT_X + i], self.state.foot_z[i])) / lf.l;
        // f = f_r e_r + (τ/l) e_t with f_r = −k_l Δl and τ = −k_h Δθ, both zero here, so
        // ḟ = ḟ_r e_r + (τ̇/l) e_t; e_t = (e_r,z, −e_r,x).
        let f_dot_z = -c.k_l * lf.dl_dot * er.y + (-c.k_h * lf.dth_dot / lf.l) * -er.x;
        f_dot_z < 0.0
    }

    /// Records an event at the current time and checks the state after it; false if the
    /// simulation must stop (a fall, or too many events in one RK4 step).
    /// Leg i's foot (x, z) as the state holds it (stance: the contact point).
    fn foot_of(&self, i: usize) -> (f64, f64) {
        (self.state.y[idx::FOOT_X + i], self.state.foot_z[i])
    }

    fn record_event(&mut self, kind: EventKind, leg: Option<Leg>, events_in_step: &mut usize) -> bool {
        self.counters.events += 1;
        let foot = leg.map(|l| self.foot_of(l.index()));
        self.events.push(Event { t: self.state.t, kind, leg, foot });
        *events_in_step += 1;
        if !self.finite_and_healthy() {
            return false;
        }
        if *events_in_step > MAX_EVENTS_PER_RK4_STEP {
            self.state.failure = Some(Failure::EventStorm);
            return false;
        }
        true
    }

    fn accept(&mut self, st: &Stepped, t_next: f64, tb: f64) {
        self.state.y = st.y1;
        self.state.t = t_next;
        if t_next >= tb {
            // The external force changes here: the cached stage is stale.
            self.invalidate();
        } else {
            self.k1 = Some(st.f1);
            self.g0 = Some(st.g1);
        }
    }

    pub(crate) fn wrap_phase(&mut self) {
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
        self.check_failure_with(None);
    }

    /// [`Simulator::check_failure`], with sin θ_b and cos θ_b at the state if the caller has them.
    #[inline(always)]
    fn check_failure_with(&mut self, pitch_trig: Option<(f64, f64)>) {
        let y = &self.state.y;
        // The body, phase and feet: every other state is an integral of these.
        if !y.fixed_rows::<{ idx::W_LEG }>(0).iter().all(|v| v.is_finite()) {
            self.state.failure = Some(Failure::NonFinite);
            return;
        }
        let b = self.config.bounds;
        let above = y[idx::Z] - self.terrain_height(y[idx::X]);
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
        let (st, ct) = pitch_trig.unwrap_or_else(|| sin_cos1(y[idx::TH]));
        // Every hip is within max |r_h| of x and no lower than z − max |r_h| |sin θ_b|: above the
        // highest ground there, none is below it.
        let r = self.max_hip_offset;
        let (x, z) = (y[idx::X], y[idx::Z]);
        if z - r * st.abs() > self.terrain.max_height_near(x - r, x + r, &self.terrain_hint) {
            return;
        }
        for leg in Leg::ALL {
            let (hp, _) = hip(y, self.rhs.legs[leg.index()].r_h, st, ct);
            if hp.y < self.terrain_height(hp.x) {
                self.state.failure = Some(Failure::HipBelowGround(leg));
                return;
            }
        }
    }

    // ---- Read-outs -------------------------------------------------------------------------

    /// The force of every leg on the body (zero in swing), with its spring and power terms.
    pub fn leg_forces(&self) -> [LegForce; NUM_LEGS] {
        let y = &self.state.y;
        let (st, ct) = sin_cos1(y[idx::TH]);
        let (sp, cp) = sin_cos1(y[idx::PHI]);
        let mut out = [LegForce::default(); NUM_LEGS];
        for (i, o) in out.iter_mut().enumerate() {
            if self.state.contact[i].in_stance() {
                *o = self.stance_force(y, i, &Trig { st, ct, sp, cp });
            }
        }
        out
    }

    /// Foot positions (stance: the contact point; swing: the rest-configuration foot).
    pub fn foot_positions(&self) -> [Vector2<f64>; NUM_LEGS] {
        let y = &self.state.y;
        let (sp, cp) = sin_cos1(y[idx::PHI]);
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
        let (st, ct) = sin_cos1(y[idx::TH]);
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

/// The work of an actuator that moves a linear spring's rest point at once, its deflection going
/// from `from` to `to` (stiffness k): (work, its positive part). The deflection moves linearly,
/// so the power is positive where |deflection| grows: from 0, or from `from` if it keeps its sign.
fn rest_jump_work(k: f64, from: f64, to: f64) -> (f64, f64) {
    let work = 0.5 * k * (to * to - from * from);
    let positive = if from * to < 0.0 { 0.5 * k * to * to } else { work.max(0.0) };
    (work, positive)
}

/// The dense output of a step of length s: the cubic Hermite through (y0, k1) and (y1, f1), at τ
/// into the step (the whole state; event location interpolates only what the guards read).
#[inline]
pub(crate) fn hermite(
    y0: &StateVec,
    k1: &StateVec,
    y1: &StateVec,
    f1: &StateVec,
    s: f64,
    tau: f64,
) -> StateVec {
    let th = tau / s;
    let th2 = th * th;
    let th3 = th2 * th;
    y0 * (2.0 * th3 - 3.0 * th2 + 1.0)
        + k1 * (s * (th3 - 2.0 * th2 + th))
        + y1 * (3.0 * th2 - 2.0 * th3)
        + f1 * (s * (th3 - th2))
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn stops_at_events_continue_bit_for_bit() {
        // With the dense output's events the RK4 grid restarts at every event, and a stop does not
        // wrap the phase: stopping at every apex and tripod touchdown and going on from there is
        // the run without the stops, bit for bit, events and all.
        let cfg = SimConfig { h: 0.05, events: EventLocation::DenseOutput, ..Default::default() };
        let terrain = Terrain::Steps { edges: vec![1.5, 3.0, 4.2], heights: vec![0.2, -0.1, 0.15] };
        let mut one = Simulator::with_config(ModelParams::default(), terrain, cfg).unwrap();
        one.reset(BodyState { z: 1.05, xd: 0.9, ..Default::default() }, 2.5);
        let mut stopped = one.clone();
        one.step(8.0);
        let all: Vec<Event> = one.events().to_vec();
        let mut seen = Vec::new();
        let mut stops = Vec::new();
        while stopped.run_to_event(8.0, StopAt::APEX_OR_TOUCHDOWN) {
            seen.extend_from_slice(stopped.events());
            let e = *seen.last().unwrap();
            if e.kind == EventKind::Touchdown {
                // The tripod's first foot down: the others of its tripod are in the air.
                let leg = e.leg.unwrap();
                let down = Leg::ALL
                    .iter()
                    .filter(|l| l.tripod() == leg.tripod() && stopped.contacts()[l.index()].in_stance());
                assert_eq!(down.count(), 1, "{e:?}");
                assert_eq!(
                    e.foot,
                    Some((stopped.state().y[idx::FOOT_X + leg.index()], stopped.state().foot_z[leg.index()]))
                );
            }
            stops.push(e.kind);
        }
        seen.extend_from_slice(stopped.events());
        assert_eq!(stopped.snapshot(), one.snapshot());
        assert_eq!(seen, all);
        let count = |k| stops.iter().filter(|&&s| s == k).count();
        assert!(count(EventKind::Apex) >= 3 && count(EventKind::Touchdown) >= 6, "{stops:?}");
        // Every touchdown stop is one of its tripod's, and no other event stops.
        assert!(stops.iter().all(|k| matches!(k, EventKind::Apex | EventKind::Touchdown)));
        let tds = all.iter().filter(|e| e.kind == EventKind::Touchdown).count();
        assert!(tds > count(EventKind::Touchdown), "{tds}");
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
        for h in [-1.0, 0.0, 1e-300, 5e-324, 9.9e-5, 0.2, f64::NAN, f64::INFINITY] {
            let cfg = SimConfig { h, ..Default::default() };
            let e = Simulator::with_config(ModelParams::default(), Terrain::Flat, cfg).unwrap_err();
            assert_eq!(e.field, "h");
            assert!(e.to_string().contains("[1e-4, 0.1]"), "{e}");
            assert_eq!(H_ALLOWED, format!("[{H_MIN:e}, {H_MAX}]"));
        }
        for h in [H_MIN, 0.025, H_MAX] {
            Simulator::with_config(
                ModelParams::default(),
                Terrain::Flat,
                SimConfig { h, ..Default::default() },
            )
            .unwrap();
        }
    }

    #[test]
    fn a_time_that_a_step_cannot_advance_fails_instead_of_looping() {
        let mut sim = Simulator::new(ModelParams::with(0.5, 0.175 * std::f64::consts::PI, 0.0)).unwrap();
        sim.reset(BodyState { z: 1.05, xd: 0.9, ..Default::default() }, 2.5);
        for t in [1e15, 1e300, f64::INFINITY, f64::NAN] {
            let mut s = sim.snapshot();
            s.t = t;
            sim.restore(&s);
            assert_eq!(sim.step(0.05), Some(Failure::TimeOutOfRange));
            assert!(!sim.run_to_apex(t + 1.0));
            assert_eq!(sim.failure().map(|f| f.reason()), Some("time_out_of_range"));
        }
        // Large but resolvable times still step.
        let mut s = sim.snapshot();
        s.t = 1e6;
        s.failure = None;
        sim.restore(&s);
        sim.reset(BodyState { z: 1.05, xd: 0.9, ..Default::default() }, 2.5);
        let mut s = sim.snapshot();
        s.t = 1e6;
        sim.restore(&s);
        assert_eq!(sim.step(1.0), None);
        assert!((sim.time() - (1e6 + 1.0)).abs() < 1e-6);
    }
}
