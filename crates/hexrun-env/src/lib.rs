//! hexrun-env: the reinforcement-learning task layer over the hexapod engine (`hexrun-core`),
//! with no Python in it.
//!
//! An action modulates the feedforward pattern around the paper's gait (the zero action *is*
//! the gait), the observation is the body state without x, the phase, the contacts and the
//! pattern in force (plus what the task adds), and the reward is forward speed minus the
//! actuators' positive power plus a healthy bonus. [`VecEnv`] steps a batch of [`HexEnv`]s in
//! parallel into caller-provided buffers; a single env and a batch member run the same code, so
//! equal seeds give bit-identical rollouts.
//!
//! ```
//! use hexrun_env::{EnvConfig, FlatTask, HexEnv, Task, orbit::paper_params};
//! let mut env = HexEnv::new(EnvConfig::new(paper_params(), Task::Flat(FlatTask))).unwrap();
//! env.reset(Some(7), None).unwrap();
//! let info = *env.step(&[0.0f32; 8]).unwrap();
//! assert!(!info.terminated && info.x_velocity > 0.5);
//! ```
#![warn(missing_docs)]

pub mod action;
pub mod config;
pub mod env;
pub mod error;
pub mod info;
pub mod limits;
pub mod orbit;
pub mod rng;
pub mod setting;
pub mod settings;
pub mod task;
pub mod vec_env;
pub mod wire;

pub use action::{ActionError, ActionSpec, FEEDFORWARD_NAMES, NUM_FEEDFORWARD};
pub use config::{Decision, EnvConfig, RewardPer, RewardWeights, TimeGrid};
pub use env::{EnvState, HexEnv};
pub use error::EnvError;
pub use info::{StepEnd, StepInfo, INFO_FIELDS};
pub use rng::SplitMix64;
pub use settings::{Setting, Value};
pub use task::{FlatTask, SpeedTask, Task, TaskKind, TaskLogic, TerrainTask};
pub use vec_env::{Autoreset, VecEnv, SCALAR_FIELDS};
