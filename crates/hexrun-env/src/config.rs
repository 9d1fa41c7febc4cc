//! The configuration of an environment ([`EnvConfig`]): the model, integration, decision mode,
//! actions, reward weights, reset noise and task, and the observation layout they give. Its
//! defaults, ranges and construction from settings by name are the tables of [`crate::settings`].

use crate::action::{self, ActionSpec, NUM_FEEDFORWARD};
use crate::limits::V_MAX;
use crate::task::Task;
use hexrun_core::{ModelParams, SimConfig, NUM_LEGS};
use std::f64::consts::PI;

/// When the agent decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// Every `control_dt` of simulated time.
    Fixed,
    /// Once per half stride: each step runs to the next apex (ż crossing zero from above), for
    /// at most one stride period 1/f and never longer than [`MAX_DECISION_PERIODS`] nominal
    /// periods (a pattern that stands still has no apex).
    HalfStride,
    /// At events: each step runs to the next touchdown of either tripod (the first foot of a
    /// tripod that lands while none of its feet is on the ground) or the next apex, whichever
    /// comes first, within the half stride's bounds (an apex in the first eighth of a stride
    /// period is passed, as in [`Decision::HalfStride`]; at most one stride period 1/f and
    /// [`MAX_DECISION_PERIODS`] nominal periods).
    Touchdown,
}

impl Decision {
    /// Every mode, in the order of the setting's choices.
    pub const ALL: [Decision; 3] = [Decision::Fixed, Decision::HalfStride, Decision::Touchdown];

    /// The setting's value.
    pub fn name(self) -> &'static str {
        match self {
            Decision::Fixed => "fixed",
            Decision::HalfStride => "half_stride",
            Decision::Touchdown => "touchdown",
        }
    }
}

/// Where the RK4 integration of a step may cut its steps (the `time_grid` setting).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeGrid {
    /// Each env step is one engine call from where the step starts (the RK4 grid restarts there).
    /// A half-stride or touchdown step then cuts no RK4 step at multiples of `control_dt`, so a
    /// constant action's trajectory differs between decision modes by the integration error.
    PerStep,
    /// The RK4 steps of every decision mode end at the ticks t_k = t_{k-1} + `control_dt` from
    /// the reset (where the fixed mode's steps end), the phase is wrapped and the task's
    /// per-step draws (ground ahead, pushes) are made only there; steps that end at events stop
    /// on the engine's event without wrapping, where the RK4 grid restarts anyway (with
    /// `event_location = "dense_output"`). A constant action then runs bit for bit the same
    /// trajectory in every decision mode.
    ControlDt,
}

impl TimeGrid {
    /// The setting's value.
    pub fn name(self) -> &'static str {
        match self {
            TimeGrid::PerStep => "per_step",
            TimeGrid::ControlDt => "control_dt",
        }
    }
}

/// How a step's reward terms scale with the step's duration (the `reward_per` setting).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RewardPer {
    /// Each term once per decision, whatever the decision lasts (the ids' rewards).
    Decision,
    /// Each term times the step's duration over `control_dt`: a step is rewarded as the fixed
    /// mode's steps over the same time, so that a return does not depend on how often the agent
    /// decides (the forward terms of an episode add up to `forward` · distance / `control_dt`).
    Time,
}

impl RewardPer {
    /// The setting's value.
    pub fn name(self) -> &'static str {
        match self {
            RewardPer::Decision => "decision",
            RewardPer::Time => "time",
        }
    }
}

/// The longest half-stride decision, in nominal stride periods 1/f of the params' gait: with
/// the default action ranges (f ≥ f/2) a period 1/f never exceeds it.
pub const MAX_DECISION_PERIODS: f64 = 2.0;

/// Reward weights of the base reward (MuJoCo-v5 style: every weight is a constructor argument
/// of the env); the task adds its own term ([`crate::task::TaskLogic::reward`]).
///
/// `reward = forward · ẋ + task term − ctrl_cost · P⁺ + healthy`, with ẋ the mean forward speed
/// over the step and P⁺ the mean positive actuator power over the step (the COT integrand, eq. 9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardWeights {
    /// Weight of the forward speed.
    pub forward: f64,
    /// Weight of the mean positive actuator power.
    pub ctrl_cost: f64,
    /// Reward per step while healthy (not fallen).
    pub healthy: f64,
}

/// Everything that defines an environment. The defaults, ranges and docs of every setting are in
/// [`crate::settings`].
#[derive(Clone, Debug, PartialEq)]
pub struct EnvConfig {
    /// The model; its feedforward pattern is the nominal gait (the zero action).
    pub params: ModelParams,
    /// Integration settings and fall detection (the unhealthy state); the RK4 step's default is
    /// the settings table's `h`.
    pub sim: SimConfig,
    /// Simulated time per step in [`Decision::Fixed`] mode.
    pub control_dt: f64,
    /// When the agent decides.
    pub decision: Decision,
    /// Where a step's integration may cut RK4 steps.
    pub time_grid: TimeGrid,
    /// Simulated time after which an episode is truncated, its last step ending there (in
    /// [`Decision::Fixed`] or on the control_dt time grid: at the first tick at or after it); 0:
    /// no limit.
    pub max_episode_time: f64,
    /// How the reward terms scale with a step's duration.
    pub reward_per: RewardPer,
    /// Which feedforward parameters the action sets, and their ranges.
    pub actions: ActionSpec,
    /// Reward weights.
    pub reward: RewardWeights,
    /// Half width of the uniform noise added at reset to z, θ_b, ẋ, ż and θ̇_b.
    pub reset_noise_scale: f64,
    /// The task.
    pub task: Task,
}

impl EnvConfig {
    /// Every number zero: the tables' defaults are applied to this ([`crate::settings::defaults`]).
    pub(crate) fn blank(params: ModelParams, task: Task) -> Self {
        EnvConfig {
            params,
            sim: SimConfig::default(),
            control_dt: 0.0,
            decision: Decision::Fixed,
            time_grid: TimeGrid::PerStep,
            max_episode_time: 0.0,
            reward_per: RewardPer::Decision,
            actions: ActionSpec::all(&params),
            reward: RewardWeights { forward: 0.0, ctrl_cost: 0.0, healthy: 0.0 },
            reset_noise_scale: 0.0,
            task,
        }
    }

    /// A fingerprint of the configuration (FNV-1a of its exact debug form: every setting and
    /// model parameter bit for bit), carried by saved env states.
    pub fn fingerprint(&self) -> u64 {
        let text = format!("{self:?}");
        text.bytes()
            .fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
    }

    /// Length of the observation vector.
    pub fn obs_dim(&self) -> usize {
        BASE_OBS + self.task.observations().len()
    }

    /// The name of every observation component.
    pub fn observation_names(&self) -> Vec<String> {
        let mut n: Vec<String> =
            ["height", "pitch", "x_velocity", "z_velocity", "pitch_rate", "sin_phase", "cos_phase"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        n.extend(hexrun_core::Leg::ALL.iter().map(|l| format!("contact_{}", l.name())));
        n.extend(action::FEEDFORWARD_NAMES.iter().map(|s| format!("ff_{s}")));
        n.extend(self.task.observations().into_iter().map(|o| o.0));
        n
    }

    /// The observation bounds (low, high); observations are clipped to them.
    pub fn obs_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let mut lo = vec![0.0, -PI, -V_MAX, -V_MAX, -V_MAX, -1.0, -1.0];
        let mut hi = vec![H_MAX, PI, V_MAX, V_MAX, V_MAX, 1.0, 1.0];
        lo.extend([0.0; NUM_LEGS]);
        hi.extend([1.0; NUM_LEGS]);
        lo.extend([-1.0; NUM_FEEDFORWARD]);
        hi.extend([1.0; NUM_FEEDFORWARD]);
        for (_, l, h) in self.task.observations() {
            lo.push(l);
            hi.push(h);
        }
        (lo, hi)
    }

    /// The nominal duration of a step: `control_dt`, a half stride 1/(2 f) of the nominal gait,
    /// or (touchdown mode: a touchdown and an apex per half stride) a quarter stride 1/(4 f).
    pub fn dt(&self) -> f64 {
        match self.decision {
            Decision::Fixed => self.control_dt,
            Decision::HalfStride => 0.5 / self.params.frequency,
            Decision::Touchdown => 0.25 / self.params.frequency,
        }
    }

    /// The longest step: `control_dt`, or in an event mode [`MAX_DECISION_PERIODS`] nominal
    /// periods (with the control_dt grid: to the first tick after it).
    pub fn max_step_time(&self) -> f64 {
        match self.decision {
            Decision::Fixed => self.control_dt,
            Decision::HalfStride | Decision::Touchdown => {
                let bound = MAX_DECISION_PERIODS / self.params.frequency;
                match self.time_grid {
                    TimeGrid::PerStep => bound,
                    TimeGrid::ControlDt => bound + self.control_dt,
                }
            }
        }
    }
}

/// Observation components before the task's extras.
pub const BASE_OBS: usize = 7 + NUM_LEGS + NUM_FEEDFORWARD;
/// Observation bound on the height above ground.
const H_MAX: f64 = 10.0;
