//! One environment: the hexapod under feedforward control, its observation, reward and
//! termination, and the task (flat ground, rough ground with pushes, or a target speed).
//!
//! The batch in [`crate::vec_env`] steps many of these; a single env and the batch run exactly this
//! code, so equal seeds give bit-identical rollouts.

use crate::action::{self, ActionError, ActionSpec, FeedforwardVec, NUM_FEEDFORWARD};
use crate::orbit;
use crate::rng::SplitMix64;
use hexrun_core::model::idx;
use hexrun_core::{
    BodyState, Contact, Event, Failure, Impulse, Leg, ModelParams, ParamError, SimConfig, SimState,
    Simulator, Terrain, NUM_LEGS,
};
use std::f64::consts::{PI, TAU};
use std::fmt;
use std::sync::Arc;

/// When the agent decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// Every `control_dt` of simulated time.
    Fixed,
    /// Once per half stride: each step runs to the next apex (ż crossing zero from above), or for
    /// at most one stride period 1/f if no apex comes.
    HalfStride,
}

/// Reward weights (MuJoCo-v5 style: every weight is a constructor argument of the env).
///
/// `reward = forward · ẋ + tracking · exp(−((ẋ − v*)/σ)²) − ctrl_cost · P⁺ + healthy`, with ẋ the
/// mean forward speed over the step, v* the target speed (speed task only; the tracking term is 0
/// otherwise) and P⁺ the mean positive actuator power over the step (the COT integrand, eq. 9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardWeights {
    /// Weight of the forward speed. Default 1.
    pub forward: f64,
    /// Weight of the speed-tracking term (speed task). Default 1.
    pub tracking: f64,
    /// σ of the speed-tracking term (÷ sqrt(g h0)). Default 0.25.
    pub tracking_sigma: f64,
    /// Weight of the mean positive actuator power. Default 0.5.
    pub ctrl_cost: f64,
    /// Reward per step while healthy (not fallen). Default 1.
    pub healthy: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights { forward: 1.0, tracking: 1.0, tracking_sigma: 0.25, ctrl_cost: 0.5, healthy: 1.0 }
    }
}

/// Rough ground: random step-ups and step-downs ahead of the body and random force impulses.
#[derive(Clone, Debug, PartialEq)]
pub struct TerrainTask {
    /// Largest height change at one step edge (÷ h0). Default 0.25 (the paper's Fig. 9).
    pub max_step: f64,
    /// Range of the distance between edges (÷ h0). Default (1.0, 3.0).
    pub gap: (f64, f64),
    /// Flat ground ahead of the start position (÷ h0). Default 2.0.
    pub flat_start: f64,
    /// Largest |ground level| (÷ h0); a step that would leave it goes the other way. Default 0.75.
    pub max_level: f64,
    /// Largest impulse force (÷ m g); magnitudes are uniform in [0, this), directions uniform.
    /// Default 1.0. Zero turns the impulses off.
    pub impulse_force: f64,
    /// Duration of an impulse. Default 0.1.
    pub impulse_duration: f64,
    /// Range of the time between impulses. Default (2.0, 6.0).
    pub impulse_interval: (f64, f64),
    /// Horizontal offsets ahead of the COM where the observation samples the ground (÷ h0).
    /// Default 0.2, 0.4, …, 2.0.
    pub scan: Vec<f64>,
}

impl Default for TerrainTask {
    fn default() -> Self {
        TerrainTask {
            max_step: 0.25,
            gap: (1.0, 3.0),
            flat_start: 2.0,
            max_level: 0.75,
            impulse_force: 1.0,
            impulse_duration: 0.1,
            impulse_interval: (2.0, 6.0),
            scan: (1..=10).map(|k| 0.2 * k as f64).collect(),
        }
    }
}

/// A target speed drawn per episode, in the observation, tracked by the reward.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedTask {
    /// Range of the target speed v* (÷ sqrt(g h0)). Default (0.6, 1.2).
    pub target_range: (f64, f64),
}

impl Default for SpeedTask {
    fn default() -> Self {
        SpeedTask { target_range: (0.6, 1.2) }
    }
}

/// The task on top of the running model.
#[derive(Clone, Debug, PartialEq)]
pub enum Task {
    /// Flat ground, run forward efficiently (HexRun-v0).
    Flat,
    /// Rough ground with pushes (HexRunTerrain-v0).
    Terrain(TerrainTask),
    /// Track a target speed (HexRunSpeed-v0).
    Speed(SpeedTask),
}

/// Everything that defines an environment.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvConfig {
    /// The model; its feedforward pattern is the nominal gait (the zero action).
    pub params: ModelParams,
    /// Integration settings and fall detection (the unhealthy state). Default RK4 step h = 0.05.
    pub sim: SimConfig,
    /// Simulated time per step in [`Decision::Fixed`] mode. Default 0.05 (one RK4 step).
    pub control_dt: f64,
    /// When the agent decides.
    pub decision: Decision,
    /// Which feedforward parameters the action sets, and their ranges.
    pub actions: ActionSpec,
    /// Reward weights.
    pub reward: RewardWeights,
    /// Half width of the uniform noise added at reset to z, θ_b, ẋ, ż and θ̇_b. Default 0.01.
    pub reset_noise_scale: f64,
    /// The task.
    pub task: Task,
}

impl EnvConfig {
    /// Defaults around `params` (all eight actions, flat ground).
    pub fn new(params: ModelParams, task: Task) -> Self {
        EnvConfig {
            params,
            // Twice the research step: SPEC §9's fixed points within 2e-6 instead of 1.3e-7
            // (`cargo bench -p hexrun-core --bench throughput`); one RK4 step per control_dt.
            sim: SimConfig { h: 0.05, ..SimConfig::default() },
            control_dt: 0.05,
            decision: Decision::Fixed,
            actions: ActionSpec::all(&params),
            reward: RewardWeights::default(),
            reset_noise_scale: 0.01,
            task,
        }
    }

    /// Rejects invalid settings, naming them.
    pub fn validate(&self) -> Result<(), EnvError> {
        self.params.validate()?;
        let bad = |what: &str, v: f64, allowed: &str| {
            Err(EnvError::Config(format!("{what} = {v}: allowed {allowed}")))
        };
        if !(self.control_dt > 0.0 && self.control_dt <= 10.0) {
            return bad("control_dt", self.control_dt, "(0, 10]");
        }
        if !(self.reset_noise_scale >= 0.0 && self.reset_noise_scale <= 0.5) {
            return bad("reset_noise_scale", self.reset_noise_scale, "[0, 0.5]");
        }
        let r = &self.reward;
        for (name, v) in [
            ("forward_reward_weight", r.forward),
            ("tracking_reward_weight", r.tracking),
            ("ctrl_cost_weight", r.ctrl_cost),
            ("healthy_reward", r.healthy),
        ] {
            if !v.is_finite() {
                return bad(name, v, "finite");
            }
        }
        if !(r.tracking_sigma > 0.0 && r.tracking_sigma.is_finite()) {
            return bad("tracking_sigma", r.tracking_sigma, "(0, inf)");
        }
        if self.actions.nominal != action::to_vec(&self.params.feedforward()) {
            return Err(EnvError::Config(
                "the action nominal must be the feedforward pattern of params".into(),
            ));
        }
        self.actions.validate()?;
        match &self.task {
            Task::Flat => {}
            Task::Speed(s) => {
                let (lo, hi) = s.target_range;
                if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi && hi <= V_MAX) {
                    return bad("target_speed_range low", lo, "0 <= low <= high <= 50");
                }
            }
            Task::Terrain(t) => {
                if !(t.max_step >= 0.0 && t.max_step <= 1.0) {
                    return bad("max_step_height", t.max_step, "[0, 1]");
                }
                if !(t.gap.0 >= 0.1 && t.gap.1 >= t.gap.0 && t.gap.1 <= 100.0) {
                    return bad("step_gap low", t.gap.0, "0.1 <= low <= high <= 100");
                }
                if !(t.flat_start >= 0.0 && t.flat_start <= 100.0) {
                    return bad("flat_start", t.flat_start, "[0, 100]");
                }
                if !(t.max_level >= t.max_step && t.max_level <= 10.0) {
                    return bad("max_level", t.max_level, "[max_step_height, 10]");
                }
                if !(t.impulse_force >= 0.0 && t.impulse_force <= 10.0) {
                    return bad("impulse_force", t.impulse_force, "[0, 10]");
                }
                if !(t.impulse_duration > 0.0 && t.impulse_duration <= 10.0) {
                    return bad("impulse_duration", t.impulse_duration, "(0, 10]");
                }
                let (lo, hi) = t.impulse_interval;
                if !(lo >= 0.1 && hi >= lo && hi <= 1e6) {
                    return bad("impulse_interval low", lo, "0.1 <= low <= high");
                }
                if t.scan.len() > 64 || t.scan.iter().any(|d| d.is_nan() || d.abs() > 20.0) {
                    return Err(EnvError::Config("terrain_scan: at most 64 offsets in [-20, 20]".into()));
                }
            }
        }
        Ok(())
    }

    /// Length of the observation vector.
    pub fn obs_dim(&self) -> usize {
        BASE_OBS
            + match &self.task {
                Task::Flat => 0,
                Task::Speed(_) => 1,
                Task::Terrain(t) => t.scan.len(),
            }
    }

    /// The name of every observation component.
    pub fn observation_names(&self) -> Vec<String> {
        let mut n: Vec<String> =
            ["height", "pitch", "x_velocity", "z_velocity", "pitch_rate", "sin_phase", "cos_phase"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        n.extend(Leg::ALL.iter().map(|l| format!("contact_{}", l.name())));
        n.extend(action::FEEDFORWARD_NAMES.iter().map(|s| format!("ff_{s}")));
        match &self.task {
            Task::Flat => {}
            Task::Speed(_) => n.push("target_speed".into()),
            Task::Terrain(t) => n.extend(t.scan.iter().map(|d| format!("terrain_{d:.2}"))),
        }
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
        match &self.task {
            Task::Flat => {}
            // The target's bounds are those of any speed, not of this config's draw: a fixed target
            // (low = high) is a valid task, but not a valid Box.
            Task::Speed(_) => {
                lo.push(0.0);
                hi.push(V_MAX);
            }
            Task::Terrain(t) => {
                let m = 2.0 * t.max_level;
                lo.extend(t.scan.iter().map(|_| -m));
                hi.extend(t.scan.iter().map(|_| m));
            }
        }
        (lo, hi)
    }

    /// The nominal duration of a step: `control_dt`, or a half stride 1/(2 f) of the nominal gait.
    pub fn dt(&self) -> f64 {
        match self.decision {
            Decision::Fixed => self.control_dt,
            Decision::HalfStride => 0.5 / self.params.frequency,
        }
    }
}

/// Observation components before the task's extras.
pub const BASE_OBS: usize = 7 + NUM_LEGS + NUM_FEEDFORWARD;
/// Observation bound on velocities.
const V_MAX: f64 = 50.0;
/// Observation bound on the height above ground.
const H_MAX: f64 = 10.0;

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

/// The scalar info fields of a batch row, in this order (see [`StepInfo::write_row`]).
pub const INFO_FIELDS: [&str; 14] = [
    "reward_forward",
    "reward_tracking",
    "reward_ctrl",
    "reward_healthy",
    "x_position",
    "x_velocity",
    "actuator_power",
    "cost_of_transport",
    "duration",
    "time",
    "target_speed",
    "slip",
    "num_events",
    "failure_code",
];

impl StepInfo {
    /// Writes the fields of [`INFO_FIELDS`] into `out` (booleans as 0/1, the failure as
    /// [`failure_code`]).
    pub fn write_row(&self, out: &mut [f64]) {
        out[..INFO_FIELDS.len()].copy_from_slice(&[
            self.reward_forward,
            self.reward_tracking,
            self.reward_ctrl,
            self.reward_healthy,
            self.x_position,
            self.x_velocity,
            self.actuator_power,
            self.cost_of_transport,
            self.duration,
            self.time,
            self.target_speed,
            f64::from(u8::from(self.slip)),
            self.num_events as f64,
            f64::from(failure_code(self.failure)),
        ]);
    }
}

/// A failure as a small integer: 0 none, 1 height out of bounds, 2 pitch out of bounds,
/// 3 non-finite state, 4 event storm, 5 time out of range, 10 + leg index for a hip below ground.
pub fn failure_code(f: Option<Failure>) -> u8 {
    match f {
        None => 0,
        Some(Failure::HeightOutOfBounds) => 1,
        Some(Failure::PitchOutOfBounds) => 2,
        Some(Failure::NonFinite) => 3,
        Some(Failure::EventStorm) => 4,
        Some(Failure::TimeOutOfRange) => 5,
        Some(Failure::HipBelowGround(leg)) => 10 + leg.index() as u8,
    }
}

/// The inverse of [`failure_code`].
pub fn failure_from_code(c: u8) -> Option<Failure> {
    match c {
        1 => Some(Failure::HeightOutOfBounds),
        2 => Some(Failure::PitchOutOfBounds),
        3 => Some(Failure::NonFinite),
        4 => Some(Failure::EventStorm),
        5 => Some(Failure::TimeOutOfRange),
        10..=15 => Some(Failure::HipBelowGround(Leg::from_index(usize::from(c - 10)))),
        _ => None,
    }
}

/// The generated ground of the terrain task: steps, extended ahead of the body as it runs.
#[derive(Clone, Debug, Default, PartialEq)]
struct GroundGen {
    edges: Vec<f64>,
    heights: Vec<f64>,
    /// Position of the next edge to generate.
    next_edge: f64,
    level: f64,
}

/// Ground is generated this far ahead of the body (÷ h0), in chunks of this length.
const GROUND_AHEAD: f64 = 25.0;
const GROUND_CHUNK: f64 = 25.0;

/// The saved state of an environment (see [`HexEnv::get_state`]).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvState {
    sim: SimState,
    rng: SplitMix64,
    ff: FeedforwardVec,
    x_start: f64,
    work_start: f64,
    target_speed: f64,
    ground: GroundGen,
    impulse: Option<Impulse>,
    last: StepInfo,
}

/// One environment.
#[derive(Clone, Debug)]
pub struct HexEnv {
    cfg: Arc<EnvConfig>,
    low: Arc<[f64]>,
    high: Arc<[f64]>,
    start: Arc<SimState>,
    periodic_start: bool,
    sim: Simulator,
    rng: SplitMix64,
    ff: FeedforwardVec,
    x_start: f64,
    work_start: f64,
    target_speed: f64,
    ground: GroundGen,
    impulse: Option<Impulse>,
    last: StepInfo,
    events: Vec<Event>,
}

impl HexEnv {
    /// A new environment (seeded with 0; call [`HexEnv::reset`] before stepping).
    pub fn new(cfg: EnvConfig) -> Result<Self, EnvError> {
        Self::shared(Arc::new(cfg))
    }

    /// A new environment sharing a configuration (the batch does this).
    pub fn shared(cfg: Arc<EnvConfig>) -> Result<Self, EnvError> {
        cfg.validate()?;
        let (lo, hi) = cfg.obs_bounds();
        let start = orbit::start_state(&cfg.params, &cfg.sim);
        let sim = Simulator::with_config(cfg.params, Terrain::Flat, cfg.sim)?;
        let mut env = HexEnv {
            low: lo.into(),
            high: hi.into(),
            start: Arc::new(start.state),
            periodic_start: start.periodic,
            sim,
            rng: SplitMix64::new(0),
            ff: cfg.actions.nominal,
            x_start: 0.0,
            work_start: 0.0,
            target_speed: 0.0,
            ground: GroundGen::default(),
            impulse: None,
            last: StepInfo::default(),
            events: Vec::with_capacity(64),
            cfg,
        };
        env.reset(Some(0), None)?;
        Ok(env)
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }
    /// A copy with its own configuration allocation. Members of a batch step on different cores;
    /// sharing one `Arc` would make every step bounce its reference count between the cores.
    pub(crate) fn with_own_config(&self) -> Self {
        HexEnv { cfg: Arc::new((*self.cfg).clone()), ..self.clone() }
    }
    /// The shared configuration.
    pub fn config_arc(&self) -> &Arc<EnvConfig> {
        &self.cfg
    }
    /// The engine (read-only: for read-outs such as forces, feet and events).
    pub fn sim(&self) -> &Simulator {
        &self.sim
    }
    /// Whether the start state is the apex of a periodic orbit of the parameters.
    pub fn periodic_start(&self) -> bool {
        self.periodic_start
    }
    /// The start state (before noise).
    pub fn start_state(&self) -> &SimState {
        &self.start
    }
    /// The info of the last step or reset.
    pub fn last_info(&self) -> &StepInfo {
        &self.last
    }
    /// The engine events of the last step, in time order.
    pub fn events(&self) -> &[Event] {
        &self.events
    }
    /// The feedforward vector in force.
    pub fn feedforward(&self) -> &FeedforwardVec {
        &self.ff
    }
    /// Whether the episode has ended by a fall.
    pub fn terminated(&self) -> bool {
        self.sim.failure().is_some()
    }
    /// Length of the observation.
    pub fn obs_dim(&self) -> usize {
        self.low.len()
    }
    /// Number of action components.
    pub fn act_dim(&self) -> usize {
        self.cfg.actions.len()
    }
    /// The observation bounds.
    pub fn obs_bounds(&self) -> (&[f64], &[f64]) {
        (&self.low, &self.high)
    }

    fn positive_work(&self) -> f64 {
        let y = &self.sim.state().y;
        (0..NUM_LEGS).map(|i| y[idx::W_LEG_POS + i] + y[idx::W_HIP_POS + i]).sum()
    }

    /// Starts an episode. `seed` restarts the random stream (else it continues); `init` sets an
    /// exact body state and phase (no noise; legs whose rest foot is below ground start in
    /// stance), else the start is the orbit's apex plus uniform noise of `reset_noise_scale` on
    /// z, θ_b, ẋ, ż and θ̇_b. The task draws (target speed, ground, impulses) come first.
    pub fn reset(&mut self, seed: Option<u64>, init: Option<(BodyState, f64)>) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = SplitMix64::new(s);
        }
        let cfg = Arc::clone(&self.cfg);
        self.sim.clear_impulses();
        self.impulse = None;
        self.target_speed = 0.0;
        let x0 = init.map_or(self.start.y[idx::X], |(b, _)| b.x);
        match &cfg.task {
            Task::Flat => {}
            Task::Speed(s) => self.target_speed = self.rng.range(s.target_range.0, s.target_range.1),
            Task::Terrain(t) => {
                self.ground = GroundGen { next_edge: x0 + t.flat_start, ..GroundGen::default() };
                self.extend_ground(t, x0 + GROUND_AHEAD)?;
                if t.impulse_force > 0.0 {
                    self.schedule_impulse(t, 0.0)?;
                }
            }
        }
        self.ff = cfg.actions.nominal;
        match init {
            Some((body, phase)) => {
                let vals = [body.x, body.z, body.th, body.xd, body.zd, body.thd, phase];
                if vals.iter().any(|v| !v.is_finite()) {
                    return Err(EnvError::State(format!("the initial state must be finite, got {vals:?}")));
                }
                self.sim.set_feedforward(action::from_vec(&self.ff))?;
                self.sim.reset(body, phase);
            }
            None => {
                let mut s = (*self.start).clone();
                let n = cfg.reset_noise_scale;
                for k in [idx::Z, idx::TH, idx::XD, idx::ZD, idx::THD] {
                    s.y[k] += self.rng.range(-n, n);
                }
                self.sim.restore(&s);
            }
        }
        if let Some(f) = self.sim.failure() {
            return Err(EnvError::State(format!("the initial state has already fallen ({})", f.reason())));
        }
        self.events.clear();
        let b = self.sim.body();
        self.x_start = b.x;
        self.work_start = self.positive_work();
        self.last = StepInfo {
            x_position: b.x,
            x_velocity: b.xd,
            cost_of_transport: f64::INFINITY,
            time: self.sim.time(),
            target_speed: self.target_speed,
            ..StepInfo::default()
        };
        Ok(())
    }

    fn extend_ground(&mut self, t: &TerrainTask, to: f64) -> Result<(), EnvError> {
        let g = &mut self.ground;
        if g.next_edge >= to {
            return Ok(());
        }
        while g.next_edge < to {
            let mut dh = self.rng.range(-t.max_step, t.max_step);
            if (g.level + dh).abs() > t.max_level {
                dh = -dh;
            }
            g.level += dh;
            g.edges.push(g.next_edge);
            g.heights.push(g.level);
            g.next_edge += self.rng.range(t.gap.0, t.gap.1);
        }
        let terrain = Terrain::Steps { edges: g.edges.clone(), heights: g.heights.clone() };
        self.sim.set_terrain(terrain)?;
        Ok(())
    }

    /// Replaces the pending impulse by the next one, starting `interval` after `after`.
    fn schedule_impulse(&mut self, t: &TerrainTask, after: f64) -> Result<(), EnvError> {
        let start = after + self.rng.range(t.impulse_interval.0, t.impulse_interval.1);
        let magnitude = self.rng.range(0.0, t.impulse_force);
        let direction = self.rng.range(0.0, TAU);
        let imp = Impulse { magnitude, direction, start, duration: t.impulse_duration };
        self.sim.clear_impulses();
        self.sim.add_impulse(imp)?;
        self.impulse = Some(imp);
        Ok(())
    }

    /// Applies an action and advances one decision interval. Errors on a wrong length, a
    /// non-finite component, or a call after the episode terminated.
    pub fn step<A: Copy + Into<f64>>(&mut self, action: &[A]) -> Result<&StepInfo, EnvError> {
        if let Some(f) = self.sim.failure() {
            return Err(EnvError::State(format!(
                "step() called after the episode terminated ({}); call reset()",
                f.reason()
            )));
        }
        let cfg = Arc::clone(&self.cfg);
        let ff = cfg.actions.apply(action)?;
        if ff != self.ff {
            self.sim.set_feedforward(action::from_vec(&ff))?;
            self.ff = ff;
        }
        let b0 = self.sim.body();
        let t0 = self.sim.time();
        let w0 = self.positive_work();
        if let Task::Terrain(t) = &cfg.task {
            if b0.x + GROUND_AHEAD > self.ground.next_edge {
                self.extend_ground(t, b0.x + GROUND_AHEAD + GROUND_CHUNK)?;
            }
            if let Some(imp) = self.impulse {
                if t0 >= imp.start + imp.duration {
                    self.schedule_impulse(t, imp.start + imp.duration)?;
                }
            }
        }
        match cfg.decision {
            Decision::Fixed => {
                self.sim.step(cfg.control_dt);
                self.events.clear();
                self.events.extend_from_slice(self.sim.events());
            }
            Decision::HalfStride => {
                // To the next apex at least a quarter of a half stride away (a reset with noise on
                // ż can put an apex just ahead), within one stride period.
                let period = 1.0 / ff[0];
                self.events.clear();
                loop {
                    let reached = self.sim.run_to_apex(t0 + period);
                    self.events.extend_from_slice(self.sim.events());
                    if !reached || self.sim.failure().is_some() || self.sim.time() - t0 >= 0.125 * period {
                        break;
                    }
                }
            }
        }
        let b1 = self.sim.body();
        let t1 = self.sim.time();
        let w1 = self.positive_work();
        let duration = t1 - t0;
        let (v, power) =
            if duration > 0.0 { ((b1.x - b0.x) / duration, (w1 - w0) / duration) } else { (0.0, 0.0) };
        let failure = self.sim.failure();
        let w = &cfg.reward;
        let reward_forward = w.forward * v;
        let reward_tracking = match cfg.task {
            Task::Speed(_) => {
                let e = (v - self.target_speed) / w.tracking_sigma;
                w.tracking * (-e * e).exp()
            }
            _ => 0.0,
        };
        let reward_ctrl = -w.ctrl_cost * power;
        let reward_healthy = if failure.is_none() { w.healthy } else { 0.0 };
        let distance = b1.x - self.x_start;
        let events = &self.events;
        let slip = events.iter().any(|e| e.kind == hexrun_core::EventKind::SlipStart)
            || self.sim.contacts().iter().any(|c| matches!(c, Contact::Slip { .. }));
        let sanitize = |v: f64| if v.is_finite() { v } else { 0.0 };
        self.last = StepInfo {
            reward: sanitize(reward_forward + reward_tracking + reward_ctrl + reward_healthy),
            reward_forward: sanitize(reward_forward),
            reward_tracking: sanitize(reward_tracking),
            reward_ctrl: sanitize(reward_ctrl),
            reward_healthy,
            x_position: b1.x,
            x_velocity: v,
            actuator_power: power,
            cost_of_transport: if distance > 0.0 { (w1 - self.work_start) / distance } else { f64::INFINITY },
            duration,
            time: t1,
            target_speed: self.target_speed,
            slip,
            terminated: failure.is_some(),
            failure,
            num_events: events.len(),
        };
        Ok(&self.last)
    }

    /// Writes the observation into `out` (length [`HexEnv::obs_dim`]): clipped to the bounds,
    /// non-finite values (a diverged state) replaced by 0.
    pub fn write_obs(&self, out: &mut [f64]) {
        let y = &self.sim.state().y;
        let terrain = self.sim.terrain();
        let x = y[idx::X];
        let zg = terrain.height(x);
        let (sp, cp) = y[idx::PHI].sin_cos();
        out[0] = y[idx::Z] - zg;
        out[1] = y[idx::TH];
        out[2] = y[idx::XD];
        out[3] = y[idx::ZD];
        out[4] = y[idx::THD];
        out[5] = sp;
        out[6] = cp;
        for (o, c) in out[7..7 + NUM_LEGS].iter_mut().zip(self.sim.contacts()) {
            *o = f64::from(u8::from(c.in_stance()));
        }
        self.cfg.actions.normalise(&self.ff, &mut out[7 + NUM_LEGS..BASE_OBS]);
        match &self.cfg.task {
            Task::Flat => {}
            Task::Speed(_) => out[BASE_OBS] = self.target_speed,
            Task::Terrain(t) => {
                for (o, d) in out[BASE_OBS..].iter_mut().zip(&t.scan) {
                    *o = terrain.height(x + d) - zg;
                }
            }
        }
        for ((o, lo), hi) in out.iter_mut().zip(self.low.iter()).zip(self.high.iter()) {
            *o = if o.is_finite() { o.clamp(*lo, *hi) } else { 0.0 };
        }
    }

    /// The target speed of the episode (speed task; else 0).
    pub fn target_speed(&self) -> f64 {
        self.target_speed
    }

    /// Saves everything that evolves (engine state, random stream, episode accumulators,
    /// generated ground, pending impulse).
    pub fn get_state(&self) -> EnvState {
        EnvState {
            sim: self.sim.snapshot(),
            rng: self.rng,
            ff: self.ff,
            x_start: self.x_start,
            work_start: self.work_start,
            target_speed: self.target_speed,
            ground: self.ground.clone(),
            impulse: self.impulse,
            last: self.last,
        }
    }

    /// Restores a state saved by [`HexEnv::get_state`] of an env with the same configuration.
    pub fn set_state(&mut self, s: &EnvState) -> Result<(), EnvError> {
        if let Task::Terrain(_) = self.cfg.task {
            let g = &s.ground;
            self.sim.set_terrain(Terrain::Steps { edges: g.edges.clone(), heights: g.heights.clone() })?;
        } else {
            self.sim.set_terrain(Terrain::Flat)?;
        }
        self.sim.clear_impulses();
        if let Some(imp) = s.impulse {
            self.sim.add_impulse(imp)?;
        }
        s.sim.feedforward.validate()?;
        self.sim.restore(&s.sim);
        self.rng = s.rng;
        self.ff = s.ff;
        self.x_start = s.x_start;
        self.work_start = s.work_start;
        self.target_speed = s.target_speed;
        self.ground = s.ground.clone();
        self.impulse = s.impulse;
        self.last = s.last;
        Ok(())
    }
}

// ---- Serialisation of EnvState (for pickling) ---------------------------------------------

const STATE_MAGIC: &[u8; 8] = b"HEXENV01";

struct Writer(Vec<u8>);
impl Writer {
    fn f(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn b(&mut self, v: u8) {
        self.0.push(v);
    }
}

struct Reader<'a>(&'a [u8]);
impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], EnvError> {
        if self.0.len() < n {
            return Err(EnvError::State("truncated env state".into()));
        }
        let (a, b) = self.0.split_at(n);
        self.0 = b;
        Ok(a)
    }
    fn f(&mut self) -> Result<f64, EnvError> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn u(&mut self) -> Result<u64, EnvError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn b(&mut self) -> Result<u8, EnvError> {
        Ok(self.take(1)?[0])
    }
}

fn contact_code(c: Contact) -> u8 {
    match c {
        Contact::Swing => 0,
        Contact::Stick => 1,
        Contact::Slip { dir } if dir > 0 => 2,
        Contact::Slip { .. } => 3,
    }
}

fn contact_from_code(c: u8) -> Result<Contact, EnvError> {
    match c {
        0 => Ok(Contact::Swing),
        1 => Ok(Contact::Stick),
        2 => Ok(Contact::Slip { dir: 1 }),
        3 => Ok(Contact::Slip { dir: -1 }),
        _ => Err(EnvError::State("bad contact code in env state".into())),
    }
}

/// Serialises an engine state (little-endian, versioned by the env state's header).
pub fn write_sim_state(s: &SimState, out: &mut Vec<u8>) {
    let mut w = Writer(std::mem::take(out));
    w.f(s.t);
    s.y.iter().for_each(|&v| w.f(v));
    s.contact.iter().for_each(|&c| w.b(contact_code(c)));
    s.foot_z.iter().for_each(|&v| w.f(v));
    action::to_vec(&s.feedforward).iter().for_each(|&v| w.f(v));
    w.f(s.liftoff_loss);
    w.f(s.foot_ke_loss);
    w.b(u8::from(s.slipped));
    w.b(failure_code(s.failure));
    *out = w.0;
}

fn read_sim_state(r: &mut Reader<'_>) -> Result<SimState, EnvError> {
    let t = r.f()?;
    let mut y = hexrun_core::model::StateVec::zeros();
    for v in y.iter_mut() {
        *v = r.f()?;
    }
    let mut contact = [Contact::Swing; NUM_LEGS];
    for c in contact.iter_mut() {
        *c = contact_from_code(r.b()?)?;
    }
    let mut foot_z = [0.0; NUM_LEGS];
    for v in foot_z.iter_mut() {
        *v = r.f()?;
    }
    let mut ff = [0.0; NUM_FEEDFORWARD];
    for v in ff.iter_mut() {
        *v = r.f()?;
    }
    Ok(SimState {
        t,
        y,
        contact,
        foot_z,
        feedforward: action::from_vec(&ff),
        liftoff_loss: r.f()?,
        foot_ke_loss: r.f()?,
        slipped: r.b()? != 0,
        failure: failure_from_code(r.b()?),
    })
}

/// Reads an engine state written by [`write_sim_state`].
pub fn parse_sim_state(bytes: &[u8]) -> Result<SimState, EnvError> {
    let mut r = Reader(bytes);
    let s = read_sim_state(&mut r)?;
    if !r.0.is_empty() {
        return Err(EnvError::State("trailing bytes after the simulator state".into()));
    }
    Ok(s)
}

impl EnvState {
    /// The engine state inside.
    pub fn sim_state(&self) -> &SimState {
        &self.sim
    }

    /// Serialises the state (little-endian, versioned).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = STATE_MAGIC.to_vec();
        write_sim_state(&self.sim, &mut out);
        let mut w = Writer(out);
        w.u(self.rng.state());
        self.ff.iter().for_each(|&v| w.f(v));
        w.f(self.x_start);
        w.f(self.work_start);
        w.f(self.target_speed);
        let g = &self.ground;
        w.u(g.edges.len() as u64);
        g.edges.iter().chain(&g.heights).for_each(|&v| w.f(v));
        w.f(g.next_edge);
        w.f(g.level);
        match self.impulse {
            None => w.b(0),
            Some(i) => {
                w.b(1);
                [i.magnitude, i.direction, i.start, i.duration].iter().for_each(|&v| w.f(v));
            }
        }
        let l = &self.last;
        let mut row = [0.0; INFO_FIELDS.len()];
        l.write_row(&mut row);
        row.iter().for_each(|&v| w.f(v));
        w.f(l.reward);
        w.b(u8::from(l.terminated));
        w.0
    }

    /// Reads a state written by [`EnvState::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, EnvError> {
        let mut r = Reader(bytes);
        if r.take(8)? != STATE_MAGIC {
            return Err(EnvError::State("not a hexrun env state (bad header)".into()));
        }
        let sim = read_sim_state(&mut r)?;
        let rng = SplitMix64::new(r.u()?);
        let mut ff = [0.0; NUM_FEEDFORWARD];
        for v in ff.iter_mut() {
            *v = r.f()?;
        }
        let x_start = r.f()?;
        let work_start = r.f()?;
        let target_speed = r.f()?;
        let n = r.u()? as usize;
        if n > bytes.len() / 16 {
            return Err(EnvError::State("bad ground length in env state".into()));
        }
        let mut edges = Vec::with_capacity(n);
        for _ in 0..n {
            edges.push(r.f()?);
        }
        let mut heights = Vec::with_capacity(n);
        for _ in 0..n {
            heights.push(r.f()?);
        }
        let ground = GroundGen { edges, heights, next_edge: r.f()?, level: r.f()? };
        let impulse = match r.b()? {
            0 => None,
            _ => Some(Impulse { magnitude: r.f()?, direction: r.f()?, start: r.f()?, duration: r.f()? }),
        };
        let mut row = [0.0; INFO_FIELDS.len()];
        for v in row.iter_mut() {
            *v = r.f()?;
        }
        let reward = r.f()?;
        let terminated = r.b()? != 0;
        if !r.0.is_empty() {
            return Err(EnvError::State("trailing bytes in env state".into()));
        }
        let last = StepInfo {
            reward,
            reward_forward: row[0],
            reward_tracking: row[1],
            reward_ctrl: row[2],
            reward_healthy: row[3],
            x_position: row[4],
            x_velocity: row[5],
            actuator_power: row[6],
            cost_of_transport: row[7],
            duration: row[8],
            time: row[9],
            target_speed: row[10],
            slip: row[11] != 0.0,
            num_events: row[12] as usize,
            failure: failure_from_code(row[13] as u8),
            terminated,
        };
        Ok(EnvState { sim, rng, ff, x_start, work_start, target_speed, ground, impulse, last })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::orbit::paper_params;

    fn env(task: Task) -> HexEnv {
        HexEnv::new(EnvConfig::new(paper_params(), task)).unwrap()
    }

    #[test]
    fn zero_action_is_the_open_loop_gait() {
        let mut e = env(Task::Flat);
        let mut cfg = EnvConfig::new(paper_params(), Task::Flat);
        cfg.reset_noise_scale = 0.0;
        let mut e0 = HexEnv::new(cfg).unwrap();
        e0.reset(Some(3), None).unwrap();
        let mut sim = Simulator::with_config(paper_params(), Terrain::Flat, e0.config().sim).unwrap();
        sim.restore(e0.start_state());
        for _ in 0..400 {
            let info = *e0.step(&[0.0f32; 8]).unwrap();
            sim.step(0.05);
            assert_eq!(e0.sim().state(), sim.state());
            assert!(!info.terminated);
        }
        // The paper's gait runs at about 0.93 on average.
        let v = e0.last_info().x_position / e0.last_info().time;
        assert!((v - 0.9).abs() < 0.05, "{v}");
        assert!(e.step(&[0.0f64; 3]).is_err());
        assert!(e.step(&[f64::INFINITY, 0., 0., 0., 0., 0., 0., 0.]).is_err());
    }

    #[test]
    fn same_seed_same_rollout_and_state_round_trip() {
        for task in [Task::Flat, Task::Terrain(TerrainTask::default()), Task::Speed(SpeedTask::default())] {
            let mut a = env(task.clone());
            let mut b = env(task.clone());
            a.reset(Some(42), None).unwrap();
            b.reset(Some(42), None).unwrap();
            let mut oa = vec![0.0; a.obs_dim()];
            let mut ob = vec![0.0; b.obs_dim()];
            let mut rng = SplitMix64::new(9);
            let mut saved = None;
            for k in 0..300 {
                let act: Vec<f64> = (0..8).map(|_| rng.range(-1.0, 1.0)).collect();
                if k == 150 {
                    saved = Some((a.get_state(), act.clone()));
                }
                let ia = *a.step(&act).unwrap();
                let ib = *b.step(&act).unwrap();
                a.write_obs(&mut oa);
                b.write_obs(&mut ob);
                assert_eq!(ia, ib);
                assert_eq!(oa, ob);
                if ia.terminated {
                    a.reset(None, None).unwrap();
                    b.reset(None, None).unwrap();
                }
            }
            let (s, act) = saved.unwrap();
            let bytes = s.to_bytes();
            let s2 = EnvState::from_bytes(&bytes).unwrap();
            assert_eq!(s, s2);
            b.set_state(&s2).unwrap();
            a.set_state(&s).unwrap();
            assert_eq!(*a.step(&act).unwrap(), *b.step(&act).unwrap());
        }
    }

    #[test]
    fn half_stride_decisions_end_at_apex() {
        let mut cfg = EnvConfig::new(paper_params(), Task::Flat);
        cfg.decision = Decision::HalfStride;
        let mut e = HexEnv::new(cfg).unwrap();
        for _ in 0..10 {
            let info = *e.step(&[0.0f64; 8]).unwrap();
            assert!((info.duration - 1.0).abs() < 0.05, "{}", info.duration);
            assert!(e.sim().body().zd <= 0.0 && e.sim().body().zd > -1e-6);
        }
    }

    #[test]
    fn terrain_task_generates_steps_and_scans() {
        let mut e = env(Task::Terrain(TerrainTask::default()));
        let mut o = vec![0.0; e.obs_dim()];
        let mut seen_step = false;
        for _ in 0..200 {
            if e.step(&[0.0f64; 8]).unwrap().terminated {
                break;
            }
            e.write_obs(&mut o);
            seen_step |= o[BASE_OBS..].iter().any(|v| v.abs() > 1e-9);
        }
        assert!(seen_step);
    }

    #[test]
    fn initial_state_and_errors() {
        let mut e = env(Task::Speed(SpeedTask::default()));
        let body = BodyState { z: 1.05, xd: 0.9, ..Default::default() };
        e.reset(Some(1), Some((body, 2.5))).unwrap();
        assert_eq!(e.sim().body(), body);
        let low = BodyState { z: 0.1, ..Default::default() };
        assert!(e.reset(None, Some((low, 0.0))).is_err());
        let mut cfg = EnvConfig::new(paper_params(), Task::Flat);
        cfg.control_dt = -1.0;
        assert!(matches!(HexEnv::new(cfg), Err(EnvError::Config(_))));
        let t = e.target_speed();
        assert!((0.6..1.2).contains(&t));
        let _ = PI;
    }
}
