//! `SimState`: a full engine state, opaque, versioned bytes.

use crate::convert::{body_tuple, value_error};
use hexrun_core::model::idx;
use hexrun_core::SimState;
use hexrun_env::wire::{contact_code, sim_state_from_bytes, sim_state_to_bytes};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// A full engine state (body, phase, contacts, feet, work integrals, feedforward pattern).
/// Opaque; picklable; compare with ==.
#[pyclass(module = "hexrun_gym._hexrun", name = "SimState", frozen)]
#[derive(Clone)]
pub struct PySimState {
    /// The state.
    pub inner: SimState,
}

#[pymethods]
impl PySimState {
    /// Time.
    #[getter]
    fn t(&self) -> f64 {
        self.inner.t
    }
    /// (x, z, theta, xd, zd, thd).
    #[getter]
    fn body(&self) -> (f64, f64, f64, f64, f64, f64) {
        body_tuple(&self.inner.y)
    }
    /// The phase phi in [0, 2 pi).
    #[getter]
    fn phase(&self) -> f64 {
        self.inner.y[idx::PHI]
    }
    /// Contact per leg (LF, RM, LH, RF, LM, RH), codes of CONTACT_CODES: 0 swing, 1 stick,
    /// 2 slipping forward, 3 slipping backward.
    #[getter]
    fn contacts(&self) -> Vec<u8> {
        self.inner.contact.iter().map(|&c| contact_code(c)).collect()
    }
    /// The failure reason, or None.
    #[getter]
    fn failure(&self) -> Option<&'static str> {
        self.inner.failure.map(|f| f.reason())
    }
    /// Serialised bytes (versioned; see `from_bytes`).
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &sim_state_to_bytes(&self.inner))
    }
    /// Reads bytes written by `to_bytes` (ValueError for another layout version or bad data).
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Self> {
        let inner = sim_state_from_bytes(data).map_err(value_error)?;
        hexrun_core::limits::check_sim_state(&inner).map_err(value_error)?;
        Ok(PySimState { inner })
    }
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PySimState>().is_ok_and(|o| o.get().inner == self.inner)
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let py = slf.py();
        let f = py.get_type::<PySimState>().getattr("from_bytes")?;
        Ok((f, (slf.get().to_bytes(py),)))
    }
    fn __repr__(&self) -> String {
        let b = body_tuple(&self.inner.y);
        format!("SimState(t={}, body={:?}, phase={})", self.inner.t, b, self.inner.y[idx::PHI])
    }
}

/// Adds the class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySimState>()
}
