//! `ModelParams`: the model's parameters, read and written through one field table.

use crate::convert::{real, value_error};
use hexrun_core::ModelParams;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

/// How a field reads in Python.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// One number.
    Scalar,
    /// One number per position (front, middle, hind); all legs of a position share it.
    PerPosition,
    /// A bool (0/1 through `get`/`set`).
    Bool,
}

/// One model parameter: its name and how to read and write it. `pos` is the position for
/// per-position fields (ignored otherwise).
struct Field {
    name: &'static str,
    kind: Kind,
    get: fn(&ModelParams, usize) -> f64,
    set: fn(&mut ModelParams, usize, f64),
}

macro_rules! scalar {
    ($name:ident, $($path:ident).+) => {
        Field { name: stringify!($name), kind: Kind::Scalar, get: |p, _| p.$($path).+, set: |p, _, v| p.$($path).+ = v }
    };
}

macro_rules! per_position {
    ($name:ident) => {
        Field {
            name: stringify!($name),
            kind: Kind::PerPosition,
            get: |p, i| p.legs[i].$name,
            set: |p, i, v| p.legs[i].$name = v,
        }
    };
}

/// Every parameter, in the order of `to_dict`. One row per parameter: get and set come from the
/// same path, so a new row cannot read one field and write another.
const FIELDS: &[Field] = &[
    scalar!(j, j),
    scalar!(frequency, frequency),
    scalar!(phi0, phi0),
    per_position!(r_h),
    per_position!(theta0),
    per_position!(delta_l0),
    per_position!(delta_theta0),
    per_position!(k_l),
    per_position!(d_l),
    per_position!(k_h),
    per_position!(d_h),
    Field {
        name: "slip",
        kind: Kind::Bool,
        get: |p, _| f64::from(u8::from(p.slip.enabled)),
        set: |p, _, v| p.slip.enabled = v != 0.0,
    },
    scalar!(foot_mass, slip.foot_mass),
    scalar!(mu_static, slip.mu_static),
    scalar!(mu_kinetic, slip.mu_kinetic),
];

fn field(name: &str) -> PyResult<&'static Field> {
    FIELDS.iter().find(|f| f.name == name).ok_or_else(|| {
        let known: Vec<&str> = FIELDS.iter().map(|f| f.name).collect();
        PyTypeError::new_err(format!("unknown model parameter {name:?}; known: {}", known.join(", ")))
    })
}

fn apply_overrides(p: &mut ModelParams, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    let Some(kw) = kwargs else { return Ok(()) };
    for (k, v) in kw.iter() {
        let key: String = k.extract()?;
        let f = field(&key)?;
        match f.kind {
            Kind::Scalar => (f.set)(p, 0, real(&v, &key)?),
            Kind::Bool => {
                let b: bool = v
                    .extract()
                    .map_err(|_| PyTypeError::new_err(format!("{key} must be a bool (True or False)")))?;
                (f.set)(p, 0, f64::from(u8::from(b)));
            }
            Kind::PerPosition => {
                let vals = if v.extract::<f64>().is_ok() && !v.is_instance_of::<pyo3::types::PyBool>() {
                    [real(&v, &key)?; 3]
                } else {
                    let xs: Vec<Bound<'_, PyAny>> = v.extract().map_err(|_| {
                        PyTypeError::new_err(format!(
                            "{key} must be a number or three numbers (front, middle, hind)"
                        ))
                    })?;
                    if xs.len() != 3 || v.is_instance_of::<pyo3::types::PyString>() {
                        return Err(PyValueError::new_err(format!(
                            "{key} must be a number or three numbers (front, middle, hind)"
                        )));
                    }
                    [real(&xs[0], &key)?, real(&xs[1], &key)?, real(&xs[2], &key)?]
                };
                for (pos, x) in vals.into_iter().enumerate() {
                    // Every leg at this position (LF, RM, LH, RF, LM, RH: index % 3).
                    (f.set)(p, pos, x);
                }
            }
        }
    }
    p.validate().map_err(value_error)
}

/// The model's parameters (Table II of the paper, dimensionless). Keyword arguments override the
/// defaults; a per-leg parameter takes one number (all positions) or three (front, middle, hind).
/// Out-of-range values raise ValueError naming the parameter and its allowed range.
#[pyclass(module = "hexrun_gym._hexrun", name = "ModelParams", frozen)]
#[derive(Clone)]
pub struct PyModelParams {
    /// The parameters.
    pub inner: ModelParams,
}

impl PyModelParams {
    fn get_field<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let f = field(name)?;
        let p = &self.inner;
        Ok(match f.kind {
            Kind::Scalar => (f.get)(p, 0).into_pyobject(py)?.into_any(),
            Kind::Bool => pyo3::types::PyBool::new(py, (f.get)(p, 0) != 0.0).to_owned().into_any(),
            Kind::PerPosition => PyTuple::new(py, (0..3).map(|i| (f.get)(p, i)))?.into_any(),
        })
    }
}

/// The `#[pymethods]` of [`PyModelParams`] with its field properties generated from one table:
/// each row `/// doc` + `name` declares the getter `name`, read through the field table
/// (`get_field(py, "name")`). pyo3 allows one `#[pymethods]` block per class, so the other
/// methods go through the macro too, in their order (before the getters, and after).
macro_rules! field_getters {
    (
        impl $ty:ident { $($before:tt)* }
        getters { $( $(#[doc = $doc:literal])* $name:ident ),* $(,)? }
        { $($after:tt)* }
    ) => {
        #[pymethods]
        impl $ty {
            $($before)*
            $(
                $(#[doc = $doc])*
                #[getter]
                fn $name<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                    self.get_field(py, stringify!($name))
                }
            )*
            $($after)*
        }
    };
}

field_getters! {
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
            for f in FIELDS {
                d.set_item(f.name, self.get_field(py, f.name)?)?;
            }
            Ok(d)
        }

        /// The names of all parameters (the field table).
        #[staticmethod]
        fn field_names() -> Vec<&'static str> {
            FIELDS.iter().map(|f| f.name).collect()
        }

        /// The fixed rest lengths l0 = h0 / sin(theta0) (front, middle, hind).
        #[getter]
        fn l0(&self) -> (f64, f64, f64) {
            let l = self.inner.legs.map(|l| l.l0());
            (l[0], l[1], l[2])
        }
    }
    // One property per row, read through the field table (properties, so that the stubs can
    // type them).
    getters {
        j,
        frequency,
        phi0,
        slip,
        /// Per position (front, middle, hind).
        r_h,
        /// Per position (front, middle, hind).
        theta0,
        /// Per position (front, middle, hind).
        delta_l0,
        /// Per position (front, middle, hind).
        delta_theta0,
        /// Per position (front, middle, hind).
        k_l,
        /// Per position (front, middle, hind).
        d_l,
        /// Per position (front, middle, hind).
        k_h,
        /// Per position (front, middle, hind).
        d_h,
        /// Slip model parameter.
        foot_mass,
        /// Slip model parameter.
        mu_static,
        /// Slip model parameter.
        mu_kinetic,
    }
    {
        fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
            other.cast::<PyModelParams>().is_ok_and(|o| o.get().inner == self.inner)
        }

        fn __hash__(&self) -> u64 {
            // FNV-1a over every field of the table.
            let p = &self.inner;
            let mut h: u64 = 1469598103934665603;
            for f in FIELDS {
                let n = if f.kind == Kind::PerPosition { 3 } else { 1 };
                for i in 0..n {
                    h ^= (f.get)(p, i).to_bits();
                    h = h.wrapping_mul(1099511628211);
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
}

#[pyfunction]
fn _model_params_from_dict(d: &Bound<'_, PyDict>) -> PyResult<PyModelParams> {
    PyModelParams::new(Some(d))
}

/// The `params` argument: None is the paper's gait.
pub fn params_arg(p: Option<&Bound<'_, PyAny>>) -> PyResult<ModelParams> {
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

/// Adds the class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModelParams>()?;
    m.add_function(wrap_pyfunction!(_model_params_from_dict, m)?)?;
    Ok(())
}
