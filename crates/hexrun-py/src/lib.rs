//! The compiled module `hexrun_gym._hexrun`: thin newtypes over `hexrun-core` and `hexrun-env`.
//!
//! No physics and no task logic live here: every method converts its arguments, calls the Rust
//! crates once, and converts the result. Errors become `ValueError`; a panic (a bug) is caught at
//! the boundary of the stepping calls and becomes `RuntimeError`. The GIL is released around
//! every batched call.
#![warn(missing_docs)]

mod paper;

use hexrun_core::analysis::FixedPointOptions;
use hexrun_core::analysis::{find_fixed_point as core_find_fixed_point, half_stride_energetics, Apex};
use hexrun_core::model::idx;
use hexrun_core::sim::FailureBounds;
use hexrun_core::{
    BodyState, Contact, EventKind, Feedforward, Impulse, Leg, LegPosition, ModelParams, SimConfig, SimState,
    Simulator, Terrain, NUM_LEGS,
};
use hexrun_env::env::{failure_code, parse_sim_state, write_sim_state};
use hexrun_env::{
    action, ActionSpec, Autoreset, Decision, EnvConfig, EnvError, EnvState, HexEnv, SpeedTask, StepInfo,
    Task, TerrainTask, VecEnv, INFO_FIELDS, SCALAR_FIELDS,
};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyTuple};
use std::fmt::Display;
use std::panic::{catch_unwind, AssertUnwindSafe};

fn value_error(e: impl Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Runs `f`, turning a panic into `RuntimeError` (a panic is a bug; it must not abort Python).
fn guarded<T>(f: impl FnOnce() -> Result<T, EnvError>) -> PyResult<T> {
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

// ---- ModelParams ------------------------------------------------------------------------------

/// The model's parameters (Table II of the paper, dimensionless). Keyword arguments override the
/// defaults; a per-leg parameter takes one number (all positions) or three (front, middle, hind).
/// Out-of-range values raise ValueError naming the parameter and its allowed range.
#[pyclass(module = "hexrun_gym._hexrun", name = "ModelParams", frozen)]
#[derive(Clone)]
pub struct PyModelParams {
    inner: ModelParams,
}

const LEG_FIELDS: [&str; 8] = ["r_h", "theta0", "delta_l0", "delta_theta0", "k_l", "d_l", "k_h", "d_h"];

fn leg_field<'a>(p: &'a mut ModelParams, name: &str, pos: usize) -> &'a mut f64 {
    let l = &mut p.legs[pos];
    match name {
        "r_h" => &mut l.r_h,
        "theta0" => &mut l.theta0,
        "delta_l0" => &mut l.delta_l0,
        "delta_theta0" => &mut l.delta_theta0,
        "k_l" => &mut l.k_l,
        "d_l" => &mut l.d_l,
        "k_h" => &mut l.k_h,
        _ => &mut l.d_h,
    }
}

fn per_leg(v: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 3]> {
    if let Ok(x) = v.extract::<f64>() {
        return Ok([x; 3]);
    }
    let xs: Vec<f64> = v.extract().map_err(|_| {
        PyValueError::new_err(format!("{name} must be a number or three numbers (front, middle, hind)"))
    })?;
    xs.try_into().map_err(|_| {
        PyValueError::new_err(format!("{name} must be a number or three numbers (front, middle, hind)"))
    })
}

fn apply_overrides(p: &mut ModelParams, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    let Some(kw) = kwargs else { return Ok(()) };
    for (k, v) in kw.iter() {
        let key: String = k.extract()?;
        let num = |v: &Bound<'_, PyAny>| -> PyResult<f64> {
            v.extract::<f64>().map_err(|_| PyValueError::new_err(format!("{key} must be a number")))
        };
        match key.as_str() {
            "j" => p.j = num(&v)?,
            "frequency" => p.frequency = num(&v)?,
            "phi0" => p.phi0 = num(&v)?,
            "slip" => p.slip.enabled = v.is_truthy()?,
            "foot_mass" => p.slip.foot_mass = num(&v)?,
            "mu_static" => p.slip.mu_static = num(&v)?,
            "mu_kinetic" => p.slip.mu_kinetic = num(&v)?,
            name if LEG_FIELDS.contains(&name) => {
                for (pos, x) in per_leg(&v, name)?.into_iter().enumerate() {
                    *leg_field(p, name, pos) = x;
                }
            }
            _ => {
                return Err(PyTypeError::new_err(format!(
                    "unknown model parameter {key:?}; known: j, frequency, phi0, {}, slip, foot_mass, mu_static, \
                     mu_kinetic",
                    LEG_FIELDS.join(", ")
                )))
            }
        }
    }
    p.validate().map_err(value_error)
}

#[pymethods]
impl PyModelParams {
    #[new]
    #[pyo3(signature = (**overrides))]
    fn new(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut inner = ModelParams::default();
        apply_overrides(&mut inner, overrides)?;
        Ok(PyModelParams { inner })
    }

    /// The paper's running gait: Table II with frequency 0.5, phi0 = 0.175 pi, d_l = 0.
    #[staticmethod]
    fn paper() -> Self {
        PyModelParams { inner: hexrun_env::orbit::paper_params() }
    }

    /// A copy with some parameters changed.
    #[pyo3(signature = (**overrides))]
    fn replace(&self, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut inner = self.inner;
        apply_overrides(&mut inner, overrides)?;
        Ok(PyModelParams { inner })
    }

    /// All parameters as a dict (per-leg ones as (front, middle, hind) tuples).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let p = &self.inner;
        d.set_item("j", p.j)?;
        d.set_item("frequency", p.frequency)?;
        d.set_item("phi0", p.phi0)?;
        for name in LEG_FIELDS {
            let mut q = *p;
            let v: Vec<f64> = (0..3).map(|i| *leg_field(&mut q, name, i)).collect();
            d.set_item(name, PyTuple::new(py, v)?)?;
        }
        d.set_item("slip", p.slip.enabled)?;
        d.set_item("foot_mass", p.slip.foot_mass)?;
        d.set_item("mu_static", p.slip.mu_static)?;
        d.set_item("mu_kinetic", p.slip.mu_kinetic)?;
        Ok(d)
    }

    /// The fixed rest lengths l0 = h0 / sin(theta0) (front, middle, hind).
    #[getter]
    fn l0(&self) -> (f64, f64, f64) {
        let l = self.inner.legs.map(|l| l.l0());
        (l[0], l[1], l[2])
    }
    #[getter]
    fn j(&self) -> f64 {
        self.inner.j
    }
    #[getter]
    fn frequency(&self) -> f64 {
        self.inner.frequency
    }
    #[getter]
    fn phi0(&self) -> f64 {
        self.inner.phi0
    }
    #[getter]
    fn slip(&self) -> bool {
        self.inner.slip.enabled
    }

    /// Per position (front, middle, hind).
    #[getter]
    fn r_h(&self) -> (f64, f64, f64) {
        let l = self.inner.legs.map(|l| l.r_h);
        (l[0], l[1], l[2])
    }
    /// Per position (front, middle, hind).
    #[getter]
    fn theta0(&self) -> (f64, f64, f64) {
        let l = self.inner.legs.map(|l| l.theta0);
        (l[0], l[1], l[2])
    }
    /// Per position (front, middle, hind).
    #[getter]
    fn delta_l0(&self) -> (f64, f64, f64) {
        let l = self.inner.legs.map(|l| l.delta_l0);
        (l[0], l[1], l[2])
    }
    /// Per position (front, middle, hind).
    #[getter]
    fn delta_theta0(&self) -> (f64, f64, f64) {
        let l = self.inner.legs.map(|l| l.delta_theta0);
        (l[0], l[1], l[2])
    }
    /// Per position (front, middle, hind).
    #[getter]
    fn k_l(&self) -> (f64, f64, f64) {
        let l = self.inner.legs.map(|l| l.k_l);
        (l[0], l[1], l[2])
    }
    /// Per position (front, middle, hind).
    #[getter]
    fn d_l(&self) -> (f64, f64, f64) {
        let l = self.inner.legs.map(|l| l.d_l);
        (l[0], l[1], l[2])
    }
    /// Per position (front, middle, hind).
    #[getter]
    fn k_h(&self) -> (f64, f64, f64) {
        let l = self.inner.legs.map(|l| l.k_h);
        (l[0], l[1], l[2])
    }
    /// Per position (front, middle, hind).
    #[getter]
    fn d_h(&self) -> (f64, f64, f64) {
        let l = self.inner.legs.map(|l| l.d_h);
        (l[0], l[1], l[2])
    }
    /// Slip model parameter.
    #[getter]
    fn foot_mass(&self) -> f64 {
        self.inner.slip.foot_mass
    }
    /// Slip model parameter.
    #[getter]
    fn mu_static(&self) -> f64 {
        self.inner.slip.mu_static
    }
    /// Slip model parameter.
    #[getter]
    fn mu_kinetic(&self) -> f64 {
        self.inner.slip.mu_kinetic
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyModelParams>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __hash__(&self) -> u64 {
        let p = &self.inner;
        let mut h: u64 = 1469598103934665603;
        let mut mix = |x: f64| {
            h ^= x.to_bits();
            h = h.wrapping_mul(1099511628211);
        };
        mix(p.j);
        mix(p.frequency);
        mix(p.phi0);
        for l in &p.legs {
            for x in [l.r_h, l.theta0, l.delta_l0, l.delta_theta0, l.k_l, l.d_l, l.k_h, l.d_h] {
                mix(x);
            }
        }
        h
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let d = self.to_dict(py)?;
        let items: Vec<String> =
            d.iter().map(|(k, v)| Ok(format!("{}={}", k.str()?, v.repr()?))).collect::<PyResult<_>>()?;
        Ok(format!("ModelParams({})", items.join(", ")))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let py = slf.py();
        let f = py.import("hexrun_gym._hexrun")?.getattr("_model_params_from_dict")?;
        Ok((f, (slf.get().to_dict(py)?,)))
    }
}

#[pyfunction]
fn _model_params_from_dict(d: &Bound<'_, PyDict>) -> PyResult<PyModelParams> {
    PyModelParams::new(Some(d))
}

fn params_arg(p: Option<&Bound<'_, PyAny>>) -> PyResult<ModelParams> {
    match p {
        None => Ok(hexrun_env::orbit::paper_params()),
        Some(o) if o.is_none() => Ok(hexrun_env::orbit::paper_params()),
        Some(o) => Ok(o
            .cast::<PyModelParams>()
            .map_err(|_| PyTypeError::new_err("params must be a hexrun_gym.ModelParams"))?
            .get()
            .inner),
    }
}

// ---- Engine states and the research simulator ----------------------------------------------------

/// A full engine state (body, phase, contacts, feet, work integrals, feedforward pattern).
/// Opaque; picklable; compare with ==.
#[pyclass(module = "hexrun_gym._hexrun", name = "SimState", frozen)]
#[derive(Clone)]
pub struct PySimState {
    inner: SimState,
}

fn body_tuple(y: &hexrun_core::model::StateVec) -> (f64, f64, f64, f64, f64, f64) {
    (y[idx::X], y[idx::Z], y[idx::TH], y[idx::XD], y[idx::ZD], y[idx::THD])
}

fn contact_code(c: Contact) -> i8 {
    match c {
        Contact::Swing => 0,
        Contact::Stick => 1,
        Contact::Slip { .. } => 2,
    }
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
    /// Contact per leg (LF, RM, LH, RF, LM, RH): 0 swing, 1 stick, 2 slip.
    #[getter]
    fn contacts(&self) -> Vec<i8> {
        self.inner.contact.iter().map(|&c| contact_code(c)).collect()
    }
    /// The failure reason, or None.
    #[getter]
    fn failure(&self) -> Option<&'static str> {
        self.inner.failure.map(|f| f.reason())
    }
    /// Serialised bytes (see `from_bytes`).
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let mut out = Vec::new();
        write_sim_state(&self.inner, &mut out);
        PyBytes::new(py, &out)
    }
    /// Reads bytes written by `to_bytes`.
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Self> {
        Ok(PySimState { inner: parse_sim_state(data).map_err(value_error)? })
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

fn event_kind_name(k: EventKind) -> &'static str {
    match k {
        EventKind::Touchdown => "touchdown",
        EventKind::Liftoff => "liftoff",
        EventKind::SlipStart => "slip_start",
        EventKind::SlipStop => "slip_stop",
        EventKind::SlipReverse => "slip_reverse",
        EventKind::Apex => "apex",
    }
}

fn events_tuple<'py>(py: Python<'py>, events: &[hexrun_core::Event]) -> PyResult<Bound<'py, PyTuple>> {
    if events.is_empty() {
        return Ok(PyTuple::empty(py));
    }
    let items = events
        .iter()
        .map(|e| (e.t, event_kind_name(e.kind), e.leg.map(Leg::name)).into_pyobject(py))
        .collect::<PyResult<Vec<_>>>()?;
    PyTuple::new(py, items)
}

fn terrain_arg(kind: &str, xs: Option<Vec<f64>>, zs: Option<Vec<f64>>) -> PyResult<Terrain> {
    match kind {
        "flat" => Ok(Terrain::Flat),
        "steps" => Ok(Terrain::Steps { edges: xs.unwrap_or_default(), heights: zs.unwrap_or_default() }),
        "profile" => Ok(Terrain::Profile { xs: xs.unwrap_or_default(), zs: zs.unwrap_or_default() }),
        _ => Err(PyValueError::new_err(format!("terrain kind {kind:?}: allowed 'flat', 'steps', 'profile'"))),
    }
}

/// The engine: one hexapod, stepped in fixed RK4 steps with located events.
#[pyclass(module = "hexrun_gym._hexrun", name = "Simulator")]
pub struct PySimulator {
    inner: Simulator,
}

#[pymethods]
impl PySimulator {
    #[new]
    #[pyo3(signature = (params=None, *, h=0.025, min_height=0.2, max_height=10.0, max_pitch=1.2, terrain="flat", terrain_x=None, terrain_z=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        params: Option<&Bound<'_, PyAny>>,
        h: f64,
        min_height: f64,
        max_height: f64,
        max_pitch: f64,
        terrain: &str,
        terrain_x: Option<Vec<f64>>,
        terrain_z: Option<Vec<f64>>,
    ) -> PyResult<Self> {
        let p = params_arg(params)?;
        let cfg = SimConfig {
            h,
            bounds: FailureBounds { min_height, max_height, max_pitch },
            ..Default::default()
        };
        let t = terrain_arg(terrain, terrain_x, terrain_z)?;
        Ok(PySimulator { inner: Simulator::with_config(p, t, cfg).map_err(value_error)? })
    }

    /// Sets the body state (x, z, theta, xd, zd, thd) and phase at t = 0.
    fn reset(&mut self, body: (f64, f64, f64, f64, f64, f64), phase: f64) -> PyResult<()> {
        let (x, z, th, xd, zd, thd) = body;
        if ![x, z, th, xd, zd, thd, phase].iter().all(|v| v.is_finite()) {
            return Err(PyValueError::new_err("the state must be finite"));
        }
        self.inner.reset(BodyState { x, z, th, xd, zd, thd }, phase);
        Ok(())
    }
    /// The full state.
    fn get_state(&self) -> PySimState {
        PySimState { inner: self.inner.snapshot() }
    }
    /// Restores a full state (including its feedforward pattern).
    fn set_state(&mut self, state: &PySimState) -> PyResult<()> {
        state.inner.feedforward.validate().map_err(value_error)?;
        self.inner.restore(&state.inner);
        Ok(())
    }
    /// Changes the feedforward pattern (phase stays continuous).
    fn set_feedforward(
        &mut self,
        frequency: f64,
        phi0: f64,
        delta_l0: (f64, f64, f64),
        delta_theta0: (f64, f64, f64),
    ) -> PyResult<()> {
        let ff = Feedforward {
            frequency,
            phi0,
            delta_l0: [delta_l0.0, delta_l0.1, delta_l0.2],
            delta_theta0: [delta_theta0.0, delta_theta0.1, delta_theta0.2],
        };
        self.inner.set_feedforward(ff).map_err(value_error)
    }
    /// Schedules a force impulse (magnitude ÷ m g, direction rad from +x, absolute start time).
    fn add_impulse(&mut self, magnitude: f64, direction: f64, start: f64, duration: f64) -> PyResult<()> {
        self.inner.add_impulse(Impulse { magnitude, direction, start, duration }).map_err(value_error)
    }
    /// Removes the scheduled impulses.
    fn clear_impulses(&mut self) {
        self.inner.clear_impulses();
    }
    /// Replaces the terrain: "flat", "steps" (edges, heights) or "profile" (xs, zs).
    #[pyo3(signature = (kind, xs=None, zs=None))]
    fn set_terrain(&mut self, kind: &str, xs: Option<Vec<f64>>, zs: Option<Vec<f64>>) -> PyResult<()> {
        self.inner.set_terrain(terrain_arg(kind, xs, zs)?).map_err(value_error)
    }
    /// Advances by dt; returns the failure reason if the body fell, else None.
    fn step(&mut self, dt: f64) -> PyResult<Option<&'static str>> {
        if !dt.is_finite() {
            return Err(PyValueError::new_err("dt must be finite"));
        }
        Ok(self.inner.step(dt).map(|f| f.reason()))
    }
    /// Runs to the next apex or t_max; returns whether an apex was reached.
    fn run_to_apex(&mut self, t_max: f64) -> PyResult<bool> {
        if !t_max.is_finite() {
            return Err(PyValueError::new_err("t_max must be finite"));
        }
        Ok(self.inner.run_to_apex(t_max))
    }
    /// Time.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }
    /// Phase in [0, 2 pi).
    #[getter]
    fn phase(&self) -> f64 {
        self.inner.phase()
    }
    /// (x, z, theta, xd, zd, thd).
    #[getter]
    fn body(&self) -> (f64, f64, f64, f64, f64, f64) {
        body_tuple(&self.inner.state().y)
    }
    /// The failure reason, or None.
    #[getter]
    fn failure(&self) -> Option<&'static str> {
        self.inner.failure().map(|f| f.reason())
    }
    /// Events of the last step: tuples (t, kind, leg).
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        events_tuple(py, self.inner.events())
    }
    /// The energy account as a dict.
    fn energy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.inner.energy();
        let d = PyDict::new(py);
        for (k, v) in [
            ("body", e.body),
            ("spring", e.spring),
            ("foot_kinetic", e.foot_kinetic),
            ("leg_work", e.leg_work),
            ("hip_work", e.hip_work),
            ("positive_work", e.positive_work),
            ("damper_loss", e.damper_loss),
            ("friction_loss", e.friction_loss),
            ("liftoff_loss", e.liftoff_loss),
            ("external_work", e.external_work),
            ("total", e.total()),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Records a run into numpy arrays (one crossing into Rust): samples every `dt` until
    /// `t_end` (absolute time) or until `half_strides` apexes have passed (the apex states are
    /// extra samples), whichever comes first, or until a fall.
    #[pyo3(signature = (dt, t_end=None, half_strides=None))]
    fn record<'py>(
        &mut self,
        py: Python<'py>,
        dt: f64,
        t_end: Option<f64>,
        half_strides: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(PyValueError::new_err(format!("dt = {dt}: allowed (0, inf)")));
        }
        if t_end.is_none() && half_strides.is_none() {
            return Err(PyValueError::new_err("give t_end or half_strides"));
        }
        if let Some(t) = t_end {
            if !t.is_finite() {
                return Err(PyValueError::new_err("t_end must be finite"));
            }
        }
        let sim = &mut self.inner;
        let rec = py.detach(|| guarded(|| Ok(record(sim, dt, t_end, half_strides))))?;
        let d = PyDict::new(py);
        let n = rec.t.len();
        d.set_item("time", PyArray1::from_vec(py, rec.t))?;
        d.set_item("body", PyArray1::from_vec(py, rec.body).reshape([n, 6])?)?;
        d.set_item("phase", PyArray1::from_vec(py, rec.phase))?;
        d.set_item("force", PyArray1::from_vec(py, rec.force).reshape([n, NUM_LEGS, 2])?)?;
        d.set_item("f_r", PyArray1::from_vec(py, rec.f_r).reshape([n, NUM_LEGS])?)?;
        d.set_item("tau", PyArray1::from_vec(py, rec.tau).reshape([n, NUM_LEGS])?)?;
        d.set_item("power_leg", PyArray1::from_vec(py, rec.p_leg).reshape([n, NUM_LEGS])?)?;
        d.set_item("power_hip", PyArray1::from_vec(py, rec.p_hip).reshape([n, NUM_LEGS])?)?;
        d.set_item("contacts", PyArray1::from_vec(py, rec.contacts).reshape([n, NUM_LEGS])?)?;
        d.set_item("positive_work", PyArray1::from_vec(py, rec.pos_work))?;
        d.set_item("body_energy", PyArray1::from_vec(py, rec.energy))?;
        d.set_item("is_apex", PyArray1::from_vec(py, rec.is_apex))?;
        d.set_item("events", events_tuple(py, &rec.events)?)?;
        d.set_item("failure", rec.failure)?;
        Ok(d)
    }
}

#[derive(Default)]
struct Record {
    t: Vec<f64>,
    body: Vec<f64>,
    phase: Vec<f64>,
    force: Vec<f64>,
    f_r: Vec<f64>,
    tau: Vec<f64>,
    p_leg: Vec<f64>,
    p_hip: Vec<f64>,
    contacts: Vec<i8>,
    pos_work: Vec<f64>,
    energy: Vec<f64>,
    is_apex: Vec<bool>,
    events: Vec<hexrun_core::Event>,
    failure: Option<&'static str>,
}

impl Record {
    fn sample(&mut self, sim: &Simulator, apex: bool) {
        let y = &sim.state().y;
        self.t.push(sim.time());
        let b = body_tuple(y);
        self.body.extend([b.0, b.1, b.2, b.3, b.4, b.5]);
        self.phase.push(y[idx::PHI]);
        for (lf, c) in sim.leg_forces().iter().zip(sim.contacts()) {
            self.force.extend([lf.f.x, lf.f.y]);
            self.f_r.push(lf.f_r);
            self.tau.push(lf.tau);
            self.p_leg.push(lf.p_leg);
            self.p_hip.push(lf.p_hip);
            self.contacts.push(contact_code(c));
        }
        let e = sim.energy();
        self.pos_work.push(e.positive_work);
        self.energy.push(e.body);
        self.is_apex.push(apex);
    }
}

/// The recording loop of [`PySimulator::record`] (sampling only; the engine does the physics).
fn record(sim: &mut Simulator, dt: f64, t_end: Option<f64>, half_strides: Option<usize>) -> Record {
    let mut rec = Record::default();
    let t0 = sim.time();
    rec.sample(sim, false);
    let mut k: u64 = 0;
    let mut apexes = 0;
    let t_stop = t_end.unwrap_or(f64::INFINITY);
    // Without a time limit, give up after 10^4 half-stride periods without the apexes.
    let t_stop = t_stop.min(t0 + 1e4 / sim.params().frequency);
    while sim.failure().is_none() && sim.time() < t_stop && half_strides.is_none_or(|n| apexes < n) {
        let next = (t0 + (k + 1) as f64 * dt).min(t_stop);
        if half_strides.is_some() {
            let reached = sim.run_to_apex(next);
            rec.events.extend_from_slice(sim.events());
            if reached {
                apexes += 1;
                rec.sample(sim, true);
                continue;
            }
        } else {
            sim.step(next - sim.time());
            rec.events.extend_from_slice(sim.events());
        }
        k += 1;
        rec.sample(sim, false);
    }
    rec.failure = sim.failure().map(|f| f.reason());
    rec
}

// ---- Analysis ----------------------------------------------------------------------------------

/// The periodic orbit of `params` as the fixed point of the apex return map: a dict with the
/// apex (xd, zd, thd, z, th, phase), the Floquet multipliers (list of (re, im), largest modulus
/// first), mean_speed, half_period, half_stride_length, residual, newton, spectral_radius,
/// cost_of_transport (positive work per distance over a half stride, eq. 9), and the full state.
#[pyfunction]
#[pyo3(signature = (params=None, *, h=0.025, guess=None))]
fn find_fixed_point<'py>(
    py: Python<'py>,
    params: Option<&Bound<'py, PyAny>>,
    h: f64,
    guess: Option<(f64, f64, f64, f64, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params_arg(params)?;
    let config = SimConfig { h, ..SimConfig::default() };
    let opts = FixedPointOptions {
        config,
        guess: guess.map(|(xd, thd, z, th, phase)| Apex { xd, thd, z, th, phase }),
        ..FixedPointOptions::default()
    };
    let (orbit, en) = py.detach(|| {
        guarded(|| {
            let orbit = core_find_fixed_point(&p, &opts).map_err(|e| EnvError::State(e.to_string()))?;
            let en = half_stride_energetics(&p, &orbit, config, 0.001)
                .map_err(|e| EnvError::State(e.to_string()))?;
            Ok((orbit, en))
        })
    })?;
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

// ---- Environments --------------------------------------------------------------------------------

fn get<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        None => Ok(None),
        Some(v) if v.is_none() => Ok(None),
        Some(v) => v.extract::<T>().map(Some).map_err(|e| {
            let e: PyErr = e.into();
            PyValueError::new_err(format!("{key}: {e}"))
        }),
    }
}

use pyo3::conversion::FromPyObjectOwned;

const CONFIG_KEYS: [&str; 24] = [
    "params",
    "task",
    "h",
    "control_dt",
    "decision",
    "actions",
    "action_half_ranges",
    "forward_reward_weight",
    "tracking_reward_weight",
    "tracking_sigma",
    "ctrl_cost_weight",
    "healthy_reward",
    "reset_noise_scale",
    "healthy_z_range",
    "max_pitch",
    "max_step_height",
    "step_gap",
    "flat_start",
    "max_level",
    "impulse_force",
    "impulse_duration",
    "impulse_interval",
    "terrain_scan",
    "target_speed_range",
];

/// Builds an env configuration from a dict of the keys in `CONFIG_KEYS` (None: default).
fn parse_config(d: &Bound<'_, PyDict>) -> PyResult<EnvConfig> {
    for k in d.keys() {
        let k: String = k.extract()?;
        if !CONFIG_KEYS.contains(&k.as_str()) {
            return Err(PyValueError::new_err(format!("unknown env setting {k:?}")));
        }
    }
    let params = params_arg(d.get_item("params")?.as_ref())?;
    let task_name: String = get(d, "task")?.unwrap_or_else(|| "flat".into());
    let task = match task_name.as_str() {
        "flat" => Task::Flat,
        "speed" => {
            let mut s = SpeedTask::default();
            if let Some(r) = get(d, "target_speed_range")? {
                s.target_range = r;
            }
            Task::Speed(s)
        }
        "terrain" => {
            let mut t = TerrainTask::default();
            if let Some(v) = get(d, "max_step_height")? {
                t.max_step = v;
            }
            if let Some(v) = get(d, "step_gap")? {
                t.gap = v;
            }
            if let Some(v) = get(d, "flat_start")? {
                t.flat_start = v;
            }
            if let Some(v) = get(d, "max_level")? {
                t.max_level = v;
            }
            if let Some(v) = get(d, "impulse_force")? {
                t.impulse_force = v;
            }
            if let Some(v) = get(d, "impulse_duration")? {
                t.impulse_duration = v;
            }
            if let Some(v) = get(d, "impulse_interval")? {
                t.impulse_interval = v;
            }
            if let Some(v) = get(d, "terrain_scan")? {
                t.scan = v;
            }
            Task::Terrain(t)
        }
        other => {
            return Err(PyValueError::new_err(format!("task {other:?}: allowed 'flat', 'terrain', 'speed'")))
        }
    };
    let mut cfg = EnvConfig::new(params, task);
    if let Some(h) = get(d, "h")? {
        cfg.sim.h = h;
    }
    if let Some((lo, hi)) = get::<(f64, f64)>(d, "healthy_z_range")? {
        cfg.sim.bounds.min_height = lo;
        cfg.sim.bounds.max_height = hi;
    }
    if let Some(v) = get(d, "max_pitch")? {
        cfg.sim.bounds.max_pitch = v;
    }
    if let Some(v) = get(d, "control_dt")? {
        cfg.control_dt = v;
    }
    if let Some(v) = get::<String>(d, "decision")? {
        cfg.decision = match v.as_str() {
            "fixed" => Decision::Fixed,
            "half_stride" => Decision::HalfStride,
            _ => {
                return Err(PyValueError::new_err(format!("decision {v:?}: allowed 'fixed', 'half_stride'")))
            }
        };
    }
    let names: Option<Vec<String>> = get(d, "actions")?;
    let ranges: Option<Vec<(String, f64)>> = get::<Bound<'_, PyDict>>(d, "action_half_ranges")?
        .map(|r| r.iter().map(|(k, v)| Ok((k.extract()?, v.extract()?))).collect::<PyResult<_>>())
        .transpose()?;
    if names.is_some() || ranges.is_some() {
        let names =
            names.unwrap_or_else(|| action::FEEDFORWARD_NAMES.iter().map(|s| s.to_string()).collect());
        let nr: Vec<&str> = names.iter().map(String::as_str).collect();
        let rr: Vec<(&str, f64)> = ranges.iter().flatten().map(|(k, v)| (k.as_str(), *v)).collect();
        cfg.actions = ActionSpec::new(&params, &nr, &rr).map_err(value_error)?;
    }
    let w = &mut cfg.reward;
    for (key, slot) in [
        ("forward_reward_weight", &mut w.forward),
        ("tracking_reward_weight", &mut w.tracking),
        ("tracking_sigma", &mut w.tracking_sigma),
        ("ctrl_cost_weight", &mut w.ctrl_cost),
        ("healthy_reward", &mut w.healthy),
    ] {
        if let Some(v) = get(d, key)? {
            *slot = v;
        }
    }
    if let Some(v) = get(d, "reset_noise_scale")? {
        cfg.reset_noise_scale = v;
    }
    cfg.validate().map_err(value_error)?;
    Ok(cfg)
}

fn parse_init(init: Option<(f64, f64, f64, f64, f64, f64, f64)>) -> Option<(BodyState, f64)> {
    init.map(|(x, z, th, xd, zd, thd, phase)| (BodyState { x, z, th, xd, zd, thd }, phase))
}

/// Reads a 1-D action of `n` numbers without copying the array when it is float32 or float64.
fn with_action<T>(
    obj: &Bound<'_, PyAny>,
    n: usize,
    f: impl FnOnce(ActionRef<'_>) -> PyResult<T>,
) -> PyResult<T> {
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 1 || arr.shape()[0] != n {
            return Err(PyValueError::new_err(format!(
                "action must have shape ({n},), got {:?}",
                arr.shape()
            )));
        }
        if let Ok(a) = obj.cast::<PyArray1<f32>>() {
            // SAFETY: read once, here, while holding the GIL; nothing else runs meanwhile.
            if let Ok(s) = unsafe { a.as_slice() } {
                return f(ActionRef::F32(s));
            }
        } else if let Ok(a) = obj.cast::<PyArray1<f64>>() {
            // SAFETY: as above.
            if let Ok(s) = unsafe { a.as_slice() } {
                return f(ActionRef::F64(s));
            }
        }
    }
    let v: Vec<f64> = obj
        .extract()
        .map_err(|_| PyValueError::new_err(format!("action must be a sequence of {n} numbers")))?;
    if v.len() != n {
        return Err(PyValueError::new_err(format!("action must have shape ({n},), got ({},)", v.len())));
    }
    f(ActionRef::F64(&v))
}

enum ActionRef<'a> {
    F32(&'a [f32]),
    F64(&'a [f64]),
}

fn info_dict<'py>(py: Python<'py>, env: &HexEnv, info: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(intern!(py, "x_position"), info.x_position)?;
    d.set_item(intern!(py, "x_velocity"), info.x_velocity)?;
    d.set_item(intern!(py, "reward_forward"), info.reward_forward)?;
    d.set_item(intern!(py, "reward_ctrl"), info.reward_ctrl)?;
    d.set_item(intern!(py, "reward_healthy"), info.reward_healthy)?;
    if let Task::Speed(_) = env.config().task {
        d.set_item(intern!(py, "reward_tracking"), info.reward_tracking)?;
        d.set_item(intern!(py, "target_speed"), info.target_speed)?;
    }
    d.set_item(intern!(py, "actuator_power"), info.actuator_power)?;
    d.set_item(intern!(py, "cost_of_transport"), info.cost_of_transport)?;
    d.set_item(intern!(py, "time"), info.time)?;
    let contacts: [bool; NUM_LEGS] = env.sim().contacts().map(|c| c.in_stance());
    d.set_item(intern!(py, "contacts"), PyArray1::from_slice(py, &contacts))?;
    d.set_item(intern!(py, "events"), events_tuple(py, env.events())?)?;
    d.set_item(intern!(py, "slip"), info.slip)?;
    if let Some(f) = info.failure {
        d.set_item(intern!(py, "termination_reason"), f.reason())?;
    }
    Ok(d)
}

/// One environment (the Rust side of `hexrun_gym.envs`).
#[pyclass(module = "hexrun_gym._hexrun", name = "Env")]
pub struct PyEnv {
    inner: HexEnv,
    obs: Vec<f64>,
}

impl PyEnv {
    fn obs_array<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.write_obs(&mut self.obs);
        PyArray1::from_slice(py, &self.obs)
    }
}

#[pymethods]
impl PyEnv {
    /// `config`: a dict of env settings (see hexrun_gym.envs); unknown keys raise ValueError.
    #[new]
    fn new(config: &Bound<'_, PyDict>) -> PyResult<Self> {
        let cfg = parse_config(config)?;
        let inner = guarded(|| HexEnv::new(cfg))?;
        let obs = vec![0.0; inner.obs_dim()];
        Ok(PyEnv { inner, obs })
    }

    /// Starts an episode: returns (obs, info). `initial_state` = (x, z, theta, xd, zd, thd, phase).
    #[pyo3(signature = (seed=None, initial_state=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        initial_state: Option<(f64, f64, f64, f64, f64, f64, f64)>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        let env = &mut self.inner;
        guarded(|| env.reset(seed, parse_init(initial_state)))?;
        let info = *self.inner.last_info();
        let d = info_dict(py, &self.inner, &info)?;
        Ok((self.obs_array(py), d))
    }

    /// Applies an action: returns (obs, reward, terminated, truncated=False, info).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool, Bound<'py, PyDict>)> {
        let n = self.inner.act_dim();
        let env = &mut self.inner;
        let info = with_action(action, n, |a| {
            guarded(|| match a {
                ActionRef::F32(s) => env.step(s).copied(),
                ActionRef::F64(s) => env.step(s).copied(),
            })
        })?;
        let d = info_dict(py, &self.inner, &info)?;
        Ok((self.obs_array(py), info.reward, info.terminated, false, d))
    }

    /// Length of the observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }
    /// Number of action components.
    #[getter]
    fn act_dim(&self) -> usize {
        self.inner.act_dim()
    }
    /// Names of the action components.
    #[getter]
    fn action_names(&self) -> Vec<&'static str> {
        self.inner.config().actions.names()
    }
    /// Names of the observation components.
    #[getter]
    fn observation_names(&self) -> Vec<String> {
        self.inner.config().observation_names()
    }
    /// Lower observation bounds.
    #[getter]
    fn obs_low<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.obs_bounds().0)
    }
    /// Upper observation bounds.
    #[getter]
    fn obs_high<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.obs_bounds().1)
    }
    /// The nominal step duration (control_dt, or a half stride).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.config().dt()
    }
    /// Whether the start state is the periodic orbit's apex.
    #[getter]
    fn periodic_start(&self) -> bool {
        self.inner.periodic_start()
    }
    /// The start state before noise.
    fn start_state(&self) -> PySimState {
        PySimState { inner: self.inner.start_state().clone() }
    }
    /// The engine state now.
    fn sim_state(&self) -> PySimState {
        PySimState { inner: self.inner.sim().snapshot() }
    }
    /// The feedforward parameters in force (frequency, phi0, delta_l0 x3, delta_theta0 x3).
    fn feedforward<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.feedforward())
    }
    /// The whole evolving state as bytes (see set_state).
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.inner.get_state().to_bytes())
    }
    /// Restores bytes from get_state of an env with the same settings.
    fn set_state(&mut self, state: &[u8]) -> PyResult<()> {
        let s = EnvState::from_bytes(state).map_err(value_error)?;
        let env = &mut self.inner;
        guarded(|| env.set_state(&s))
    }
    /// The observation now (a new array).
    fn observation<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.obs_array(py)
    }
    /// Geometry for drawing: dict of numpy arrays (hips, feet, contacts, body, terrain samples).
    #[pyo3(signature = (x_min, x_max, samples=200))]
    fn render_data<'py>(
        &self,
        py: Python<'py>,
        x_min: f64,
        x_max: f64,
        samples: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        render_data(py, self.inner.sim(), x_min, x_max, samples)
    }
}

fn render_data<'py>(
    py: Python<'py>,
    sim: &Simulator,
    x_min: f64,
    x_max: f64,
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let flat =
        |v: [nalgebra::Vector2<f64>; NUM_LEGS]| v.iter().flat_map(|p| [p.x, p.y]).collect::<Vec<f64>>();
    d.set_item("hips", PyArray1::from_vec(py, flat(sim.hip_positions())).reshape([NUM_LEGS, 2])?)?;
    d.set_item("feet", PyArray1::from_vec(py, flat(sim.foot_positions())).reshape([NUM_LEGS, 2])?)?;
    let c: Vec<i8> = sim.contacts().iter().map(|&c| contact_code(c)).collect();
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

/// A batch of environments stepped in parallel in Rust (the core of the native vector env and
/// the SB3 adapter). Buffers are caller-owned numpy arrays written in place.
#[pyclass(module = "hexrun_gym._hexrun", name = "VecEnv")]
pub struct PyVecEnv {
    inner: VecEnv,
}

fn rw_slice<'a, T: numpy::Element>(
    w: &'a mut numpy::PyReadwriteArray<'_, T, numpy::ndarray::IxDyn>,
    what: &str,
) -> PyResult<&'a mut [T]> {
    w.as_slice_mut().map_err(|_| PyValueError::new_err(format!("{what} must be a C-contiguous array")))
}

fn out_array<'py, T: numpy::Element>(
    o: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<numpy::PyReadwriteArray<'py, T, numpy::ndarray::IxDyn>> {
    let a = o.cast::<numpy::PyArrayDyn<T>>().map_err(|_| {
        PyValueError::new_err(format!("{what} must be a numpy array of dtype {}", std::any::type_name::<T>()))
    })?;
    a.try_readwrite().map_err(|_| PyValueError::new_err(format!("{what} must be writeable and not aliased")))
}

#[pymethods]
impl PyVecEnv {
    /// `autoreset`: "next_step", "same_step" or "disabled".
    #[new]
    #[pyo3(signature = (config, num_envs, autoreset="next_step", max_episode_steps=None))]
    fn new(
        config: &Bound<'_, PyDict>,
        num_envs: usize,
        autoreset: &str,
        max_episode_steps: Option<u64>,
    ) -> PyResult<Self> {
        let cfg = parse_config(config)?;
        let mode = match autoreset {
            "next_step" => Autoreset::NextStep,
            "same_step" => Autoreset::SameStep,
            "disabled" => Autoreset::Disabled,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "autoreset {autoreset:?}: allowed next_step, same_step, disabled"
                )))
            }
        };
        Ok(PyVecEnv { inner: guarded(|| VecEnv::new(cfg, num_envs, mode, max_episode_steps))? })
    }

    /// Resets members (all, or where `mask` is true), seeding member i with seeds[i] if given,
    /// into `obs` (n, obs_dim) float64 and `scalars` (n, SCALAR_FIELDS) float64.
    #[pyo3(signature = (obs, scalars, seeds=None, mask=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        obs: &Bound<'_, PyAny>,
        scalars: &Bound<'_, PyAny>,
        seeds: Option<Vec<Option<u64>>>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<()> {
        let mut o = out_array::<f64>(obs, "obs")?;
        let mut s = out_array::<f64>(scalars, "scalars")?;
        let (o, s) = (rw_slice(&mut o, "obs")?, rw_slice(&mut s, "scalars")?);
        let inner = &mut self.inner;
        py.detach(|| guarded(|| inner.reset(seeds.as_deref(), mask.as_deref(), o, s)))
    }

    /// Steps all members with `actions` (n, act_dim) float32 or float64, writing `obs`,
    /// `scalars` and (same-step mode) `final_obs` in place. The GIL is released meanwhile.
    #[pyo3(signature = (actions, obs, scalars, final_obs=None))]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: &Bound<'_, PyAny>,
        obs: &Bound<'_, PyAny>,
        scalars: &Bound<'_, PyAny>,
        final_obs: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let n = self.inner.len();
        let ad = self.inner.act_dim();
        let shape_ok = |a: &Bound<'_, PyUntypedArray>| a.ndim() == 2 && a.shape() == [n, ad];
        let arr = actions
            .cast::<PyUntypedArray>()
            .map_err(|_| PyValueError::new_err("actions must be a numpy array"))?;
        if !shape_ok(arr) {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, {ad}), got {:?}",
                arr.shape()
            )));
        }
        let mut o = out_array::<f64>(obs, "obs")?;
        let mut s = out_array::<f64>(scalars, "scalars")?;
        let mut f = final_obs.map(|f| out_array::<f64>(f, "final_obs")).transpose()?;
        let o = rw_slice(&mut o, "obs")?;
        let s = rw_slice(&mut s, "scalars")?;
        let f = match f.as_mut() {
            Some(f) => Some(rw_slice(f, "final_obs")?),
            None => None,
        };
        let inner = &mut self.inner;
        if let Ok(a) = actions.cast::<PyArray2<f32>>() {
            let ro = a.try_readonly().map_err(|_| PyValueError::new_err("actions are being written"))?;
            let a = ro.as_slice().map_err(|_| PyValueError::new_err("actions must be C-contiguous"))?;
            py.detach(|| guarded(|| inner.step(a, o, s, f)))
        } else if let Ok(a) = actions.cast::<PyArray2<f64>>() {
            let ro = a.try_readonly().map_err(|_| PyValueError::new_err("actions are being written"))?;
            let a = ro.as_slice().map_err(|_| PyValueError::new_err("actions must be C-contiguous"))?;
            py.detach(|| guarded(|| inner.step(a, o, s, f)))
        } else {
            Err(PyValueError::new_err("actions must have dtype float32 or float64"))
        }
    }

    /// Number of members.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.len()
    }
    /// Observation length.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }
    /// Action length.
    #[getter]
    fn act_dim(&self) -> usize {
        self.inner.act_dim()
    }
    /// The events of member i's last step: tuples (t, kind, leg).
    fn events<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyTuple>> {
        events_tuple(py, self.member(i)?.events())
    }
    /// Member i's contacts (six booleans).
    fn contacts(&self, i: usize) -> PyResult<Vec<bool>> {
        Ok(self.member(i)?.sim().contacts().iter().map(|c| c.in_stance()).collect())
    }
    /// Member i's full state as bytes (as Env.get_state).
    fn get_state<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyBytes>> {
        Ok(PyBytes::new(py, &self.member(i)?.get_state().to_bytes()))
    }
    /// Restores member i from Env.get_state bytes.
    fn set_state(&mut self, i: usize, state: &[u8]) -> PyResult<()> {
        let s = EnvState::from_bytes(state).map_err(value_error)?;
        let e = self.inner.env_mut(i).ok_or_else(|| PyValueError::new_err(format!("no env {i}")))?;
        guarded(|| e.set_state(&s))
    }
    /// Geometry of member i for drawing (as Env.render_data).
    #[pyo3(signature = (i, x_min, x_max, samples=200))]
    fn render_data<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        x_min: f64,
        x_max: f64,
        samples: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        render_data(py, self.member(i)?.sim(), x_min, x_max, samples)
    }
}

impl PyVecEnv {
    fn member(&self, i: usize) -> PyResult<&HexEnv> {
        self.inner
            .env(i)
            .ok_or_else(|| PyValueError::new_err(format!("no env {i} in a batch of {}", self.inner.len())))
    }
}

/// The compiled module.
#[pymodule]
fn _hexrun(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModelParams>()?;
    m.add_class::<PySimState>()?;
    m.add_class::<PySimulator>()?;
    m.add_class::<PyEnv>()?;
    m.add_class::<PyVecEnv>()?;
    m.add_function(wrap_pyfunction!(find_fixed_point, m)?)?;
    m.add_function(wrap_pyfunction!(_model_params_from_dict, m)?)?;
    paper::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("FEEDFORWARD_NAMES", action::FEEDFORWARD_NAMES.to_vec())?;
    m.add("DEFAULT_HALF_RANGES", action::DEFAULT_HALF_RANGES.to_vec())?;
    m.add("INFO_FIELDS", INFO_FIELDS.to_vec())?;
    m.add("SCALAR_FIELDS", SCALAR_FIELDS)?;
    m.add("LEG_NAMES", Leg::ALL.iter().map(|l| l.name()).collect::<Vec<_>>())?;
    m.add("POSITION_NAMES", LegPosition::ALL.iter().map(|p| p.name()).collect::<Vec<_>>())?;
    m.add("CONFIG_KEYS", CONFIG_KEYS.to_vec())?;
    let _ = failure_code;
    Ok(())
}
