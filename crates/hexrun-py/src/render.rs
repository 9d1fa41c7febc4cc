//! `Renderer`: frames of an `Env` drawn by hexrun-render (RGB uint8 arrays), and the switch for
//! recording the engine's states at a frame rate between decisions.

use crate::convert::{guarded, value_error};
use crate::env::PyEnv;
use crate::vec_env::PyVecEnv;
use hexrun_env::Task;
use hexrun_render::{Overlay, Renderer, Rgb};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Draws side views of an `Env` (`width`×`height` RGB frames, each side in [16, 4096]).
#[pyclass(module = "hexrun_gym._hexrun", name = "Renderer")]
pub struct PyRenderer {
    inner: Renderer,
}

fn scan(env: &hexrun_env::HexEnv) -> &[f64] {
    match &env.config().task {
        Task::Terrain(t) => &t.terrain_scan,
        _ => &[],
    }
}

#[pymethods]
impl PyRenderer {
    #[new]
    fn new(width: u32, height: u32) -> PyResult<Self> {
        Ok(PyRenderer { inner: Renderer::new(width, height).map_err(value_error)? })
    }

    /// Frame width (pixels).
    #[getter]
    fn width(&self) -> u32 {
        self.inner.width()
    }

    /// Frame height (pixels).
    #[getter]
    fn height(&self) -> u32 {
        self.inner.height()
    }

    /// The env's current state: an (height, width, 3) uint8 array.
    #[pyo3(signature = (env, label=""))]
    fn draw<'py>(
        &mut self,
        py: Python<'py>,
        env: PyRef<'_, PyEnv>,
        label: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let overlay = Overlay { label, scan: scan(&env.inner) };
        let mut rgb = vec![0u8; self.frame_len()];
        guarded(|| {
            self.inner.draw(env.inner.sim(), &overlay);
            self.inner.write_rgb(&mut rgb);
            Ok(())
        })?;
        self.shaped(py, rgb, None)
    }

    /// Member `i` of a `VecEnv` now: an (height, width, 3) uint8 array.
    #[pyo3(signature = (vec_env, i, label=""))]
    fn draw_member<'py>(
        &mut self,
        py: Python<'py>,
        vec_env: PyRef<'_, PyVecEnv>,
        i: usize,
        label: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let env = vec_env.member(i)?;
        let overlay = Overlay { label, scan: scan(env) };
        let mut rgb = vec![0u8; self.frame_len()];
        guarded(|| {
            self.inner.draw(env.sim(), &overlay);
            self.inner.write_rgb(&mut rgb);
            Ok(())
        })?;
        self.shaped(py, rgb, None)
    }

    /// The frames the env recorded since the last call (see `record`): an (n, height, width, 3)
    /// uint8 array, n ≥ 0. MemoryError (nothing allocated, the frames dropped) if they would
    /// take more than `hexrun_render::MAX_FRAMES_BYTES`.
    #[pyo3(signature = (env, label=""))]
    fn draw_recorded<'py>(
        &mut self,
        py: Python<'py>,
        mut env: PyRefMut<'_, PyEnv>,
        label: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let frames = env.inner.take_frames();
        // Sizes first: a long step at a high render_fps can record more frames than memory holds
        // (they are dropped: drawn later they would still not fit).
        hexrun_render::check_frames(frames.len(), self.inner.width(), self.inner.height())
            .map_err(pyo3::exceptions::PyMemoryError::new_err)?;
        let env = &*env;
        let overlay = Overlay { label, scan: scan(&env.inner) };
        let n = self.frame_len();
        let mut rgb = vec![0u8; n * frames.len()];
        guarded(|| {
            for (f, out) in frames.iter().zip(rgb.chunks_exact_mut(n)) {
                self.inner.draw_frame(env.inner.sim(), f, &overlay);
                self.inner.write_rgb(out);
            }
            Ok(())
        })?;
        self.shaped(py, rgb, Some(frames.len()))
    }

    /// Makes `env` record its state every 1/`fps` simulated time units from its integration steps
    /// (None stops); the rollout is bit for bit the same. Each reset starts the frames anew.
    #[staticmethod]
    #[pyo3(signature = (env, fps))]
    fn record(mut env: PyRefMut<'_, PyEnv>, fps: Option<f64>) -> PyResult<()> {
        if let Some(f) = fps {
            if !(f.is_finite() && f > 0.0 && f <= 10_000.0) {
                return Err(value_error(format!("render_fps = {f} is out of range (0, 10000]")));
            }
        }
        guarded(|| env.inner.record_frames(fps.map(|f| 1.0 / f)))
    }

    /// Pixel coordinates (x right, y down) of the world point (x, z) in the last frame drawn.
    fn to_pixel(&self, x: f64, z: f64) -> (f64, f64) {
        self.inner.camera().to_pixel(x, z)
    }
}

impl PyRenderer {
    fn frame_len(&self) -> usize {
        self.inner.width() as usize * self.inner.height() as usize * 3
    }

    fn shaped<'py>(&self, py: Python<'py>, rgb: Vec<u8>, n: Option<usize>) -> PyResult<Bound<'py, PyAny>> {
        let (h, w) = (self.inner.height() as usize, self.inner.width() as usize);
        let a = PyArray1::from_vec(py, rgb);
        Ok(match n {
            Some(n) => a.reshape([n, h, w, 3])?.into_any(),
            None => a.reshape([h, w, 3])?.into_any(),
        })
    }
}

/// Adds `Renderer` and `RENDER_COLOURS` (name → (r, g, b) of what the frames show).
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("MAX_FRAMES_BYTES", hexrun_render::MAX_FRAMES_BYTES)?;
    m.add_class::<PyRenderer>()?;
    let colours = PyDict::new(m.py());
    let named: [(&str, Rgb); 10] = [
        ("left_tripod", hexrun_render::TRIPOD_COLOURS[0]),
        ("right_tripod", hexrun_render::TRIPOD_COLOURS[1]),
        ("sky", hexrun_render::SKY),
        ("ground", hexrun_render::GROUND),
        ("surface", hexrun_render::SURFACE),
        ("scan", hexrun_render::SCAN),
        ("slip", hexrun_render::SLIP),
        ("push", hexrun_render::PUSH),
        ("body", hexrun_render::BODY),
        ("text", hexrun_render::TEXT),
    ];
    for (name, c) in named {
        colours.set_item(name, (c[0], c[1], c[2]))?;
    }
    m.add("RENDER_COLOURS", colours)?;
    m.add("RENDER_SIZE_RANGE", hexrun_render::SIZE_RANGE)?;
    Ok(())
}
