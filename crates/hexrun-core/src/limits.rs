//! The limits of what the research API and the env accept: the RK4 step's range ([`H_RANGE`]),
//! velocities, position and time of a state, and the checks of an engine state and an exact
//! initial state against them.

use crate::interval::{fmt_num, Interval};
use crate::model::idx;
use crate::params::ParamError;
use crate::sim::{BodyState, SimState, H_MAX};
use std::fmt;

/// The RK4 step bounds of the research API and the env: below the lower bound an orbit search
/// takes seconds (h = 1e-5: 14 s) and a step millions of RK4 steps.
pub const H_RANGE: Interval = Interval::closed(1e-3, H_MAX);
/// Observation bound on velocities (also the largest |velocity| of an initial or saved state).
pub const V_MAX: f64 = 50.0;
/// Largest |x| of an initial or saved state (÷ h0): beyond it steps of x lose the precision that
/// translation invariance needs.
pub const X_MAX: f64 = 1e6;
/// Largest time of a saved state: far below where t + h == t.
pub const T_MAX: f64 = 1e9;

/// A value outside these limits.
#[derive(Clone, Debug, PartialEq)]
pub enum LimitError {
    /// A state's feedforward pattern out of range.
    Param(ParamError),
    /// A step, state or initial state out of its limit (the message says which).
    Out(String),
}

impl fmt::Display for LimitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LimitError::Param(e) => e.fmt(f),
            LimitError::Out(s) => f.write_str(s),
        }
    }
}

impl std::error::Error for LimitError {}

impl From<ParamError> for LimitError {
    fn from(e: ParamError) -> Self {
        LimitError::Param(e)
    }
}

/// Checks an RK4 step against [`H_RANGE`].
pub fn check_h(h: f64) -> Result<(), LimitError> {
    if H_RANGE.contains(h) {
        Ok(())
    } else {
        Err(LimitError::Out(format!("h = {}: allowed {H_RANGE}", fmt_num(h))))
    }
}

/// The most RK4 steps one `step` or `run_to_apex` call of the research API may take (about a
/// second of work; a single engine call cannot be interrupted, so longer ones must be split by
/// the caller).
pub const MAX_STEPS_PER_CALL: f64 = 1e7;

/// Checks that advancing by `span` (named `what` in the message) in RK4 steps of `h` takes at
/// most [`MAX_STEPS_PER_CALL`] steps.
pub fn check_span(what: &str, span: f64, h: f64) -> Result<(), LimitError> {
    let steps = span / h;
    if steps > MAX_STEPS_PER_CALL {
        return Err(LimitError::Out(format!(
            "{what} = {span} is {steps:.3e} RK4 steps; at most {MAX_STEPS_PER_CALL:e} per call (split it, or use \
             run(), which can be interrupted)"
        )));
    }
    Ok(())
}

/// Checks a step duration: finite and ≥ 0.
pub fn check_dt(dt: f64) -> Result<(), LimitError> {
    if dt.is_finite() && dt >= 0.0 {
        Ok(())
    } else {
        Err(LimitError::Out(format!("dt = {dt}: allowed [0, inf)")))
    }
}

/// Checks the end time of a run to the next apex: finite.
pub fn check_t_max(t_max: f64) -> Result<(), LimitError> {
    if t_max.is_finite() {
        Ok(())
    } else {
        Err(LimitError::Out("t_max must be finite".into()))
    }
}

/// Checks that an engine state can be stepped: time within [0, [`T_MAX`]], and unless it has
/// fallen, finite, position within [`X_MAX`], velocities within [`V_MAX`]; a valid feedforward
/// pattern.
pub fn check_sim_state(s: &SimState) -> Result<(), LimitError> {
    let bad = |what: String| Err(LimitError::Out(format!("invalid state: {what}")));
    if !(s.t.is_finite() && (0.0..=T_MAX).contains(&s.t)) {
        return bad(format!("t = {} (allowed [0, {T_MAX:e}])", s.t));
    }
    if s.failure.is_some() {
        // A state that has fallen (possibly diverged: non-finite) never advances again; it is
        // kept as it was, so that a finished episode still round-trips.
        return s.feedforward.validate().map_err(LimitError::from);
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

/// Checks an exact initial state: finite, |x| ≤ [`X_MAX`], velocities within [`V_MAX`].
pub fn check_initial_state(b: &BodyState, phase: f64) -> Result<(), LimitError> {
    let vals = [b.x, b.z, b.th, b.xd, b.zd, b.thd, phase];
    if vals.iter().any(|v| !v.is_finite()) {
        return Err(LimitError::Out(format!("the initial state must be finite, got {vals:?}")));
    }
    if b.x.abs() > X_MAX {
        return Err(LimitError::Out(format!("initial x = {}: allowed |x| <= {X_MAX:e}", b.x)));
    }
    for (name, v) in [("xd", b.xd), ("zd", b.zd), ("thd", b.thd)] {
        if v.abs() > V_MAX {
            return Err(LimitError::Out(format!("initial {name} = {v}: allowed |{name}| <= {V_MAX}")));
        }
    }
    if phase.abs() > 1e6 {
        return Err(LimitError::Out(format!("initial phase = {phase}: allowed |phase| <= 1e6")));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn h_range_message() {
        assert!(check_h(0.025).is_ok());
        assert_eq!(check_h(0.5).unwrap_err().to_string(), "h = 0.5: allowed [0.001, 0.1]");
        assert!(check_h(f64::NAN).is_err());
    }
}
