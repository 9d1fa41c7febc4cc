//! The limits of a state the env can step and save. They are the research API's
//! ([`hexrun_core::limits`], one home): this module re-exports them and gives the checks the
//! env's error type.

use crate::error::EnvError;
use hexrun_core::limits::{self, LimitError};
use hexrun_core::model::idx;
use hexrun_core::{BodyState, Contact, Leg, ModelParams, SimState, Simulator};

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

/// Largest distance of a stance foot from its hip, in multiples of the longest rest length the
/// feedforward range allows (l0 + 0.5): stepped rollouts stay below 1.2.
pub const STANCE_REACH: f64 = 2.0;

/// Checks that a restored engine state (`sim`, its terrain set) that is not marked fallen is a
/// state the model can be in: the fall checks find it healthy (else it would be terminated
/// without ever having fallen), no foot slips unless the slip model is on, and every stance foot
/// lies within [`STANCE_REACH`] rest lengths of its hip.
pub fn check_geometry(params: &ModelParams, sim: &Simulator) -> Result<(), EnvError> {
    let bad = |what: String| Err(EnvError::State(format!("invalid state: {what}")));
    let y = &sim.state().y;
    if let Some(f) = sim.failure() {
        let b = &sim.config().bounds;
        return bad(format!(
            "it is not marked fallen, but the fall checks find it fallen ({}): z = {}, θ_b = {} \
             (healthy_z_range = ({}, {}) above the ground, max_pitch = {})",
            f.reason(),
            y[idx::Z],
            y[idx::TH],
            b.min_height,
            b.max_height,
            b.max_pitch
        ));
    }
    let (feet, hips) = (sim.foot_positions(), sim.hip_positions());
    for (i, leg) in Leg::ALL.iter().enumerate() {
        let c = sim.contacts()[i];
        if matches!(c, Contact::Slip { .. }) && !params.slip.enabled {
            return bad(format!("leg {} slips, but the model has no slip (params slip = False)", leg.name()));
        }
        if !c.in_stance() {
            continue;
        }
        let reach = STANCE_REACH * (params.legs[leg.position() as usize].l0() + 0.5);
        let d = (feet[i] - hips[i]).norm();
        if !(d > 0.0 && d <= reach) {
            return bad(format!(
                "the stance foot of leg {} is {d} from its hip (allowed (0, {reach:.4}]: {STANCE_REACH} rest lengths)",
                leg.name()
            ));
        }
    }
    Ok(())
}
