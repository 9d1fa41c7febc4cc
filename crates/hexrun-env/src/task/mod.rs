//! The tasks on top of the running model, one module each (its settings, extra observations,
//! reset, what happens before a step, its reward term and its evolving state). This file is the
//! registration: the three enums below and `dispatch!` list every task once.
//!
//! A task implements [`TaskLogic`]; adding one means a module here, a variant in [`TaskKind`],
//! [`Task`] and [`TaskState`] and an arm in `dispatch!` (and its Python class and id).

pub mod flat;
pub mod speed;
pub mod terrain;

pub use flat::FlatTask;
pub use speed::{SpeedState, SpeedTask, Tracking};
pub use terrain::{TerrainState, TerrainTask};

use crate::env::EnvError;
use crate::rng::SplitMix64;
use crate::settings::{Init, Setting};
use crate::wire::Fields;
use hexrun_core::Simulator;
use std::fmt::Debug;

/// What a task adds to the running model.
pub trait TaskLogic {
    /// What evolves per episode (saved by `get_state`).
    type State: Clone + Debug + PartialEq + Default;
    /// The task's name (the `task` key of the binding; the Python class's `task`).
    const NAME: &'static str;
    /// The task's own settings (after [`crate::settings::COMMON`]).
    const SETTINGS: &'static [Setting];
    /// Common settings whose default differs for this task.
    const DEFAULT_OVERRIDES: &'static [(&'static str, Init)] = &[];
    /// Optional [`crate::wire::INFO_FIELDS`] this task shows in a single env's `info`.
    const INFO: &'static [&'static str] = &[];

    /// Checks between settings that the ranges of the table cannot express.
    fn validate(&self) -> Result<(), EnvError> {
        Ok(())
    }
    /// Extra observation components after the base ones: (name, low, high).
    fn observations(&self) -> Vec<(String, f64, f64)> {
        Vec::new()
    }
    /// Writes the extra observation components (`out` has [`TaskLogic::observations`]'s length).
    fn write_obs(&self, _state: &Self::State, _sim: &Simulator, _out: &mut [f64]) {}
    /// Starts an episode: the task's draws, before the start state's noise. `x0` is the start x.
    fn reset(
        &self,
        _state: &mut Self::State,
        _rng: &mut SplitMix64,
        _sim: &mut Simulator,
        _x0: f64,
    ) -> Result<(), EnvError> {
        Ok(())
    }
    /// Runs before each step's integration (after the action's feedforward is set).
    fn before_step(
        &self,
        _state: &mut Self::State,
        _rng: &mut SplitMix64,
        _sim: &mut Simulator,
    ) -> Result<(), EnvError> {
        Ok(())
    }
    /// The task's reward term (`reward_tracking`) for a mean forward speed `v` over the step just
    /// integrated (`sim` is the state at its end).
    fn reward(&self, _state: &Self::State, _sim: &Simulator, _v: f64) -> f64 {
        0.0
    }
    /// The target speed of the episode (`target_speed` of the info), 0 if the task has none.
    fn target_speed(&self, _state: &Self::State) -> f64 {
        0.0
    }
    /// Checks a saved state (finite, consistent with the settings) before it is restored.
    fn check_state(&self, _state: &Self::State) -> Result<(), EnvError> {
        Ok(())
    }
    /// Puts what the engine needs of a (checked) saved state into it (terrain, impulses).
    fn restore(&self, _state: &Self::State, sim: &mut Simulator) -> Result<(), EnvError> {
        sim.set_terrain(hexrun_core::Terrain::Flat)?;
        sim.clear_impulses();
        Ok(())
    }
    /// The saved state's fields, in order (one list for writing and reading).
    fn fields(_state: &mut Self::State, _f: &mut dyn Fields) {}
}

/// Which task (without its settings).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskKind {
    /// [`FlatTask`].
    Flat,
    /// [`TerrainTask`].
    Terrain,
    /// [`SpeedTask`].
    Speed,
}

/// A task with its settings.
#[derive(Clone, Debug, PartialEq)]
pub enum Task {
    /// Flat ground, run forward efficiently (HexRun-v0).
    Flat,
    /// Rough ground with pushes (HexRunTerrain-v0).
    Terrain(TerrainTask),
    /// Track a target speed (HexRunSpeed-v0).
    Speed(SpeedTask),
}

/// A task's evolving state.
#[derive(Clone, Debug, PartialEq)]
pub enum TaskState {
    /// [`FlatTask`] has none.
    Flat(()),
    /// Generated ground and the pending push.
    Terrain(TerrainState),
    /// The episode's target speed.
    Speed(SpeedState),
}

/// Runs `$body` with `$t` bound to the task's [`TaskLogic`] value, `$s` to its state and `$T`
/// to its type; `$other` if the state belongs to another task (never, for a state the env made).
macro_rules! dispatch {
    ($task:expr, $state:expr, |$t:ident, $s:ident, $T:ident| $body:expr, $other:expr) => {
        match ($task, $state) {
            (Task::Flat, TaskState::Flat($s)) => {
                #[allow(dead_code)]
                type $T = FlatTask;
                let $t = &FlatTask;
                $body
            }
            (Task::Terrain($t), TaskState::Terrain($s)) => {
                #[allow(dead_code)]
                type $T = TerrainTask;
                $body
            }
            (Task::Speed($t), TaskState::Speed($s)) => {
                #[allow(dead_code)]
                type $T = SpeedTask;
                $body
            }
            #[allow(unreachable_patterns)]
            _ => $other,
        }
    };
}

/// Runs `$body` with `$T` bound to the task type of a [`TaskKind`].
macro_rules! dispatch_kind {
    ($kind:expr, |$T:ident| $body:expr) => {
        match $kind {
            TaskKind::Flat => {
                #[allow(dead_code)]
                type $T = FlatTask;
                $body
            }
            TaskKind::Terrain => {
                #[allow(dead_code)]
                type $T = TerrainTask;
                $body
            }
            TaskKind::Speed => {
                #[allow(dead_code)]
                type $T = SpeedTask;
                $body
            }
        }
    };
}

fn mismatch() -> EnvError {
    EnvError::State("the task state belongs to another task".into())
}

impl TaskKind {
    /// Every task.
    pub const ALL: [TaskKind; 3] = [TaskKind::Flat, TaskKind::Terrain, TaskKind::Speed];

    /// The task's name.
    pub fn name(self) -> &'static str {
        dispatch_kind!(self, |T| T::NAME)
    }
    /// The task called `name`.
    pub fn from_name(name: &str) -> Result<Self, EnvError> {
        Self::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| {
            let all: Vec<_> = Self::ALL.iter().map(|k| format!("{:?}", k.name())).collect();
            EnvError::Config(format!("task {name:?}: allowed {}", all.join(", ")))
        })
    }
    /// The task's own settings.
    pub fn settings(self) -> &'static [Setting] {
        dispatch_kind!(self, |T| T::SETTINGS)
    }
    /// Common settings whose default the task changes.
    pub fn default_overrides(self) -> &'static [(&'static str, Init)] {
        dispatch_kind!(self, |T| T::DEFAULT_OVERRIDES)
    }
    /// Optional info fields the task shows.
    pub fn info_fields(self) -> &'static [&'static str] {
        dispatch_kind!(self, |T| T::INFO)
    }
}

impl Task {
    /// Which task.
    pub fn kind(&self) -> TaskKind {
        match self {
            Task::Flat => TaskKind::Flat,
            Task::Terrain(_) => TaskKind::Terrain,
            Task::Speed(_) => TaskKind::Speed,
        }
    }
    /// A task with every setting zero (the table's defaults are then applied to it).
    pub(crate) fn blank(kind: TaskKind) -> Task {
        match kind {
            TaskKind::Flat => Task::Flat,
            TaskKind::Terrain => Task::Terrain(TerrainTask::blank()),
            TaskKind::Speed => Task::Speed(SpeedTask::blank()),
        }
    }
    /// The task with the defaults of its table.
    pub fn default_of(kind: TaskKind) -> Task {
        crate::settings::defaults(kind).task
    }
    /// A fresh state for this task.
    pub fn new_state(&self) -> TaskState {
        match self {
            Task::Flat => TaskState::Flat(()),
            Task::Terrain(_) => TaskState::Terrain(TerrainState::default()),
            Task::Speed(_) => TaskState::Speed(SpeedState::default()),
        }
    }
    /// See [`TaskLogic::validate`].
    pub fn validate(&self) -> Result<(), EnvError> {
        dispatch!(self, &self.new_state(), |t, _s, T| t.validate(), Err(mismatch()))
    }
    /// See [`TaskLogic::observations`].
    pub fn observations(&self) -> Vec<(String, f64, f64)> {
        dispatch!(self, &self.new_state(), |t, _s, T| t.observations(), Vec::new())
    }
    /// See [`TaskLogic::write_obs`].
    pub fn write_obs(&self, state: &TaskState, sim: &Simulator, out: &mut [f64]) {
        dispatch!(self, state, |t, s, T| t.write_obs(s, sim, out), ())
    }
    /// See [`TaskLogic::reset`].
    pub fn reset(
        &self,
        state: &mut TaskState,
        rng: &mut SplitMix64,
        sim: &mut Simulator,
        x0: f64,
    ) -> Result<(), EnvError> {
        dispatch!(self, state, |t, s, T| t.reset(s, rng, sim, x0), Err(mismatch()))
    }
    /// See [`TaskLogic::before_step`].
    pub fn before_step(
        &self,
        state: &mut TaskState,
        rng: &mut SplitMix64,
        sim: &mut Simulator,
    ) -> Result<(), EnvError> {
        dispatch!(self, state, |t, s, T| t.before_step(s, rng, sim), Err(mismatch()))
    }
    /// See [`TaskLogic::reward`].
    pub fn reward(&self, state: &TaskState, sim: &Simulator, v: f64) -> f64 {
        dispatch!(self, state, |t, s, T| t.reward(s, sim, v), 0.0)
    }
    /// See [`TaskLogic::target_speed`].
    pub fn target_speed(&self, state: &TaskState) -> f64 {
        dispatch!(self, state, |t, s, T| t.target_speed(s), 0.0)
    }
    /// See [`TaskLogic::check_state`].
    pub fn check_state(&self, state: &TaskState) -> Result<(), EnvError> {
        dispatch!(self, state, |t, s, T| t.check_state(s), Err(mismatch()))
    }
    /// See [`TaskLogic::restore`].
    pub fn restore(&self, state: &TaskState, sim: &mut Simulator) -> Result<(), EnvError> {
        dispatch!(self, state, |t, s, T| t.restore(s, sim), Err(mismatch()))
    }
    /// See [`TaskLogic::fields`].
    pub fn fields(&self, state: &mut TaskState, f: &mut dyn Fields) {
        dispatch!(self, state, |_t, s, T| T::fields(s, f), ())
    }
}
