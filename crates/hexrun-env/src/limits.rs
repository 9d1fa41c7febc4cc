//! The limits of a state the env can step and save. They are the research API's
//! ([`hexrun_core::limits`], one home): this module re-exports them and gives the checks the
//! env's error type.

use crate::error::EnvError;
use hexrun_core::limits::{self, LimitError};
use hexrun_core::{BodyState, SimState};

pub use hexrun_core::limits::{T_MAX, V_MAX, X_MAX};

impl From<LimitError> for EnvError {
    fn from(e: LimitError) -> Self {
        match e {
            LimitError::Param(e) => EnvError::Param(e),
            LimitError::Out(s) => EnvError::State(s),
        }
    }
}

/// [`hexrun_core::limits::check_sim_state`] as an [`EnvError`].
pub fn check_sim_state(s: &SimState) -> Result<(), EnvError> {
    limits::check_sim_state(s).map_err(EnvError::from)
}

/// [`hexrun_core::limits::check_initial_state`] as an [`EnvError`].
pub fn check_initial_state(b: &BodyState, phase: f64) -> Result<(), EnvError> {
    limits::check_initial_state(b, phase).map_err(EnvError::from)
}
