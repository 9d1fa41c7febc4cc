//! Parameter studies (`hexrun sweep`): per point of a grid of model parameters and initial
//! conditions, the periodic orbit (apex fixed point, Floquet multipliers, speed, energetics) and
//! the transient from a start near it (strides to settle: Fig. 8's region-of-attraction measure).
//!
//! A composition of [`crate::sweep::orbits`] and [`crate::sweep::strides_to_settle`]: each point
//! is computed on its own, sequentially, so the numbers do not depend on how the points are
//! split into calls or on the number of threads.

use crate::analysis::FixedPointOptions;
use crate::params::ModelParams;
use crate::pool::{self, never, Cancel};
use crate::sim::BodyState;
use crate::sweep::{
    orbit_columns, orbit_point, strides_to_settle_with, Column, Columns, OrbitPoint, SettleCriterion,
    Transient, MAX_ROA_STRIDES, MAX_SWEEP_POINTS,
};
use rayon::prelude::*;
use rayon::ThreadPool;
use std::collections::HashMap;
use std::sync::Arc;

/// The initial condition of a transient, relative to the orbit's apex: each coordinate given
/// replaces the apex's (as Fig. 8 replaces ẋ and ż, and sets θ_b or θ̇_b), and `dz` is added to
/// the height (Fig. 8's z* + 0.2). The start is at x = 0, t = 0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Start {
    /// ẋ (else the apex's).
    pub xd: Option<f64>,
    /// ż (else 0, the apex's).
    pub zd: Option<f64>,
    /// z (else the apex's).
    pub z: Option<f64>,
    /// Added to z after the replacement.
    pub dz: f64,
    /// θ_b (else the apex's).
    pub th: Option<f64>,
    /// θ̇_b (else the apex's).
    pub thd: Option<f64>,
    /// φ (rad; else the apex's).
    pub phase: Option<f64>,
}

/// The keys of a start by name, in [`Start`]'s order.
pub const START_KEYS: [&str; 7] = ["xd", "zd", "z", "dz", "th", "thd", "phase"];

impl Start {
    /// A start from coordinates by name (of [`START_KEYS`]; each finite); the error names the
    /// first bad key met.
    pub fn from_named(d: &HashMap<String, f64>) -> Result<Self, String> {
        for (k, v) in d {
            if !START_KEYS.contains(&k.as_str()) {
                return Err(format!("unknown start key {k:?}; known: {}", START_KEYS.join(", ")));
            }
            if !v.is_finite() {
                return Err(format!("start {k} = {v}: allowed a finite number"));
            }
        }
        let get = |k: &str| d.get(k).copied();
        Ok(Start {
            xd: get("xd"),
            zd: get("zd"),
            z: get("z"),
            dz: get("dz").unwrap_or(0.0),
            th: get("th"),
            thd: get("thd"),
            phase: get("phase"),
        })
    }

    /// The body state and phase of this start near an orbit with the given apex.
    pub fn apply(&self, apex: &crate::Apex) -> (BodyState, f64) {
        let mut b = apex.body();
        b.xd = self.xd.unwrap_or(b.xd);
        b.zd = self.zd.unwrap_or(b.zd);
        b.z = self.z.unwrap_or(b.z) + self.dz;
        b.th = self.th.unwrap_or(b.th);
        b.thd = self.thd.unwrap_or(b.thd);
        (b, self.phase.unwrap_or(apex.phase))
    }
}

/// One point of a study: the parameters and, optionally, a start whose transient is measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StudyPoint {
    /// The model's parameters.
    pub params: ModelParams,
    /// The start of the transient (None: no transient).
    pub start: Option<Start>,
}

/// The result of one point.
#[derive(Clone, Debug)]
pub struct StudyResult {
    /// The orbit and its energetics (as [`crate::sweep::orbits`]).
    pub orbit: OrbitPoint,
    /// How the transient from the point's start ended; None without a start or an orbit.
    pub transient: Option<Transient>,
}

/// One point: its orbit, then the transient from its start against that orbit.
pub fn study_point(point: &StudyPoint, opts: &FixedPointOptions, crit: SettleCriterion) -> StudyResult {
    study_point_with(point, opts, crit, &never)
}

/// [`study_point`], asking `cancel` between half strides.
pub fn study_point_with(
    point: &StudyPoint,
    opts: &FixedPointOptions,
    crit: SettleCriterion,
    cancel: Cancel<'_>,
) -> StudyResult {
    let orbit = orbit_point(&point.params, opts, cancel);
    let transient = match (&orbit.orbit, &point.start) {
        (Ok(o), Some(s)) => {
            let (body, phase) = s.apply(&o.apex);
            Some(strides_to_settle_with(&point.params, opts.config, o, body, phase, crit, cancel))
        }
        _ => None,
    };
    StudyResult { orbit, transient }
}

/// Every point, in parallel over this process's pool; results in input order, independent of
/// the number of threads and of how a grid is split into calls.
pub fn study(points: &[StudyPoint], opts: &FixedPointOptions, crit: SettleCriterion) -> Vec<StudyResult> {
    study_on(points, opts, crit, None, &never)
}

/// Checks the size of one call (`hexrun sweep`'s chunk) before any work: `n` points (with
/// `starts` of them given, if any), the settling criterion and the thread count, in this order.
pub fn check_chunk(
    n: usize,
    starts: Option<usize>,
    crit: SettleCriterion,
    threads: Option<usize>,
) -> Result<(), String> {
    if n > MAX_SWEEP_POINTS {
        return Err(format!("{n} points: at most {MAX_SWEEP_POINTS} per call"));
    }
    if starts.is_some_and(|s| s != n) {
        return Err("params and starts must have the same length".into());
    }
    crit.check()?;
    let max_strides = crit.max_strides;
    if n.saturating_mul(max_strides) > MAX_ROA_STRIDES {
        return Err(format!(
            "{n} points x {max_strides} strides: at most {MAX_ROA_STRIDES} per call (smaller chunks)"
        ));
    }
    if threads == Some(0) || threads.is_some_and(|t| t > 1024) {
        return Err("threads must be in [1, 1024] (or None: all cores)".into());
    }
    Ok(())
}

/// The pool of `threads` threads of this process ([`crate::pool::pool`]).
pub fn pool(threads: usize) -> Result<Arc<ThreadPool>, String> {
    pool::pool(threads)
}

/// [`study`] on a pool of `threads` threads ([`pool()`]; None: this process's default pool),
/// asking `cancel` between half strides (points cut short by it are incomplete: the caller
/// discards the results). The numbers do not depend on `threads`.
pub fn study_on(
    points: &[StudyPoint],
    opts: &FixedPointOptions,
    crit: SettleCriterion,
    pool: Option<&ThreadPool>,
    cancel: Cancel<'_>,
) -> Vec<StudyResult> {
    pool::run(pool, cancel, || points.par_iter().map(|p| study_point_with(p, opts, crit, cancel)).collect())
}

/// The columns of a study's results, in order: [`orbit_columns`] of the orbits, then
/// `residual` (NaN where there is no orbit), `newton`, and `strides` ([`Transient::code`]; -3
/// where there is no transient).
pub fn study_columns(results: &[StudyResult]) -> Columns {
    let orbits: Vec<OrbitPoint> = results.iter().map(|r| r.orbit.clone()).collect();
    let mut cols = orbit_columns(&orbits);
    let nan = f64::NAN;
    let residual = orbits.iter().map(|p| p.orbit.as_ref().map_or(nan, |o| o.residual)).collect();
    let newton = orbits.iter().map(|p| p.orbit.as_ref().is_ok_and(|o| o.newton)).collect();
    let strides = results.iter().map(|r| r.transient.map_or(-3, |t| t.code())).collect();
    cols.extend([
        ("residual", Column::Float(residual)),
        ("newton", Column::Bool(newton)),
        ("strides", Column::Int(strides)),
    ]);
    cols
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::find_fixed_point;
    use crate::sweep::strides_to_settle;
    use std::f64::consts::PI;

    #[test]
    fn a_point_is_the_orbit_sweep_and_the_transient_of_its_start() {
        let p = ModelParams::with(0.5, 0.175 * PI, 0.1);
        let opts = FixedPointOptions::default();
        let crit = SettleCriterion { tol: 1e-3, max_strides: 30 };
        let start = Start { xd: Some(0.5), ..Start::default() };
        let pts = [StudyPoint { params: p, start: Some(start) }, StudyPoint { params: p, start: None }];
        let r = study(&pts, &opts, crit);
        let o = find_fixed_point(&p, &opts).unwrap();
        assert_eq!(r[0].orbit.orbit.as_ref().unwrap().apex, o.apex);
        let mut b = o.apex.body();
        b.xd = 0.5;
        assert_eq!(r[0].transient, Some(strides_to_settle(&p, opts.config, &o, b, o.apex.phase, crit)));
        assert!(matches!(r[0].transient, Some(Transient::Settled(n)) if n > 0));
        assert_eq!(r[1].transient, None);
        // One call or one per point: the same numbers.
        let one = study_point(&pts[0], &opts, crit);
        assert_eq!(one.orbit.orbit.as_ref().unwrap().floquet, r[0].orbit.orbit.as_ref().unwrap().floquet);
    }

    #[test]
    fn start_replaces_the_given_coordinates_and_offsets_z() {
        let apex = crate::Apex { xd: 1.0, thd: 0.1, z: 1.05, th: -0.1, phase: 2.0 };
        let s = Start { zd: Some(-0.5), dz: 0.2, phase: Some(1.0), ..Start::default() };
        let (b, ph) = s.apply(&apex);
        assert_eq!((b.xd, b.zd, b.z, b.th, b.thd, ph), (1.0, -0.5, 1.05 + 0.2, -0.1, 0.1, 1.0));
    }
}
