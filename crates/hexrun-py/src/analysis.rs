//! `find_fixed_point`: the periodic orbit of a gait and its energetics.

use crate::convert::guarded;
use crate::model_params::params_arg;
use crate::sim_state::PySimState;
use crate::simulator::event_location_arg;
use hexrun_core::analysis::FixedPointOptions;
use hexrun_core::continuation::orbit_with_energetics;
use hexrun_core::{Apex, SimConfig};
use hexrun_env::EnvError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// The start apex of a search from (ẋ, θ̇_b, z, θ_b, φ).
pub fn guess_apex(g: Option<(f64, f64, f64, f64, f64)>) -> Option<Apex> {
    g.map(|(xd, thd, z, th, phase)| Apex { xd, thd, z, th, phase })
}

/// The periodic orbit of `params` as the fixed point of the apex return map: a dict with the
/// apex (xd, zd, thd, z, th, phase), the Floquet multipliers (list of (re, im), largest modulus
/// first), mean_speed, half_period, half_stride_length, residual, newton, spectral_radius,
/// cost_of_transport (positive work per distance over a half stride, eq. 9), and the full state.
#[pyfunction]
#[pyo3(signature = (params=None, *, h=0.025, guess=None, event_location="rk4_map"))]
fn find_fixed_point<'py>(
    py: Python<'py>,
    params: Option<&Bound<'py, PyAny>>,
    h: f64,
    guess: Option<(f64, f64, f64, f64, f64)>,
    event_location: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params_arg(params)?;
    hexrun_core::limits::check_h(h).map_err(crate::convert::value_error)?;
    let opts = FixedPointOptions {
        config: SimConfig { h, events: event_location_arg(event_location)?, ..SimConfig::default() },
        guess: guess_apex(guess),
        ..FixedPointOptions::default()
    };
    let sig = crate::convert::Signals::new();
    let found = py.detach(|| {
        guarded(|| orbit_with_energetics(&p, &opts, &|| sig.cancelled()).map_err(EnvError::State))
    });
    sig.finish(py)?;
    let (orbit, en) = found?;
    let d = PyDict::new(py);
    let a = orbit.apex;
    for (k, v) in [("xd", a.xd), ("zd", 0.0), ("thd", a.thd), ("z", a.z), ("th", a.th), ("phase", a.phase)] {
        d.set_item(k, v)?;
    }
    d.set_item("floquet", PyList::new(py, orbit.floquet.iter().copied())?)?;
    d.set_item("spectral_radius", orbit.spectral_radius())?;
    d.set_item("mean_speed", orbit.mean_speed)?;
    d.set_item("half_period", orbit.half_period)?;
    d.set_item("half_stride_length", orbit.half_stride_length)?;
    d.set_item("residual", orbit.residual)?;
    d.set_item("newton", orbit.newton)?;
    d.set_item("cost_of_transport", en.cost_of_transport)?;
    d.set_item("body_energy_fluctuation", en.body_energy_fluctuation)?;
    d.set_item("positive_work_ratio", en.positive_work_ratio)?;
    d.set_item("state", PySimState { inner: orbit.state })?;
    Ok(d)
}

/// Adds the function.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(find_fixed_point, m)?)
}
