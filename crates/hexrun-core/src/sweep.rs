//! Parameter sweeps of the paper's section III, parallel over cores: periodic orbits over a grid
//! of parameters (Figs. 3, 4, 11, and the Floquet maps) and regions of attraction (Fig. 8).

use crate::analysis::{
    apex_wait_limit, canonical, find_fixed_point_with, half_stride_energetics, Apex, FixedPointOptions,
    HalfStrideEnergetics, PeriodicOrbit,
};
use crate::params::ModelParams;
use crate::pool::{self, never, Cancel};
use crate::sim::{BodyState, SimConfig, Simulator};
use crate::terrain::Terrain;
use rayon::prelude::*;

/// Most strides (cells × max_strides) of one region-of-attraction or study call, a few minutes
/// of work on two cores (the calls take a cancellation hook; larger maps go in chunks, as
/// `hexrun paper` and `hexrun sweep` do, so that progress shows).
pub const MAX_ROA_STRIDES: usize = 4_000_000;
/// Most points of one orbit sweep or study call (each an orbit search of up to a second).
pub const MAX_SWEEP_POINTS: usize = 4096;

impl SettleCriterion {
    /// Checks `tol` > 0 and `max_strides` in [1, 10000] (the message names both).
    pub fn check(&self) -> Result<(), String> {
        if self.tol.is_nan() || self.tol <= 0.0 || self.max_strides == 0 || self.max_strides > 10_000 {
            return Err("tol must be > 0 and max_strides in [1, 10000]".into());
        }
        Ok(())
    }
}

/// Checks a region-of-attraction grid (`xd` × `zd` cells, z shifted by `z_offset`) and its
/// criterion before the work: finite values, [`SettleCriterion::check`], and at most
/// [`MAX_ROA_STRIDES`] cells × strides in one call.
pub fn check_roa_grid(xd: &[f64], zd: &[f64], z_offset: f64, crit: SettleCriterion) -> Result<(), String> {
    if !xd.iter().chain(zd).chain([&z_offset]).all(|v| v.is_finite()) {
        return Err("initial velocities and z_offset must be finite".into());
    }
    crit.check()?;
    let cells = xd.len().saturating_mul(zd.len());
    if cells.saturating_mul(crit.max_strides) > MAX_ROA_STRIDES {
        return Err(format!(
            "a {} x {} grid of {cells} cells x {} strides: at most {MAX_ROA_STRIDES} cells x strides per call \
             (split the grid)",
            zd.len(),
            xd.len(),
            crit.max_strides
        ));
    }
    Ok(())
}

/// One point of an orbit sweep.
#[derive(Clone, Debug)]
pub struct OrbitPoint {
    /// The parameters of this point.
    pub params: ModelParams,
    /// The orbit, or why there is none (as text).
    pub orbit: Result<PeriodicOrbit, String>,
    /// Its half-stride energetics (COT, energy fluctuation), when the orbit exists.
    pub energetics: Option<HalfStrideEnergetics>,
}

/// Finds the periodic orbit (and its energetics) for each parameter set, in parallel.
/// Results are in input order and independent of the number of threads.
pub fn orbits(params: &[ModelParams], opts: &FixedPointOptions) -> Vec<OrbitPoint> {
    orbits_with(params, opts, &never)
}

/// [`orbits`] on this process's pool ([`pool::run`]), asking `cancel` between half strides
/// (points cut short by it have the error "cancelled").
pub fn orbits_with(params: &[ModelParams], opts: &FixedPointOptions, cancel: Cancel<'_>) -> Vec<OrbitPoint> {
    pool::run(None, cancel, || params.par_iter().map(|p| orbit_point(p, opts, cancel)).collect())
}

/// The orbit of one point and its energetics, on the calling thread.
pub fn orbit_point(p: &ModelParams, opts: &FixedPointOptions, cancel: Cancel<'_>) -> OrbitPoint {
    let orbit = find_fixed_point_with(p, opts, cancel).map_err(|e| e.to_string());
    let energetics = orbit.as_ref().ok().and_then(|o| half_stride_energetics(p, o, opts.config, 1e-3).ok());
    OrbitPoint { params: *p, orbit, energetics }
}

/// One column of a sweep's or study's table, one entry per point: what `hexrun_gym` receives as a
/// numpy array (or, for `Pairs` and `Text`, a list).
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// Flags.
    Bool(Vec<bool>),
    /// Integers (codes such as [`Transient::code`]).
    Int(Vec<i64>),
    /// Numbers (NaN where a point has none).
    Float(Vec<f64>),
    /// Rows of `width` numbers each, row-major.
    Rows(Vec<f64>, usize),
    /// A list of (re, im) pairs per point.
    Pairs(Vec<Vec<(f64, f64)>>),
    /// A text or none per point.
    Text(Vec<Option<String>>),
}

/// A table of named columns, in order.
pub type Columns = Vec<(&'static str, Column)>;

/// The columns of orbit-sweep points, in order: `ok`, `apex` (rows of SPEC §9's (xd, zd, thd,
/// z, th, phase)), `mean_speed`, `half_period`, `half_stride_length`, `spectral_radius`,
/// `cost_of_transport`, `body_energy_fluctuation`, `positive_work_ratio` (NaN where there is
/// no orbit), `floquet` (the multipliers; empty where none) and `error` (why there is no orbit).
pub fn orbit_columns(points: &[OrbitPoint]) -> Columns {
    let n = points.len();
    let nan = f64::NAN;
    let mut ok = Vec::with_capacity(n);
    let mut apex = Vec::with_capacity(6 * n);
    let (mut speed, mut period, mut length, mut radius) = (vec![], vec![], vec![], vec![]);
    let (mut cot, mut fluct, mut work) = (vec![], vec![], vec![]);
    let mut floquet = Vec::with_capacity(n);
    let mut errors = Vec::with_capacity(n);
    for p in points {
        match &p.orbit {
            Ok(o) => {
                ok.push(true);
                apex.extend(o.apex.as_spec_tuple());
                speed.push(o.mean_speed);
                period.push(o.half_period);
                length.push(o.half_stride_length);
                radius.push(if o.floquet.is_empty() { nan } else { o.spectral_radius() });
                floquet.push(o.floquet.clone());
                errors.push(None);
            }
            Err(e) => {
                ok.push(false);
                apex.extend([nan; 6]);
                for v in [&mut speed, &mut period, &mut length, &mut radius] {
                    v.push(nan);
                }
                floquet.push(vec![]);
                errors.push(Some(e.clone()));
            }
        }
        let en = p.energetics;
        cot.push(en.map_or(nan, |e| e.cost_of_transport));
        fluct.push(en.map_or(nan, |e| e.body_energy_fluctuation));
        work.push(en.map_or(nan, |e| e.positive_work_ratio));
    }
    vec![
        ("ok", Column::Bool(ok)),
        ("apex", Column::Rows(apex, 6)),
        ("mean_speed", Column::Float(speed)),
        ("half_period", Column::Float(period)),
        ("half_stride_length", Column::Float(length)),
        ("spectral_radius", Column::Float(radius)),
        ("cost_of_transport", Column::Float(cot)),
        ("body_energy_fluctuation", Column::Float(fluct)),
        ("positive_work_ratio", Column::Float(work)),
        ("floquet", Column::Pairs(floquet)),
        ("error", Column::Text(errors)),
    ]
}

/// Distances ([`Apex::distance`], largest coordinate difference, phase mod the tripod swap) of
/// apex samples to `target`: `body` rows x, z, θ_b, ẋ, ż, θ̇_b, `phase`, and `ground` the
/// terrain height under each COM (the state is taken relative to it), with the model `params`.
pub fn apex_distances(
    params: ModelParams,
    body: &[[f64; 6]],
    phase: &[f64],
    ground: &[f64],
    target: &Apex,
) -> Result<Vec<f64>, String> {
    if phase.len() != body.len() || ground.len() != body.len() {
        return Err("body, phase and ground must have the same length".into());
    }
    let mut sim = Simulator::new(params).map_err(|e| e.to_string())?;
    Ok(body
        .iter()
        .zip(phase)
        .zip(ground)
        .map(|((b, &ph), &zg)| {
            let (x, z, th, xd, zd, thd) = (b[0], b[1], b[2], b[3], b[4], b[5]);
            sim.reset(BodyState { x, z: z - zg, th, xd, zd, thd }, ph);
            Apex::of(&canonical(sim.state())).distance(target)
        })
        .collect())
}

/// How the apexes at `distances` from the orbit's ended ([`settled`], the one definition): the
/// last one farther than `tol` decides.
pub fn settled_within(distances: &[f64], tol: f64) -> Transient {
    let last_off = distances.iter().rposition(|d| *d > tol);
    settled(last_off, distances.len())
}

/// How a transient from an initial state ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transient {
    /// Settled on the orbit after this many full strides.
    Settled(usize),
    /// The body fell.
    Fell,
    /// Still moving off the orbit after the allowed strides.
    NotSettled,
}

impl Transient {
    /// Full strides to settle, or -1 (fell) or -2 (not settled): a number for a plot or a CSV.
    pub fn code(&self) -> i64 {
        match self {
            Transient::Settled(n) => *n as i64,
            Transient::Fell => -1,
            Transient::NotSettled => -2,
        }
    }
}

/// Settling criterion for transients: the apex state stays within `tol` of the orbit's apex
/// (largest coordinate difference, [`Apex::distance`]) until `max_strides` full strides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SettleCriterion {
    /// Distance to the orbit's apex that counts as on the orbit. Default 1e-3.
    pub tol: f64,
    /// Full strides simulated. Default 60.
    pub max_strides: usize,
}

impl Default for SettleCriterion {
    fn default() -> Self {
        SettleCriterion { tol: 1e-3, max_strides: 60 }
    }
}

/// Full strides until the gait from `start` (body state and phase at t = 0) settles on `orbit`:
/// the number of strides after which every later apex lies within `crit.tol` of the orbit's.
pub fn strides_to_settle(
    params: &ModelParams,
    config: SimConfig,
    orbit: &PeriodicOrbit,
    start: BodyState,
    phase: f64,
    crit: SettleCriterion,
) -> Transient {
    strides_to_settle_with(params, config, orbit, start, phase, crit, &never)
}

/// [`strides_to_settle`], asking `cancel` before each half stride (once it says so, the
/// transient counts as not settled).
pub fn strides_to_settle_with(
    params: &ModelParams,
    config: SimConfig,
    orbit: &PeriodicOrbit,
    start: BodyState,
    phase: f64,
    crit: SettleCriterion,
    cancel: Cancel<'_>,
) -> Transient {
    let Ok(mut sim) = Simulator::with_config(*params, Terrain::Flat, config) else {
        return Transient::Fell;
    };
    sim.reset(start, phase);
    let limit = apex_wait_limit(params);
    // Index of the last half stride whose apex was off the orbit.
    let mut last_off: Option<usize> = None;
    for k in 0..2 * crit.max_strides {
        if cancel() {
            return Transient::NotSettled;
        }
        let reached = sim.run_to_apex(sim.time() + limit);
        if sim.failure().is_some() {
            return Transient::Fell;
        }
        if !reached {
            last_off = Some(k);
            continue;
        }
        if Apex::of(&canonical(sim.state())).distance(&orbit.apex) > crit.tol {
            last_off = Some(k);
        }
    }
    settled(last_off, 2 * crit.max_strides)
}

/// The one definition of "settled": of `half_strides` apexes, the last off the orbit was number
/// `last_off` (from 0; None: none was). The last [`SETTLED_HALF_STRIDES`] must be on the orbit
/// for the gait to count as settled, after the full strides returned.
pub fn settled(last_off: Option<usize>, half_strides: usize) -> Transient {
    match last_off {
        None => Transient::Settled(0),
        Some(k) if k + SETTLED_HALF_STRIDES >= half_strides => Transient::NotSettled,
        Some(k) => Transient::Settled((k + 2).div_ceil(2)),
    }
}

/// Half strides that must end on the orbit after the last one off it (see [`settled`]).
pub const SETTLED_HALF_STRIDES: usize = 10;

/// A region-of-attraction map (Fig. 8): strides to settle from the orbit's apex with the initial
/// horizontal and vertical velocities replaced by each pair of `xd` × `zd`, after `modify`
/// changes the other initial states. Row-major in `zd` (outer) and `xd` (inner), in parallel.
/// On this process's pool ([`pool::run`]), asking `cancel` before each half stride (cells cut
/// short by it count as not settled).
#[allow(clippy::too_many_arguments)]
pub fn region_of_attraction(
    params: &ModelParams,
    config: SimConfig,
    orbit: &PeriodicOrbit,
    xd: &[f64],
    zd: &[f64],
    modify: impl Fn(&mut BodyState) + Sync,
    crit: SettleCriterion,
    cancel: Cancel<'_>,
) -> Vec<Transient> {
    let cells: Vec<(f64, f64)> = zd.iter().flat_map(|&v| xd.iter().map(move |&u| (u, v))).collect();
    pool::run(None, cancel, || {
        cells
            .par_iter()
            .map(|&(u, v)| {
                let mut b = orbit.apex.body();
                modify(&mut b);
                b.xd = u;
                b.zd = v;
                strides_to_settle_with(params, config, orbit, b, orbit.apex.phase, crit, cancel)
            })
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::find_fixed_point;
    use std::f64::consts::PI;

    #[test]
    fn orbit_columns_are_one_entry_per_point_in_schema_order() {
        let names = |c: &Columns| c.iter().map(|(n, _)| *n).collect::<Vec<_>>();
        let empty = orbit_columns(&[]);
        assert_eq!(names(&empty)[..3], ["ok", "apex", "mean_speed"]);
        assert_eq!(names(&empty).last(), Some(&"error"));
        let p = ModelParams::with(0.5, 0.175 * PI, 0.0);
        let pts = orbits(&[p], &FixedPointOptions::default());
        for (name, c) in orbit_columns(&pts) {
            let n = match c {
                Column::Bool(v) => v.len(),
                Column::Int(v) => v.len(),
                Column::Float(v) => v.len(),
                Column::Rows(v, w) => v.len() / w,
                Column::Pairs(v) => v.len(),
                Column::Text(v) => v.len(),
            };
            assert_eq!(n, 1, "{name}");
        }
    }

    #[test]
    fn settled_within_is_settled_of_the_last_apex_off() {
        assert_eq!(settled_within(&[], 1e-3), Transient::Settled(0));
        let mut d = vec![1.0; 5];
        d.extend([0.0; 20]);
        assert_eq!(settled_within(&d, 1e-3), settled(Some(4), 25));
    }

    #[test]
    fn orbits_are_in_input_order_and_deterministic() {
        let ps: Vec<ModelParams> =
            [0.5, 0.7].iter().map(|&f| ModelParams::with(f, 0.175 * PI, 0.0)).collect();
        let a = orbits(&ps, &FixedPointOptions::default());
        let b = orbits(&ps, &FixedPointOptions::default());
        let speed = |r: &[OrbitPoint]| -> Vec<f64> {
            r.iter().map(|p| p.orbit.as_ref().unwrap().mean_speed).collect()
        };
        assert_eq!(speed(&a), speed(&b));
        assert!(speed(&a)[1] > speed(&a)[0]);
        assert!(a[0].energetics.unwrap().cost_of_transport > 0.0);
    }

    #[test]
    fn on_the_orbit_is_settled_at_once_and_far_off_it_falls() {
        let p = ModelParams::with(0.5, 0.175 * PI, 0.1);
        let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
        let crit = SettleCriterion { tol: 1e-3, max_strides: 30 };
        let cfg = SimConfig::default();
        assert_eq!(strides_to_settle(&p, cfg, &o, o.apex.body(), o.apex.phase, crit), Transient::Settled(0));
        let mut b = o.apex.body();
        b.xd = 0.5;
        match strides_to_settle(&p, cfg, &o, b, o.apex.phase, crit) {
            Transient::Settled(n) => assert!(n > 0 && n < 30),
            other => panic!("{other:?}"),
        }
        b.zd = -3.0;
        assert_eq!(strides_to_settle(&p, cfg, &o, b, o.apex.phase, crit), Transient::Fell);
    }
}
