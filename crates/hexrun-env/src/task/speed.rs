//! HexRunSpeed-v0: a target speed v* drawn per episode, shown in the observation and tracked by
//! the reward term `tracking_reward_weight · exp(−((ẋ̄ − v*)/tracking_sigma)²)`.

use super::TaskLogic;
use crate::env::{EnvConfig, EnvError, V_MAX};
use crate::rng::SplitMix64;
use crate::settings::{pair, Init, Interval, Range, Setting, Value};
use crate::wire::Fields;
use hexrun_core::Simulator;

/// The speed task's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedTask {
    /// Range of the target speed v* (÷ sqrt(g h0)).
    pub target_speed_range: (f64, f64),
    /// Weight of the speed-tracking term.
    pub tracking_reward_weight: f64,
    /// σ of the speed-tracking term (÷ sqrt(g h0)).
    pub tracking_sigma: f64,
}

/// The speed task's evolving state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedState {
    /// The episode's target speed.
    pub target_speed: f64,
}

impl SpeedTask {
    pub(crate) fn blank() -> Self {
        SpeedTask { target_speed_range: (0.0, 0.0), tracking_reward_weight: 0.0, tracking_sigma: 0.0 }
    }
}

impl Default for SpeedTask {
    /// The defaults of [`SpeedTask::SETTINGS`].
    fn default() -> Self {
        match crate::task::Task::default_of(crate::task::TaskKind::Speed) {
            crate::task::Task::Speed(s) => s,
            _ => SpeedTask::blank(),
        }
    }
}

fn me(c: &EnvConfig) -> Option<&SpeedTask> {
    match &c.task {
        crate::task::Task::Speed(s) => Some(s),
        _ => None,
    }
}

fn me_mut(c: &mut EnvConfig) -> Option<&mut SpeedTask> {
    match &mut c.task {
        crate::task::Task::Speed(s) => Some(s),
        _ => None,
    }
}

/// A number setting of this task.
macro_rules! speed_number {
    ($name:literal, $default:expr, $range:expr, $doc:literal, $f:ident) => {
        Setting {
            name: $name,
            default: Init::Float($default),
            range: Range::Number($range),
            doc: $doc,
            get: |c| me(c).map(|t| Value::Float(t.$f)),
            set: |c, v| me_mut(c).map(|t| t.$f = crate::settings::num(v)).is_some(),
        }
    };
}

impl TaskLogic for SpeedTask {
    type State = SpeedState;
    const NAME: &'static str = "speed";
    const SETTINGS: &'static [Setting] = &[
        Setting {
            name: "target_speed_range",
            default: Init::Pair(0.6, 1.2),
            range: Range::Pair(Interval::closed(0.0, V_MAX), false),
            doc: "range of the target speed v* (sqrt(g h0)); low = high fixes it",
            get: |c| me(c).map(|t| Value::Pair(t.target_speed_range.0, t.target_speed_range.1)),
            set: |c, v| me_mut(c).map(|t| t.target_speed_range = pair(v)).is_some(),
        },
        speed_number!(
            "tracking_reward_weight",
            1.0,
            Interval::FINITE,
            "weight of the tracking term",
            tracking_reward_weight
        ),
        speed_number!(
            "tracking_sigma",
            0.25,
            Interval::open(0.0, f64::INFINITY),
            "width σ of the tracking term (sqrt(g h0))",
            tracking_sigma
        ),
    ];
    // Tracking, not speed, is the objective: the forward term is off by default.
    const DEFAULT_OVERRIDES: &'static [(&'static str, Init)] = &[("forward_reward_weight", Init::Float(0.0))];
    const INFO: &'static [&'static str] = &["reward_tracking", "target_speed"];

    fn observations(&self) -> Vec<(String, f64, f64)> {
        // The bounds are those of any speed, not of this config's draw: a fixed target
        // (low = high) is a valid task, but not a valid Box.
        vec![("target_speed".into(), 0.0, V_MAX)]
    }
    fn write_obs(&self, state: &SpeedState, _sim: &Simulator, out: &mut [f64]) {
        out[0] = state.target_speed;
    }
    fn reset(
        &self,
        state: &mut SpeedState,
        rng: &mut SplitMix64,
        _sim: &mut Simulator,
        _x0: f64,
    ) -> Result<(), EnvError> {
        state.target_speed = rng.range(self.target_speed_range.0, self.target_speed_range.1);
        Ok(())
    }
    fn reward(&self, state: &SpeedState, v: f64) -> f64 {
        let e = (v - state.target_speed) / self.tracking_sigma;
        self.tracking_reward_weight * (-e * e).exp()
    }
    fn target_speed(&self, state: &SpeedState) -> f64 {
        state.target_speed
    }
    fn check_state(&self, state: &SpeedState) -> Result<(), EnvError> {
        let (lo, hi) = self.target_speed_range;
        if !(lo..=hi).contains(&state.target_speed) {
            return Err(EnvError::State(format!(
                "saved target speed {} outside target_speed_range ({lo}, {hi})",
                state.target_speed
            )));
        }
        Ok(())
    }
    fn fields(state: &mut SpeedState, f: &mut dyn Fields) {
        f.f64(&mut state.target_speed);
    }
}
