//! The hybrid part of the engine: the named guards and their one evaluator, the location of
//! their roots inside an RK4 step (dense output, then the RK4 map itself), and the reset maps
//! that change the contact mode at an event.

use crate::isa::dispatched;
use crate::lanes;
use crate::model::{
    eval_lanes, head, idx, rest_config, rest_foot, rest_foot_at, rest_lanes, sin_cos1, Contact, Lanes, Leg,
    LegForce, Mode, RestLanes, StateVec, Trig, LANES, NUM_LEGS,
};
use crate::sim::{hermite, EventLocation, Simulator};
use crate::terrain::RiserContact;
use nalgebra::Vector2;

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
    /// The leg's foot (x, z) just after the event (None for `Apex`): at a touchdown, the point
    /// where it landed.
    pub foot: Option<(f64, f64)>,
}

/// The guards the engine watches. Each is a function of the state in the current mode that
/// crosses zero from above at its event; `f64::INFINITY` means "not armed".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Guard {
    /// The leg's contact guard: in swing the rest foot's clearance above the terrain under it
    /// (touchdown), in stance the vertical ground reaction f_z (lift-off; SPEC §5).
    Contact(Leg),
    /// The leg's friction guard (slip model on, stance only): while sticking
    /// μ_s f_z − |f_x| + [`SLIP_MARGIN`] (the foot slides when its force leaves the cone), while
    /// sliding dir · v_foot (the foot comes to rest; SPEC §6).
    Slip(Leg),
    /// ż: the apex of a half stride (no mode change).
    Apex,
}

/// Number of guards.
pub(crate) const NUM_GUARDS: usize = 2 * NUM_LEGS + 1;

/// Every guard's value at one state, indexed by [`Guard::index`].
pub(crate) type Guards = [f64; NUM_GUARDS];

impl Guard {
    /// Every guard, in index order: the contact guards, the friction guards, the apex.
    pub const ALL: [Guard; NUM_GUARDS] = {
        let mut all = [Guard::Apex; NUM_GUARDS];
        let mut i = 0;
        while i < NUM_LEGS {
            all[i] = Guard::Contact(Leg::ALL[i]);
            all[NUM_LEGS + i] = Guard::Slip(Leg::ALL[i]);
            i += 1;
        }
        all
    };

    /// Position in [`Guard::ALL`].
    #[inline]
    pub fn index(self) -> usize {
        match self {
            Guard::Contact(leg) => leg.index(),
            Guard::Slip(leg) => NUM_LEGS + leg.index(),
            Guard::Apex => 2 * NUM_LEGS,
        }
    }

    /// The leg the guard belongs to (None for the apex).
    pub fn leg(self) -> Option<Leg> {
        match self {
            Guard::Contact(leg) | Guard::Slip(leg) => Some(leg),
            Guard::Apex => None,
        }
    }
}

/// Event times are located to this tolerance (time units), on the integrator's own solution.
pub const EVENT_TOL: f64 = 1e-9;
/// A sticking foot slides once |f_x| exceeds μ_s f_z by this much (÷ m g): at a touchdown the leg
/// is at rest and its force is zero up to rounding, which must not count as outside the cone.
pub const SLIP_MARGIN: f64 = 1e-12;
/// A stance leg lifts off once its vertical force has fallen this far below zero (÷ m g). At a
/// touchdown the leg is at rest, so without dampers its force is zero up to rounding: a leg that
/// would pull at once (f_z = 0, ḟ_z < 0, SPEC §5's lift-off) lifts off at once, instead of
/// lifting off or staying in stance, pulling on the ground, by the sign of a rounding error.
pub const LIFTOFF_MARGIN: f64 = 1e-12;
/// Width of the bracket a dense-output event ends on: the chord through its ends is within
/// |g''/g'| w²/8 ≈ 1e-12 of the root (w = 1e-6, |g''/g'| ≲ 10 per time unit).
const DENSE_BRACKET: f64 = 1e-6;
/// A guard whose fall across a dense-output event's last bracket, per unit time, is more than
/// this many times its mean fall rate over the step has jumped there (a riser under a swing foot:
/// the fall is the step's height, in a bracket of 1e-6), not crossed smoothly (the two rates
/// then agree to a small factor).
const JUMP_RATIO: f64 = 100.0;
/// Largest Newton correction δ applied to an RK4 probe as a first-order move y + δ ẏ: its error,
/// O(δ²) in the state and (slope error) · δ ≲ 1e-10 in time, stays below `EVENT_TOL`.
const CORRECTION_MAX: f64 = 1e-6;

/// Each leg lane's length l and angle θ at an evaluated state (a stance leg's; a swing lane holds
/// a dummy leg's): less the rest configuration's l0 and θ0 there, the spring deflections, bit for
/// bit those of [`crate::model::leg_force`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct LegShape {
    pub l: Lanes,
    pub theta: Lanes,
}

/// The located first event of a step: its guard, its time after the step's start, its state,
/// and the RK4 probes spent.
pub(crate) struct Located {
    pub guard: Guard,
    pub tau: f64,
    pub y: StateVec,
    pub probes: u64,
}

impl Simulator {
    /// The formula of a leg's guard `g` (contact or slip; not the apex): `rest_foot` is where the
    /// rest leg puts the foot (read in swing), `force` the leg's ground reaction force (read in
    /// stance); each is called only when the formula needs it. Both guard evaluators use it.
    #[inline(always)]
    fn leg_guard(
        &self,
        g: Guard,
        leg: usize,
        y: &StateVec,
        rest_foot: impl FnOnce() -> Vector2<f64>,
        force: impl FnOnce() -> Vector2<f64>,
    ) -> f64 {
        match (g, self.state.contact[leg]) {
            (Guard::Contact(_), Contact::Swing) => {
                let foot = rest_foot();
                foot.y - self.terrain_height(foot.x)
            }
            (Guard::Contact(_), _) => force().y + LIFTOFF_MARGIN,
            (Guard::Slip(_), Contact::Slip { dir }) => f64::from(dir) * y[idx::FOOT_VX + leg],
            (Guard::Slip(_), Contact::Stick) if self.params.slip.enabled => {
                let f = force();
                self.params.slip.mu_static * f.y - f.x.abs() + SLIP_MARGIN
            }
            _ => f64::INFINITY,
        }
    }

    /// Guard g at y, `trig` being sin/cos of θ_b and φ at y (the root finding's evaluator; the
    /// step's last stage evaluates every guard at once in [`Simulator::eval_with_guards_phase`]).
    #[inline(always)]
    pub(crate) fn guard_value(&self, g: Guard, y: &StateVec, trig: &Trig) -> f64 {
        let leg = match g {
            Guard::Apex => return y[idx::ZD],
            Guard::Contact(leg) | Guard::Slip(leg) => leg.index(),
        };
        let c = &self.rhs.legs[leg];
        self.leg_guard(
            g,
            leg,
            y,
            || rest_foot_at(y, c, &rest_config(c, self.rhs.omega, trig.sp, trig.cp), trig.st, trig.ct),
            || self.stance_force(y, leg, trig).f,
        )
    }

    /// Guard g at y (root finding).
    #[inline(always)]
    pub(crate) fn guard(&self, y: &StateVec, g: Guard) -> f64 {
        if g == Guard::Apex {
            return y[idx::ZD];
        }
        self.guard_value(g, y, &Trig::of(y[idx::TH], y[idx::PHI]))
    }

    /// f(y) and every guard at y in one pass over the legs as lanes, with sin φ, cos φ at y and
    /// the rest configurations there (`rest_lanes` at them) given; also returns the trig at y and
    /// the legs' shape. One lane call gives sin and cos of θ_b (a spare lane) and of every leg's
    /// rest angle θ0 + θ_b (the swing feet's positions).
    #[inline(always)]
    pub(crate) fn eval_with_guards_phase(
        &self,
        y: &StateVec,
        mode: &Mode,
        (sp, cp): (f64, f64),
        rest: &RestLanes,
    ) -> (StateVec, Guards, Trig, LegShape) {
        let th = y[idx::TH];
        let mut a = [th; LANES];
        for (a, th0) in a.iter_mut().zip(&rest.th0[..NUM_LEGS]) {
            *a = th0 + th;
        }
        let (sa, ca) = lanes::sin_cos(a);
        let tr = Trig { st: sa[NUM_LEGS], ct: ca[NUM_LEGS], sp, cp };
        let (dy, legs) = eval_lanes(&self.rhs, mode, head(y), &tr, rest);
        // Where the rest legs put the feet (read for the swing legs).
        let (mut rx, mut rz) = ([0.0; LANES], [0.0; LANES]);
        for i in 0..LANES {
            rx[i] = legs.hx[i] + rest.l0[i] * ca[i];
            rz[i] = legs.hz[i] + rest.l0[i] * -sa[i];
        }
        let mut g = [f64::INFINITY; NUM_GUARDS];
        for leg in Leg::ALL {
            let i = leg.index();
            let foot = || Vector2::new(rx[i], rz[i]);
            let force = || Vector2::new(legs.fx[i], legs.fz[i]);
            g[Guard::Contact(leg).index()] = self.leg_guard(Guard::Contact(leg), i, y, foot, force);
            g[Guard::Slip(leg).index()] = self.leg_guard(Guard::Slip(leg), i, y, foot, force);
        }
        g[Guard::Apex.index()] = y[idx::ZD];
        (dy, g, tr, LegShape { l: legs.l, theta: legs.theta })
    }

    #[inline(always)]
    pub(crate) fn eval_with_guards_impl(&self, y: &StateVec, ext: Vector2<f64>) -> (StateVec, Guards) {
        let (sp, cp) = sin_cos1(y[idx::PHI]);
        let rest = rest_lanes(&self.rhs, sp, cp);
        let (dy, g, _, _) = self.eval_with_guards_phase(y, &self.mode(ext), (sp, cp), &rest);
        (dy, g)
    }

    dispatched! {
        /// f(y) and every guard at y ([`Simulator::eval_with_guards_phase`]).
        pub(crate) fn eval_with_guards(&self, y: &StateVec, ext: Vector2<f64>) -> (StateVec, Guards)
            => eval_with_guards_impl
    }

    /// Whether guard g crossed zero from above over a step from values g0 to g1.
    #[inline]
    pub(crate) fn crossed(g0: &Guards, g1: &Guards, g: Guard) -> bool {
        g0[g.index()] > 0.0 && g1[g.index()] <= 0.0
    }

    /// Whether any guard crossed zero from above over a step ([`Simulator::crossed`] of every
    /// guard, in one branch-free pass).
    #[inline(always)]
    pub(crate) fn any_crossed(g0: &Guards, g1: &Guards) -> bool {
        let mut any = false;
        for (a, b) in g0.iter().zip(g1) {
            any |= (*a > 0.0) & (*b <= 0.0);
        }
        any
    }

    /// A sticking foot whose force is already outside the friction cone at the start of a step
    /// (after a touchdown, a feedforward change or a restored state): SPEC §6 makes sticking a
    /// condition on the force, not an event of its crossing, so such a foot slides now.
    pub(crate) fn stuck_outside_cone(&self, g0: &Guards) -> Option<Leg> {
        if !self.params.slip.enabled {
            return None;
        }
        Leg::ALL
            .into_iter()
            .find(|l| self.state.contact[l.index()] == Contact::Stick && g0[Guard::Slip(*l).index()] <= 0.0)
    }

    /// Locates the earliest event of a step from (y0, k1) over s to (y1, f1), where the guards
    /// went from g0 to g1: the earliest root among the crossing guards on the step's dense output,
    /// then ([`EventLocation::Rk4Map`]) refined on the RK4 map itself so that the event state is
    /// the integrator's own, or ([`EventLocation::DenseOutput`]) taken on the dense output.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn locate_impl(
        &self,
        y0: &StateVec,
        k1: &StateVec,
        y1: &StateVec,
        f1: &StateVec,
        s: f64,
        ext: Vector2<f64>,
        g0: &Guards,
        g1: &Guards,
    ) -> Located {
        // Dense output: cubic Hermite through (y0, k1) and (y1, f1), for the states a guard reads
        // (body, phase, feet); the work integrals are left out.
        let herm = |tau: f64| -> StateVec {
            let th = tau / s;
            let th2 = th * th;
            let th3 = th2 * th;
            let (a, b, c, d) = (
                2.0 * th3 - 3.0 * th2 + 1.0,
                s * (th3 - 2.0 * th2 + th),
                3.0 * th2 - 2.0 * th3,
                s * (th3 - th2),
            );
            let mut y = StateVec::zeros();
            for k in 0..idx::W_LEG {
                y[k] = y0[k] * a + k1[k] * b + y1[k] * c + f1[k] * d;
            }
            y
        };
        // The earliest root (itself accurate to O(h^4) ~ 1e-8 in time: the refinement does the rest).
        let dense = self.config().events == EventLocation::DenseOutput;
        let tol = if dense { DENSE_BRACKET } else { 10.0 * EVENT_TOL };
        let mut first: Option<(Guard, Bracket, f64)> = None;
        for g in Guard::ALL.into_iter().filter(|&g| Self::crossed(g0, g1, g)) {
            let (a, b) = (g0[g.index()], g1[g.index()]);
            let br = illinois(
                #[inline(always)]
                |tau| self.guard(&herm(tau), g),
                0.0,
                s,
                a,
                b,
                tol,
            );
            if first.is_none_or(|(_, f, _)| br.b < f.b) {
                first = Some((g, br, a - b));
            }
        }
        let (guard, br, fall) = first.expect("a crossing guard has a root");
        if dense {
            // The chord of the last bracket: the event time is then a smooth function of the
            // step's start (to ~1e-12), as the analysis's differences need, and the state is the
            // dense output there. A guard that jumps inside the bracket (a foot meeting a riser)
            // has no root for the chord: its event is at the jump, on the crossed side (b), as
            // on the RK4 map; else the foot would touch down in the air before the riser.
            let jumped = (br.fa - br.fb) * s > JUMP_RATIO * (br.b - br.a) * fall;
            let tau = if br.b - br.a <= tol && !jumped { br.chord_root() } else { br.b };
            return Located { guard, tau, y: hermite(y0, k1, y1, f1, s, tau), probes: 0 };
        }
        let tau_h = br.b;
        // The guard's local slope on the dense output.
        let slope = {
            let e = 1e-7 * s;
            let (a, b) = ((tau_h - e).max(0.0), (tau_h + e).min(s));
            (self.guard(&herm(b), guard) - self.guard(&herm(a), guard)) / (b - a)
        };
        let (tau, y, probes) = self.refine(y0, k1, s, ext, guard, tau_h, slope, y1);
        Located { guard, tau, y, probes }
    }

    dispatched! {
        /// [`Simulator::locate_impl`], compiled for the CPU.
        #[allow(clippy::too_many_arguments)]
        pub(crate) fn locate(
            &self,
            y0: &StateVec,
            k1: &StateVec,
            y1: &StateVec,
            f1: &StateVec,
            s: f64,
            ext: Vector2<f64>,
            g0: &Guards,
            g1: &Guards,
        ) -> Located => locate_impl
    }

    /// Locates the root of guard g on the RK4 map τ ↦ RK4(y0, τ). It starts at the dense-output
    /// root; once a Newton correction δ (with the dense-output slope, then secants of the probes)
    /// is below `CORRECTION_MAX`, the event state is the RK4 state at τ moved by δ along ẏ. Usually
    /// one probe does it. The map from state to event stays smooth (the analysis differentiates
    /// it). Guards that jump (a foot meeting a riser) fall back to bisection of the bracket.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn refine(
        &self,
        y0: &StateVec,
        k1: &StateVec,
        s: f64,
        ext: Vector2<f64>,
        g: Guard,
        tau_h: f64,
        slope: f64,
        y1: &StateVec,
    ) -> (f64, StateVec, u64) {
        let (mut lo, mut hi) = (0.0, s);
        let (mut best_tau, mut best_y) = (s, *y1);
        let newton_ok = slope.is_finite() && slope < 0.0;
        let mut slope = slope;
        let mut prev: Option<(f64, f64)> = None;
        let mut tau = tau_h;
        let mut probes = 0;
        for iter in 0..64u64 {
            probes = iter + 1;
            let y = self.rk4(y0, k1, tau, ext);
            let gv = self.guard(&y, g);
            if let Some((tp, gp)) = prev {
                // Secant on the integrator's own guard values, once there are two.
                let sec = (gv - gp) / (tau - tp);
                if sec.is_finite() && sec < 0.0 {
                    slope = sec;
                }
            }
            prev = Some((tau, gv));
            if gv <= 0.0 {
                hi = tau;
                best_tau = tau;
                best_y = y;
            } else {
                lo = tau;
            }
            if newton_ok && iter < 6 {
                // A hair past the root, so that the apex (no mode change) lands on the crossed side.
                let delta = -gv / slope + 1e-3 * EVENT_TOL;
                let next = tau + delta;
                if delta.abs() <= CORRECTION_MAX && next >= 0.0 && next <= s + EVENT_TOL {
                    let dy = self.f(&y, ext);
                    return (next, y + dy * delta, probes);
                }
                tau = if next > lo && next < hi { next } else { 0.5 * (lo + hi) };
            } else {
                if hi - lo <= EVENT_TOL {
                    break;
                }
                tau = 0.5 * (lo + hi);
            }
        }
        (best_tau, best_y, probes)
    }

    /// With [`RiserContact::PassThrough`], a swing foot whose touchdown guard fell through zero
    /// because it crossed onto the face of a step is no touchdown: the leg stays in swing, its
    /// guard now negative (the foot inside the step) until the foot has come up above the tread.
    /// As for the apex, the guard sits at a jump and may not fire again before it has been
    /// positive. Returns whether that was the case (nothing else changes).
    pub(crate) fn passes_riser(&mut self, g: Guard) -> bool {
        let Guard::Contact(leg) = g else { return false };
        let j = leg.index();
        if self.config().riser != RiserContact::PassThrough || self.state.contact[j].in_stance() {
            return false;
        }
        let y = self.state.y;
        let (sp, cp) = sin_cos1(y[idx::PHI]);
        let foot = rest_foot(&y, &self.rhs.legs[j], &self.rest_of(j, sp, cp));
        if !self.terrain().on_riser(foot.x, foot.y) {
            return false;
        }
        self.hold_at_root(g);
        true
    }

    /// Caches the first stage and the guards at the current state, guard g held at ≤ 0: it sits
    /// at a root or a jump, a rounding error from either side, and may not fire before it has
    /// been positive (a foot passing a riser, a rest foot back where it touched down).
    pub(crate) fn hold_at_root(&mut self, g: Guard) {
        let (f, mut now) = self.eval_with_guards(&self.state.y, self.ext_force(self.state.t));
        now[g.index()] = now[g.index()].min(0.0);
        self.k1 = Some(f);
        self.g0 = Some(now);
    }

    /// The reset map of guard g's event at the current state.
    pub(crate) fn apply_event(&mut self, g: Guard) -> EventKind {
        let i = match g {
            Guard::Apex => return EventKind::Apex,
            Guard::Contact(leg) | Guard::Slip(leg) => leg.index(),
        };
        let y = self.state.y;
        let trig = Trig::of(y[idx::TH], y[idx::PHI]);
        let contact = self.state.contact[i];
        let slide_dir = |f: Vector2<f64>| if f.x > 0.0 { -1 } else { 1 };
        match (g, contact) {
            (Guard::Contact(_), Contact::Swing) => {
                // Touchdown: the foot is fixed where the rest leg puts it (Δl = Δθ = 0).
                let foot = rest_foot(&y, &self.rhs.legs[i], &self.rest_of(i, trig.sp, trig.cp));
                self.state.y[idx::FOOT_X + i] = foot.x;
                self.state.y[idx::FOOT_VX + i] = 0.0;
                self.state.foot_z[i] = foot.y;
                self.state.contact[i] = Contact::Stick;
                EventKind::Touchdown
            }
            (Guard::Contact(_), _) => {
                // Lift-off: the massless leg snaps back to rest; its spring energy is released.
                let lf: LegForce = self.stance_force(&y, i, &trig);
                let c = &self.rhs.legs[i];
                self.state.liftoff_loss += 0.5 * c.k_l * lf.dl * lf.dl + 0.5 * c.k_h * lf.dth * lf.dth;
                let v = y[idx::FOOT_VX + i];
                self.state.foot_ke_loss += 0.5 * self.rhs.foot_mass * v * v;
                self.state.y[idx::FOOT_VX + i] = 0.0;
                self.state.contact[i] = Contact::Swing;
                EventKind::Liftoff
            }
            (Guard::Slip(_), Contact::Stick) => {
                let f = self.stance_force(&y, i, &trig).f;
                self.state.contact[i] = Contact::Slip { dir: slide_dir(f) };
                self.state.slipped = true;
                EventKind::SlipStart
            }
            (Guard::Slip(_), Contact::Slip { .. }) => {
                let f = self.stance_force(&y, i, &trig).f;
                self.state.y[idx::FOOT_VX + i] = 0.0;
                if f.x.abs() <= self.params.slip.mu_static * f.y {
                    self.state.contact[i] = Contact::Stick;
                    EventKind::SlipStop
                } else {
                    self.state.contact[i] = Contact::Slip { dir: slide_dir(f) };
                    EventKind::SlipReverse
                }
            }
            (Guard::Slip(_), Contact::Swing) | (Guard::Apex, _) => {
                unreachable!("friction guards of swing legs are never armed")
            }
        }
    }
}

/// The bracket a regula falsi search ends on: f(a) > 0 ≥ f(b), with f's values there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Bracket {
    pub a: f64,
    pub fa: f64,
    pub b: f64,
    pub fb: f64,
}

impl Bracket {
    /// The root of the chord through the bracket's ends, a hair past it towards b (within
    /// [a, b]); b if the chord has no root inside.
    pub fn chord_root(&self) -> f64 {
        let c = self.b - self.fb * (self.b - self.a) / (self.fb - self.fa);
        if c >= self.a && c <= self.b {
            (c + 1e-3 * EVENT_TOL).min(self.b)
        } else {
            self.b
        }
    }
}

/// Regula falsi with the Illinois modification on a bracket with f(a) > 0 ≥ f(b); returns the
/// last bracket: b is on the f ≤ 0 side within `tol` of the root.
#[inline(always)]
pub(crate) fn illinois(
    mut f: impl FnMut(f64) -> f64,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
    tol: f64,
) -> Bracket {
    let mut side = 0;
    // f(a) and f(b) themselves (fa and fb are halved by the Illinois rule).
    let (mut fa_true, mut fb_true) = (fa, fb);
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
            fb_true = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            fa_true = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
        if fc == 0.0 {
            break;
        }
    }
    Bracket { a, fa: fa_true, b, fb: fb_true }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn illinois_finds_root_on_crossed_side() {
        let br = illinois(|t| 0.3 - t, 0.0, 1.0, 0.3, -0.7, 1e-14);
        let r = br.b;
        assert!((r - 0.3).abs() < 1e-13 && 0.3 - r <= 0.0 && br.fb == 0.3 - r);
        assert!(br.fa == 0.3 - br.a && br.fa > 0.0);
        // The chord of a bracket of a smooth function: within rounding of the root.
        let br = illinois(|t| (t - 0.3) * (t - 2.0), 0.0, 1.0, 0.6, -1.0, 1e-8);
        assert!((br.chord_root() - 0.3).abs() < 1e-14, "{br:?}");
        // A discontinuous guard: converges to the jump.
        let r = illinois(|t| if t < 0.42 { 1.0 } else { -1.0 }, 0.0, 1.0, 1.0, -1.0, 1e-12).b;
        assert!((r - 0.42).abs() < 1e-11);
    }

    #[test]
    fn guard_indices_are_a_bijection() {
        for (k, g) in Guard::ALL.iter().enumerate() {
            assert_eq!(g.index(), k);
        }
        assert_eq!(Guard::ALL[2 * NUM_LEGS], Guard::Apex);
        assert_eq!(Guard::Slip(Leg::RH).leg(), Some(Leg::RH));
    }
}
