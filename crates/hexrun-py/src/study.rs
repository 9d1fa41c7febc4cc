//! `study_chunk`: one chunk of a parameter study (`hexrun sweep`), a thin shim over
//! `hexrun_core::study` (its limits, its kept rayon pools, `study_on`) with the GIL released. The
//! in-process backend and every Ray worker call this same function, so the numbers do not depend
//! on the backend.

use crate::convert::{columns_dict, guarded, Signals};
use crate::model_params::PyModelParams;
use hexrun_core::analysis::FixedPointOptions;
use hexrun_core::study::{check_chunk, pool, study_columns, study_on, Start, StudyPoint};
use hexrun_core::sweep::SettleCriterion;
use hexrun_core::SimConfig;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::HashMap;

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
    hexrun_core::limits::check_h(h).map_err(crate::convert::value_error)?;
    let crit = SettleCriterion { tol, max_strides };
    check_chunk(params.len(), starts.as_ref().map(Vec::len), crit, threads).map_err(PyValueError::new_err)?;
    let starts: Vec<Option<Start>> = match starts {
        None => vec![None; params.len()],
        Some(s) => s
            .iter()
            .map(|d| d.as_ref().map(Start::from_named).transpose())
            .collect::<Result<_, _>>()
            .map_err(PyValueError::new_err)?,
    };
    let points: Vec<StudyPoint> =
        params.iter().zip(starts).map(|(p, start)| StudyPoint { params: p.inner, start }).collect();
    let opts =
        FixedPointOptions { config: SimConfig { h, ..SimConfig::default() }, ..FixedPointOptions::default() };
    let pool = threads.map(pool).transpose().map_err(PyValueError::new_err)?;
    let sig = Signals::new();
    let results =
        py.detach(|| guarded(|| Ok(study_on(&points, &opts, crit, pool.as_deref(), &|| sig.cancelled()))))?;
    sig.finish(py)?;
    columns_dict(py, study_columns(&results))
}

/// Adds the function.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(study_chunk, m)?)
}
