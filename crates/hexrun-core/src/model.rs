//! The continuous dynamics (SPEC §1–4, §6): leg forces and the right-hand side of the ODE.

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
    pub omega: f64,
    pub j: f64,
    pub foot_mass: f64,
    pub mu_kinetic: f64,
}

impl Rhs {
    pub fn new(p: &ModelParams) -> Self {
        let mut legs = [LegConst::default(); NUM_LEGS];
        for leg in Leg::ALL {
            let lp = &p.legs[leg.position() as usize];
            let (sin_dphi, cos_dphi) = leg.phase_offset(p.phi0).sin_cos();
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
            omega: 2.0 * PI * p.frequency,
            j: p.j,
            foot_mass: p.slip.foot_mass,
            mu_kinetic: p.slip.mu_kinetic,
        }
    }

    /// Follows a new feedforward pattern: bit for bit `Rhs::new` of the parameters with `ff`
    /// written in (a restored state must continue exactly), without recomputing what `ff` leaves
    /// alone (a controller changes it every step).
    pub fn set_feedforward(&mut self, ff: &Feedforward, old_phi0: f64) {
        self.omega = 2.0 * PI * ff.frequency;
        for leg in Leg::ALL {
            let c = &mut self.legs[leg.index()];
            let k = leg.position() as usize;
            c.dl0 = ff.delta_l0[k];
            c.dth0 = ff.delta_theta0[k];
            if ff.phi0 != old_phi0 {
                let (s, co) = leg.phase_offset(ff.phi0).sin_cos();
                c.sin_dphi = s;
                c.cos_dphi = co;
            }
        }
    }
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
    let (s, co) = y[idx::TH].sin_cos();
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
    let (sa, ca) = (rest.th0 + y[idx::TH]).sin_cos();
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
    let alpha = d.y.atan2(-d.x);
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

/// The modes and foot heights that fix the vector field between events.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Mode<'a> {
    pub contact: &'a [Contact; NUM_LEGS],
    pub foot_z: &'a [f64; NUM_LEGS],
    pub ext_force: Vector2<f64>,
}

/// ẏ = f(y) in the current mode.
#[inline]
pub(crate) fn derivative(rhs: &Rhs, mode: &Mode, y: &StateVec) -> StateVec {
    derivative_and_forces(rhs, mode, y, None, y[idx::PHI].sin_cos()).0
}

/// sin and cos of θ_b and of φ at one state.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Trig {
    pub st: f64,
    pub ct: f64,
    pub sp: f64,
    pub cp: f64,
}

/// ẏ = f(y), also writing each stance leg's ground reaction force into `grf` (for the guards,
/// so that the last stage of a step and its guards share one evaluation). `phase_trig` is
/// sin φ, cos φ at y (the caller may have it: RK4's two midpoint stages share φ).
#[inline(always)]
pub(crate) fn derivative_and_forces(
    rhs: &Rhs,
    mode: &Mode,
    y: &StateVec,
    mut grf: Option<&mut [Vector2<f64>; NUM_LEGS]>,
    phase_trig: (f64, f64),
) -> (StateVec, Trig) {
    let mut dy = StateVec::zeros();
    let (sp, cp) = phase_trig;
    let (st, ct) = y[idx::TH].sin_cos();
    let mut fx = mode.ext_force.x;
    let mut fz = mode.ext_force.y - 1.0;
    let mut moment = 0.0;
    let mut damp = 0.0;
    let mut fric = 0.0;
    for i in 0..NUM_LEGS {
        let contact = mode.contact[i];
        if !contact.in_stance() {
            continue;
        }
        let c = &rhs.legs[i];
        let rest = rest_config(c, rhs.omega, sp, cp);
        let foot = Vector2::new(y[idx::FOOT_X + i], mode.foot_z[i]);
        let lf = leg_force(y, i, c, &rest, foot, st, ct);
        if let Some(g) = grf.as_deref_mut() {
            g[i] = lf.f;
        }
        fx += lf.f.x;
        fz += lf.f.y;
        moment += -lf.tau - c.r_h * st * lf.f.x - c.r_h * ct * lf.f.y;
        dy[idx::W_LEG + i] = lf.p_leg;
        dy[idx::W_HIP + i] = lf.p_hip;
        dy[idx::W_LEG_POS + i] = lf.p_leg.max(0.0);
        dy[idx::W_HIP_POS + i] = lf.p_hip.max(0.0);
        damp += c.d_l * lf.dl_dot * lf.dl_dot + c.d_h * lf.dth_dot * lf.dth_dot;
        if let Contact::Slip { dir } = contact {
            let v = y[idx::FOOT_VX + i];
            let friction = -rhs.mu_kinetic * lf.f.y * f64::from(dir);
            dy[idx::FOOT_X + i] = v;
            dy[idx::FOOT_VX + i] = (-lf.f.x + friction) / rhs.foot_mass;
            fric += -friction * v;
        }
    }
    dy[idx::X] = y[idx::XD];
    dy[idx::Z] = y[idx::ZD];
    dy[idx::TH] = y[idx::THD];
    dy[idx::XD] = fx;
    dy[idx::ZD] = fz;
    dy[idx::THD] = moment / rhs.j;
    dy[idx::PHI] = rhs.omega;
    dy[idx::DAMP] = damp;
    dy[idx::FRICTION] = fric;
    dy[idx::EXT_WORK] = mode.ext_force.x * y[idx::XD] + mode.ext_force.y * y[idx::ZD];
    (dy, Trig { st, ct, sp, cp })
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
        rhs.set_feedforward(&ff, old);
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
