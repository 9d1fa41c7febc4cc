//! `VecEnv`: a batch of environments stepped in parallel in Rust, into caller-owned buffers.

use crate::convert::{events_tuple, guarded, render_data, value_error, Signals};
use crate::settings::env_config;
use hexrun_env::{Autoreset, HexEnv, TaskKind, Value, VecEnv};
use numpy::{PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};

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
        py: Python<'_>,
        config: &Bound<'_, PyDict>,
        num_envs: usize,
        autoreset: &str,
        max_episode_steps: Option<u64>,
    ) -> PyResult<Self> {
        let cfg = env_config(config)?;
        let mode = Autoreset::from_name(autoreset).map_err(value_error)?;
        VecEnv::check_size(&cfg, num_envs).map_err(value_error)?;
        Ok(PyVecEnv { inner: py.detach(|| guarded(|| VecEnv::new(cfg, num_envs, mode, max_episode_steps)))? })
    }

    /// Resets members (all, or where `mask` is true), seeding member i with seeds[i] if given,
    /// into `obs` (n, obs_dim) float64 and `scalars` (n, SCALAR_FIELDS) float64. Terrain task:
    /// `terrain[i]`, a pair (max_step_height, max_level), gives member i those settings from this
    /// reset on (None: keep its own); its max_level may not exceed the batch's.
    #[pyo3(signature = (obs, scalars, seeds=None, mask=None, terrain=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        obs: &Bound<'_, PyAny>,
        scalars: &Bound<'_, PyAny>,
        seeds: Option<Vec<Option<u64>>>,
        mask: Option<Vec<bool>>,
        terrain: Option<Vec<Option<(f64, f64)>>>,
    ) -> PyResult<()> {
        let mut o = out_array::<f64>(obs, "obs")?;
        let mut s = out_array::<f64>(scalars, "scalars")?;
        let (o, s) = (rw_slice(&mut o, "obs")?, rw_slice(&mut s, "scalars")?);
        let inner = &mut self.inner;
        let Some(terrain) = terrain else {
            return py.detach(|| guarded(|| inner.reset(seeds.as_deref(), mask.as_deref(), o, s)));
        };
        if inner.config().task.kind() != TaskKind::Terrain {
            return Err(PyValueError::new_err("terrain: only the terrain task has step heights"));
        }
        let settings: Vec<_> = terrain
            .iter()
            .map(|t| {
                t.map(|(h, l)| {
                    vec![
                        ("max_step_height".to_string(), Value::Float(h)),
                        ("max_level".to_string(), Value::Float(l)),
                    ]
                })
            })
            .collect();
        py.detach(|| {
            guarded(|| {
                inner.reset_with_task_settings(seeds.as_deref(), mask.as_deref(), &settings, "terrain", o, s)
            })
        })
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
        // Ctrl-C stops a long batch step (KeyboardInterrupt; the batch is then part-stepped).
        let sig = Signals::new();
        let cancel = || sig.cancelled();
        let r = if let Ok(a) = actions.cast::<PyArray2<f32>>() {
            let ro = a.try_readonly().map_err(|_| PyValueError::new_err("actions are being written"))?;
            let a = ro.as_slice().map_err(|_| PyValueError::new_err("actions must be C-contiguous"))?;
            py.detach(|| guarded(|| inner.step_with(a, o, s, f, &cancel)))
        } else if let Ok(a) = actions.cast::<PyArray2<f64>>() {
            let ro = a.try_readonly().map_err(|_| PyValueError::new_err("actions are being written"))?;
            let a = ro.as_slice().map_err(|_| PyValueError::new_err("actions must be C-contiguous"))?;
            py.detach(|| guarded(|| inner.step_with(a, o, s, f, &cancel)))
        } else {
            Err(PyValueError::new_err("actions must have dtype float32 or float64"))
        };
        sig.finish(py)?;
        r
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
    /// The engine's work summed over the members since the batch was built (for benchmarks):
    /// RK4 steps, event probes and events located.
    fn work_counters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut sum = hexrun_core::WorkCounters::default();
        for c in (0..self.inner.len()).filter_map(|i| self.inner.env(i)).map(|e| e.sim().counters()) {
            sum.rk4_steps += c.rk4_steps;
            sum.event_probes += c.event_probes;
            sum.events += c.events;
        }
        crate::env::counters_dict(py, sum)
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
        Ok(PyBytes::new(py, &self.member(i)?.get_state_bytes()))
    }
    /// Restores member i from Env.get_state bytes.
    fn set_state(&mut self, i: usize, state: &[u8]) -> PyResult<()> {
        let n = self.inner.len();
        if i >= n {
            return Err(PyValueError::new_err(format!("no env {i} in a batch of {n}")));
        }
        let inner = &mut self.inner;
        guarded(|| inner.set_state_bytes(i, state))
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
    pub(crate) fn member(&self, i: usize) -> PyResult<&HexEnv> {
        self.inner
            .env(i)
            .ok_or_else(|| PyValueError::new_err(format!("no env {i} in a batch of {}", self.inner.len())))
    }
}

/// Adds the class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyVecEnv>()
}
