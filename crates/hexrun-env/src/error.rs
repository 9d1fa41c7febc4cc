//! The error type of the task layer ([`EnvError`]): a bad parameter, action, setting or state.

use crate::action::ActionError;
use hexrun_core::ParamError;
use std::fmt;

/// Errors of the task layer.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvError {
    /// A model parameter out of range.
    Param(ParamError),
    /// A bad action or action specification.
    Action(ActionError),
    /// A bad environment setting.
    Config(String),
    /// A bad state or call order (e.g. an initial state that has already fallen).
    State(String),
}

impl fmt::Display for EnvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EnvError::Param(e) => e.fmt(f),
            EnvError::Action(e) => e.fmt(f),
            EnvError::Config(s) | EnvError::State(s) => f.write_str(s),
        }
    }
}

impl std::error::Error for EnvError {}

impl From<ParamError> for EnvError {
    fn from(e: ParamError) -> Self {
        EnvError::Param(e)
    }
}

impl From<ActionError> for EnvError {
    fn from(e: ActionError) -> Self {
        EnvError::Action(e)
    }
}
