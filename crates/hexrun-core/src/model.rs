//! The continuous dynamics (SPEC §1–4, §6): leg forces and the right-hand side of the ODE.

use crate::lanes;
use crate::params::{Feedforward, LegPosition, ModelParams};
use nalgebra::{SVector, Vector2};
use std::f64::consts::PI;

/// Number of legs.
pub const NUM_LEGS: usize = 6;

/// The six legs, left tripod first: LF, RM, LH, then RF, LM, RH.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Leg {
    /// Left front (left tripod).
    LF = 0,
    /// Right middle (left tripod).
    RM = 1,
    /// Left hind (left tripod).
    LH = 2,
    /// Right front (right tripod).
    RF = 3,
    /// Left middle (right tripod).
    LM = 4,
    /// Right hind (right tripod).
    RH = 5,
}

impl Leg {
    /// All legs, in index order.
    pub const ALL: [Leg; NUM_LEGS] = [Leg::LF, Leg::RM, Leg::LH, Leg::RF, Leg::LM, Leg::RH];

    /// The leg with index `i` (0..6).
    pub fn from_index(i: usize) -> Leg {
        Leg::ALL[i]
    }
    /// Index 0..6.
    pub fn index(self) -> usize {
        self as usize
    }
    /// Front, middle or hind.
    pub fn position(self) -> LegPosition {
        LegPosition::ALL[self.index() % 3]
    }
    /// 0 for the left tripod (LF, RM, LH), 1 for the right.
    pub fn tripod(self) -> usize {
        self.index() / 3
    }
    /// The same position in the other tripod (LF ↔ RF, RM ↔ LM, LH ↔ RH).
    pub fn mirror(self) -> Leg {
        Leg::ALL[(self.index() + 3) % NUM_LEGS]
    }
    /// Name, e.g. "LF".
    pub fn name(self) -> &'static str {
        ["LF", "RM", "LH", "RF", "LM", "RH"][self.index()]
    }
    /// Δφ_i (SPEC §2): hind 0, middle φ0, front 2 φ0, plus π for the right tripod.
    pub fn phase_offset(self, phi0: f64) -> f64 {
        let k = match self.position() {
            LegPosition::Front => 2.0,
            LegPosition::Middle => 1.0,
            LegPosition::Hind => 0.0,
        };
        self.tripod() as f64 * PI + k * phi0
    }
}

/// Layout of the continuous state vector `y` that the integrator advances.
///
/// The work and dissipation integrals are states too, so that they are integrated to the same
/// order as the motion (the energy balance is then a test of the integrator, not of a quadrature).
pub mod idx {
    /// Body x (COM, forward).
    pub const X: usize = 0;
    /// Body z (COM, up).
    pub const Z: usize = 1;
    /// Body pitch θ_b (clockwise positive, nose down).
    pub const TH: usize = 2;
    /// ẋ.
    pub const XD: usize = 3;
    /// ż.
    pub const ZD: usize = 4;
    /// θ̇_b.
    pub const THD: usize = 5;
    /// The actuation phase φ (φ̇ = ω).
    pub const PHI: usize = 6;
    /// Foot x positions (6): meaningful in stance.
    pub const FOOT_X: usize = 7;
    /// Foot x velocities (6): non-zero only while slipping.
    pub const FOOT_VX: usize = 13;
    /// Leg actuator work ∫ f_r l̇0 dt, per leg (6).
    pub const W_LEG: usize = 19;
    /// Hip actuator work ∫ τ_h θ̇0 dt, per leg (6).
    pub const W_HIP: usize = 25;
    /// Positive leg actuator work ∫ max(f_r l̇0, 0) dt, per leg (6).
    pub const W_LEG_POS: usize = 31;
    /// Positive hip actuator work ∫ max(τ_h θ̇0, 0) dt, per leg (6).
    pub const W_HIP_POS: usize = 37;
    /// Energy dissipated by leg and hip dampers.
    pub const DAMP: usize = 43;
    /// Energy dissipated by Coulomb friction of slipping feet.
    pub const FRICTION: usize = 44;
    /// Work of the external force (disturbance impulses).
    pub const EXT_WORK: usize = 45;
    /// Length of the state vector.
    pub const N: usize = 46;
}

/// The integrated state vector.
pub type StateVec = SVector<f64, { idx::N }>;

/// Contact mode of one leg.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Contact {
    /// In the air; the foot is where the rest configuration puts it.
    #[default]
    Swing,
    /// Foot fixed on the ground.
    Stick,
    /// Foot sliding along the ground (slip model on); `dir` is the sign of its velocity.
    Slip {
        /// +1 sliding forward, −1 backward.
        dir: i8,
    },
}

impl Contact {
    /// True in stance (stick or slip).
    pub fn in_stance(self) -> bool {
        !matches!(self, Contact::Swing)
    }
}

/// Per-leg constants precomputed from the parameters and the feedforward pattern.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct LegConst {
    pub r_h: f64,
    pub l0: f64,
    pub dl0: f64,
    pub th0: f64,
    pub dth0: f64,
    pub k_l: f64,
    pub d_l: f64,
    pub k_h: f64,
    pub d_h: f64,
    /// sin and cos of Δφ_i: sin(φ + Δφ) from sin φ and cos φ without more trig.
    pub sin_dphi: f64,
    pub cos_dphi: f64,
}

/// Everything the right-hand side needs besides the state: constants of the current mode.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rhs {
    pub legs: [LegConst; NUM_LEGS],
    /// `legs` as lanes.
    pub lanes: LegLanes,
    pub omega: f64,
    pub j: f64,
    pub foot_mass: f64,
    pub mu_kinetic: f64,
}

impl Rhs {
    pub fn new(p: &ModelParams) -> Self {
        let mut legs = [LegConst::default(); NUM_LEGS];
        let (sin_dphis, cos_dphis) = phase_offset_trig(p.phi0);
        for leg in Leg::ALL {
            let lp = &p.legs[leg.position() as usize];
            let (sin_dphi, cos_dphi) = (sin_dphis[leg.index()], cos_dphis[leg.index()]);
            legs[leg.index()] = LegConst {
                r_h: lp.r_h,
                l0: lp.l0(),
                dl0: lp.delta_l0,
                th0: lp.theta0,
                dth0: lp.delta_theta0,
                k_l: lp.k_l,
                d_l: lp.d_l,
                k_h: lp.k_h,
                d_h: lp.d_h,
                sin_dphi,
                cos_dphi,
            };
        }
        Rhs {
            legs,
            lanes: LegLanes::new(&legs),
            omega: 2.0 * PI * p.frequency,
            j: p.j,
            foot_mass: p.slip.foot_mass,
            mu_kinetic: p.slip.mu_kinetic,
        }
    }

    /// Follows a new feedforward pattern: bit for bit `Rhs::new` of the parameters with `ff`
    /// written in (a restored state must continue exactly), without recomputing what `ff` leaves
    /// alone (a controller changes it every step): the legs' lanes take the legs' new values in
    /// place (those [`LegLanes::new`] would give). `offsets` is [`phase_offset_trig`] of
    /// `ff.phi0` if φ0 changed, else `None`.
    #[inline(always)]
    pub fn set_feedforward(&mut self, ff: &Feedforward, offsets: Option<([f64; NUM_LEGS], [f64; NUM_LEGS])>) {
        self.omega = 2.0 * PI * ff.frequency;
        let lanes = &mut self.lanes;
        for leg in Leg::ALL {
            let i = leg.index();
            let c = &mut self.legs[i];
            let k = leg.position() as usize;
            c.dl0 = ff.delta_l0[k];
            c.dth0 = ff.delta_theta0[k];
            if let Some((s, co)) = offsets {
                c.sin_dphi = s[i];
                c.cos_dphi = co[i];
            }
            lanes.dl0[i] = c.dl0;
            lanes.dth0[i] = c.dth0;
            lanes.sin_dphi[i] = c.sin_dphi;
            lanes.cos_dphi[i] = c.cos_dphi;
        }
    }
}

/// sin and cos of every leg's phase offset Δφ_i at φ0, from one lane call.
#[inline(always)]
pub(crate) fn phase_offset_trig(phi0: f64) -> ([f64; NUM_LEGS], [f64; NUM_LEGS]) {
    let mut x = [0.0; NUM_LEGS];
    for leg in Leg::ALL {
        x[leg.index()] = leg.phase_offset(phi0);
    }
    lanes::sin_cos(x)
}

/// The feedforward rest configuration of one leg at a phase: l0(t), its rate, θ0(t), its rate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RestConfig {
    /// Rest length l0_i(t).
    pub l0: f64,
    /// Its rate l̇0_i(t).
    pub l0_dot: f64,
    /// Rest angle θ0_i(t).
    pub th0: f64,
    /// Its rate θ̇0_i(t).
    pub th0_dot: f64,
}

#[inline(always)]
pub(crate) fn rest_config(c: &LegConst, omega: f64, sin_phi: f64, cos_phi: f64) -> RestConfig {
    // a = φ + Δφ_i
    let sa = sin_phi * c.cos_dphi + cos_phi * c.sin_dphi;
    let ca = cos_phi * c.cos_dphi - sin_phi * c.sin_dphi;
    RestConfig {
        l0: c.l0 + c.dl0 * sa,
        l0_dot: c.dl0 * omega * ca,
        th0: c.th0 + 0.5 * c.dth0 * (1.0 - ca),
        th0_dot: 0.5 * c.dth0 * omega * sa,
    }
}

/// Position and velocity of a hip; `s, c` are sin θ_b and cos θ_b.
#[inline(always)]
pub(crate) fn hip(y: &StateVec, r_h: f64, s: f64, c: f64) -> (Vector2<f64>, Vector2<f64>) {
    let thd = y[idx::THD];
    (
        Vector2::new(y[idx::X] + r_h * c, y[idx::Z] - r_h * s),
        Vector2::new(y[idx::XD] - r_h * s * thd, y[idx::ZD] - r_h * c * thd),
    )
}

/// Where the rest configuration puts a swing foot.
#[inline]
pub(crate) fn rest_foot(y: &StateVec, c: &LegConst, rest: &RestConfig) -> Vector2<f64> {
    let (s, co) = sin_cos1(y[idx::TH]);
    rest_foot_at(y, c, rest, s, co)
}

/// [`rest_foot`] with sin θ_b, cos θ_b given.
#[inline]
pub(crate) fn rest_foot_at(
    y: &StateVec,
    c: &LegConst,
    rest: &RestConfig,
    sin_th: f64,
    cos_th: f64,
) -> Vector2<f64> {
    let (hp, _) = hip(y, c.r_h, sin_th, cos_th);
    let (sa, ca) = sin_cos1(rest.th0 + y[idx::TH]);
    hp + rest.l0 * Vector2::new(ca, -sa)
}

/// The forces of one stance leg (SPEC §4).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegForce {
    /// Force of the leg on the body at the hip (= ground reaction force), (x, z).
    pub f: Vector2<f64>,
    /// Radial force f_r (positive pushes the hip away from the foot).
    pub f_r: f64,
    /// Hip torque τ_h on the leg, clockwise positive; the body gets −τ_h.
    pub tau: f64,
    /// Leg length l.
    pub l: f64,
    /// Leg angle θ (clockwise from the body axis).
    pub theta: f64,
    /// Spring deflections Δl and Δθ.
    pub dl: f64,
    /// Δθ.
    pub dth: f64,
    /// Rates Δl̇ and Δθ̇ (for the dampers).
    pub dl_dot: f64,
    /// Δθ̇.
    pub dth_dot: f64,
    /// Leg actuator power f_r l̇0.
    pub p_leg: f64,
    /// Hip actuator power τ_h θ̇0.
    pub p_hip: f64,
}

#[inline(always)]
pub(crate) fn leg_force(
    y: &StateVec,
    i: usize,
    c: &LegConst,
    rest: &RestConfig,
    foot: Vector2<f64>,
    sin_th: f64,
    cos_th: f64,
) -> LegForce {
    let (hp, hv) = hip(y, c.r_h, sin_th, cos_th);
    let d = hp - foot;
    let l = d.norm();
    let inv_l = 1.0 / l;
    let er = d * inv_l;
    let et = Vector2::new(er.y, -er.x);
    let vrel = hv - Vector2::new(y[idx::FOOT_VX + i], 0.0);
    let l_dot = er.dot(&vrel);
    // hip → foot = l (cos α, −sin α) with α = θ + θ_b, so α = atan2(d_z, −d_x).
    let alpha = atan2_1(d.y, -d.x);
    let alpha_dot = et.dot(&vrel) * inv_l;
    let theta = alpha - y[idx::TH];
    let theta_dot = alpha_dot - y[idx::THD];
    let dl = l - rest.l0;
    let dl_dot = l_dot - rest.l0_dot;
    let dth = theta - rest.th0;
    let dth_dot = theta_dot - rest.th0_dot;
    let f_r = -(c.k_l * dl + c.d_l * dl_dot);
    let tau = -(c.k_h * dth + c.d_h * dth_dot);
    LegForce {
        f: f_r * er + (tau * inv_l) * et,
        f_r,
        tau,
        l,
        theta,
        dl,
        dth,
        dl_dot,
        dth_dot,
        p_leg: f_r * rest.l0_dot,
        p_hip: tau * rest.th0_dot,
    }
}

// The legs as lanes: leg i in lane i of an 8-wide array, lanes 6 and 7 spare (they compute a
// harmless dummy leg that every reduction leaves out). Each ISA clone of a step vectorises the
// per-lane loops to its own width (see `crate::isa`).
pub(crate) use crate::lanes::{Lanes, LANES};

/// sin and cos of one value: bit for bit a lane of [`lanes::sin_cos`].
#[inline(always)]
pub(crate) fn sin_cos1(x: f64) -> (f64, f64) {
    let (s, c) = lanes::sin_cos([x]);
    (s[0], c[0])
}

/// atan2 of one pair: bit for bit a lane of [`lanes::atan2`].
#[inline(always)]
pub(crate) fn atan2_1(y: f64, x: f64) -> f64 {
    lanes::atan2_fast([y], [x])[0]
}

/// The per-leg constants of [`LegConst`] as lanes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LegLanes {
    pub r_h: Lanes,
    pub l0: Lanes,
    pub dl0: Lanes,
    pub th0: Lanes,
    pub dth0: Lanes,
    pub k_l: Lanes,
    pub d_l: Lanes,
    pub k_h: Lanes,
    pub d_h: Lanes,
    pub sin_dphi: Lanes,
    pub cos_dphi: Lanes,
}

impl LegLanes {
    pub fn new(legs: &[LegConst; NUM_LEGS]) -> Self {
        // The spare lanes: a unit leg at the COM, at rest.
        let mut l = LegLanes {
            r_h: [0.0; LANES],
            l0: [1.0; LANES],
            dl0: [0.0; LANES],
            th0: [0.0; LANES],
            dth0: [0.0; LANES],
            k_l: [0.0; LANES],
            d_l: [0.0; LANES],
            k_h: [0.0; LANES],
            d_h: [0.0; LANES],
            sin_dphi: [0.0; LANES],
            cos_dphi: [1.0; LANES],
        };
        for (i, c) in legs.iter().enumerate() {
            l.r_h[i] = c.r_h;
            l.l0[i] = c.l0;
            l.dl0[i] = c.dl0;
            l.th0[i] = c.th0;
            l.dth0[i] = c.dth0;
            l.k_l[i] = c.k_l;
            l.d_l[i] = c.d_l;
            l.k_h[i] = c.k_h;
            l.d_h[i] = c.d_h;
            l.sin_dphi[i] = c.sin_dphi;
            l.cos_dphi[i] = c.cos_dphi;
        }
        l
    }
}

/// The modes and foot heights that fix the vector field between events, as lanes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Mode {
    /// Leg in stance (stick or slip).
    pub stance: [bool; LANES],
    /// Leg slipping.
    pub slip: [bool; LANES],
    /// The slip direction (±1) of a slipping leg, else 0.
    pub dir: Lanes,
    /// Height of each stance foot.
    pub foot_z: Lanes,
    pub ext_force: Vector2<f64>,
}

impl Mode {
    #[inline(always)]
    pub fn new(contact: &[Contact; NUM_LEGS], foot_z: &[f64; NUM_LEGS], ext_force: Vector2<f64>) -> Self {
        let mut m = Mode {
            stance: [false; LANES],
            slip: [false; LANES],
            dir: [0.0; LANES],
            foot_z: [0.0; LANES],
            ext_force,
        };
        for i in 0..NUM_LEGS {
            m.stance[i] = contact[i].in_stance();
            if let Contact::Slip { dir } = contact[i] {
                m.slip[i] = true;
                m.dir[i] = f64::from(dir);
            }
            m.foot_z[i] = foot_z[i];
        }
        m
    }
}

/// The states ẏ depends on: body, phase, feet (the work integrals feed nothing back).
pub(crate) type Head = [f64; idx::W_LEG];

/// The [`Head`] of a state.
#[inline(always)]
pub(crate) fn head(y: &StateVec) -> &Head {
    y.as_slice()[..idx::W_LEG].try_into().expect("W_LEG < N")
}

/// sin and cos of θ_b and of φ at one state.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Trig {
    pub st: f64,
    pub ct: f64,
    pub sp: f64,
    pub cp: f64,
}

impl Trig {
    /// The trig of a state, from one lane call.
    #[inline(always)]
    pub fn of(th: f64, phi: f64) -> Trig {
        // Four lanes: one vector on AVX2 and AVX-512 (the results do not depend on the width).
        let (s, c) = lanes::sin_cos([th, phi, 0.0, 0.0]);
        Trig { st: s[0], ct: c[0], sp: s[1], cp: c[1] }
    }
}

/// Every leg's rest configuration ([`rest_config`]) as lanes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RestLanes {
    pub l0: Lanes,
    pub l0_dot: Lanes,
    pub th0: Lanes,
    pub th0_dot: Lanes,
}

/// [`rest_config`] of every lane at sin φ, cos φ.
#[inline(always)]
pub(crate) fn rest_lanes(rhs: &Rhs, sin_phi: f64, cos_phi: f64) -> RestLanes {
    let c = &rhs.lanes;
    let omega = rhs.omega;
    let mut r =
        RestLanes { l0: [0.0; LANES], l0_dot: [0.0; LANES], th0: [0.0; LANES], th0_dot: [0.0; LANES] };
    for i in 0..LANES {
        let sa = sin_phi * c.cos_dphi[i] + cos_phi * c.sin_dphi[i];
        let ca = cos_phi * c.cos_dphi[i] - sin_phi * c.sin_dphi[i];
        r.l0[i] = c.l0[i] + c.dl0[i] * sa;
        r.l0_dot[i] = c.dl0[i] * omega * ca;
        r.th0[i] = c.th0[i] + 0.5 * c.dth0[i] * (1.0 - ca);
        r.th0_dot[i] = 0.5 * c.dth0[i] * omega * sa;
    }
    r
}

/// Per leg lane, what an evaluation computes besides ẏ: the ground reaction force (zero in
/// swing), the hip position, and the leg's length and angle (a stance leg's; a swing lane's are
/// a dummy leg's).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct LegLaneOut {
    pub fx: Lanes,
    pub fz: Lanes,
    pub hx: Lanes,
    pub hz: Lanes,
    pub l: Lanes,
    pub theta: Lanes,
}

/// ẏ = f(y) in the current mode, every leg a lane, with each leg's ground reaction force and
/// hip. The same operations as [`rest_config`], [`hip`] and [`leg_force`], lane by lane, and
/// the sums across legs in leg order, so the bits do not depend on the vector width.
#[inline(always)]
pub(crate) fn eval_lanes(
    rhs: &Rhs,
    mode: &Mode,
    y: &Head,
    tr: &Trig,
    rest: &RestLanes,
) -> (StateVec, LegLaneOut) {
    let c = &rhs.lanes;
    let (st, ct) = (tr.st, tr.ct);
    let (x, z, th, xd, zd, thd) = (y[idx::X], y[idx::Z], y[idx::TH], y[idx::XD], y[idx::ZD], y[idx::THD]);
    let mut foot_x = [x; LANES];
    let mut foot_z = [z - 1.0; LANES];
    let mut foot_vx = [0.0; LANES];
    foot_x[..NUM_LEGS].copy_from_slice(&y[idx::FOOT_X..idx::FOOT_X + NUM_LEGS]);
    foot_z[..NUM_LEGS].copy_from_slice(&mode.foot_z[..NUM_LEGS]);
    foot_vx[..NUM_LEGS].copy_from_slice(&y[idx::FOOT_VX..idx::FOOT_VX + NUM_LEGS]);
    let mut out = LegLaneOut::default();
    let mut dz = [0.0; LANES];
    let mut mdx = [0.0; LANES];
    for i in 0..LANES {
        out.hx[i] = x + c.r_h[i] * ct;
        out.hz[i] = z - c.r_h[i] * st;
        let dxi = out.hx[i] - foot_x[i];
        let dzi = out.hz[i] - foot_z[i];
        // A swing leg's foot may sit at its hip: give the lane a unit leg (its results are
        // dropped) so that nothing divides by zero.
        let stance = mode.stance[i];
        dz[i] = if stance { dzi } else { -1.0 };
        mdx[i] = if stance { -dxi } else { 0.0 };
    }
    // hip → foot = l (cos α, −sin α) with α = θ + θ_b, so α = atan2(d_z, −d_x).
    let alpha = lanes::atan2_fast(dz, mdx);
    let (mut p_leg, mut p_hip, mut tau, mut damp) = ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
    for i in 0..LANES {
        let (dx, dzi) = (-mdx[i], dz[i]);
        let hvx = xd - c.r_h[i] * st * thd;
        let hvz = zd - c.r_h[i] * ct * thd;
        let l = (dx * dx + dzi * dzi).sqrt();
        let inv_l = 1.0 / l;
        let (erx, erz) = (dx * inv_l, dzi * inv_l);
        let (etx, etz) = (erz, -erx);
        let (vrx, vrz) = (hvx - foot_vx[i], hvz - 0.0);
        let l_dot = erx * vrx + erz * vrz;
        let alpha_dot = (etx * vrx + etz * vrz) * inv_l;
        let theta = alpha[i] - th;
        let theta_dot = alpha_dot - thd;
        let dl = l - rest.l0[i];
        let dl_dot = l_dot - rest.l0_dot[i];
        let dth = theta - rest.th0[i];
        let dth_dot = theta_dot - rest.th0_dot[i];
        let f_r = -(c.k_l[i] * dl + c.d_l[i] * dl_dot);
        let t = -(c.k_h[i] * dth + c.d_h[i] * dth_dot);
        let tl = t * inv_l;
        let stance = mode.stance[i];
        out.l[i] = l;
        out.theta[i] = theta;
        out.fx[i] = if stance { f_r * erx + tl * etx } else { 0.0 };
        out.fz[i] = if stance { f_r * erz + tl * etz } else { 0.0 };
        tau[i] = if stance { t } else { 0.0 };
        p_leg[i] = if stance { f_r * rest.l0_dot[i] } else { 0.0 };
        p_hip[i] = if stance { t * rest.th0_dot[i] } else { 0.0 };
        damp[i] = if stance { c.d_l[i] * dl_dot * dl_dot + c.d_h[i] * dth_dot * dth_dot } else { 0.0 };
    }
    let mut dy = StateVec::zeros();
    let mut fx = mode.ext_force.x;
    let mut fz = mode.ext_force.y - 1.0;
    let mut moment = 0.0;
    let mut damp_sum = 0.0;
    let mut fric = 0.0;
    // The sums across legs in leg order, as the scalar loop over stance legs (a swing leg adds
    // zeros, which change no sum).
    for i in 0..NUM_LEGS {
        if !mode.stance[i] {
            continue;
        }
        let (fxi, fzi) = (out.fx[i], out.fz[i]);
        fx += fxi;
        fz += fzi;
        moment += -tau[i] - c.r_h[i] * st * fxi - c.r_h[i] * ct * fzi;
        damp_sum += damp[i];
        if mode.slip[i] {
            let v = foot_vx[i];
            let friction = -rhs.mu_kinetic * fzi * mode.dir[i];
            dy[idx::FOOT_X + i] = v;
            dy[idx::FOOT_VX + i] = (-fxi + friction) / rhs.foot_mass;
            fric += -friction * v;
        }
    }
    for i in 0..NUM_LEGS {
        dy[idx::W_LEG + i] = p_leg[i];
        dy[idx::W_HIP + i] = p_hip[i];
        dy[idx::W_LEG_POS + i] = p_leg[i].max(0.0);
        dy[idx::W_HIP_POS + i] = p_hip[i].max(0.0);
    }
    dy[idx::X] = xd;
    dy[idx::Z] = zd;
    dy[idx::TH] = thd;
    dy[idx::XD] = fx;
    dy[idx::ZD] = fz;
    dy[idx::THD] = moment / rhs.j;
    dy[idx::PHI] = rhs.omega;
    dy[idx::DAMP] = damp_sum;
    dy[idx::FRICTION] = fric;
    dy[idx::EXT_WORK] = mode.ext_force.x * xd + mode.ext_force.y * zd;
    (dy, out)
}

/// ẏ = f(y) in the current mode.
#[inline(always)]
pub(crate) fn derivative(rhs: &Rhs, mode: &Mode, y: &Head) -> StateVec {
    let tr = Trig::of(y[idx::TH], y[idx::PHI]);
    eval_lanes(rhs, mode, y, &tr, &rest_lanes(rhs, tr.sp, tr.cp)).0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feedforward_update_equals_a_fresh_rhs() {
        let mut p = ModelParams::with(0.5, 0.3, 0.1);
        let mut rhs = Rhs::new(&p);
        let old = p.phi0;
        let ff = Feedforward {
            frequency: 0.61,
            phi0: 0.47,
            delta_l0: [0.2, 0.3, 0.1],
            delta_theta0: [0.5, 0.6, 0.7],
        };
        rhs.set_feedforward(&ff, (ff.phi0 != old).then(|| phase_offset_trig(ff.phi0)));
        p.set_feedforward(&ff);
        let fresh = Rhs::new(&p);
        assert_eq!(format!("{rhs:?}"), format!("{fresh:?}"));
    }

    #[test]
    fn phase_offsets_follow_spec() {
        let p0 = 0.3;
        assert_eq!(Leg::LH.phase_offset(p0), 0.0);
        assert!((Leg::RM.phase_offset(p0) - p0).abs() < 1e-15);
        assert!((Leg::LF.phase_offset(p0) - 2.0 * p0).abs() < 1e-15);
        assert!((Leg::RH.phase_offset(p0) - PI).abs() < 1e-15);
        assert!((Leg::LM.phase_offset(p0) - PI - p0).abs() < 1e-15);
        assert!((Leg::RF.phase_offset(p0) - PI - 2.0 * p0).abs() < 1e-15);
        for leg in Leg::ALL {
            assert_eq!(leg.mirror().mirror(), leg);
            assert_eq!(leg.mirror().position(), leg.position());
        }
    }

    #[test]
    fn rest_foot_touches_ground_at_nominal_height() {
        // z = 1, zero pitch, phase where every rest leg is at θ0, l0 (a = 0 ⇒ sin a = 0, cos a = 1).
        let p = ModelParams::default();
        let rhs = Rhs::new(&p);
        let mut y = StateVec::zeros();
        y[idx::Z] = 1.0;
        for i in [Leg::LF, Leg::RM, Leg::LH] {
            let c = &rhs.legs[i.index()];
            let rest = rest_config(c, rhs.omega, 0.0, 1.0);
            assert!((rest.l0 - c.l0).abs() < 1e-15 && (rest.th0 - c.th0).abs() < 1e-15);
            let foot = rest_foot(&y, c, &rest);
            assert!(foot.y.abs() < 1e-12, "{}: foot z {}", i.name(), foot.y);
        }
    }

    #[test]
    fn spring_at_rest_gives_no_force_and_forces_follow_signs() {
        let p = ModelParams::default();
        let rhs = Rhs::new(&p);
        let mut y = StateVec::zeros();
        y[idx::Z] = 1.0;
        let c = &rhs.legs[Leg::LH.index()];
        let rest = rest_config(c, 0.0, 0.0, 1.0);
        let foot = rest_foot(&y, c, &rest);
        let lf = leg_force(&y, Leg::LH.index(), c, &rest, foot, 0.0, 1.0);
        assert!(lf.f.norm() < 1e-12 && lf.dth.abs() < 1e-12);
        // Lower the body: the leg is compressed and pushes the body up.
        y[idx::Z] = 0.9;
        let lf = leg_force(&y, Leg::LH.index(), c, &rest, foot, 0.0, 1.0);
        assert!(lf.f_r > 0.0 && lf.f.y > 0.0);
    }
}
