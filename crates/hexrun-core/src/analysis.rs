//! Gait analysis: the apex return map, its fixed point (the periodic orbit), Floquet multipliers,
//! and the energetics of a half stride (SPEC §7, §9).

use crate::model::{idx, Contact, NUM_LEGS};
use crate::params::{ModelParams, ParamError};
use crate::pool::{never, Cancel};
use crate::sim::{BodyState, SimConfig, SimState, Simulator};
use crate::terrain::Terrain;
use nalgebra::{DMatrix, DVector};
use std::f64::consts::{PI, TAU};
use std::fmt;

/// The apex state of SPEC §9: (ẋ, ż = 0, θ̇_b, z, θ_b, φ).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Apex {
    /// ẋ.
    pub xd: f64,
    /// θ̇_b.
    pub thd: f64,
    /// z.
    pub z: f64,
    /// θ_b.
    pub th: f64,
    /// φ (rad).
    pub phase: f64,
}

impl Apex {
    /// Reads the apex coordinates of a state (ż is taken as zero).
    pub fn of(state: &SimState) -> Apex {
        let y = &state.y;
        Apex { xd: y[idx::XD], thd: y[idx::THD], z: y[idx::Z], th: y[idx::TH], phase: y[idx::PHI] }
    }

    /// As the tuple SPEC §9 lists: (ẋ, ż, θ̇_b, z, θ_b, φ).
    pub fn as_spec_tuple(&self) -> [f64; 6] {
        [self.xd, 0.0, self.thd, self.z, self.th, self.phase]
    }

    /// The body state at this apex, at x = 0.
    pub fn body(&self) -> BodyState {
        BodyState { x: 0.0, z: self.z, th: self.th, xd: self.xd, zd: 0.0, thd: self.thd }
    }

    /// Largest absolute difference of the five coordinates (phase difference taken mod 2π).
    pub fn distance(&self, other: &Apex) -> f64 {
        let dphi = (self.phase - other.phase + PI).rem_euclid(TAU) - PI;
        [self.xd - other.xd, self.thd - other.thd, self.z - other.z, self.th - other.th, dphi]
            .iter()
            .fold(0.0, |m, v| m.max(v.abs()))
    }
}

/// Why an analysis did not produce a result.
#[derive(Clone, Debug, PartialEq)]
pub enum AnalysisError {
    /// Invalid parameters.
    Param(ParamError),
    /// The body fell before the gait settled.
    Fell {
        /// Half strides completed.
        half_strides: usize,
        /// The failure's reason.
        reason: &'static str,
    },
    /// No apex within the time limit of a half stride ([`apex_wait_limit`]).
    NoApex,
    /// The caller's cancellation hook stopped the search.
    Cancelled,
    /// The gait did not settle within the allowed number of half strides.
    NotSettled {
        /// The last apex-to-apex distance.
        residual: f64,
    },
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalysisError::Param(e) => e.fmt(f),
            AnalysisError::Fell { half_strides, reason } => {
                write!(f, "the body fell ({reason}) after {half_strides} half strides")
            }
            AnalysisError::NoApex => write!(f, "no apex within a half stride's time limit"),
            AnalysisError::Cancelled => write!(f, "cancelled"),
            AnalysisError::NotSettled { residual } => {
                write!(f, "the gait did not settle (last apex-to-apex distance {residual:.3e})")
            }
        }
    }
}

impl std::error::Error for AnalysisError {}

impl From<ParamError> for AnalysisError {
    fn from(e: ParamError) -> Self {
        AnalysisError::Param(e)
    }
}

/// The same state seen with the tripods swapped: legs i ↔ i + 3 and φ → φ − π. The model is
/// symmetric under this map, so a half stride followed by it is the return map of the gait.
pub fn mirror(state: &SimState) -> SimState {
    let mut s = state.clone();
    for i in 0..NUM_LEGS {
        let m = (i + 3) % NUM_LEGS;
        s.contact[m] = state.contact[i];
        s.foot_z[m] = state.foot_z[i];
        for k in [idx::FOOT_X, idx::FOOT_VX, idx::W_LEG, idx::W_HIP, idx::W_LEG_POS, idx::W_HIP_POS] {
            s.y[k + m] = state.y[k + i];
        }
    }
    s.y[idx::PHI] = (state.y[idx::PHI] - PI).rem_euclid(TAU);
    s
}

/// A state with φ in [0, π): the mirror of `state` if its phase is in [π, 2π).
pub fn canonical(state: &SimState) -> SimState {
    if state.y[idx::PHI] >= PI {
        mirror(state)
    } else {
        state.clone()
    }
}

/// The longest wait for an apex, in time units, whatever the frequency: a body that has come to
/// rest on damped legs has no apex, and at a low frequency five half strides would take hours of
/// work to tell (f = 1e-4: 25,000 time units). Twenty times the paper gait's wait.
pub const MAX_APEX_WAIT: f64 = 100.0;

/// Time limit when searching for the next apex: five half-stride periods (a transient can skip
/// an apex: ż may dip towards zero without crossing it), at most [`MAX_APEX_WAIT`].
pub fn apex_wait_limit(params: &ModelParams) -> f64 {
    (2.5 / params.frequency).min(MAX_APEX_WAIT)
}

/// Runs `sim` to its next apex; fails if the body falls or no apex comes, or if `cancel` says
/// so first.
fn next_apex(sim: &mut Simulator, half_strides: usize, cancel: Cancel<'_>) -> Result<(), AnalysisError> {
    if cancel() {
        return Err(AnalysisError::Cancelled);
    }
    let t_max = sim.time() + apex_wait_limit(sim.params());
    let reached = sim.run_to_apex(t_max);
    if let Some(f) = sim.failure() {
        return Err(AnalysisError::Fell { half_strides, reason: f.reason() });
    }
    if !reached {
        return Err(AnalysisError::NoApex);
    }
    Ok(())
}

/// The result of simulating from an apex until successive apexes agree.
#[derive(Clone, Debug)]
pub struct Settled {
    /// The full state at the last apex, canonical (φ in [0, π)), x and time as reached.
    pub state: SimState,
    /// Half strides simulated.
    pub half_strides: usize,
    /// The last apex-to-apex distance.
    pub residual: f64,
}

/// Simulates from `start` (a full state at an apex) until the apex state changes by less than
/// `tol` over `window` successive half strides (the paper: 1e-5 over 100), or `max_half_strides`.
pub fn settle(
    sim: &mut Simulator,
    start: &SimState,
    tol: f64,
    window: usize,
    max_half_strides: usize,
) -> Result<Settled, AnalysisError> {
    settle_with(sim, start, tol, window, max_half_strides, &never)
}

/// [`settle`], asking `cancel` before each half stride.
pub fn settle_with(
    sim: &mut Simulator,
    start: &SimState,
    tol: f64,
    window: usize,
    max_half_strides: usize,
    cancel: Cancel<'_>,
) -> Result<Settled, AnalysisError> {
    sim.restore(start);
    let mut prev = Apex::of(&canonical(sim.state()));
    let mut calm = 0;
    let mut residual = f64::INFINITY;
    for n in 1..=max_half_strides {
        next_apex(sim, n - 1, cancel)?;
        let now = Apex::of(&canonical(sim.state()));
        residual = now.distance(&prev);
        prev = now;
        calm = if residual < tol { calm + 1 } else { 0 };
        if calm >= window {
            return Ok(Settled { state: canonical(sim.state()), half_strides: n, residual });
        }
    }
    Err(AnalysisError::NotSettled { residual })
}

/// Section coordinates of an apex state: ẋ, θ̇_b, z, θ_b, φ, then each stance foot's x relative
/// to the body (a stance foot at apex is part of the state the return map needs).
fn coords(state: &SimState) -> DVector<f64> {
    let y = &state.y;
    let mut v = vec![y[idx::XD], y[idx::THD], y[idx::Z], y[idx::TH], y[idx::PHI]];
    for i in 0..NUM_LEGS {
        if state.contact[i].in_stance() {
            v.push(y[idx::FOOT_X + i] - y[idx::X]);
        }
    }
    DVector::from_vec(v)
}

/// A fresh state at x = 0, t = 0 with the section coordinates `c` and the modes of `base`.
fn from_coords(c: &DVector<f64>, base: &SimState) -> SimState {
    let mut s = base.clone();
    s.t = 0.0;
    s.y = crate::model::StateVec::zeros();
    s.y[idx::XD] = c[0];
    s.y[idx::THD] = c[1];
    s.y[idx::Z] = c[2];
    s.y[idx::TH] = c[3];
    s.y[idx::PHI] = c[4].rem_euclid(TAU);
    let mut k = 5;
    for i in 0..NUM_LEGS {
        if s.contact[i].in_stance() {
            s.y[idx::FOOT_X + i] = c[k];
            k += 1;
        } else {
            s.y[idx::FOOT_X + i] = 0.0;
        }
    }
    s.liftoff_loss = 0.0;
    s.foot_ke_loss = 0.0;
    s.slipped = false;
    s.failure = None;
    s
}

/// The return map on section coordinates: one half stride, then the tripod swap. `None` when the
/// body falls or the contact modes at the next apex differ from `base`'s.
fn return_map(
    sim: &mut Simulator,
    c: &DVector<f64>,
    base: &SimState,
    cancel: Cancel<'_>,
) -> Option<DVector<f64>> {
    sim.restore(&from_coords(c, base));
    next_apex(sim, 0, cancel).ok()?;
    let m = mirror(sim.state());
    if m.contact.map(|c| c.in_stance()) != base.contact.map(|c| c.in_stance())
        || m.contact.iter().any(|c| matches!(c, Contact::Slip { .. }))
    {
        return None;
    }
    let mut out = coords(&m);
    // Keep the phase on the same branch as the input.
    out[4] = c[4] + (out[4] - c[4] + PI).rem_euclid(TAU) - PI;
    Some(out)
}

/// Jacobian of the return map by central differences.
fn jacobian(
    sim: &mut Simulator,
    c: &DVector<f64>,
    base: &SimState,
    cancel: Cancel<'_>,
) -> Option<DMatrix<f64>> {
    let n = c.len();
    let mut jac = DMatrix::zeros(n, n);
    for k in 0..n {
        let e = 1e-6 * c[k].abs().max(1.0);
        let mut cp = c.clone();
        cp[k] += e;
        let fp = return_map(sim, &cp, base, cancel)?;
        let mut cm = c.clone();
        cm[k] -= e;
        let fm = return_map(sim, &cm, base, cancel)?;
        jac.set_column(k, &((fp - fm) / (2.0 * e)));
    }
    Some(jac)
}

/// A periodic orbit found as a fixed point of the apex return map.
#[derive(Clone, Debug)]
pub struct PeriodicOrbit {
    /// The full state at apex, canonical (φ in [0, π)), at x = 0 and t = 0.
    pub state: SimState,
    /// The apex coordinates (SPEC §9).
    pub apex: Apex,
    /// Duration of a half stride (apex to apex).
    pub half_period: f64,
    /// Distance covered in a half stride.
    pub half_stride_length: f64,
    /// Mean forward speed: length / period.
    pub mean_speed: f64,
    /// |P(c) − c| at the returned point.
    pub residual: f64,
    /// Whether Newton's method converged (else the state comes from simulation alone).
    pub newton: bool,
    /// Half strides simulated before Newton took over.
    pub settle_half_strides: usize,
    /// Floquet multipliers of the half-stride return map (with the tripod swap), largest modulus
    /// first, as (re, im). The full stride's are their squares. Empty if the Jacobian could not
    /// be formed.
    pub floquet: Vec<(f64, f64)>,
}

impl PeriodicOrbit {
    /// Largest Floquet multiplier modulus (< 1: the orbit is stable).
    pub fn spectral_radius(&self) -> f64 {
        self.floquet.iter().map(|(re, im)| re.hypot(*im)).fold(0.0, f64::max)
    }
}

/// Options of [`find_fixed_point`].
#[derive(Clone, Debug)]
pub struct FixedPointOptions {
    /// Terrain (flat for the paper's orbits).
    pub terrain: Terrain,
    /// Integration settings.
    pub config: SimConfig,
    /// Starting apex; default: z = 1.05, ẋ = 0.9, φ = 2.5 (near the paper's SLIP-like orbit).
    pub guess: Option<Apex>,
    /// Simulate until successive apexes agree to this before Newton (default 1e-4).
    pub settle_tol: f64,
    /// Most half strides simulated (default 2000).
    pub max_half_strides: usize,
    /// Newton's tolerance on |P(c) − c| (default 1e-11).
    pub newton_tol: f64,
}

impl Default for FixedPointOptions {
    fn default() -> Self {
        FixedPointOptions {
            terrain: Terrain::Flat,
            config: SimConfig::default(),
            guess: None,
            settle_tol: 1e-4,
            max_half_strides: 2000,
            newton_tol: 1e-11,
        }
    }
}

/// Finds the gait's periodic orbit as a fixed point of the apex return map: simulation until
/// the state settles, then Newton's method on the map (with a finite-difference Jacobian), and
/// the Floquet multipliers from the Jacobian at the fixed point. If Newton fails (the contact
/// modes change under perturbation), simulation continues until the apex settles to
/// `newton_tol`.
pub fn find_fixed_point(
    params: &ModelParams,
    opts: &FixedPointOptions,
) -> Result<PeriodicOrbit, AnalysisError> {
    find_fixed_point_with(params, opts, &never)
}

/// [`find_fixed_point`], asking `cancel` before each half stride it simulates
/// ([`AnalysisError::Cancelled`] once it says so).
pub fn find_fixed_point_with(
    params: &ModelParams,
    opts: &FixedPointOptions,
    cancel: Cancel<'_>,
) -> Result<PeriodicOrbit, AnalysisError> {
    let mut sim = Simulator::with_config(*params, opts.terrain.clone(), opts.config)?;
    let guess = opts.guess.unwrap_or(Apex { xd: 0.9, thd: 0.0, z: 1.05, th: -0.1, phase: 2.5 });
    sim.reset(guess.body(), guess.phase);
    let start = sim.snapshot();
    let settled = settle_with(&mut sim, &start, opts.settle_tol, 3, opts.max_half_strides, cancel)?;
    let base = settled.state.clone();
    let mut c = coords(&base);
    let mut newton = false;
    let mut residual = f64::INFINITY;
    for _ in 0..20 {
        let Some(pc) = return_map(&mut sim, &c, &base, cancel) else { break };
        let r = &pc - &c;
        residual = r.amax();
        if residual < opts.newton_tol {
            newton = true;
            break;
        }
        let Some(jac) = jacobian(&mut sim, &c, &base, cancel) else { break };
        let n = c.len();
        let Some(delta) = (jac - DMatrix::identity(n, n)).lu().solve(&r) else { break };
        c -= delta;
    }
    let state = if newton {
        from_coords(&c, &base)
    } else {
        // Fallback: the gait as simulation leaves it.
        let s = settle_with(&mut sim, &base, opts.newton_tol.max(1e-12), 3, opts.max_half_strides, cancel)?;
        residual = s.residual;
        let mut st = s.state;
        c = coords(&st);
        st = from_coords(&c, &st);
        st
    };
    // One half stride for period, length and speed.
    sim.restore(&state);
    next_apex(&mut sim, 0, cancel)?;
    let half_period = sim.time();
    let half_stride_length = sim.body().x;
    let floquet = jacobian(&mut sim, &c, &state, cancel)
        .map(|jac| {
            let mut ev: Vec<(f64, f64)> = jac.complex_eigenvalues().iter().map(|z| (z.re, z.im)).collect();
            ev.sort_by(|a, b| b.0.hypot(b.1).total_cmp(&a.0.hypot(a.1)));
            ev
        })
        .unwrap_or_default();
    if cancel() {
        return Err(AnalysisError::Cancelled);
    }
    Ok(PeriodicOrbit {
        apex: Apex::of(&state),
        state,
        half_period,
        half_stride_length,
        mean_speed: half_stride_length / half_period,
        residual,
        newton,
        settle_half_strides: settled.half_strides,
        floquet,
    })
}

/// The energetics of one half stride of an orbit (SPEC §7, §9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfStrideEnergetics {
    /// (max E − min E) / max E over the half stride (the paper: 8.17 %).
    pub body_energy_fluctuation: f64,
    /// Positive work of all motors over the half stride / max E (the paper: 15.92 %).
    pub positive_work_ratio: f64,
    /// Cost of transport, eq. 9: positive work / distance (m = g = 1).
    pub cost_of_transport: f64,
    /// Largest body energy in the half stride.
    pub max_body_energy: f64,
    /// Net actuator work over the half stride (≈ dissipation on the orbit).
    pub net_work: f64,
}

/// Simulates one half stride from `orbit.state`, sampling the body energy every `sample_dt`.
pub fn half_stride_energetics(
    params: &ModelParams,
    orbit: &PeriodicOrbit,
    config: SimConfig,
    sample_dt: f64,
) -> Result<HalfStrideEnergetics, AnalysisError> {
    let mut sim = Simulator::with_config(*params, Terrain::Flat, config)?;
    sim.restore(&orbit.state);
    let j = params.j;
    let mut e_max = sim.body().energy(j);
    let mut e_min = e_max;
    let n = (orbit.half_period / sample_dt).ceil() as usize;
    let dt = orbit.half_period / n as f64;
    for _ in 0..n {
        sim.step(dt);
        if let Some(f) = sim.failure() {
            return Err(AnalysisError::Fell { half_strides: 0, reason: f.reason() });
        }
        let e = sim.body().energy(j);
        e_max = e_max.max(e);
        e_min = e_min.min(e);
    }
    let acc = sim.energy();
    Ok(HalfStrideEnergetics {
        body_energy_fluctuation: (e_max - e_min) / e_max,
        positive_work_ratio: acc.positive_work / e_max,
        cost_of_transport: acc.positive_work / sim.body().x,
        max_body_energy: e_max,
        net_work: acc.leg_work + acc.hip_work,
    })
}
