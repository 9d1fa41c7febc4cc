//! The tasks on top of the running model, one module each (its settings, extra observations,
//! reset, what happens before a step, its reward term and its evolving state: one
//! [`TaskLogic`] impl). This file is the registry: the one list at its end names every task,
//! and [`TaskKind`], [`Task`], [`TaskState`] and their dispatch are generated from it.
//!
//! Adding a task means its module (a type implementing [`TaskLogic`]), its `mod` line and its
//! line in the list (and its Python class and id).

pub mod flat;
pub mod logic;
pub mod speed;
pub mod terrain;

pub use flat::FlatTask;
pub use logic::{table_default, TaskLogic};
pub use speed::{SpeedState, SpeedTask, Tracking};
pub use terrain::{Streams, TerrainObservation, TerrainState, TerrainTask};

use crate::error::EnvError;
use crate::rng::SplitMix64;
use crate::setting::Init;
use crate::wire::Fields;
use hexrun_core::Simulator;
use std::fmt;

/// A task of the registry: its [`TaskKind`] and its place in [`Task`].
pub trait Registered: TaskLogic {
    /// Its kind.
    const KIND: TaskKind;
    /// The task's settings inside `task`, if `task` is this task.
    fn of(task: &Task) -> Option<&Self>;
    /// The same, to change them.
    fn of_mut(task: &mut Task) -> Option<&mut Self>;
}

/// Something done with a task's type, for whichever kind ([`TaskKind::visit`]).
pub trait KindVisitor {
    /// What it gives.
    type Out;
    /// Does it with the task type `T`.
    fn visit<T: Registered>(self) -> Self::Out;
}

fn mismatch() -> EnvError {
    EnvError::State("the task state belongs to another task".into())
}

/// Generates the enums and their dispatch from the list of tasks: `Variant(Type)`, each with its
/// doc line.
macro_rules! tasks {
    ($($(#[doc = $doc:literal])+ $V:ident($T:ident),)+) => {
        /// Which task (without its settings).
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum TaskKind {
            $(#[doc = concat!("[`", stringify!($T), "`].")] $V,)+
        }

        /// A task with its settings.
        #[derive(Clone, PartialEq)]
        pub enum Task {
            $($(#[doc = $doc])+ $V($T),)+
        }

        /// A task's evolving state.
        #[derive(Clone, Debug, PartialEq)]
        pub enum TaskState {
            $(#[doc = concat!("The state of [`", stringify!($T), "`].")] $V(<$T as TaskLogic>::State),)+
        }

        // By hand: as derived with a task without settings (a unit type) printed as a unit
        // variant (`Flat`, not `Flat(FlatTask)`). The configuration's fingerprint, carried by
        // saved states, is this text.
        impl fmt::Debug for Task {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                match self {
                    $(Task::$V(t) => {
                        if std::mem::size_of::<$T>() == 0 {
                            f.write_str(stringify!($V))
                        } else {
                            f.debug_tuple(stringify!($V)).field(t).finish()
                        }
                    })+
                }
            }
        }

        $(
            impl Registered for $T {
                const KIND: TaskKind = TaskKind::$V;
                fn of(task: &Task) -> Option<&Self> {
                    match task {
                        Task::$V(t) => Some(t),
                        #[allow(unreachable_patterns)]
                        _ => None,
                    }
                }
                fn of_mut(task: &mut Task) -> Option<&mut Self> {
                    match task {
                        Task::$V(t) => Some(t),
                        #[allow(unreachable_patterns)]
                        _ => None,
                    }
                }
            }

            impl From<$T> for Task {
                fn from(t: $T) -> Task {
                    Task::$V(t)
                }
            }
        )+

        impl TaskKind {
            /// Every task.
            pub const ALL: [TaskKind; [$(stringify!($V)),+].len()] = [$(TaskKind::$V),+];

            /// Runs `v` with this kind's task type.
            pub fn visit<V: KindVisitor>(self, v: V) -> V::Out {
                match self {
                    $(TaskKind::$V => v.visit::<$T>(),)+
                }
            }
        }

        impl Task {
            /// Which task.
            pub fn kind(&self) -> TaskKind {
                match self {
                    $(Task::$V(_) => TaskKind::$V,)+
                }
            }
            /// A task with every setting zero (the table's defaults are then applied to it).
            pub(crate) fn blank(kind: TaskKind) -> Task {
                match kind {
                    $(TaskKind::$V => Task::$V(<$T as TaskLogic>::blank()),)+
                }
            }
            /// A fresh state for this task.
            pub fn new_state(&self) -> TaskState {
                match self {
                    $(Task::$V(_) => TaskState::$V(Default::default()),)+
                }
            }
            /// See [`TaskLogic::validate`].
            pub fn validate(&self) -> Result<(), EnvError> {
                match self {
                    $(Task::$V(t) => t.validate(),)+
                }
            }
            /// See [`TaskLogic::start_grounds`].
            pub fn start_grounds(&self, x0: f64, reach: f64) -> Option<(Vec<hexrun_core::Terrain>, String)> {
                match self {
                    $(Task::$V(t) => t.start_grounds(x0, reach),)+
                }
            }
            /// See [`TaskLogic::observations`].
            pub fn observations(&self) -> Vec<(String, f64, f64)> {
                match self {
                    $(Task::$V(t) => t.observations(),)+
                }
            }
            /// See [`TaskLogic::write_obs`].
            pub fn write_obs(&self, state: &TaskState, sim: &Simulator, out: &mut [f64]) {
                match (self, state) {
                    $((Task::$V(t), TaskState::$V(s)) => t.write_obs(s, sim, out),)+
                    #[allow(unreachable_patterns)]
                    _ => (),
                }
            }
            /// See [`TaskLogic::reset`].
            pub fn reset(
                &self,
                state: &mut TaskState,
                rng: &mut SplitMix64,
                sim: &mut Simulator,
                x0: f64,
            ) -> Result<(), EnvError> {
                match (self, state) {
                    $((Task::$V(t), TaskState::$V(s)) => t.reset(s, rng, sim, x0),)+
                    #[allow(unreachable_patterns)]
                    _ => Err(mismatch()),
                }
            }
            /// See [`TaskLogic::before_step`].
            pub fn before_step(
                &self,
                state: &mut TaskState,
                rng: &mut SplitMix64,
                sim: &mut Simulator,
            ) -> Result<(), EnvError> {
                match (self, state) {
                    $((Task::$V(t), TaskState::$V(s)) => t.before_step(s, rng, sim),)+
                    #[allow(unreachable_patterns)]
                    _ => Err(mismatch()),
                }
            }
            /// See [`TaskLogic::reward`].
            pub fn reward(&self, state: &TaskState, sim: &Simulator, v: f64) -> f64 {
                match (self, state) {
                    $((Task::$V(t), TaskState::$V(s)) => t.reward(s, sim, v),)+
                    #[allow(unreachable_patterns)]
                    _ => 0.0,
                }
            }
            /// See [`TaskLogic::target_speed`].
            pub fn target_speed(&self, state: &TaskState) -> f64 {
                match (self, state) {
                    $((Task::$V(t), TaskState::$V(s)) => t.target_speed(s),)+
                    #[allow(unreachable_patterns)]
                    _ => 0.0,
                }
            }
            /// See [`TaskLogic::check_state`].
            pub fn check_state(&self, state: &TaskState) -> Result<(), EnvError> {
                match (self, state) {
                    $((Task::$V(t), TaskState::$V(s)) => t.check_state(s),)+
                    #[allow(unreachable_patterns)]
                    _ => Err(mismatch()),
                }
            }
            /// See [`TaskLogic::restore`].
            pub fn restore(&self, state: &TaskState, sim: &mut Simulator) -> Result<(), EnvError> {
                match (self, state) {
                    $((Task::$V(t), TaskState::$V(s)) => t.restore(s, sim),)+
                    #[allow(unreachable_patterns)]
                    _ => Err(mismatch()),
                }
            }
            /// See [`TaskLogic::after_step`].
            pub fn after_step(
                &self,
                state: &mut TaskState,
                sim: &Simulator,
                events: &[hexrun_core::Event],
                end: Option<crate::info::StepEnd>,
            ) {
                match (self, state) {
                    $((Task::$V(t), TaskState::$V(s)) => t.after_step(s, sim, events, end),)+
                    #[allow(unreachable_patterns)]
                    _ => (),
                }
            }
            /// See [`TaskLogic::fields`].
            pub fn fields(&self, state: &mut TaskState, f: &mut dyn Fields) {
                match (self, state) {
                    $((Task::$V(t), TaskState::$V(s)) => t.fields(s, f),)+
                    #[allow(unreachable_patterns)]
                    _ => (),
                }
            }
        }
    };
}

/// The task's name.
struct Name;
impl KindVisitor for Name {
    type Out = &'static str;
    fn visit<T: Registered>(self) -> &'static str {
        T::NAME
    }
}

/// The common settings whose default the task changes.
struct Overrides;
impl KindVisitor for Overrides {
    type Out = &'static [(&'static str, Init)];
    fn visit<T: Registered>(self) -> Self::Out {
        T::DEFAULT_OVERRIDES
    }
}

/// The optional info fields the task shows.
struct Info;
impl KindVisitor for Info {
    type Out = &'static [&'static str];
    fn visit<T: Registered>(self) -> Self::Out {
        T::INFO
    }
}

impl TaskKind {
    /// The task's name.
    pub fn name(self) -> &'static str {
        self.visit(Name)
    }
    /// The task called `name`.
    pub fn from_name(name: &str) -> Result<Self, EnvError> {
        Self::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| {
            let all: Vec<_> = Self::ALL.iter().map(|k| format!("{:?}", k.name())).collect();
            EnvError::Config(format!("task {name:?}: allowed {}", all.join(", ")))
        })
    }
    /// Common settings whose default the task changes.
    pub fn default_overrides(self) -> &'static [(&'static str, Init)] {
        self.visit(Overrides)
    }
    /// Optional info fields the task shows.
    pub fn info_fields(self) -> &'static [&'static str] {
        self.visit(Info)
    }
}

// The registry: every task, once.
tasks! {
    /// Flat ground, run forward efficiently (HexRun-v0).
    Flat(FlatTask),
    /// Rough ground with pushes (HexRunTerrain-v0).
    Terrain(TerrainTask),
    /// Track a target speed (HexRunSpeed-v0).
    Speed(SpeedTask),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_text_is_the_derived_one_of_unit_and_tuple_variants() {
        // The configuration's fingerprint (saved states) reads it.
        assert_eq!(format!("{:?}", Task::Flat(FlatTask)), "Flat");
        let t = SpeedTask::default();
        assert_eq!(format!("{:?}", Task::Speed(t)), format!("Speed({t:?})"));
    }
}
