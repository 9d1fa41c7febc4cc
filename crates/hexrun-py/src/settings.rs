//! The env settings and wire tables of `hexrun-env`, reflected into Python: `env_settings(task)`
//! lists every setting (name, type, default, range, doc) for the Python constructors and their
//! docstrings, and `env_config` converts keyword arguments generically by each setting's range.

use crate::convert::{real, value_error};
use crate::model_params::{params_arg, PyModelParams};
use hexrun_env::info::INFO_FIELDS;
use hexrun_env::settings::{self, Range, Value};
use hexrun_env::task::TaskKind;
use hexrun_env::wire::{failure_table, CONTACTS};
use hexrun_env::{action, EnvConfig};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyString, PyTuple};

/// A setting's value as a Python object.
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::None => py.None().into_bound(py),
        Value::Float(x) => x.into_pyobject(py)?.into_any(),
        Value::Pair(a, b) => PyTuple::new(py, [*a, *b])?.into_any(),
        Value::List(xs) => PyTuple::new(py, xs)?.into_any(),
        Value::Str(s) => PyString::new(py, s).into_any(),
        Value::Names(n) => PyList::new(py, n)?.into_any(),
        Value::Map(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, x)?;
            }
            d.into_any()
        }
        Value::Params(p) => Bound::new(py, PyModelParams { inner: **p })?.into_any(),
    })
}

fn type_error(name: &str, range: &Range, obj: &Bound<'_, PyAny>) -> PyErr {
    let t = obj.get_type().name().map(|n| n.to_string()).unwrap_or_default();
    PyTypeError::new_err(format!("{name} must be {}, not {t}", range.python_type()))
}

/// A sequence (list, tuple, array), not a string or bytes.
fn items<'py>(name: &str, range: &Range, obj: &Bound<'py, PyAny>) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() || obj.is_instance_of::<PyDict>() {
        return Err(type_error(name, range, obj));
    }
    obj.try_iter().map_err(|_| type_error(name, range, obj))?.collect()
}

/// Converts a Python value by the setting's range (types only; the range is checked in Rust).
fn from_py(name: &str, range: &Range, obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    match range {
        Range::Number(_) => Ok(Value::Float(real(obj, name)?)),
        Range::Pair(..) => {
            let xs = items(name, range, obj)?;
            if xs.len() != 2 {
                return Err(PyValueError::new_err(format!(
                    "{name} must be a pair (low, high), got {} values",
                    xs.len()
                )));
            }
            Ok(Value::Pair(real(&xs[0], name)?, real(&xs[1], name)?))
        }
        Range::List(_, n) => {
            let xs = items(name, range, obj)?;
            if xs.len() > *n {
                return Err(PyValueError::new_err(format!("{name}: {} values, at most {n}", xs.len())));
            }
            Ok(Value::List(xs.iter().map(|x| real(x, name)).collect::<PyResult<_>>()?))
        }
        Range::Choice(_) => Ok(Value::Str(
            obj.cast::<PyString>().map_err(|_| type_error(name, range, obj))?.to_str()?.to_owned(),
        )),
        Range::Actions => {
            let xs = items(name, range, obj)?;
            if xs.len() > 64 {
                return Err(PyValueError::new_err(format!("{name}: {} names, at most 64", xs.len())));
            }
            let names = xs
                .iter()
                .map(|x| {
                    Ok(x.cast::<PyString>().map_err(|_| type_error(name, range, x))?.to_str()?.to_owned())
                })
                .collect::<PyResult<_>>()?;
            Ok(Value::Names(names))
        }
        Range::HalfRanges => {
            let d = obj.cast::<PyDict>().map_err(|_| type_error(name, range, obj))?;
            let m = d
                .iter()
                .map(|(k, v)| {
                    let k =
                        k.cast::<PyString>().map_err(|_| type_error(name, range, &k))?.to_str()?.to_owned();
                    Ok((k, real(&v, name)?))
                })
                .collect::<PyResult<_>>()?;
            Ok(Value::Map(m))
        }
        Range::Params => Ok(Value::Params(Box::new(params_arg(Some(obj))?))),
    }
}

/// Builds an env configuration from a dict: `task` and the settings of `env_settings(task)`
/// (None: the default). Unknown keys raise ValueError, wrong types TypeError, values outside the
/// range ValueError naming the setting and its range.
pub fn env_config(d: &Bound<'_, PyDict>) -> PyResult<EnvConfig> {
    let task: String = match d.get_item("task")? {
        None => "flat".into(),
        Some(t) => t.extract().map_err(|_| PyTypeError::new_err("task must be a str"))?,
    };
    let kind = TaskKind::from_name(&task).map_err(value_error)?;
    let mut values = Vec::with_capacity(d.len());
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        if key == "task" || v.is_none() {
            continue;
        }
        let s = settings::find(kind, &key).ok_or_else(|| {
            let known: Vec<&str> = settings::all(kind).map(|s| s.name).collect();
            PyValueError::new_err(format!(
                "unknown env setting {key:?} for task {task:?}; known: {}",
                known.join(", ")
            ))
        })?;
        values.push((key, from_py(s.name, &s.range, &v)?));
    }
    EnvConfig::from_settings(&task, &values).map_err(value_error)
}

/// Every setting of a task, in order: dicts with name, type, default, range (text), doc.
#[pyfunction]
fn env_settings<'py>(py: Python<'py>, task: &str) -> PyResult<Bound<'py, PyList>> {
    let kind = TaskKind::from_name(task).map_err(value_error)?;
    let out = PyList::empty(py);
    for s in settings::all(kind) {
        let d = PyDict::new(py);
        d.set_item("name", s.name)?;
        d.set_item("type", s.range.python_type())?;
        d.set_item("default", to_py(py, &settings::default_of(kind, &s))?)?;
        d.set_item("range", s.range.describe())?;
        d.set_item("doc", s.doc)?;
        d.set_item("task_only", s.task_only)?;
        out.append(d)?;
    }
    Ok(out)
}

/// The observation names of a task with its default settings (for docstrings).
#[pyfunction]
fn default_observation_names(task: &str) -> PyResult<Vec<String>> {
    let kind = TaskKind::from_name(task).map_err(value_error)?;
    Ok(settings::defaults(kind).observation_names())
}

/// The settings of an env's configuration as Python values (name → value).
pub fn config_dict<'py>(py: Python<'py>, cfg: &EnvConfig) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("task", cfg.task.kind().name())?;
    for s in settings::all(cfg.task.kind()) {
        if let Some(v) = s.get(cfg) {
            d.set_item(s.name, to_py(py, &v)?)?;
        }
    }
    Ok(d)
}

/// Adds the settings and wire tables.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_function(wrap_pyfunction!(env_settings, m)?)?;
    m.add_function(wrap_pyfunction!(default_observation_names, m)?)?;
    m.add("BASE_OBS", hexrun_env::config::BASE_OBS)?;
    m.add("TASKS", TaskKind::ALL.iter().map(|k| k.name()).collect::<Vec<_>>())?;
    m.add("FEEDFORWARD_NAMES", action::FEEDFORWARD_NAMES.to_vec())?;
    m.add("DEFAULT_HALF_RANGES", action::DEFAULT_HALF_RANGES.to_vec())?;
    m.add("INFO_FIELDS", INFO_FIELDS.iter().map(|f| f.name).collect::<Vec<_>>())?;
    let kinds = PyDict::new(py);
    for f in &INFO_FIELDS {
        kinds.set_item(f.name, (f.kind.name(), f.optional))?;
    }
    m.add("INFO_FIELD_KINDS", kinds)?;
    let task_info = PyDict::new(py);
    for k in TaskKind::ALL {
        task_info.set_item(k.name(), k.info_fields().to_vec())?;
    }
    m.add("TASK_INFO_FIELDS", task_info)?;
    m.add("SCALAR_FIELDS", hexrun_env::SCALAR_FIELDS)?;
    m.add("EVENT_KINDS", hexrun_env::wire::EVENT_KINDS.map(hexrun_env::wire::event_kind_name).to_vec())?;
    m.add("FAILURE_REASONS", failure_table().into_iter().collect::<std::collections::BTreeMap<u8, &str>>())?;
    m.add(
        "CONTACT_CODES",
        CONTACTS.iter().map(|c| (c.2, c.1)).collect::<std::collections::BTreeMap<&str, u8>>(),
    )?;
    m.add("LEG_NAMES", hexrun_core::Leg::ALL.iter().map(|l| l.name()).collect::<Vec<_>>())?;
    m.add("POSITION_NAMES", hexrun_core::LegPosition::ALL.iter().map(|p| p.name()).collect::<Vec<_>>())?;
    Ok(())
}
