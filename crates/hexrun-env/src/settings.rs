//! Every env setting, declared once: its Python name, type, default, allowed range and one-line
//! doc. The defaults of [`crate::EnvConfig`], its validation, the binding's keyword parsing, the
//! Python constructors' signatures and their docstring tables are all read from these tables.
//!
//! [`COMMON`] holds the settings of every task; each task module adds its own table
//! ([`crate::task`]). A setting reads and writes its field through `get`/`set`, so the table and
//! the struct cannot drift apart silently: `tests` round-trip every entry.

use crate::env::EnvConfig;
use crate::orbit::paper_params;
use crate::task::{Task, TaskKind};
use hexrun_core::{EventLocation, ModelParams};
use std::f64::consts::PI;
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

/// An interval of numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Whether `lo` itself is excluded.
    pub lo_open: bool,
    /// Whether `hi` itself is excluded.
    pub hi_open: bool,
}

impl Interval {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Interval { lo, hi, lo_open: false, hi_open: false }
    }
    /// `(lo, hi]`.
    pub const fn left_open(lo: f64, hi: f64) -> Self {
        Interval { lo, hi, lo_open: true, hi_open: false }
    }
    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Self {
        Interval { lo, hi, lo_open: true, hi_open: true }
    }
    /// `[lo, hi)`.
    pub const fn right_open(lo: f64, hi: f64) -> Self {
        Interval { lo, hi, lo_open: false, hi_open: true }
    }
    /// Any finite number.
    pub const FINITE: Interval = Interval::open(f64::NEG_INFINITY, f64::INFINITY);

    /// Whether `v` lies in the interval (NaN never does).
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_open { v > self.lo } else { v >= self.lo };
        let below = if self.hi_open { v < self.hi } else { v <= self.hi };
        above && below
    }
}

/// A number as a message shows it: short (`0.1`, `1e300`, `10`, `inf`, `NaN`).
pub fn fmt_num(v: f64) -> String {
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if v == v.trunc() && v.abs() < 1e7 {
        return format!("{v:.0}");
    }
    format!("{v:?}")
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if *self == Interval::FINITE {
            return f.write_str("finite");
        }
        let num = |v: f64| {
            if v.is_infinite() {
                if v > 0.0 {
                    "inf".into()
                } else {
                    "-inf".into()
                }
            } else {
                format!("{v}")
            }
        };
        write!(
            f,
            "{}{}, {}{}",
            if self.lo_open { '(' } else { '[' },
            num(self.lo),
            num(self.hi),
            if self.hi_open { ')' } else { ']' }
        )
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

/// One env setting.
#[derive(Clone, Copy, Debug)]
pub struct Setting {
    /// The Python keyword (also the Rust field's name where there is one field).
    pub name: &'static str,
    /// The default.
    pub default: Init,
    /// The allowed values.
    pub range: Range,
    /// One line of documentation (with the unit).
    pub doc: &'static str,
    /// Reads the setting from a configuration (None if the configuration has no such setting,
    /// e.g. another task's).
    pub get: fn(&EnvConfig) -> Option<Value>,
    /// Writes a value that passed [`Range::check`]; false if the configuration has no such
    /// setting.
    pub set: fn(&mut EnvConfig, &Value) -> bool,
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

/// A number setting on a field of [`EnvConfig`] (`$($f).+` is the field path).
macro_rules! number {
    ($name:literal, $default:expr, $range:expr, $doc:literal, $($f:ident).+) => {
        $crate::settings::Setting {
            name: $name,
            default: $crate::settings::Init::Float($default),
            range: $crate::settings::Range::Number($range),
            doc: $doc,
            get: |c| Some($crate::settings::Value::Float(c.$($f).+)),
            set: |c, v| {
                c.$($f).+ = $crate::settings::num(v);
                true
            },
        }
    };
}

/// The time step bounds of the env's RK4 integration: below the lower bound the orbit search
/// at construction takes seconds (h = 1e-5: 14 s) and a step millions of RK4 steps.
pub const H_RANGE: Interval = Interval::closed(1e-3, hexrun_core::H_MAX);

/// The settings every task has.
pub const COMMON: &[Setting] = &[
    Setting {
        name: "params",
        default: Init::PaperParams,
        range: Range::Params,
        doc: "the model; None: the paper's gait; a dict overrides some of its parameters",
        get: |c| Some(Value::Params(Box::new(c.params))),
        set: |c, v| {
            if let Value::Params(p) = v {
                c.params = **p;
                c.actions = crate::action::ActionSpec::all(p);
            }
            true
        },
    },
    number!(
        "control_dt",
        0.05,
        Interval::left_open(0.0, 10.0),
        "simulated time per step (the env's dt) in fixed decision mode",
        control_dt
    ),
    Setting {
        name: "decision",
        default: Init::Str("fixed"),
        range: Range::Choice(&["fixed", "half_stride"]),
        doc: "\"half_stride\": one step per half stride (to the next apex, within a bounded time)",
        get: |c| Some(Value::Str(c.decision.name().into())),
        set: |c, v| {
            if let Value::Str(s) = v {
                c.decision = if s == "half_stride" {
                    crate::env::Decision::HalfStride
                } else {
                    crate::env::Decision::Fixed
                };
            }
            true
        },
    },
    Setting {
        name: "actions",
        default: Init::None,
        range: Range::Actions,
        doc: "the exposed action components, in order (None: all eight)",
        get: |c| {
            let all = (0..crate::action::NUM_FEEDFORWARD).collect::<Vec<_>>();
            Some(if c.actions.dims == all {
                Value::None
            } else {
                Value::Names(c.actions.names().iter().map(|s| s.to_string()).collect())
            })
        },
        set: |_, _| true, // applied by EnvConfig::from_settings (needs the names checked)
    },
    Setting {
        name: "action_half_ranges",
        default: Init::None,
        range: Range::HalfRanges,
        doc: "half ranges by action name (None: the defaults of the action table)",
        get: |c| {
            let changed: Vec<(String, f64)> = crate::action::FEEDFORWARD_NAMES
                .iter()
                .zip(c.actions.half_ranges.iter().zip(crate::action::DEFAULT_HALF_RANGES))
                .filter(|(_, (v, d))| **v != *d)
                .map(|(n, (v, _))| (n.to_string(), *v))
                .collect();
            Some(if changed.is_empty() { Value::None } else { Value::Map(changed) })
        },
        set: |_, _| true, // applied by EnvConfig::from_settings
    },
    number!(
        "forward_reward_weight",
        1.0,
        Interval::FINITE,
        "weight of the mean forward speed",
        reward.forward
    ),
    number!(
        "ctrl_cost_weight",
        0.5,
        Interval::FINITE,
        "weight of the mean positive actuator power",
        reward.ctrl_cost
    ),
    number!("healthy_reward", 1.0, Interval::FINITE, "reward per step while not fallen", reward.healthy),
    number!(
        "reset_noise_scale",
        0.01,
        Interval::closed(0.0, 0.5),
        "half width of the uniform noise on z, θ_b, ẋ, ż, θ̇_b at reset",
        reset_noise_scale
    ),
    Setting {
        name: "healthy_z_range",
        default: Init::Pair(0.2, 10.0),
        range: Range::Pair(Interval::right_open(0.0, f64::INFINITY), true),
        doc: "allowed COM height above the ground under it (h0)",
        get: |c| Some(Value::Pair(c.sim.bounds.min_height, c.sim.bounds.max_height)),
        set: |c, v| {
            (c.sim.bounds.min_height, c.sim.bounds.max_height) = pair(v);
            true
        },
    },
    number!("max_pitch", 1.2, Interval::left_open(0.0, PI), "allowed |θ_b| (rad)", sim.bounds.max_pitch),
    // Twice the research step, events on the dense output: SPEC §9's fixed points within 7e-6
    // (the research default: 1.3e-7), below a tenth of the paper's last digit (1e-4), at 0.79×
    // the instructions of a terrain decision with events on the RK4 map (`cargo bench -p
    // hexrun-core --bench throughput` prints each candidate); one RK4 step per control_dt.
    number!("h", 0.05, H_RANGE, "the engine's RK4 step (the research API's default: 0.025)", sim.h),
    Setting {
        name: "event_location",
        default: Init::Str("dense_output"),
        range: Range::Choice(&["dense_output", "rk4_map"]),
        doc: "events on the RK4 step's dense output, or refined on the RK4 map (the research API's)",
        get: |c| Some(Value::Str(c.sim.events.name().into())),
        set: |c, v| {
            if let Value::Str(s) = v {
                c.sim.events =
                    if s == "rk4_map" { EventLocation::Rk4Map } else { EventLocation::DenseOutput };
            }
            true
        },
    },
];

/// All settings of a task: [`COMMON`], then the task's own.
pub fn all(task: TaskKind) -> impl Iterator<Item = &'static Setting> {
    COMMON.iter().chain(task.settings())
}

/// The setting `name` of a task.
pub fn find(task: TaskKind, name: &str) -> Option<&'static Setting> {
    all(task).find(|s| s.name == name)
}

/// The default of a setting for a task (a task may change a common default).
pub fn default_of(task: TaskKind, s: &Setting) -> Value {
    task.default_overrides().iter().find(|(n, _)| *n == s.name).map_or(s.default, |(_, v)| *v).value()
}

/// The defaults of a task's configuration (every entry of its tables applied to a blank config).
pub fn defaults(task: TaskKind) -> EnvConfig {
    let params = paper_params();
    let mut c = EnvConfig::blank(params, Task::blank(task));
    for s in all(task) {
        (s.set)(&mut c, &default_of(task, s));
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_setting_round_trips_and_its_default_is_allowed() {
        for task in TaskKind::ALL {
            let c = defaults(task);
            let mut names = std::collections::HashSet::new();
            for s in all(task) {
                assert!(names.insert(s.name), "{} declared twice", s.name);
                let d = default_of(task, s);
                assert_eq!((s.get)(&c), Some(d.clone()), "{}: the default config disagrees", s.name);
                s.range.check(s.name, &d).unwrap();
            }
            c.validate().unwrap();
            // The config's defaults are the table's, field by field.
            assert_eq!(EnvConfig::new(paper_params(), Task::default_of(task)), c);
        }
    }

    #[test]
    fn messages_name_the_setting_and_the_failing_component() {
        let r = Range::Pair(Interval::closed(0.1, 1e6), false);
        let e = r.check("impulse_interval", &Value::Pair(0.1, 1e300)).unwrap_err();
        assert!(e.contains("high = 1e300"), "{e}");
        let e = r.check("impulse_interval", &Value::Pair(0.5, f64::NAN)).unwrap_err();
        assert!(e.contains("high = NaN"), "{e}");
        assert_eq!(Interval::left_open(0.0, 10.0).to_string(), "(0, 10]");
        assert_eq!(Interval::FINITE.to_string(), "finite");
    }
}
