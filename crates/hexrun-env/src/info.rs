//! What a step reports besides the observation ([`StepInfo`]), and its scalar fields as one table
//! ([`INFO_FIELDS`]): the order of a batch row, the keys of a single env's `info` and the saved
//! state's layout are all read from it.

use crate::wire::{failure_code, failure_from_code, Fields};
use hexrun_core::Failure;

/// What ended a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StepEnd {
    /// Its time: `control_dt` in the fixed mode, or the time bound of an event mode.
    #[default]
    Time,
    /// An apex.
    Apex,
    /// The touchdown of a tripod (0: left, LF RM LH; 1: right).
    Touchdown(u8),
    /// A fall.
    Fall,
}

/// What a step (or reset) reports besides the observation: every reward term and the
/// quantities of the `info` dict.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepInfo {
    /// The total reward.
    pub reward: f64,
    /// forward · ẋ.
    pub reward_forward: f64,
    /// tracking · exp(−((ẋ − v*)/σ)²) (speed task; else 0).
    pub reward_tracking: f64,
    /// −ctrl_cost · P⁺.
    pub reward_ctrl: f64,
    /// healthy (0 on the step that falls).
    pub reward_healthy: f64,
    /// Body x after the step.
    pub x_position: f64,
    /// Mean forward speed over the step (at reset: the instantaneous ẋ).
    pub x_velocity: f64,
    /// Mean positive actuator power over the step, P⁺.
    pub actuator_power: f64,
    /// The episode's cost of transport so far: positive actuator work / distance (eq. 9 with
    /// m = g = 1); infinite while the distance is not positive.
    pub cost_of_transport: f64,
    /// Simulated time of the step (less than the nominal on a fall).
    pub duration: f64,
    /// Simulation time after the step.
    pub time: f64,
    /// The target speed v* (speed task; else 0).
    pub target_speed: f64,
    /// Whether a foot slipped during the step.
    pub slip: bool,
    /// Whether the body fell (the episode terminates).
    pub terminated: bool,
    /// Why it fell.
    pub failure: Option<Failure>,
    /// Number of engine events in the step.
    pub num_events: usize,
}

impl StepInfo {
    /// Writes the fields of [`INFO_FIELDS`] into `out`, in order.
    pub fn write_row(&self, out: &mut [f64]) {
        for (o, f) in out.iter_mut().zip(INFO_FIELDS.iter()) {
            *o = (f.get)(self);
        }
    }
}

/// How an info field's number reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InfoKind {
    /// A float.
    Float,
    /// 0 or 1.
    Bool,
    /// A count.
    Count,
    /// A [`failure_code`].
    Failure,
}

impl InfoKind {
    /// Its name for the binding.
    pub fn name(self) -> &'static str {
        match self {
            InfoKind::Float => "float",
            InfoKind::Bool => "bool",
            InfoKind::Count => "int",
            InfoKind::Failure => "failure",
        }
    }
}

/// One scalar field of a step's info.
#[derive(Clone, Copy, Debug)]
pub struct InfoField {
    /// Its key in `info`.
    pub name: &'static str,
    /// How to read the number.
    pub kind: InfoKind,
    /// Shown only by the tasks that list it ([`crate::task::TaskLogic::INFO`]).
    pub optional: bool,
    /// Reads it.
    pub get: fn(&StepInfo) -> f64,
    /// Writes it.
    pub set: fn(&mut StepInfo, f64),
}

macro_rules! info {
    ($name:ident, $kind:ident, $opt:expr) => {
        info!($name, $kind, $opt, |i| i.$name, |i, v| i.$name = v)
    };
    ($name:ident, $kind:ident, $opt:expr, $get:expr, $set:expr) => {
        InfoField { name: stringify!($name), kind: InfoKind::$kind, optional: $opt, get: $get, set: $set }
    };
}

/// The scalar info fields of a step, in the order of a batch row (see [`StepInfo::write_row`]).
pub const INFO_FIELDS: [InfoField; 14] = [
    info!(reward_forward, Float, false),
    info!(reward_tracking, Float, true),
    info!(reward_ctrl, Float, false),
    info!(reward_healthy, Float, false),
    info!(x_position, Float, false),
    info!(x_velocity, Float, false),
    info!(actuator_power, Float, false),
    info!(cost_of_transport, Float, false),
    info!(duration, Float, false),
    info!(time, Float, false),
    info!(target_speed, Float, true),
    info!(slip, Bool, false, |i| f64::from(u8::from(i.slip)), |i, v| i.slip = v != 0.0),
    info!(num_events, Count, false, |i| i.num_events as f64, |i, v| i.num_events = v as usize),
    info!(failure_code, Failure, false, |i| f64::from(failure_code(i.failure)), |i, v| i.failure =
        failure_from_code(v as u8).ok().flatten()),
];

/// The fields of a step's info (the [`INFO_FIELDS`] table, then reward and terminated).
pub fn info_fields(i: &mut StepInfo, f: &mut dyn Fields) {
    for field in &INFO_FIELDS {
        let mut v = (field.get)(i);
        f.f64(&mut v);
        (field.set)(i, v);
    }
    f.f64(&mut i.reward);
    let mut t = u8::from(i.terminated);
    f.u8(&mut t);
    i.terminated = t != 0;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_round_trip() {
        let mut i = StepInfo { reward_ctrl: -0.5, slip: true, num_events: 7, ..StepInfo::default() };
        for f in &INFO_FIELDS {
            let v = (f.get)(&i);
            (f.set)(&mut i, v);
        }
        assert!(i.slip && i.num_events == 7 && i.reward_ctrl == -0.5);
    }
}
