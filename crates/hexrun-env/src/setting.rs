//! The vocabulary of the settings tables: a setting's [`Value`], its default ([`Init`]), what it
//! allows ([`Range`], [`Interval`]) and the entry itself ([`Setting`]). The tables are in
//! [`crate::settings`] (common) and in each task's module.

use crate::orbit::paper_params;
pub use hexrun_core::interval::{fmt_num, Interval};
use hexrun_core::ModelParams;
use std::fmt;

/// A setting's value, as the binding converts it from Python.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// Python `None` (the setting's documented meaning of "none", e.g. all actions).
    None,
    /// A number.
    Float(f64),
    /// A pair of numbers (low, high).
    Pair(f64, f64),
    /// A sequence of numbers.
    List(Vec<f64>),
    /// A string (one of a choice).
    Str(String),
    /// A sequence of names.
    Names(Vec<String>),
    /// A mapping name → number.
    Map(Vec<(String, f64)>),
    /// Model parameters.
    Params(Box<ModelParams>),
}

/// A default, as written in a table (a `const`-friendly [`Value`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Init {
    /// `None`.
    None,
    /// A number.
    Float(f64),
    /// A pair.
    Pair(f64, f64),
    /// A sequence of numbers.
    List(&'static [f64]),
    /// A string.
    Str(&'static str),
    /// The paper's gait ([`paper_params`]).
    PaperParams,
}

impl Init {
    /// As a [`Value`].
    pub fn value(&self) -> Value {
        match *self {
            Init::None => Value::None,
            Init::Float(v) => Value::Float(v),
            Init::Pair(a, b) => Value::Pair(a, b),
            Init::List(v) => Value::List(v.to_vec()),
            Init::Str(s) => Value::Str(s.into()),
            Init::PaperParams => Value::Params(Box::new(paper_params())),
        }
    }
}

/// What values a setting allows (and so its Python type).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// A number in the interval.
    Number(Interval),
    /// A pair (low, high), both in the interval, with low ≤ high (low < high if `strict`).
    Pair(Interval, bool),
    /// A sequence of at most this many numbers, each in the interval.
    List(Interval, usize),
    /// One of these strings.
    Choice(&'static [&'static str]),
    /// A sequence of action names, each once (or None: all); see [`crate::action`].
    Actions,
    /// A mapping action name → half range (or None); see [`crate::action`].
    HalfRanges,
    /// Model parameters (validated by [`ModelParams::validate`]).
    Params,
}

impl Range {
    /// The Python type annotation.
    pub fn python_type(&self) -> &'static str {
        match self {
            Range::Number(_) => "float",
            Range::Pair(..) => "tuple[float, float]",
            Range::List(..) => "Sequence[float]",
            Range::Choice(_) => "str",
            Range::Actions => "Sequence[str] | None",
            Range::HalfRanges => "Mapping[str, float] | None",
            Range::Params => "ModelParams | Mapping[str, Any] | None",
        }
    }

    /// The allowed values, as documented.
    pub fn describe(&self) -> String {
        match self {
            Range::Number(i) => i.to_string(),
            Range::Pair(i, strict) => format!("low {} high, both {i}", if *strict { "<" } else { "<=" }),
            Range::List(i, n) => format!("at most {n} values, each {i}"),
            Range::Choice(c) => c.iter().map(|s| format!("{s:?}")).collect::<Vec<_>>().join(", "),
            Range::Actions => format!("names from {}", crate::action::FEEDFORWARD_NAMES.join(", ")),
            Range::HalfRanges => "finite >= 0, the range inside valid feedforward".into(),
            Range::Params => "see ModelParams".into(),
        }
    }

    /// Checks a value of the setting `name`; the error names the setting (and the component of
    /// a pair) and the allowed range.
    pub fn check(&self, name: &str, v: &Value) -> Result<(), String> {
        let allowed = self.describe();
        match (self, v) {
            (Range::Number(i), Value::Float(x)) => {
                if i.contains(*x) {
                    Ok(())
                } else {
                    Err(format!("{name} = {}: allowed {allowed}", fmt_num(*x)))
                }
            }
            (Range::Pair(i, strict), Value::Pair(a, b)) => {
                let ab = format!("({}, {})", fmt_num(*a), fmt_num(*b));
                for (part, x) in [("low", a), ("high", b)] {
                    if !i.contains(*x) {
                        return Err(format!("{name} = {ab}: {part} = {} must be in {i}", fmt_num(*x)));
                    }
                }
                if a > b || (*strict && a == b) {
                    return Err(format!("{name} = {ab}: allowed {allowed}"));
                }
                Ok(())
            }
            (Range::List(i, n), Value::List(xs)) => {
                if xs.len() > *n {
                    return Err(format!("{name}: {} values, allowed {allowed}", xs.len()));
                }
                match xs.iter().find(|x| !i.contains(**x)) {
                    Some(x) => Err(format!("{name}: value {} not in {i}", fmt_num(*x))),
                    None => Ok(()),
                }
            }
            (Range::Choice(c), Value::Str(s)) => {
                if c.contains(&s.as_str()) {
                    Ok(())
                } else {
                    Err(format!("{name} = {s:?}: allowed {allowed}"))
                }
            }
            (Range::Actions, Value::Names(_) | Value::None)
            | (Range::HalfRanges, Value::Map(_) | Value::None)
            | (Range::Params, Value::Params(_)) => Ok(()),
            _ => Err(format!("{name}: expected {}, got {v:?}", self.python_type())),
        }
    }
}

/// One env setting, on the type `C` that holds it: [`crate::EnvConfig`] for the common table
/// ([`crate::settings::COMMON`]), the task's own type for a task's table
/// ([`crate::task::TaskLogic::SETTINGS`]).
pub struct Setting<C: 'static> {
    /// The Python keyword (also the Rust field's name where there is one field).
    pub name: &'static str,
    /// The default.
    pub default: Init,
    /// The allowed values.
    pub range: Range,
    /// One line of documentation (with the unit).
    pub doc: &'static str,
    /// Reads the setting (None if it has no value there).
    pub get: fn(&C) -> Option<Value>,
    /// Writes a value that passed [`Range::check`]; false if it has no such setting.
    pub set: fn(&mut C, &Value) -> bool,
}

// By hand: derived, they would ask `C` to be Clone/Copy/Debug too.
impl<C> Clone for Setting<C> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<C> Copy for Setting<C> {}
impl<C> fmt::Debug for Setting<C> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Setting")
            .field("name", &self.name)
            .field("default", &self.default)
            .field("range", &self.range)
            .field("doc", &self.doc)
            .finish_non_exhaustive()
    }
}

/// Reads a number (only called after [`Range::check`]).
pub fn num(v: &Value) -> f64 {
    match v {
        Value::Float(x) => *x,
        _ => f64::NAN,
    }
}

/// Reads a pair (only called after [`Range::check`]).
pub fn pair(v: &Value) -> (f64, f64) {
    match v {
        Value::Pair(a, b) => (*a, *b),
        _ => (f64::NAN, f64::NAN),
    }
}
