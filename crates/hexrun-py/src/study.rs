//! `study_chunk`: one chunk of a parameter study (`hexrun sweep`), a thin shim over
//! `hexrun_core::study::study` run on a rayon pool of a given size with the GIL released. The
//! in-process backend and every Ray worker call this same function, so the numbers do not depend
//! on the backend.

use crate::model_params::PyModelParams;
use crate::paper::{orbit_points, MAX_ROA_STRIDES, MAX_SWEEP_POINTS};
use crate::simulator::check_h;
use hexrun_core::analysis::FixedPointOptions;
use hexrun_core::study::{study, Start, StudyPoint};
use hexrun_core::sweep::SettleCriterion;
use hexrun_core::SimConfig;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::HashMap;

/// The keys of a start, in `hexrun_core::study::Start`'s order.
const START_KEYS: [&str; 7] = ["xd", "zd", "z", "dz", "th", "thd", "phase"];

fn start_arg(d: &HashMap<String, f64>) -> PyResult<Start> {
    for (k, v) in d {
        if !START_KEYS.contains(&k.as_str()) {
            return Err(PyValueError::new_err(format!(
                "unknown start key {k:?}; known: {}",
                START_KEYS.join(", ")
            )));
        }
        if !v.is_finite() {
            return Err(PyValueError::new_err(format!("start {k} = {v}: allowed a finite number")));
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

/// Per point `params[k]`: the periodic orbit (the columns of `orbit_sweep`, plus `residual` and
/// `newton`), and with `starts[k]` (a dict of some of xd, zd, z, dz, th, thd, phase replacing
/// the orbit's apex coordinates, dz added to z; None: no transient) the full strides to settle on
/// the orbit within `tol` as `strides` (int64: -1 fell, -2 not settled within `max_strides`, -3 no
/// transient). Runs on `threads` rayon threads (None: the global pool), GIL released; the numbers
/// do not depend on `threads`.
#[pyfunction]
#[pyo3(signature = (params, starts=None, *, h=0.025, tol=1e-3, max_strides=60, threads=None))]
fn study_chunk<'py>(
    py: Python<'py>,
    params: Vec<PyRef<'py, PyModelParams>>,
    starts: Option<Vec<Option<HashMap<String, f64>>>>,
    h: f64,
    tol: f64,
    max_strides: usize,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let n = params.len();
    check_h(h)?;
    if n > MAX_SWEEP_POINTS {
        return Err(PyValueError::new_err(format!("{n} points: at most {MAX_SWEEP_POINTS} per call")));
    }
    if starts.as_ref().is_some_and(|s| s.len() != n) {
        return Err(PyValueError::new_err("params and starts must have the same length"));
    }
    if tol.is_nan() || tol <= 0.0 || max_strides == 0 || max_strides > 10_000 {
        return Err(PyValueError::new_err("tol must be > 0 and max_strides in [1, 10000]"));
    }
    if n.saturating_mul(max_strides) > MAX_ROA_STRIDES {
        return Err(PyValueError::new_err(format!(
            "{n} points x {max_strides} strides: at most {MAX_ROA_STRIDES} per call (smaller chunks)"
        )));
    }
    if threads == Some(0) || threads.is_some_and(|t| t > 1024) {
        return Err(PyValueError::new_err("threads must be in [1, 1024] (or None: all cores)"));
    }
    let starts: Vec<Option<Start>> = match starts {
        None => vec![None; n],
        Some(s) => s.iter().map(|d| d.as_ref().map(start_arg).transpose()).collect::<PyResult<_>>()?,
    };
    let points: Vec<StudyPoint> =
        params.iter().zip(starts).map(|(p, start)| StudyPoint { params: p.inner, start }).collect();
    let opts =
        FixedPointOptions { config: SimConfig { h, ..SimConfig::default() }, ..FixedPointOptions::default() };
    let crit = SettleCriterion { tol, max_strides };
    let pool = match threads {
        None => None,
        Some(t) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| PyValueError::new_err(format!("cannot start {t} threads: {e}")))?,
        ),
    };
    let results = py.detach(|| match &pool {
        None => study(&points, &opts, crit),
        Some(p) => p.install(|| study(&points, &opts, crit)),
    });
    let orbits: Vec<_> = results.iter().map(|r| r.orbit.clone()).collect();
    let d = orbit_points(py, &orbits)?;
    let nan = f64::NAN;
    let residual: Vec<f64> = orbits.iter().map(|p| p.orbit.as_ref().map_or(nan, |o| o.residual)).collect();
    let newton: Vec<bool> = orbits.iter().map(|p| p.orbit.as_ref().is_ok_and(|o| o.newton)).collect();
    let strides: Vec<i64> = results.iter().map(|r| r.transient.map_or(-3, |t| t.code())).collect();
    d.set_item("residual", PyArray1::from_vec(py, residual))?;
    d.set_item("newton", PyArray1::from_vec(py, newton))?;
    d.set_item("strides", PyArray1::from_vec(py, strides))?;
    Ok(d)
}

/// Adds the function.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(study_chunk, m)?)
}
