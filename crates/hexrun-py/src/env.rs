//! `Env`: one environment (the Rust side of `hexrun_gym.envs`).

use crate::convert::{events_tuple, guarded, render_data};
use crate::settings::{config_dict, env_config};
use crate::sim_state::PySimState;
use hexrun_core::{BodyState, NUM_LEGS};
use hexrun_env::info::{InfoField, InfoKind, INFO_FIELDS};
use hexrun_env::{HexEnv, StepInfo};
use numpy::{PyArray1, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBytes, PyDict, PyString, PyTuple};

/// The initial state tuple (x, z, theta, xd, zd, thd, phase).
pub type InitTuple = (f64, f64, f64, f64, f64, f64, f64);

/// As a body state and phase.
pub fn parse_init(init: Option<InitTuple>) -> Option<(BodyState, f64)> {
    init.map(|(x, z, th, xd, zd, thd, phase)| (BodyState { x, z, th, xd, zd, thd }, phase))
}

/// A 1-D action, borrowed when it is a float32 or float64 array.
pub enum ActionRef<'a> {
    /// float32.
    F32(&'a [f32]),
    /// float64.
    F64(&'a [f64]),
}

/// Reads a 1-D action of `n` real numbers without copying the array when it is float32 or
/// float64. Strings, bytes and complex numbers are TypeErrors; a wrong shape is a ValueError.
pub fn with_action<T>(
    obj: &Bound<'_, PyAny>,
    n: usize,
    f: impl FnOnce(ActionRef<'_>) -> PyResult<T>,
) -> PyResult<T> {
    let bad_type =
        || PyTypeError::new_err(format!("action must be {n} real numbers (a float array or a sequence)"));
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
        let kind: String = arr.dtype().getattr("kind")?.extract()?;
        if !matches!(kind.as_str(), "f" | "i" | "u") {
            return Err(bad_type());
        }
    } else if obj.is_instance_of::<PyString>()
        || obj.is_instance_of::<PyBytes>()
        || obj.is_instance_of::<pyo3::types::PyByteArray>()
    {
        return Err(bad_type());
    }
    let items: Vec<Bound<'_, PyAny>> =
        obj.try_iter().map_err(|_| bad_type())?.collect::<PyResult<_>>().map_err(|_| bad_type())?;
    if items.len() != n {
        return Err(PyValueError::new_err(format!("action must have shape ({n},), got ({},)", items.len())));
    }
    let v: Vec<f64> =
        items.iter().map(|x| crate::convert::real(x, "action component")).collect::<PyResult<_>>()?;
    f(ActionRef::F64(&v))
}

/// The keys of the info fields, interned once (a new str per key and step costs as much as the
/// rest of the dict).
fn info_keys(py: Python<'_>) -> &'static [Py<PyString>] {
    static KEYS: PyOnceLock<Vec<Py<PyString>>> = PyOnceLock::new();
    KEYS.get_or_init(py, || INFO_FIELDS.iter().map(|f| PyString::intern(py, f.name).unbind()).collect())
}

/// The `info` dict of a step or reset: the info fields of the table (the optional ones when the
/// task lists them), the episode's step count (as the vector envs' infos), contacts, the events
/// when `events` is set (tuples: the one value of no fixed shape) and, on a fall, the reason.
///
/// Built by copying a template that holds the fixed keys in their order (a copy of a dict's key
/// table is one block copy) and replacing its values: no key is inserted, no table grows.
pub struct InfoDict {
    template: Py<PyDict>,
    /// The fields the task shows, with their keys.
    fields: Vec<(&'static InfoField, Py<PyString>)>,
}

impl InfoDict {
    /// The template of `env`'s task.
    pub fn new(py: Python<'_>, env: &HexEnv) -> PyResult<Self> {
        let shown = env.config().task.kind().info_fields();
        let fields: Vec<(&'static InfoField, Py<PyString>)> = INFO_FIELDS
            .iter()
            .zip(info_keys(py))
            .filter(|(f, _)| f.kind != InfoKind::Failure && (!f.optional || shown.contains(&f.name)))
            .map(|(f, k)| (f, k.clone_ref(py)))
            .collect();
        let template = PyDict::new(py);
        for (_, k) in &fields {
            template.set_item(k.bind(py), py.None())?;
        }
        template.set_item(intern!(py, "episode_step"), py.None())?;
        template.set_item(intern!(py, "contacts"), py.None())?;
        Ok(InfoDict { template: template.unbind(), fields })
    }

    /// The dict of `info` (the last step or reset of `env`).
    pub fn build<'py>(
        &self,
        py: Python<'py>,
        env: &HexEnv,
        info: &StepInfo,
        events: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = self.template.bind(py).copy()?;
        for (f, key) in &self.fields {
            let v = (f.get)(info);
            let key = key.bind(py);
            match f.kind {
                InfoKind::Float => d.set_item(key, v)?,
                InfoKind::Bool => d.set_item(key, v != 0.0)?,
                InfoKind::Count => d.set_item(key, v as u64)?,
                InfoKind::Failure => {}
            }
        }
        d.set_item(intern!(py, "episode_step"), env.episode_steps())?;
        let contacts: [bool; NUM_LEGS] = env.sim().contacts().map(|c| c.in_stance());
        d.set_item(intern!(py, "contacts"), PyArray1::from_slice(py, &contacts))?;
        if events {
            d.set_item(intern!(py, "events"), events_tuple(py, env.events())?)?;
        }
        if let Some(f) = info.failure {
            d.set_item(intern!(py, "termination_reason"), f.reason())?;
        }
        Ok(d)
    }
}

/// Work counters as a dict (rk4_steps, event_probes, events).
pub fn counters_dict(py: Python<'_>, c: hexrun_core::WorkCounters) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("rk4_steps", c.rk4_steps)?;
    d.set_item("event_probes", c.event_probes)?;
    d.set_item("events", c.events)?;
    Ok(d)
}

/// One environment.
#[pyclass(module = "hexrun_gym._hexrun", name = "Env")]
pub struct PyEnv {
    pub(crate) inner: HexEnv,
    obs: Vec<f64>,
    info: InfoDict,
    /// Whether `info` carries the step's events (opt-in: off, every info value has a fixed shape).
    #[pyo3(get, set)]
    info_events: bool,
}

impl PyEnv {
    fn obs_array<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.write_obs(&mut self.obs);
        PyArray1::from_slice(py, &self.obs)
    }
}

#[pymethods]
impl PyEnv {
    /// `config`: a dict of `task` and env settings (see `env_settings`).
    #[new]
    fn new(py: Python<'_>, config: &Bound<'_, PyDict>) -> PyResult<Self> {
        let cfg = env_config(config)?;
        let inner = py.detach(|| guarded(|| HexEnv::new(cfg)))?;
        let obs = vec![0.0; inner.obs_dim()];
        let info = InfoDict::new(py, &inner)?;
        Ok(PyEnv { inner, obs, info, info_events: false })
    }

    /// Starts an episode: returns (obs, info). `initial_state` = (x, z, theta, xd, zd, thd, phase).
    #[pyo3(signature = (seed=None, initial_state=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        initial_state: Option<InitTuple>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        let env = &mut self.inner;
        guarded(|| env.reset(seed, parse_init(initial_state)))?;
        let info = *self.inner.last_info();
        let d = self.info.build(py, &self.inner, &info, self.info_events)?;
        Ok((self.obs_array(py), d))
    }

    /// Applies an action: returns (obs, reward, terminated, truncated, info); truncated is the
    /// env's own time limit (`max_episode_time`), the step count's is Gymnasium's `TimeLimit`.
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
        let d = self.info.build(py, &self.inner, &info, self.info_events)?;
        let truncated = self.inner.time_limit_reached();
        Ok((self.obs_array(py), info.reward, info.terminated, truncated, d))
    }

    /// The events of the last step (or reset): tuples (t, kind, leg).
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        events_tuple(py, self.inner.events())
    }

    /// The engine's work since the env was built (for benchmarks): RK4 steps, event probes and
    /// events located.
    fn work_counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        counters_dict(py, self.inner.sim().counters())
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
    /// The nominal step duration (control_dt, a half stride, or a quarter stride at touchdowns).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.config().dt()
    }
    /// Whether the start state is the periodic orbit's apex.
    #[getter]
    fn periodic_start(&self) -> bool {
        self.inner.periodic_start()
    }
    /// The settings in force (task and every setting of env_settings(task)).
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        config_dict(py, self.inner.config())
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
    /// The whole evolving state as bytes (versioned, with a fingerprint of the settings).
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.inner.get_state_bytes())
    }
    /// Restores bytes from get_state of an env with the same settings (ValueError otherwise;
    /// nothing changes on an error).
    fn set_state(&mut self, state: &[u8]) -> PyResult<()> {
        let env = &mut self.inner;
        guarded(|| env.set_state_bytes(state))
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

/// Adds the class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEnv>()
}
