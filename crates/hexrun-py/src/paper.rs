//! `PaperOrbit` and `orbit_sweep`: the paper's section III sweeps for `hexrun paper`, thin
//! shims over `hexrun_core::sweep` and `hexrun_core::continuation` (periodic orbits over
//! parameter grids, region-of-attraction maps, settling). The sweeps run in parallel in Rust
//! with the GIL released; Python calls them in chunks so that a progress bar advances. No
//! physics here: every function converts its arguments, calls the core once, and converts the
//! result into numpy arrays.

use crate::analysis::guess_apex;
use crate::convert::{columns_dict, guarded, Signals};
use hexrun_core::analysis::{find_fixed_point_with, AnalysisError, FixedPointOptions, PeriodicOrbit};
use hexrun_core::continuation::orbits_each_with;
use hexrun_core::sweep::{self, SettleCriterion, MAX_SWEEP_POINTS};
use hexrun_core::{ModelParams, SimConfig};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Table II with the swept parameters of section III (frequency, φ0, leg damping of all legs).
fn sweep_params(frequency: f64, phi0: f64, d_l: f64, slip: bool) -> PyResult<ModelParams> {
    let mut p = ModelParams::with(frequency, phi0, d_l);
    p.slip.enabled = slip;
    p.validate().map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(p)
}

fn options(h: f64, guess: Option<(f64, f64, f64, f64, f64)>) -> PyResult<FixedPointOptions> {
    hexrun_core::limits::check_h(h).map_err(crate::convert::value_error)?;
    Ok(FixedPointOptions {
        config: SimConfig { h, ..SimConfig::default() },
        guess: guess_apex(guess),
        ..FixedPointOptions::default()
    })
}

/// Periodic orbits for the points (frequency[k], phi0[k], d_l[k]), in parallel over cores
/// (`hexrun_core::sweep::orbits`). Returns a dict of numpy arrays, one entry per point: `ok`,
/// `apex` (n, 6) as SPEC §9's (xd, zd, thd, z, th, phase), `mean_speed`, `half_period`,
/// `half_stride_length`, `spectral_radius`, `cost_of_transport`, `body_energy_fluctuation`,
/// `positive_work_ratio` (NaN where there is no orbit), `floquet` (a list of lists of (re, im)) and
/// `error` (a list of str or None). `guess` is the start apex (ẋ, θ̇_b, z, θ_b, φ) of every
/// point; `guesses` gives one per point instead (None: the core's default), for continuation.
#[pyfunction]
#[pyo3(signature = (frequency, phi0, d_l, *, slip=false, h=0.025, guess=None, guesses=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn orbit_sweep<'py>(
    py: Python<'py>,
    frequency: Vec<f64>,
    phi0: Vec<f64>,
    d_l: Vec<f64>,
    slip: bool,
    h: f64,
    guess: Option<(f64, f64, f64, f64, f64)>,
    guesses: Option<Vec<Option<(f64, f64, f64, f64, f64)>>>,
) -> PyResult<Bound<'py, PyDict>> {
    let n = frequency.len();
    if n > MAX_SWEEP_POINTS {
        return Err(PyValueError::new_err(format!("{n} points: at most {MAX_SWEEP_POINTS} per call")));
    }
    if phi0.len() != n || d_l.len() != n || guesses.as_ref().is_some_and(|g| g.len() != n) {
        return Err(PyValueError::new_err("frequency, phi0, d_l (and guesses) must have the same length"));
    }
    let params =
        (0..n).map(|k| sweep_params(frequency[k], phi0[k], d_l[k], slip)).collect::<PyResult<Vec<_>>>()?;
    let opts = options(h, guess)?;
    let sig = Signals::new();
    let points = match guesses {
        None => py.detach(|| guarded(|| Ok(sweep::orbits_with(&params, &opts, &|| sig.cancelled()))))?,
        Some(g) => {
            let per_point = g.iter().map(|&gk| options(h, gk.or(guess))).collect::<PyResult<Vec<_>>>()?;
            let jobs: Vec<(ModelParams, FixedPointOptions)> = params.into_iter().zip(per_point).collect();
            py.detach(|| guarded(|| Ok(orbits_each_with(&jobs, &|| sig.cancelled()))))?
        }
    };
    sig.finish(py)?;
    columns_dict(py, sweep::orbit_columns(&points))
}

/// A periodic orbit of the section III gait family, kept on the Rust side so that the
/// region-of-attraction maps (Fig. 8) can be computed in chunks against it.
#[pyclass(module = "hexrun_gym._hexrun", name = "PaperOrbit", frozen)]
pub struct PyPaperOrbit {
    params: ModelParams,
    config: SimConfig,
    orbit: PeriodicOrbit,
}

#[pymethods]
impl PyPaperOrbit {
    /// Finds the orbit of Table II with this frequency, φ0 and leg damping (ValueError if none).
    #[new]
    #[pyo3(signature = (frequency=0.5, phi0=0.175 * std::f64::consts::PI, d_l=0.0, *, slip=false, h=0.025, guess=None))]
    fn new(
        py: Python<'_>,
        frequency: f64,
        phi0: f64,
        d_l: f64,
        slip: bool,
        h: f64,
        guess: Option<(f64, f64, f64, f64, f64)>,
    ) -> PyResult<Self> {
        let params = sweep_params(frequency, phi0, d_l, slip)?;
        let opts = options(h, guess)?;
        let sig = Signals::new();
        let orbit = py.detach(|| find_fixed_point_with(&params, &opts, &|| sig.cancelled()));
        sig.finish(py)?;
        let orbit = orbit.map_err(|e| match e {
            AnalysisError::Cancelled => pyo3::exceptions::PyKeyboardInterrupt::new_err(()),
            e => PyValueError::new_err(format!("no periodic orbit: {e}")),
        })?;
        Ok(PyPaperOrbit { params, config: opts.config, orbit })
    }

    /// The apex fixed point as SPEC §9 lists it: (xd, zd, thd, z, th, phase).
    #[getter]
    fn apex(&self) -> (f64, f64, f64, f64, f64, f64) {
        let a = self.orbit.apex.as_spec_tuple();
        (a[0], a[1], a[2], a[3], a[4], a[5])
    }
    /// Mean forward speed on the orbit.
    #[getter]
    fn mean_speed(&self) -> f64 {
        self.orbit.mean_speed
    }
    /// Largest Floquet multiplier modulus of the half-stride map.
    #[getter]
    fn spectral_radius(&self) -> f64 {
        self.orbit.spectral_radius()
    }

    /// Strides to settle (Fig. 8) from the apex with (xd, zd) replaced by each pair of the grid
    /// `xd` × `zd`, after the other initial states are changed: z by `z_offset`, θ_b set to `th`
    /// and θ̇_b to `thd` when given. Returns an int64 array (len(zd), len(xd)): full strides
    /// until every later apex lies within `tol` of the orbit's (largest coordinate difference),
    /// -1 if the body fell, -2 if not settled within `max_strides` strides.
    #[pyo3(signature = (xd, zd, *, z_offset=0.0, th=None, thd=None, tol=1e-3, max_strides=60))]
    #[allow(clippy::too_many_arguments)]
    fn region_of_attraction<'py>(
        &self,
        py: Python<'py>,
        xd: Vec<f64>,
        zd: Vec<f64>,
        z_offset: f64,
        th: Option<f64>,
        thd: Option<f64>,
        tol: f64,
        max_strides: usize,
    ) -> PyResult<Bound<'py, numpy::PyArray2<i64>>> {
        let crit = SettleCriterion { tol, max_strides };
        sweep::check_roa_grid(&xd, &zd, z_offset, crit).map_err(PyValueError::new_err)?;
        let modify = move |b: &mut hexrun_core::BodyState| {
            b.z += z_offset;
            if let Some(v) = th {
                b.th = v;
            }
            if let Some(v) = thd {
                b.thd = v;
            }
        };
        let sig = Signals::new();
        let codes: Vec<i64> = py.detach(|| {
            guarded(|| {
                let cancel = || sig.cancelled();
                Ok(sweep::region_of_attraction(
                    &self.params,
                    self.config,
                    &self.orbit,
                    &xd,
                    &zd,
                    modify,
                    crit,
                    &cancel,
                )
                .iter()
                .map(|t| t.code())
                .collect())
            })
        })?;
        sig.finish(py)?;
        PyArray1::from_vec(py, codes).reshape([zd.len(), xd.len()])
    }
}

/// Distances (`hexrun_core::Apex::distance`, largest coordinate difference, phase mod the
/// tripod swap) of apex samples to an orbit's apex: `body` (n, 6) rows x, z, θ_b, ẋ, ż, θ̇_b,
/// `phase` (n), `ground` (n) the terrain height under each COM, `apex` (ẋ, θ̇_b, z, θ_b, φ).
#[pyfunction]
fn apex_distances<'py>(
    py: Python<'py>,
    body: Vec<[f64; 6]>,
    phase: Vec<f64>,
    ground: Vec<f64>,
    apex: (f64, f64, f64, f64, f64),
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let target = guess_apex(Some(apex)).unwrap_or_default();
    let d = sweep::apex_distances(hexrun_env::orbit::paper_params(), &body, &phase, &ground, &target)
        .map_err(PyValueError::new_err)?;
    Ok(PyArray1::from_vec(py, d))
}

/// Full strides to settle (`hexrun_core::sweep::settled`, the one definition): `distances` of
/// successive apexes to the orbit's; None if not settled.
#[pyfunction]
fn strides_to_settle(distances: Vec<f64>, tol: f64) -> Option<i64> {
    match sweep::settled_within(&distances, tol) {
        sweep::Transient::Settled(n) => Some(n as i64),
        _ => None,
    }
}

/// Adds the paper sweeps to the compiled module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(orbit_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(apex_distances, m)?)?;
    m.add_function(wrap_pyfunction!(strides_to_settle, m)?)?;
    m.add_class::<PyPaperOrbit>()?;
    Ok(())
}
