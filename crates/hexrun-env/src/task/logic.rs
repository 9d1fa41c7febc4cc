//! What a task adds to the running model: the one trait every task implements ([`TaskLogic`]).
//! A task module implements it once; [`crate::task`]'s registry lists the task.

use crate::error::EnvError;
use crate::info::StepEnd;
use crate::rng::SplitMix64;
use crate::setting::{Init, Setting};
use crate::wire::Fields;
use hexrun_core::{Event, Simulator, Terrain};
use std::fmt::Debug;

/// What a task adds to the running model.
pub trait TaskLogic: Sized + 'static {
    /// What evolves per episode (saved by `get_state`).
    type State: Clone + Debug + PartialEq + Default;
    /// The task's name (the `task` key of the binding; the Python class's `task`).
    const NAME: &'static str;
    /// The task's own settings (after [`crate::settings::COMMON`]).
    const SETTINGS: &'static [Setting<Self>];
    /// Common settings whose default differs for this task.
    const DEFAULT_OVERRIDES: &'static [(&'static str, Init)] = &[];
    /// Optional [`crate::info::INFO_FIELDS`] this task shows in a single env's `info`.
    const INFO: &'static [&'static str] = &[];

    /// The task with every setting zero: the tables' defaults are applied to it
    /// ([`table_default`], [`crate::settings::defaults`]).
    fn blank() -> Self;
    /// Checks between settings that the ranges of the table cannot express.
    fn validate(&self) -> Result<(), EnvError> {
        Ok(())
    }
    /// The grounds an episode can start on that the flat start check does not cover, as the
    /// extremes of every draw within `reach` of the start x `x0` (the checks of a fallen start are
    /// monotone in the ground height, so the highest and the lowest ground decide), with the
    /// settings that allow them and what is allowed instead (the message of the refusal).
    fn start_grounds(&self, _x0: f64, _reach: f64) -> Option<(Vec<Terrain>, String)> {
        None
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
        sim.set_terrain(Terrain::Flat)?;
        sim.clear_impulses();
        Ok(())
    }
    /// After each step (`end` says what ended it; `events` are its engine events in time order)
    /// and after a reset (`end` None, no events), with the engine at the step's end: what the
    /// task observes of the step.
    fn after_step(
        &self,
        _state: &mut Self::State,
        _sim: &Simulator,
        _events: &[Event],
        _end: Option<StepEnd>,
    ) {
    }
    /// The saved state's fields, in order (one list for writing and reading).
    fn fields(&self, _state: &mut Self::State, _f: &mut dyn Fields) {}
}

/// A task's defaults: every entry of its table applied to [`TaskLogic::blank`] (what
/// [`crate::settings::defaults`] gives the whole configuration).
pub fn table_default<T: TaskLogic>() -> T {
    let mut t = T::blank();
    for s in T::SETTINGS {
        (s.set)(&mut t, &s.default.value());
    }
    t
}
