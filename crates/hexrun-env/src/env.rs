//! One environment: the hexapod under feedforward control, its observation, reward and
//! termination; the task ([`crate::task`]) adds its observations, draws and reward term.
//!
//! The batch in [`crate::vec_env`] steps many of these; a single env and the batch run exactly this
//! code, so equal seeds give bit-identical rollouts.

use crate::action::{self, ActionError, ActionSpec, FeedforwardVec, NUM_FEEDFORWARD};
use crate::orbit;
use crate::rng::SplitMix64;
use crate::settings::{self, Value};
use crate::task::TaskState;
use crate::wire::{self, Fields};
use hexrun_core::model::idx;
use hexrun_core::terrain::TerrainHint;
use hexrun_core::{
    BodyState, Contact, Event, Failure, ModelParams, ParamError, SimConfig, SimState, Simulator, Terrain,
    NUM_LEGS,
};
use std::f64::consts::PI;
use std::fmt;
use std::sync::Arc;

pub use crate::task::{SpeedTask, Task, TaskKind, TerrainTask};
pub use crate::wire::{failure_code, failure_from_code, INFO_FIELDS};

/// When the agent decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// Every `control_dt` of simulated time.
    Fixed,
    /// Once per half stride: each step runs to the next apex (ż crossing zero from above), for
    /// at most one stride period 1/f and never longer than [`MAX_DECISION_PERIODS`] nominal
    /// periods (a pattern that stands still has no apex).
    HalfStride,
}

impl Decision {
    /// The setting's value.
    pub fn name(self) -> &'static str {
        match self {
            Decision::Fixed => "fixed",
            Decision::HalfStride => "half_stride",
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
    /// Every number zero: the tables' defaults are applied to this ([`settings::defaults`]).
    pub(crate) fn blank(params: ModelParams, task: Task) -> Self {
        EnvConfig {
            params,
            sim: SimConfig::default(),
            control_dt: 0.0,
            decision: Decision::Fixed,
            actions: ActionSpec::all(&params),
            reward: RewardWeights { forward: 0.0, ctrl_cost: 0.0, healthy: 0.0 },
            reset_noise_scale: 0.0,
            task,
        }
    }

    /// The defaults of the settings tables around `params` (all eight actions), with `task`.
    pub fn new(params: ModelParams, task: Task) -> Self {
        let mut c = settings::defaults(task.kind());
        c.params = params;
        c.actions = ActionSpec::all(&params);
        c.task = task;
        c
    }

    /// A configuration from settings by name (as the binding passes them): the task's defaults,
    /// then `values`; unknown names and values outside their range are errors naming them.
    pub fn from_settings(task: &str, values: &[(String, Value)]) -> Result<Self, EnvError> {
        let kind = TaskKind::from_name(task)?;
        let mut cfg = settings::defaults(kind);
        let mut found = Vec::with_capacity(values.len());
        for (k, v) in values {
            let s = settings::find(kind, k).ok_or_else(|| {
                let known: Vec<&str> = settings::all(kind).map(|s| s.name).collect();
                EnvError::Config(format!(
                    "unknown env setting {k:?} for task {task:?}; known: {}",
                    known.join(", ")
                ))
            })?;
            s.range.check(k, v).map_err(EnvError::Config)?;
            found.push((s, v));
        }
        // The model first: the action's nominal follows it.
        found.sort_by_key(|(s, _)| s.name != "params");
        for (s, v) in &found {
            (s.set)(&mut cfg, v);
        }
        let get = |n: &str| found.iter().find(|(s, _)| s.name == n).map(|(_, v)| *v);
        let names = match get("actions") {
            Some(Value::Names(n)) => Some(n.clone()),
            _ => None,
        };
        let ranges = match get("action_half_ranges") {
            Some(Value::Map(m)) => m.clone(),
            _ => Vec::new(),
        };
        if names.is_some() || !ranges.is_empty() {
            let names =
                names.unwrap_or_else(|| action::FEEDFORWARD_NAMES.iter().map(|s| s.to_string()).collect());
            let nr: Vec<&str> = names.iter().map(String::as_str).collect();
            let rr: Vec<(&str, f64)> = ranges.iter().map(|(k, v)| (k.as_str(), *v)).collect();
            cfg.actions = ActionSpec::new(&cfg.params, &nr, &rr)?;
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Rejects invalid settings, naming them (the ranges of the settings tables, then the checks
    /// between settings).
    pub fn validate(&self) -> Result<(), EnvError> {
        self.params.validate()?;
        for s in settings::all(self.task.kind()) {
            if let Some(v) = (s.get)(self) {
                s.range.check(s.name, &v).map_err(EnvError::Config)?;
            }
        }
        if self.actions.nominal != action::to_vec(&self.params.feedforward()) {
            return Err(EnvError::Config(
                "the action nominal must be the feedforward pattern of params".into(),
            ));
        }
        self.actions.validate()?;
        self.task.validate()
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
/// Observation bound on velocities (also the largest |velocity| of an initial or saved state).
pub const V_MAX: f64 = 50.0;
/// Observation bound on the height above ground.
const H_MAX: f64 = 10.0;
/// Largest |x| of an initial or saved state (÷ h0): beyond it steps of x lose the precision that
/// translation invariance needs.
pub const X_MAX: f64 = 1e6;
/// Largest time of a saved state: far below where t + h == t.
pub const T_MAX: f64 = 1e9;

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

impl StepInfo {
    /// Writes the fields of [`INFO_FIELDS`] into `out`, in order.
    pub fn write_row(&self, out: &mut [f64]) {
        for (o, f) in out.iter_mut().zip(INFO_FIELDS.iter()) {
            *o = (f.get)(self);
        }
    }
}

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

/// The saved state of an environment (see [`HexEnv::get_state`]).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvState {
    /// Fingerprint of the configuration that saved it ([`wire::fingerprint`]).
    fingerprint: u64,
    sim: SimState,
    rng: SplitMix64,
    ff: FeedforwardVec,
    x_start: f64,
    work_start: f64,
    steps: u64,
    task: TaskState,
    last: StepInfo,
}

impl EnvState {
    /// The engine state inside.
    pub fn sim_state(&self) -> &SimState {
        &self.sim
    }
    /// Steps since the episode's reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The fields in order: the one list that writing and reading share.
    fn fields(&mut self, task: &Task, f: &mut dyn Fields, bad: &mut Option<String>) {
        wire::sim_state_fields(&mut self.sim, f, bad);
        let mut r = self.rng.state();
        f.u64(&mut r);
        self.rng = SplitMix64::new(r);
        for v in self.ff.iter_mut() {
            f.f64(v);
        }
        f.f64(&mut self.x_start);
        f.f64(&mut self.work_start);
        f.u64(&mut self.steps);
        task.fields(&mut self.task, f);
        wire::info_fields(&mut self.last, f);
    }
}

/// One environment.
#[derive(Clone, Debug)]
pub struct HexEnv {
    cfg: Arc<EnvConfig>,
    fingerprint: u64,
    low: Arc<[f64]>,
    high: Arc<[f64]>,
    start: Arc<SimState>,
    periodic_start: bool,
    sim: Simulator,
    rng: SplitMix64,
    ff: FeedforwardVec,
    x_start: f64,
    work_start: f64,
    steps: u64,
    task: TaskState,
    last: StepInfo,
    events: Vec<Event>,
    /// Where the observation's last ground look-up landed (a hint changes no value).
    hint: TerrainHint,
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
        if let Some(k) = (0..lo.len()).find(|&k| lo[k].is_nan() || hi[k].is_nan() || lo[k] > hi[k]) {
            return Err(EnvError::Config(format!("observation {k} has bounds [{}, {}]", lo[k], hi[k])));
        }
        let start = orbit::start_state(&cfg.params, &cfg.sim)?;
        let sim = Simulator::with_config(cfg.params, Terrain::Flat, cfg.sim)?;
        let mut env = HexEnv {
            fingerprint: wire::fingerprint(&cfg),
            low: lo.into(),
            high: hi.into(),
            start: Arc::new(start.state),
            periodic_start: start.periodic,
            sim,
            rng: SplitMix64::new(0),
            ff: cfg.actions.nominal,
            x_start: 0.0,
            work_start: 0.0,
            steps: 0,
            task: cfg.task.new_state(),
            last: StepInfo::default(),
            events: Vec::with_capacity(64),
            hint: TerrainHint::default(),
            cfg,
        };
        env.check_start_bounds()?;
        env.reset(Some(0), None)?;
        Ok(env)
    }

    /// Rejects bounds that the start state with the reset noise can violate: every reset would
    /// otherwise risk an "already fallen" error. The fall checks depend on z and θ_b only, and
    /// monotonically, so the four corners of the noise box decide.
    fn check_start_bounds(&mut self) -> Result<(), EnvError> {
        let n = self.cfg.reset_noise_scale;
        for dz in [-n, n] {
            for dth in [-n, n] {
                let mut s = (*self.start).clone();
                s.y[idx::Z] += dz;
                s.y[idx::TH] += dth;
                self.sim.restore(&s);
                if let Some(f) = self.sim.failure() {
                    let b = &self.cfg.sim.bounds;
                    return Err(EnvError::Config(format!(
                        "healthy_z_range = ({}, {}), max_pitch = {} and reset_noise_scale = {n}: the start \
                         state (z = {:.4}, θ_b = {:.4}) with the reset noise can start fallen ({}); widen the \
                         bounds or lower reset_noise_scale",
                        b.min_height,
                        b.max_height,
                        b.max_pitch,
                        self.start.y[idx::Z],
                        self.start.y[idx::TH],
                        f.reason()
                    )));
                }
            }
        }
        Ok(())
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
    /// Steps since the last reset.
    pub fn episode_steps(&self) -> u64 {
        self.steps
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
    /// z, θ_b, ẋ, ż and θ̇_b. The task draws (target speed, ground, impulses) come first. A bad
    /// `init` is rejected before anything changes.
    pub fn reset(&mut self, seed: Option<u64>, init: Option<(BodyState, f64)>) -> Result<(), EnvError> {
        if let Some((body, phase)) = init {
            check_initial_state(&body, phase)?;
        }
        if let Some(s) = seed {
            self.rng = SplitMix64::new(s);
        }
        let cfg = Arc::clone(&self.cfg);
        let x0 = init.map_or(self.start.y[idx::X], |(b, _)| b.x);
        self.task = cfg.task.new_state();
        cfg.task.reset(&mut self.task, &mut self.rng, &mut self.sim, x0)?;
        self.ff = cfg.actions.nominal;
        match init {
            Some((body, phase)) => {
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
        self.events.clear();
        self.steps = 0;
        let b = self.sim.body();
        self.x_start = b.x;
        self.work_start = self.positive_work();
        self.last = StepInfo {
            x_position: b.x,
            x_velocity: b.xd,
            cost_of_transport: f64::INFINITY,
            time: self.sim.time(),
            target_speed: cfg.task.target_speed(&self.task),
            terminated: self.sim.failure().is_some(),
            failure: self.sim.failure(),
            ..StepInfo::default()
        };
        if let Some(f) = self.sim.failure() {
            return Err(EnvError::State(format!("the initial state has already fallen ({})", f.reason())));
        }
        Ok(())
    }

    /// Applies an action and advances one decision interval. Errors on a wrong length, a
    /// non-finite component, or a call after the episode terminated; an error changes nothing.
    pub fn step<A: Copy + Into<f64>>(&mut self, action: &[A]) -> Result<&StepInfo, EnvError> {
        if let Some(f) = self.sim.failure() {
            return Err(EnvError::State(format!(
                "step() called after the episode terminated ({}); call reset()",
                f.reason()
            )));
        }
        // The configuration is borrowed beside the fields it does not alias (no reference count
        // touched per step).
        let cfg = &*self.cfg;
        let ff = cfg.actions.apply(action)?;
        if ff != self.ff {
            self.sim.set_feedforward(action::from_vec(&ff))?;
            self.ff = ff;
        }
        let b0 = self.sim.body();
        let t0 = self.sim.time();
        let w0 = self.positive_work();
        cfg.task.before_step(&mut self.task, &mut self.rng, &mut self.sim)?;
        self.events.clear();
        match cfg.decision {
            Decision::Fixed => {
                self.sim.step(cfg.control_dt);
                self.events.extend_from_slice(self.sim.events());
            }
            Decision::HalfStride => {
                // To the next apex at least a quarter of a half stride away (a reset with noise on
                // ż can put an apex just ahead), within one stride period, and within
                // MAX_DECISION_PERIODS nominal periods.
                let period = (1.0 / ff[0]).min(MAX_DECISION_PERIODS / cfg.params.frequency);
                loop {
                    let reached = self.sim.run_to_apex(t0 + period);
                    self.events.extend_from_slice(self.sim.events());
                    if !reached || self.sim.failure().is_some() || self.sim.time() - t0 >= 0.125 * period {
                        break;
                    }
                }
            }
        }
        self.steps += 1;
        let b1 = self.sim.body();
        let t1 = self.sim.time();
        let w1 = self.positive_work();
        let duration = t1 - t0;
        let (v, power) =
            if duration > 0.0 { ((b1.x - b0.x) / duration, (w1 - w0) / duration) } else { (0.0, 0.0) };
        let failure = self.sim.failure();
        let w = &cfg.reward;
        let reward_forward = w.forward * v;
        let reward_tracking = cfg.task.reward(&self.task, &self.sim, v);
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
            target_speed: cfg.task.target_speed(&self.task),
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
        let zg = self.sim.terrain().height_near(y[idx::X], &self.hint);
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
        self.cfg.task.write_obs(&self.task, &self.sim, &mut out[BASE_OBS..]);
        for ((o, &lo), &hi) in out.iter_mut().zip(self.low.iter()).zip(self.high.iter()) {
            // `clamp` as selects, without its check of lo <= hi per element (the bounds are
            // checked once): the loop vectorises.
            let v = *o;
            let c = if v < lo { lo } else { v };
            let c = if c > hi { hi } else { c };
            *o = if v.is_finite() { c } else { 0.0 };
        }
    }

    /// Records the engine's state every `every` time units (`None` stops), restarting at each
    /// reset; the rollout is the same with it on ([`Simulator::record_frames`]).
    pub fn record_frames(&mut self, every: Option<f64>) -> Result<(), EnvError> {
        Ok(self.sim.record_frames(every)?)
    }
    /// The frames recorded since the last call ([`Simulator::take_frames`]).
    pub fn take_frames(&mut self) -> Vec<hexrun_core::Frame> {
        self.sim.take_frames()
    }

    /// The target speed of the episode (speed task; else 0).
    pub fn target_speed(&self) -> f64 {
        self.cfg.task.target_speed(&self.task)
    }

    /// Saves everything that evolves (engine state, random stream, episode accumulators and step
    /// count, the task's state).
    pub fn get_state(&self) -> EnvState {
        EnvState {
            fingerprint: self.fingerprint,
            sim: self.sim.snapshot(),
            rng: self.rng,
            ff: self.ff,
            x_start: self.x_start,
            work_start: self.work_start,
            steps: self.steps,
            task: self.task.clone(),
            last: self.last,
        }
    }

    /// Restores a state saved by [`HexEnv::get_state`] of an env with the same configuration.
    /// Everything is checked first; on an error the env is unchanged.
    pub fn set_state(&mut self, s: &EnvState) -> Result<(), EnvError> {
        if s.fingerprint != self.fingerprint {
            return Err(EnvError::State(
                "the state was saved by an env with other settings (params, task, actions, h, ...)".into(),
            ));
        }
        check_sim_state(&s.sim)?;
        let ff = action::to_vec(&s.sim.feedforward);
        if ff != s.ff {
            return Err(EnvError::State("invalid state: its feedforward and the env's disagree".into()));
        }
        if !s.ff.iter().zip(&self.cfg.actions.nominal).all(|(a, b)| a.is_finite() && b.is_finite()) {
            return Err(EnvError::State("invalid state: feedforward not finite".into()));
        }
        if !(s.x_start.is_finite() && s.work_start.is_finite()) {
            return Err(EnvError::State("invalid state: episode totals not finite".into()));
        }
        self.cfg.task.check_state(&s.task)?;
        // Apply to a copy of the engine, then commit: nothing changes if a step fails.
        let mut sim = self.sim.clone();
        self.cfg.task.restore(&s.task, &mut sim)?;
        sim.restore(&s.sim);
        self.sim = sim;
        self.rng = s.rng;
        self.ff = s.ff;
        self.x_start = s.x_start;
        self.work_start = s.work_start;
        self.steps = s.steps;
        self.task = s.task.clone();
        self.last = s.last;
        self.events.clear();
        Ok(())
    }

    /// Serialises the state (versioned, with the configuration's fingerprint).
    pub fn state_to_bytes(&self, s: &EnvState) -> Vec<u8> {
        let mut out = Vec::with_capacity(512);
        wire::write_header(&mut out, wire::ENV_STATE_MAGIC, wire::ENV_STATE_VERSION);
        out.extend_from_slice(&s.fingerprint.to_le_bytes());
        let mut w = wire::Writer(out);
        s.clone().fields(&self.cfg.task, &mut w, &mut None);
        w.0
    }

    /// Reads a state written by [`HexEnv::state_to_bytes`] of an env with this configuration.
    pub fn state_from_bytes(&self, bytes: &[u8]) -> Result<EnvState, EnvError> {
        let body = wire::read_header(bytes, wire::ENV_STATE_MAGIC, wire::ENV_STATE_VERSION, "env state")?;
        if body.len() < 8 || u64::from_le_bytes(body[..8].try_into().unwrap_or([0; 8])) != self.fingerprint {
            return Err(EnvError::State(
                "the state was saved by an env with other settings (params, task, actions, h, ...)".into(),
            ));
        }
        let mut s = self.get_state();
        let mut r = wire::Reader::new(&body[8..]);
        let mut bad = None;
        s.fields(&self.cfg.task, &mut r, &mut bad);
        r.finish()?;
        if let Some(e) = bad {
            return Err(EnvError::State(e));
        }
        Ok(s)
    }

    /// The state as bytes ([`HexEnv::get_state`] then [`HexEnv::state_to_bytes`]).
    pub fn get_state_bytes(&self) -> Vec<u8> {
        self.state_to_bytes(&self.get_state())
    }

    /// Restores bytes of [`HexEnv::get_state_bytes`]; on an error the env is unchanged.
    pub fn set_state_bytes(&mut self, bytes: &[u8]) -> Result<(), EnvError> {
        let s = self.state_from_bytes(bytes)?;
        self.set_state(&s)
    }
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
            let bytes = a.state_to_bytes(&s);
            let s2 = b.state_from_bytes(&bytes).unwrap();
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
