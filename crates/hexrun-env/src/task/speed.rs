//! HexRunSpeed-v0: a target speed v* drawn per episode, shown in the observation and tracked by
//! the reward term `tracking_reward_weight · exp(−((ẋ̄ − v*)/tracking_sigma)²)`.
//!
//! With `tracking = "distance"` (HexRunSpeed-v2) the task follows the episode's mean speed instead
//! of each step's: the observation adds the distance lag `v*·t − (x − x_start)` behind a point
//! moving at v* since the reset, and the tracking term is
//! `tracking_reward_weight · exp(−|lag| / lag_scale)`. The episode's mean speed error, the metric
//! of the speed task (docs/training.md), is `|lag| / t` at its end.

use super::logic::{table_default, TaskLogic};
use crate::error::EnvError;
use crate::limits::V_MAX;
use crate::rng::SplitMix64;
use crate::setting::{pair, Init, Interval, Range, Setting, Value};
use crate::wire::Fields;
use hexrun_core::Simulator;

/// What the speed task's tracking term and extra observation follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tracking {
    /// The step's mean speed ẋ̄ (HexRunSpeed-v0, v1).
    Speed,
    /// The distance lag behind v*·t, i.e. the episode's mean speed so far (HexRunSpeed-v2).
    Distance,
}

impl Tracking {
    /// The setting's value.
    pub fn name(self) -> &'static str {
        match self {
            Tracking::Speed => "speed",
            Tracking::Distance => "distance",
        }
    }
}

/// Bound of the `distance_lag` observation (h0): a lag this large is a lost episode anyway.
pub const LAG_MAX: f64 = 10.0;

/// The speed task's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedTask {
    /// Range of the target speed v* (÷ sqrt(g h0)).
    pub target_speed_range: (f64, f64),
    /// Weight of the speed-tracking term.
    pub tracking_reward_weight: f64,
    /// σ of the speed-tracking term (÷ sqrt(g h0)).
    pub tracking_sigma: f64,
    /// What the tracking term follows (and whether the distance lag is observed).
    pub tracking: Tracking,
    /// Scale of the distance-tracking term exp(−|lag|/lag_scale) (÷ h0).
    pub lag_scale: f64,
}

/// The speed task's evolving state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpeedState {
    /// The episode's target speed.
    pub target_speed: f64,
    /// The body's x at the reset (the distance lag's origin).
    pub x_start: f64,
}

impl SpeedState {
    /// The distance lag `v*·t − (x − x_start)` behind a point moving at v* since the reset (every
    /// episode starts at t = 0).
    pub fn distance_lag(&self, sim: &Simulator) -> f64 {
        self.target_speed * sim.time() - (sim.body().x - self.x_start)
    }
}

impl Default for SpeedTask {
    /// The defaults of [`SpeedTask::SETTINGS`].
    fn default() -> Self {
        table_default()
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
            get: |t| Some(Value::Float(t.$f)),
            set: |t, v| {
                t.$f = crate::setting::num(v);
                true
            },
        }
    };
}

impl TaskLogic for SpeedTask {
    type State = SpeedState;
    const NAME: &'static str = "speed";
    const SETTINGS: &'static [Setting<Self>] = &[
        Setting {
            name: "target_speed_range",
            default: Init::Pair(0.6, 1.2),
            range: Range::Pair(Interval::closed(0.0, V_MAX), false),
            doc: "range of the target speed v* (sqrt(g h0)); low = high fixes it",
            get: |t| Some(Value::Pair(t.target_speed_range.0, t.target_speed_range.1)),
            set: |t, v| {
                t.target_speed_range = pair(v);
                true
            },
        },
        speed_number!(
            "tracking_reward_weight",
            1.0,
            crate::settings::REWARD_WEIGHT,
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
        Setting {
            name: "tracking",
            default: Init::Str("speed"),
            range: Range::Choice(&["speed", "distance"]),
            doc: "what the tracking term follows: \"speed\", the step's mean speed; \"distance\", the lag behind v*·t (then also observed)",
            get: |t| Some(Value::Str(t.tracking.name().into())),
            set: |t, v| {
                if let Value::Str(s) = v {
                    t.tracking = if s == "distance" { Tracking::Distance } else { Tracking::Speed };
                }
                true
            },
        },
        speed_number!(
            "lag_scale",
            0.2,
            Interval::open(0.0, f64::INFINITY),
            "scale of the distance tracking term exp(−|lag|/lag_scale) (h0); tracking = \"distance\"",
            lag_scale
        ),
    ];
    // Tracking, not speed, is the objective: the forward term is off by default.
    const DEFAULT_OVERRIDES: &'static [(&'static str, Init)] = &[("forward_reward_weight", Init::Float(0.0))];
    const INFO: &'static [&'static str] = &["reward_tracking", "target_speed"];

    fn blank() -> Self {
        SpeedTask {
            target_speed_range: (0.0, 0.0),
            tracking_reward_weight: 0.0,
            tracking_sigma: 0.0,
            tracking: Tracking::Speed,
            lag_scale: 0.0,
        }
    }
    fn observations(&self) -> Vec<(String, f64, f64)> {
        // The bounds are those of any speed, not of this config's draw: a fixed target
        // (low = high) is a valid task, but not a valid Box.
        let mut obs = vec![("target_speed".into(), 0.0, V_MAX)];
        if self.tracking == Tracking::Distance {
            obs.push(("distance_lag".into(), -LAG_MAX, LAG_MAX));
        }
        obs
    }
    fn write_obs(&self, state: &SpeedState, sim: &Simulator, out: &mut [f64]) {
        out[0] = state.target_speed;
        if self.tracking == Tracking::Distance {
            out[1] = state.distance_lag(sim);
        }
    }
    fn reset(
        &self,
        state: &mut SpeedState,
        rng: &mut SplitMix64,
        _sim: &mut Simulator,
        x0: f64,
    ) -> Result<(), EnvError> {
        state.target_speed = rng.range(self.target_speed_range.0, self.target_speed_range.1);
        state.x_start = x0;
        Ok(())
    }
    fn reward(&self, state: &SpeedState, sim: &Simulator, v: f64) -> f64 {
        match self.tracking {
            Tracking::Speed => {
                let e = (v - state.target_speed) / self.tracking_sigma;
                self.tracking_reward_weight * (-e * e).exp()
            }
            Tracking::Distance => {
                self.tracking_reward_weight * (-state.distance_lag(sim).abs() / self.lag_scale).exp()
            }
        }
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
        if !state.x_start.is_finite() {
            return Err(EnvError::State(format!("saved x_start {} is not finite", state.x_start)));
        }
        Ok(())
    }
    fn fields(&self, state: &mut SpeedState, f: &mut dyn Fields) {
        f.f64(&mut state.target_speed);
        f.f64(&mut state.x_start);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::EnvConfig;
    use crate::env::HexEnv;
    use crate::rng::SplitMix64;

    fn speed_env(tracking: &str) -> HexEnv {
        let values = [
            ("decision".to_string(), Value::Str("half_stride".into())),
            ("tracking".to_string(), Value::Str(tracking.into())),
        ];
        HexEnv::new(EnvConfig::from_settings("speed", &values).unwrap()).unwrap()
    }

    #[test]
    fn distance_tracking_observes_the_lag_and_rewards_it() {
        let mut d = speed_env("distance");
        let mut s = speed_env("speed");
        assert_eq!(d.obs_dim(), s.obs_dim() + 1);
        assert_eq!(d.config().observation_names().last().map(String::as_str), Some("distance_lag"));
        d.reset(Some(7), None).unwrap();
        s.reset(Some(7), None).unwrap();
        let (x0, v_star) = (d.last_info().x_position, d.last_info().target_speed);
        let mut od = vec![0.0; d.obs_dim()];
        let mut os = vec![0.0; s.obs_dim()];
        d.write_obs(&mut od);
        assert_eq!(od[od.len() - 1], 0.0, "no lag at the reset");
        let mut rng = SplitMix64::new(3);
        let lag_scale = match &d.config().task {
            crate::task::Task::Speed(t) => t.lag_scale,
            _ => unreachable!(),
        };
        for _ in 0..20 {
            let act: Vec<f64> = (0..8).map(|_| rng.range(-0.3, 0.3)).collect();
            let id = *d.step(&act).unwrap();
            let is = *s.step(&act).unwrap();
            // The same physics and the same base observation: only the tracking term differs.
            assert_eq!(id.x_position, is.x_position);
            assert_eq!(id.time, is.time);
            d.write_obs(&mut od);
            s.write_obs(&mut os);
            assert_eq!(od[..os.len()], os[..]);
            let lag = v_star * id.time - (id.x_position - x0);
            assert!((od[od.len() - 1] - lag).abs() < 1e-12, "{} vs {lag}", od[od.len() - 1]);
            assert!((id.reward_tracking - (-lag.abs() / lag_scale).exp()).abs() < 1e-12);
            let e = (is.x_velocity - v_star) / 0.25;
            assert!((is.reward_tracking - (-e * e).exp()).abs() < 1e-12);
        }
        // At the end the lag over the time is the episode's mean speed error.
        let info = *d.last_info();
        let mean_speed = (info.x_position - x0) / info.time;
        assert!(((mean_speed - v_star).abs() - od[od.len() - 1].abs() / info.time).abs() < 1e-12);
    }

    #[test]
    fn the_lag_survives_a_state_round_trip() {
        let mut a = speed_env("distance");
        let mut b = speed_env("distance");
        a.reset(Some(11), None).unwrap();
        b.reset(Some(12), None).unwrap();
        a.step(&[0.2f64; 8]).unwrap();
        b.set_state_bytes(&a.get_state_bytes()).unwrap();
        let (ia, ib) = (*a.step(&[0.1f64; 8]).unwrap(), *b.step(&[0.1f64; 8]).unwrap());
        assert_eq!(ia, ib);
        let mut oa = vec![0.0; a.obs_dim()];
        let mut ob = vec![0.0; b.obs_dim()];
        a.write_obs(&mut oa);
        b.write_obs(&mut ob);
        assert_eq!(oa, ob);
        assert_ne!(oa[oa.len() - 1], 0.0);
    }

    #[test]
    fn a_saved_state_with_a_non_finite_start_is_rejected() {
        let t = SpeedTask::default();
        let bad = SpeedState { target_speed: 0.9, x_start: f64::NAN };
        assert!(t.check_state(&bad).is_err());
        assert!(t.check_state(&SpeedState { target_speed: 0.9, x_start: 0.0 }).is_ok());
    }
}
