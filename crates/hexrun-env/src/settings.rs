//! Every env setting, declared once: its Python name, type, default, allowed range and one-line
//! doc. The defaults of [`crate::EnvConfig`], its validation, the binding's keyword parsing, the
//! Python constructors' signatures and their docstring tables are all read from these tables.
//!
//! [`COMMON`] holds the settings of every task; each task module adds its own table
//! ([`crate::task::TaskLogic::SETTINGS`]); [`all`] lists both as [`Entry`]s of a whole
//! [`EnvConfig`]. The vocabulary (values, ranges) is [`crate::setting`]. A setting reads and writes its field through `get`/`set`, so the table and
//! the struct cannot drift apart silently: `tests` round-trip every entry.

use crate::action::{self, ActionSpec};
use crate::config::{Decision, EnvConfig, RewardPer, TimeGrid};
use crate::error::EnvError;
use crate::orbit::paper_params;
use crate::task::{KindVisitor, Registered, Task, TaskKind};
use hexrun_core::{EventLocation, ModelParams};
use std::f64::consts::PI;

pub use crate::setting::{fmt_num, num, pair, Init, Interval, Range, Setting, Value};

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

/// The time step bounds of the env's RK4 integration: the research API's
/// ([`hexrun_core::limits::H_RANGE`]).
pub use hexrun_core::limits::H_RANGE;

/// The largest |reward weight| (every weight of the reward, the task's included): the weighted
/// terms of a step then add up to a finite reward (a sum that overflowed would be reported as 0).
pub const MAX_REWARD_WEIGHT: f64 = 1e6;
/// The range of a reward weight.
pub const REWARD_WEIGHT: Interval = Interval::closed(-MAX_REWARD_WEIGHT, MAX_REWARD_WEIGHT);

/// The settings every task has.
pub const COMMON: &[Setting<EnvConfig>] = &[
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
        range: Range::Choice(&["fixed", "half_stride", "touchdown"]),
        doc: "\"half_stride\": one step per half stride (to the next apex, within a bounded time); \
              \"touchdown\": to the next touchdown of either tripod or apex, whichever comes first",
        get: |c| Some(Value::Str(c.decision.name().into())),
        set: |c, v| {
            if let Value::Str(s) = v {
                if let Some(d) = Decision::ALL.into_iter().find(|d| d.name() == s) {
                    c.decision = d;
                }
            }
            true
        },
    },
    Setting {
        name: "time_grid",
        default: Init::Str("per_step"),
        range: Range::Choice(&["per_step", "control_dt"]),
        doc:
            "\"control_dt\": every decision mode cuts the RK4 steps at the multiples of control_dt from the \
              reset, so a constant action runs the same trajectory in every mode; \"per_step\": each step \
              integrates from its start",
        get: |c| Some(Value::Str(c.time_grid.name().into())),
        set: |c, v| {
            if let Value::Str(s) = v {
                c.time_grid = if s == "control_dt" { TimeGrid::ControlDt } else { TimeGrid::PerStep };
            }
            true
        },
    },
    number!(
        "max_episode_time",
        0.0,
        Interval::closed(0.0, 1e6),
        "simulated time after which an episode is truncated, its last step ending there (in fixed \
         decisions or with time_grid=\"control_dt\": at the first control_dt tick at or after it); 0: no limit",
        max_episode_time
    ),
    Setting {
        name: "reward_per",
        default: Init::Str("decision"),
        range: Range::Choice(&["decision", "time"]),
        doc: "\"time\": each reward term times the step's duration over control_dt, so a return does not \
              depend on how often the agent decides; \"decision\": each term once per step",
        get: |c| Some(Value::Str(c.reward_per.name().into())),
        set: |c, v| {
            if let Value::Str(s) = v {
                c.reward_per = if s == "time" { RewardPer::Time } else { RewardPer::Decision };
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
    number!("forward_reward_weight", 1.0, REWARD_WEIGHT, "weight of the mean forward speed", reward.forward),
    number!(
        "ctrl_cost_weight",
        0.5,
        REWARD_WEIGHT,
        "weight of the mean positive actuator power",
        reward.ctrl_cost
    ),
    number!("healthy_reward", 1.0, REWARD_WEIGHT, "reward per step while not fallen", reward.healthy),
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

/// A setting of [`COMMON`] or of a task's table, read and written on a whole [`EnvConfig`].
#[derive(Clone, Copy, Debug)]
pub struct Entry {
    /// The Python keyword.
    pub name: &'static str,
    /// The default of the table (a task may change a common one: [`default_of`]).
    pub default: Init,
    /// The allowed values.
    pub range: Range,
    /// One line of documentation (with the unit).
    pub doc: &'static str,
    /// Whether the task's own table holds it (not [`COMMON`]).
    pub task_only: bool,
    /// Its place in its table.
    index: usize,
    get: fn(&EnvConfig, usize) -> Option<Value>,
    set: fn(&mut EnvConfig, usize, &Value) -> bool,
}

impl Entry {
    fn new<C>(s: &Setting<C>, index: usize, task_only: bool) -> Self {
        Entry {
            name: s.name,
            default: s.default,
            range: s.range,
            doc: s.doc,
            task_only,
            index,
            get: |_, _| None,
            set: |_, _, _| false,
        }
    }
    /// Reads the setting from a configuration (None if the configuration has no such setting,
    /// e.g. another task's).
    pub fn get(&self, c: &EnvConfig) -> Option<Value> {
        (self.get)(c, self.index)
    }
    /// Writes a value that passed [`Range::check`]; false if the configuration has no such
    /// setting.
    pub fn set(&self, c: &mut EnvConfig, v: &Value) -> bool {
        (self.set)(c, self.index, v)
    }
}

fn common_get(c: &EnvConfig, i: usize) -> Option<Value> {
    (COMMON[i].get)(c)
}
fn common_set(c: &mut EnvConfig, i: usize, v: &Value) -> bool {
    (COMMON[i].set)(c, v)
}
fn task_get<T: Registered>(c: &EnvConfig, i: usize) -> Option<Value> {
    T::of(&c.task).and_then(|t| (T::SETTINGS[i].get)(t))
}
fn task_set<T: Registered>(c: &mut EnvConfig, i: usize, v: &Value) -> bool {
    T::of_mut(&mut c.task).is_some_and(|t| (T::SETTINGS[i].set)(t, v))
}

/// A task's own table as entries.
struct Own;
impl KindVisitor for Own {
    type Out = Vec<Entry>;
    fn visit<T: Registered>(self) -> Vec<Entry> {
        let entry = |(i, s)| Entry { get: task_get::<T>, set: task_set::<T>, ..Entry::new(s, i, true) };
        T::SETTINGS.iter().enumerate().map(entry).collect()
    }
}

/// All settings of a task: [`COMMON`], then the task's own.
pub fn all(task: TaskKind) -> impl Iterator<Item = Entry> {
    let common = COMMON.iter().enumerate();
    common
        .map(|(i, s)| Entry { get: common_get, set: common_set, ..Entry::new(s, i, false) })
        .chain(task.visit(Own))
}

/// The setting `name` of a task.
pub fn find(task: TaskKind, name: &str) -> Option<Entry> {
    all(task).find(|s| s.name == name)
}

/// The default of a setting for a task (a task may change a common default).
pub fn default_of(task: TaskKind, s: &Entry) -> Value {
    task.default_overrides().iter().find(|(n, _)| *n == s.name).map_or(s.default, |(_, v)| *v).value()
}

/// The defaults of a task's configuration (every entry of its tables applied to a blank config).
pub fn defaults(task: TaskKind) -> EnvConfig {
    let params = paper_params();
    let mut c = EnvConfig::blank(params, Task::blank(task));
    for s in all(task) {
        s.set(&mut c, &default_of(task, &s));
    }
    c
}

impl Task {
    /// The task with the defaults of its table.
    pub fn default_of(kind: TaskKind) -> Task {
        defaults(kind).task
    }
}

/// The configuration from the tables.
impl EnvConfig {
    /// The defaults of the settings tables around `params` (all eight actions), with `task`.
    pub fn new(params: ModelParams, task: Task) -> Self {
        let mut c = defaults(task.kind());
        c.params = params;
        c.actions = ActionSpec::all(&params);
        c.task = task;
        c
    }

    /// A configuration from settings by name (as the binding passes them): the task's defaults,
    /// then `values`; unknown names and values outside their range are errors naming them.
    pub fn from_settings(task: &str, values: &[(String, Value)]) -> Result<Self, EnvError> {
        let kind = TaskKind::from_name(task)?;
        let mut cfg = defaults(kind);
        let mut found = Vec::with_capacity(values.len());
        for (k, v) in values {
            let s = find(kind, k).ok_or_else(|| {
                let known: Vec<&str> = all(kind).map(|s| s.name).collect();
                EnvError::Config(format!(
                    "unknown env setting {k:?} for task {task:?}; known: {}",
                    known.join(", ")
                ))
            })?;
            s.range.check(k, v).map_err(EnvError::Config)?;
            found.push((s, v));
        }
        // The model first: the action's nominal follows it.
        found.sort_by_key(|(s, _)| s.name != "params");
        for (s, v) in &found {
            s.set(&mut cfg, v);
        }
        let get = |n: &str| found.iter().find(|(s, _)| s.name == n).map(|(_, v)| *v);
        let names = match get("actions") {
            Some(Value::Names(n)) => Some(n.clone()),
            _ => None,
        };
        let ranges = match get("action_half_ranges") {
            Some(Value::Map(m)) => m.clone(),
            _ => Vec::new(),
        };
        if names.is_some() || !ranges.is_empty() {
            let names =
                names.unwrap_or_else(|| action::FEEDFORWARD_NAMES.iter().map(|s| s.to_string()).collect());
            let nr: Vec<&str> = names.iter().map(String::as_str).collect();
            let rr: Vec<(&str, f64)> = ranges.iter().map(|(k, v)| (k.as_str(), *v)).collect();
            cfg.actions = ActionSpec::new(&cfg.params, &nr, &rr)?;
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// This configuration with some of its task's own settings changed (as [`EnvConfig::from_settings`]
    /// checks them); a common setting, or one the task does not have, is an error naming it.
    pub fn with_task_settings(&self, values: &[(String, Value)]) -> Result<Self, EnvError> {
        let kind = self.task.kind();
        let mut cfg = self.clone();
        for (k, v) in values {
            let s = find(kind, k).filter(|s| s.task_only).ok_or_else(|| {
                let own: Vec<&str> = all(kind).filter(|s| s.task_only).map(|s| s.name).collect();
                EnvError::Config(format!(
                    "{k:?} is not a setting of the {} task's own (allowed: {})",
                    kind.name(),
                    own.join(", ")
                ))
            })?;
            s.range.check(k, v).map_err(EnvError::Config)?;
            s.set(&mut cfg, v);
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Rejects invalid settings, naming them (the ranges of the settings tables, then the checks
    /// between settings).
    pub fn validate(&self) -> Result<(), EnvError> {
        self.params.validate()?;
        for s in all(self.task.kind()) {
            if let Some(v) = s.get(self) {
                s.range.check(s.name, &v).map_err(EnvError::Config)?;
            }
        }
        if self.actions.nominal != action::to_vec(&self.params.feedforward()) {
            return Err(EnvError::Config(
                "the action nominal must be the feedforward pattern of params".into(),
            ));
        }
        self.actions.validate()?;
        self.task.validate()
    }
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
                let d = default_of(task, &s);
                assert_eq!(s.get(&c), Some(d.clone()), "{}: the default config disagrees", s.name);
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
