//! HexRun-v0: flat ground, run forward efficiently. The task adds nothing to the running model:
//! its observation, reward and reset are the base ones of [`crate::env`].

use super::logic::TaskLogic;
use crate::setting::Setting;

/// The flat-ground task.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlatTask;

impl TaskLogic for FlatTask {
    type State = ();
    const NAME: &'static str = "flat";
    const SETTINGS: &'static [Setting<Self>] = &[];

    fn blank() -> Self {
        FlatTask
    }
}
