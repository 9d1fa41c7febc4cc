//! `Simulator`: the engine without the RL task (the research API's core).

use crate::convert::{body_tuple, events_tuple, guarded, value_error, Interrupt};
use crate::model_params::params_arg;
use crate::sim_state::PySimState;
use hexrun_core::limits::{check_dt, check_h, check_initial_state, check_sim_state, check_span, check_t_max};
use hexrun_core::record::{record, RecordSpec};
use hexrun_core::sim::FailureBounds;
use hexrun_core::{BodyState, EventLocation, Feedforward, Impulse, SimConfig, Simulator, Terrain, NUM_LEGS};
use hexrun_env::wire::contact_code;
use hexrun_env::EnvError;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

fn terrain_arg(kind: &str, xs: Option<Vec<f64>>, zs: Option<Vec<f64>>) -> PyResult<Terrain> {
    match kind {
        "flat" => Ok(Terrain::Flat),
        "steps" => Ok(Terrain::Steps { edges: xs.unwrap_or_default(), heights: zs.unwrap_or_default() }),
        "profile" => Ok(Terrain::Profile { xs: xs.unwrap_or_default(), zs: zs.unwrap_or_default() }),
        _ => Err(PyValueError::new_err(format!("terrain kind {kind:?}: allowed 'flat', 'steps', 'profile'"))),
    }
}

/// The event location named as the env setting `event_location` names it.
pub fn event_location_arg(name: &str) -> PyResult<EventLocation> {
    [EventLocation::Rk4Map, EventLocation::DenseOutput].into_iter().find(|e| e.name() == name).ok_or_else(
        || PyValueError::new_err(format!("event_location = {name:?}: allowed 'rk4_map', 'dense_output'")),
    )
}

/// The engine: one hexapod, stepped in fixed RK4 steps with located events.
#[pyclass(module = "hexrun_gym._hexrun", name = "Simulator")]
pub struct PySimulator {
    inner: Simulator,
}

impl PySimulator {
    fn check_span(&self, what: &str, span: f64) -> PyResult<()> {
        check_span(what, span, self.inner.config().h).map_err(value_error)
    }
}

#[pymethods]
impl PySimulator {
    #[new]
    #[pyo3(signature = (params=None, *, h=0.025, min_height=0.2, max_height=10.0, max_pitch=1.2, terrain="flat", terrain_x=None, terrain_z=None, event_location="rk4_map"))]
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
        event_location: &str,
    ) -> PyResult<Self> {
        let p = params_arg(params)?;
        check_h(h).map_err(value_error)?;
        let cfg = SimConfig {
            h,
            bounds: FailureBounds { min_height, max_height, max_pitch },
            events: event_location_arg(event_location)?,
            ..Default::default()
        };
        let t = terrain_arg(terrain, terrain_x, terrain_z)?;
        Ok(PySimulator { inner: Simulator::with_config(p, t, cfg).map_err(value_error)? })
    }

    /// Sets the body state (x, z, theta, xd, zd, thd) and phase at t = 0.
    fn reset(&mut self, body: (f64, f64, f64, f64, f64, f64), phase: f64) -> PyResult<()> {
        let (x, z, th, xd, zd, thd) = body;
        let b = BodyState { x, z, th, xd, zd, thd };
        check_initial_state(&b, phase).map_err(value_error)?;
        self.inner.reset(b, phase);
        Ok(())
    }
    /// The full state.
    fn get_state(&self) -> PySimState {
        PySimState { inner: self.inner.snapshot() }
    }
    /// Restores a full state (including its feedforward pattern).
    fn set_state(&mut self, state: &PySimState) -> PyResult<()> {
        check_sim_state(&state.inner).map_err(value_error)?;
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
    /// The scheduled impulses: tuples (magnitude, direction, start, duration).
    fn impulses(&self) -> Vec<(f64, f64, f64, f64)> {
        self.inner.impulses().iter().map(|i| (i.magnitude, i.direction, i.start, i.duration)).collect()
    }
    /// The terrain: (kind, xs, zs) as `set_terrain` takes it.
    fn terrain(&self) -> (&'static str, Vec<f64>, Vec<f64>) {
        match self.inner.terrain() {
            Terrain::Flat => ("flat", vec![], vec![]),
            Terrain::Steps { edges, heights } => ("steps", edges.clone(), heights.clone()),
            Terrain::Profile { xs, zs } => ("profile", xs.clone(), zs.clone()),
        }
    }
    /// Replaces the terrain: "flat", "steps" (edges, heights) or "profile" (xs, zs).
    #[pyo3(signature = (kind, xs=None, zs=None))]
    fn set_terrain(&mut self, kind: &str, xs: Option<Vec<f64>>, zs: Option<Vec<f64>>) -> PyResult<()> {
        self.inner.set_terrain(terrain_arg(kind, xs, zs)?).map_err(value_error)
    }
    /// Advances by dt >= 0; returns the failure reason if the body fell, else None.
    fn step(&mut self, py: Python<'_>, dt: f64) -> PyResult<Option<&'static str>> {
        check_dt(dt).map_err(value_error)?;
        self.check_span("dt", dt)?;
        let sim = &mut self.inner;
        py.detach(|| guarded(|| Ok(sim.step(dt).map(|f| f.reason()))))
    }
    /// Runs to the next apex or t_max; returns whether an apex was reached.
    fn run_to_apex(&mut self, py: Python<'_>, t_max: f64) -> PyResult<bool> {
        check_t_max(t_max).map_err(value_error)?;
        self.check_span("t_max - time", t_max - self.inner.time())?;
        let sim = &mut self.inner;
        py.detach(|| guarded(|| Ok(sim.run_to_apex(t_max))))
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

    /// Records a run into numpy arrays (`hexrun_core::record`): samples every `dt` until `t_end`
    /// (absolute time) or until `half_strides` apexes have passed, whichever comes first, or
    /// until a fall. Sizes are checked first (ValueError); Ctrl-C stops it (KeyboardInterrupt).
    #[pyo3(signature = (dt, t_end=None, half_strides=None))]
    fn record<'py>(
        &mut self,
        py: Python<'py>,
        dt: f64,
        t_end: Option<f64>,
        half_strides: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let spec = RecordSpec { dt, t_end, half_strides };
        spec.check(self.inner.time(), self.inner.params().frequency).map_err(value_error)?;
        let sim = &mut self.inner;
        let mut stop = Interrupt::new(64);
        let rec = py.detach(|| {
            guarded(|| record(sim, spec, &mut || stop.check()).map_err(|e| EnvError::Config(e.to_string())))
        })?;
        if let Some(e) = stop.error.take() {
            return Err(e);
        }
        let d = PyDict::new(py);
        let n = rec.len();
        d.set_item("time", PyArray1::from_vec(py, rec.t))?;
        d.set_item("body", PyArray1::from_vec(py, rec.body).reshape([n, 6])?)?;
        d.set_item("phase", PyArray1::from_vec(py, rec.phase))?;
        d.set_item("force", PyArray1::from_vec(py, rec.force).reshape([n, NUM_LEGS, 2])?)?;
        d.set_item("f_r", PyArray1::from_vec(py, rec.f_r).reshape([n, NUM_LEGS])?)?;
        d.set_item("tau", PyArray1::from_vec(py, rec.tau).reshape([n, NUM_LEGS])?)?;
        d.set_item("power_leg", PyArray1::from_vec(py, rec.p_leg).reshape([n, NUM_LEGS])?)?;
        d.set_item("power_hip", PyArray1::from_vec(py, rec.p_hip).reshape([n, NUM_LEGS])?)?;
        let contacts: Vec<i8> = rec.contacts.iter().map(|&c| contact_code(c) as i8).collect();
        d.set_item("contacts", PyArray1::from_vec(py, contacts).reshape([n, NUM_LEGS])?)?;
        d.set_item("positive_work", PyArray1::from_vec(py, rec.positive_work))?;
        d.set_item("body_energy", PyArray1::from_vec(py, rec.body_energy))?;
        d.set_item("is_apex", PyArray1::from_vec(py, rec.is_apex))?;
        d.set_item("events", events_tuple(py, &rec.events)?)?;
        d.set_item("failure", rec.failure.map(|f| f.reason()))?;
        d.set_item("stop", rec.stop.map(|s| s.name()))?;
        Ok(d)
    }
}

/// Adds the class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("MAX_RECORD_SAMPLES", hexrun_core::record::MAX_SAMPLES)?;
    m.add_class::<PySimulator>()
}
