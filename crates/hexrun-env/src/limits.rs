//! The limits of a state the env can step and save: velocities, position and time, and the
//! checks of an engine state and an exact initial state against them.

use crate::error::EnvError;
use hexrun_core::model::idx;
use hexrun_core::{BodyState, Contact, Leg, ModelParams, SimState, Simulator};

/// Observation bound on velocities (also the largest |velocity| of an initial or saved state).
pub const V_MAX: f64 = 50.0;
/// Largest |x| of an initial or saved state (÷ h0): beyond it steps of x lose the precision that
/// translation invariance needs.
pub const X_MAX: f64 = 1e6;
/// Largest time of a saved state: far below where t + h == t.
pub const T_MAX: f64 = 1e9;

/// Checks that an engine state can be stepped: time within [0, [`T_MAX`]], and unless it has
/// fallen, finite, position within [`X_MAX`], velocities within [`V_MAX`]; a valid feedforward
/// pattern.
pub fn check_sim_state(s: &SimState) -> Result<(), EnvError> {
    let bad = |what: String| Err(EnvError::State(format!("invalid state: {what}")));
    if !(s.t.is_finite() && (0.0..=T_MAX).contains(&s.t)) {
        return bad(format!("t = {} (allowed [0, {T_MAX:e}])", s.t));
    }
    if s.failure.is_some() {
        // A state that has fallen (possibly diverged: non-finite) never advances again; it is
        // kept as it was, so that a finished episode still round-trips.
        return s.feedforward.validate().map_err(EnvError::from);
    }
    if let Some(k) = s.y.iter().position(|v| !v.is_finite()) {
        return bad(format!("component {k} of the state vector is {}", s.y[k]));
    }
    if s.y[idx::X].abs() > X_MAX {
        return bad(format!("x = {} (allowed |x| <= {X_MAX:e})", s.y[idx::X]));
    }
    for (name, k) in [("xd", idx::XD), ("zd", idx::ZD), ("thd", idx::THD)] {
        if s.y[k].abs() > V_MAX {
            return bad(format!("{name} = {} (allowed |{name}| <= {V_MAX})", s.y[k]));
        }
    }
    if !s.foot_z.iter().chain([&s.liftoff_loss, &s.foot_ke_loss]).all(|v| v.is_finite()) {
        return bad("foot heights or losses not finite".into());
    }
    s.feedforward.validate()?;
    Ok(())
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

/// Checks an exact initial state: finite, |x| ≤ [`X_MAX`], velocities within [`V_MAX`].
pub fn check_initial_state(b: &BodyState, phase: f64) -> Result<(), EnvError> {
    let vals = [b.x, b.z, b.th, b.xd, b.zd, b.thd, phase];
    if vals.iter().any(|v| !v.is_finite()) {
        return Err(EnvError::State(format!("the initial state must be finite, got {vals:?}")));
    }
    if b.x.abs() > X_MAX {
        return Err(EnvError::State(format!("initial x = {}: allowed |x| <= {X_MAX:e}", b.x)));
    }
    for (name, v) in [("xd", b.xd), ("zd", b.zd), ("thd", b.thd)] {
        if v.abs() > V_MAX {
            return Err(EnvError::State(format!("initial {name} = {v}: allowed |{name}| <= {V_MAX}")));
        }
    }
    if phase.abs() > 1e6 {
        return Err(EnvError::State(format!("initial phase = {phase}: allowed |phase| <= 1e6")));
    }
    Ok(())
}
