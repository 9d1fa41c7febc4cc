//! Conversions shared by the classes: errors, events, body tuples, drawing data.

use hexrun_core::model::{idx, StateVec};
use hexrun_core::sweep::Column;
use hexrun_core::{Event, Leg, Simulator, NUM_LEGS};
use hexrun_env::wire::{contact_code, event_kind_name};
use hexrun_env::EnvError;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::fmt::Display;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// A `ValueError` with the error's message.
pub fn value_error(e: impl Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A table of columns (`hexrun_core::sweep::Columns`) as a dict, in order: numpy arrays, and
/// lists for `Pairs` (a list of (re, im) tuples per entry) and `Text` (str or None).
pub fn columns_dict<'py>(py: Python<'py>, columns: Vec<(&str, Column)>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, column) in columns {
        match column {
            Column::Bool(v) => d.set_item(name, PyArray1::from_vec(py, v))?,
            Column::Int(v) => d.set_item(name, PyArray1::from_vec(py, v))?,
            Column::Float(v) => d.set_item(name, PyArray1::from_vec(py, v))?,
            Column::Rows(v, width) => {
                let n = v.len() / width;
                d.set_item(name, PyArray1::from_vec(py, v).reshape([n, width])?)?
            }
            Column::Pairs(v) => {
                let list = PyList::empty(py);
                for pairs in v {
                    list.append(PyList::new(py, pairs)?)?;
                }
                d.set_item(name, list)?
            }
            Column::Text(v) => d.set_item(name, PyList::new(py, v)?)?,
        }
    }
    Ok(d)
}

/// Runs `f`, turning a panic into `RuntimeError` (a panic is a bug; it must not abort Python).
pub fn guarded<T>(f: impl FnOnce() -> Result<T, EnvError>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r.map_err(value_error),
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(PyRuntimeError::new_err(format!("hexrun internal error (please report): {msg}")))
        }
    }
}

/// (x, z, θ_b, ẋ, ż, θ̇_b) of a state vector.
pub fn body_tuple(y: &StateVec) -> (f64, f64, f64, f64, f64, f64) {
    (y[idx::X], y[idx::Z], y[idx::TH], y[idx::XD], y[idx::ZD], y[idx::THD])
}

/// Events as a tuple of (t, kind, leg).
pub fn events_tuple<'py>(py: Python<'py>, events: &[Event]) -> PyResult<Bound<'py, PyTuple>> {
    if events.is_empty() {
        return Ok(PyTuple::empty(py));
    }
    let items = events
        .iter()
        .map(|e| (e.t, event_kind_name(e.kind), e.leg.map(Leg::name)).into_pyobject(py))
        .collect::<PyResult<Vec<_>>>()?;
    PyTuple::new(py, items)
}

/// Geometry for drawing: hips, feet, contacts, body, terrain samples.
pub fn render_data<'py>(
    py: Python<'py>,
    sim: &Simulator,
    x_min: f64,
    x_max: f64,
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    if !(x_min.is_finite() && x_max.is_finite()) {
        return Err(PyValueError::new_err("x_min and x_max must be finite"));
    }
    let d = PyDict::new(py);
    let flat =
        |v: [nalgebra::Vector2<f64>; NUM_LEGS]| v.iter().flat_map(|p| [p.x, p.y]).collect::<Vec<f64>>();
    d.set_item("hips", PyArray1::from_vec(py, flat(sim.hip_positions())).reshape([NUM_LEGS, 2])?)?;
    d.set_item("feet", PyArray1::from_vec(py, flat(sim.foot_positions())).reshape([NUM_LEGS, 2])?)?;
    let c: Vec<u8> = sim.contacts().iter().map(|&c| contact_code(c)).collect();
    d.set_item("contacts", PyArray1::from_vec(py, c))?;
    let b = body_tuple(&sim.state().y);
    d.set_item("body", PyArray1::from_vec(py, vec![b.0, b.1, b.2, b.3, b.4, b.5]))?;
    let r_h: Vec<f64> = sim.params().legs.iter().map(|l| l.r_h).collect();
    d.set_item("r_h", PyArray1::from_vec(py, r_h))?;
    let n = samples.clamp(2, 10_000);
    let xs: Vec<f64> = (0..n).map(|k| x_min + (x_max - x_min) * k as f64 / (n - 1) as f64).collect();
    let zs: Vec<f64> = xs.iter().map(|&x| sim.terrain().height(x)).collect();
    d.set_item("terrain_x", PyArray1::from_vec(py, xs))?;
    d.set_item("terrain_z", PyArray1::from_vec(py, zs))?;
    d.set_item("time", sim.time())?;
    d.set_item("phase", sim.phase())?;
    let rest: Vec<f64> = sim.leg_forces().iter().map(|lf| lf.dl).collect();
    d.set_item("leg_compression", PyArray1::from_vec(py, rest))?;
    Ok(d)
}

/// An interrupt check for long calls with the GIL released: re-attaches every `every` calls and
/// asks Python for pending signals (Ctrl-C); keeps the error to raise it after the call.
pub struct Interrupt {
    every: u32,
    count: u32,
    /// The pending exception, if a signal handler raised.
    pub error: Option<PyErr>,
}

impl Interrupt {
    /// Checks every `every` calls.
    pub fn new(every: u32) -> Self {
        Interrupt { every: every.max(1), count: 0, error: None }
    }
    /// True if the call should stop.
    pub fn check(&mut self) -> bool {
        // Counts up to `every`, then checks and starts again (no modulo, no overflow).
        self.count += 1;
        if self.count < self.every {
            return false;
        }
        self.count = 0;
        if let Err(e) = Python::attach(|py| py.check_signals()) {
            self.error = Some(e);
        }
        self.error.is_some()
    }
}

/// The cancellation hook (`hexrun_core::pool::Cancel`) of a long call made with the GIL released:
/// on the thread that made the call, it asks Python for pending signals (Ctrl-C) at most every
/// [`Signals::EVERY_MS`] ms; on every thread it is true once a signal handler raised. The call's
/// threads stop at their next check, and [`Signals::finish`] raises the handler's exception
/// (KeyboardInterrupt) after the call, before any result is converted.
pub struct Signals {
    caller: std::thread::ThreadId,
    start: std::time::Instant,
    last_ms: std::sync::atomic::AtomicU64,
    stop: std::sync::atomic::AtomicBool,
    error: std::sync::Mutex<Option<PyErr>>,
}

impl Signals {
    /// Milliseconds between two checks on the calling thread.
    pub const EVERY_MS: u64 = 10;

    /// A hook for a call made on this thread.
    #[allow(clippy::new_without_default)]
    pub fn new() -> Self {
        Signals {
            caller: std::thread::current().id(),
            start: std::time::Instant::now(),
            last_ms: Default::default(),
            stop: Default::default(),
            error: Default::default(),
        }
    }

    /// True if the call should stop.
    pub fn cancelled(&self) -> bool {
        use std::sync::atomic::Ordering::Relaxed;
        if self.stop.load(Relaxed) {
            return true;
        }
        if std::thread::current().id() == self.caller {
            let now = self.start.elapsed().as_millis() as u64;
            if now >= self.last_ms.load(Relaxed) + Self::EVERY_MS {
                self.last_ms.store(now, Relaxed);
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    *self.error.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = Some(e);
                    self.stop.store(true, Relaxed);
                }
            }
        }
        self.stop.load(Relaxed)
    }

    /// The exception a signal handler raised during the call, else any signal pending now.
    pub fn finish(self, py: Python<'_>) -> PyResult<()> {
        match self.error.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner) {
            Some(e) => Err(e),
            None => py.check_signals(),
        }
    }
}

/// A `TypeError` unless `obj` is a real number (not a bool, str or complex).
pub fn real(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!("{name} must be a number, not a bool")));
    }
    obj.extract::<f64>().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "{name} must be a real number, not {}",
            obj.get_type().name().map(|n| n.to_string()).unwrap_or_default()
        ))
    })
}
