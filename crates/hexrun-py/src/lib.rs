//! The compiled module `hexrun_gym._hexrun`: thin newtypes over `hexrun-core` and `hexrun-env`,
//! one module per exposed class.
//!
//! Conversions and the GIL only: no physics, no task logic, no limits, no schemas and no
//! per-sample loops live here (they are the crates': `hexrun_core::limits`, the column tables of
//! `hexrun_core::sweep` and `hexrun_core::study`, `hexrun_env::settings`, ...). Every method
//! converts its arguments, calls the Rust crates, and converts the result. Errors become
//! `ValueError` (bad values) or `TypeError` (wrong types); a panic (a bug) is caught at the
//! boundary and becomes `RuntimeError`. The GIL is released around long calls, which check for
//! Ctrl-C.
#![warn(missing_docs)]

mod analysis;
mod convert;
mod env;
mod model_params;
mod paper;
mod render;
mod settings;
mod sim_state;
mod simulator;
mod study;
mod vec_env;

use pyo3::prelude::*;

/// The compiled module.
#[pymodule]
fn _hexrun(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // Loads numpy's C API now: loading it later runs Python code, which a pending Ctrl-C would
    // interrupt halfway (the numpy crate then panics instead of raising KeyboardInterrupt).
    numpy::PyArray1::<f64>::zeros(m.py(), 0, false);
    model_params::register(m)?;
    sim_state::register(m)?;
    simulator::register(m)?;
    env::register(m)?;
    vec_env::register(m)?;
    analysis::register(m)?;
    paper::register(m)?;
    render::register(m)?;
    settings::register(m)?;
    study::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
