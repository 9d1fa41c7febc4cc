//! One environment: the hexapod under feedforward control, its observation, reward and
//! termination; the task ([`crate::task`]) adds its observations, draws and reward term.
//!
//! The batch in [`crate::vec_env`] steps many of these; a single env and the batch run exactly this
//! code, so equal seeds give bit-identical rollouts.

use crate::action::{self, FeedforwardVec};
use crate::config::{Decision, EnvConfig, RewardPer, TimeGrid, BASE_OBS, MAX_DECISION_PERIODS};
use crate::error::EnvError;
use crate::info::{StepEnd, StepInfo};
use crate::limits::{check_geometry, check_initial_state, check_sim_state};
use crate::orbit;
use crate::rng::SplitMix64;
use crate::task::TaskState;
use crate::wire::{self, Fields};
use hexrun_core::model::idx;
use hexrun_core::terrain::TerrainHint;
use hexrun_core::{BodyState, Contact, Event, EventKind, SimState, Simulator, StopAt, Terrain, NUM_LEGS};
use std::sync::Arc;

/// The saved state of an environment (see [`HexEnv::get_state`]).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvState {
    /// Fingerprint of the configuration that saved it ([`EnvConfig::fingerprint`]).
    fingerprint: u64,
    sim: SimState,
    rng: SplitMix64,
    ff: FeedforwardVec,
    x_start: f64,
    work_start: f64,
    steps: u64,
    /// The last control_dt tick passed (the control_dt time grid's; saved only with that grid).
    tick: f64,
    /// The episode's start time (kept and saved only with a `max_episode_time`).
    t_start: f64,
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
    fn fields(&mut self, cfg: &EnvConfig, f: &mut dyn Fields, bad: &mut Option<String>) {
        let task = &cfg.task;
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
        if cfg.time_grid == TimeGrid::ControlDt {
            f.f64(&mut self.tick);
        }
        if cfg.max_episode_time > 0.0 {
            f.f64(&mut self.t_start);
        }
        task.fields(&mut self.task, f);
        crate::info::info_fields(&mut self.last, f);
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
    /// The last control_dt tick passed ([`TimeGrid::ControlDt`]).
    tick: f64,
    /// The episode's start time (with a `max_episode_time`; else 0).
    t_start: f64,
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
            fingerprint: cfg.fingerprint(),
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
            tick: 0.0,
            t_start: 0.0,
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

    /// Rejects settings under which a reset can start fallen: every such reset would be an
    /// "already fallen" error (in a batch, out of an autoreset). The bounds with the reset noise
    /// on flat ground, then the task's grounds near the start ([`Task::start_grounds`]). The fall
    /// checks depend on z and θ_b only, and monotonically (also in the ground height), so the
    /// four corners of the noise box on the extreme grounds decide.
    fn check_start_bounds(&mut self) -> Result<(), EnvError> {
        let n = self.cfg.reset_noise_scale;
        let x0 = self.start.y[idx::X];
        let reach = self.cfg.params.legs.iter().map(|l| l.r_h.abs()).fold(0.0, f64::max);
        let (grounds, why) = self.cfg.task.start_grounds(x0, reach).unwrap_or_default();
        let mut result = Ok(());
        'grounds: for (k, ground) in std::iter::once(Terrain::Flat).chain(grounds).enumerate() {
            self.sim.set_terrain(ground)?;
            for dz in [-n, n] {
                for dth in [-n, n] {
                    let mut s = (*self.start).clone();
                    s.y[idx::Z] += dz;
                    s.y[idx::TH] += dth;
                    self.sim.restore(&s);
                    if let Some(f) = self.sim.failure() {
                        let b = &self.cfg.sim.bounds;
                        result = Err(EnvError::Config(if k == 0 {
                            format!(
                                "healthy_z_range = ({}, {}), max_pitch = {} and reset_noise_scale = {n}: the \
                                 start state (z = {:.4}, θ_b = {:.4}) with the reset noise can start fallen ({}); \
                                 widen the bounds or lower reset_noise_scale",
                                b.min_height,
                                b.max_height,
                                b.max_pitch,
                                self.start.y[idx::Z],
                                self.start.y[idx::TH],
                                f.reason()
                            )
                        } else {
                            format!("{why} ({}, with reset_noise_scale = {n})", f.reason())
                        }));
                        break 'grounds;
                    }
                }
            }
        }
        self.sim.set_terrain(Terrain::Flat)?;
        result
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
    /// `init` is rejected before anything changes; a reset that fails later (an `init` that has
    /// already fallen) is undone, so that a failed reset changes nothing.
    pub fn reset(&mut self, seed: Option<u64>, init: Option<(BodyState, f64)>) -> Result<(), EnvError> {
        if let Some((body, phase)) = init {
            check_initial_state(&body, phase)?;
        }
        let before = self.clone();
        let r = self.reset_checked(seed, init);
        if r.is_err() {
            *self = before;
        }
        r
    }

    fn reset_checked(&mut self, seed: Option<u64>, init: Option<(BodyState, f64)>) -> Result<(), EnvError> {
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
        // Kept (and saved) on the control_dt grid only: elsewhere 0, so saved states compare equal.
        self.tick = if cfg.time_grid == TimeGrid::ControlDt { self.sim.time() } else { 0.0 };
        self.t_start = if cfg.max_episode_time > 0.0 { self.sim.time() } else { 0.0 };
        cfg.task.after_step(&mut self.task, &self.sim, &[], None);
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

    /// Changes the configuration to `cfg`, which may differ from the env's in the task's settings
    /// only, with an observation of the same length, and resets with `seed` (as
    /// [`HexEnv::reset`]): from here on the env is the one built with `cfg`, bit for bit. On an
    /// error (settings that can start fallen, a reset that fails) nothing changes.
    pub fn reset_with_config(&mut self, cfg: EnvConfig, seed: Option<u64>) -> Result<(), EnvError> {
        cfg.validate()?;
        let same_but_task = EnvConfig { task: self.cfg.task.clone(), ..cfg.clone() } == *self.cfg;
        if !same_but_task || cfg.task.kind() != self.cfg.task.kind() {
            return Err(EnvError::Config("only the task's own settings may change".into()));
        }
        let (lo, hi) = cfg.obs_bounds();
        if lo.len() != self.low.len() {
            return Err(EnvError::Config(format!(
                "the settings change the observation's length ({} instead of {})",
                lo.len(),
                self.low.len()
            )));
        }
        let before = self.clone();
        self.fingerprint = cfg.fingerprint();
        self.low = lo.into();
        self.high = hi.into();
        self.cfg = Arc::new(cfg);
        let r = self.check_start_bounds().and_then(|()| self.reset_checked(seed, None));
        if r.is_err() {
            *self = before;
        }
        r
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
        self.events.clear();
        // An event mode's step: to the next apex (or tripod touchdown) but not an apex in the first
        // eighth of a stride period (a reset with noise on ż can put an apex just ahead), within
        // one stride period, and within MAX_DECISION_PERIODS nominal periods.
        let period = (1.0 / ff[0]).min(MAX_DECISION_PERIODS / cfg.params.frequency);
        // The episode's time limit bounds the step too (its last step ends there).
        let bound = (t0 + period).min(self.time_limit());
        let stop = match cfg.decision {
            Decision::Touchdown => StopAt::APEX_OR_TOUCHDOWN,
            _ => StopAt { wrap: false, ..StopAt::APEX },
        };
        let end = match (cfg.decision, cfg.time_grid) {
            (Decision::Fixed, _) => {
                cfg.task.before_step(&mut self.task, &mut self.rng, &mut self.sim)?;
                self.sim.step(cfg.control_dt);
                self.events.extend_from_slice(self.sim.events());
                if cfg.time_grid == TimeGrid::ControlDt {
                    self.tick = self.sim.time();
                }
                StepEnd::Time
            }
            (Decision::HalfStride, TimeGrid::PerStep) => {
                cfg.task.before_step(&mut self.task, &mut self.rng, &mut self.sim)?;
                loop {
                    let reached = self.sim.run_to_apex(bound);
                    self.events.extend_from_slice(self.sim.events());
                    if !reached || self.sim.failure().is_some() {
                        break StepEnd::Time;
                    }
                    if self.sim.time() - t0 >= 0.125 * period {
                        break StepEnd::Apex;
                    }
                }
            }
            (_, TimeGrid::PerStep) => {
                cfg.task.before_step(&mut self.task, &mut self.rng, &mut self.sim)?;
                loop {
                    let stopped = self.sim.run_to_event(bound, stop);
                    self.events.extend_from_slice(self.sim.events());
                    if !stopped || self.sim.failure().is_some() {
                        break StepEnd::Time;
                    }
                    if let Some(end) = decision_end(self.events.last(), self.sim.time() - t0, period) {
                        break end;
                    }
                }
            }
            (_, TimeGrid::ControlDt) => loop {
                // The task's draws at the ticks only, as the fixed mode makes them.
                if self.sim.time() == self.tick {
                    cfg.task.before_step(&mut self.task, &mut self.rng, &mut self.sim)?;
                }
                let next = self.tick + cfg.control_dt;
                let stopped = self.sim.run_to_event(next, stop);
                self.events.extend_from_slice(self.sim.events());
                if self.sim.failure().is_some() {
                    break StepEnd::Time;
                }
                if stopped {
                    if let Some(end) = decision_end(self.events.last(), self.sim.time() - t0, period) {
                        break end;
                    }
                    continue;
                }
                self.tick = next;
                if self.sim.time() - t0 >= period || self.time_limit_reached() {
                    break StepEnd::Time;
                }
            },
        };
        let end = if self.sim.failure().is_some() { StepEnd::Fall } else { end };
        cfg.task.after_step(&mut self.task, &self.sim, &self.events, Some(end));
        self.steps += 1;
        let b1 = self.sim.body();
        let t1 = self.sim.time();
        let w1 = self.positive_work();
        let duration = t1 - t0;
        let (v, power) =
            if duration > 0.0 { ((b1.x - b0.x) / duration, (w1 - w0) / duration) } else { (0.0, 0.0) };
        let failure = self.sim.failure();
        let w = &cfg.reward;
        // Per time: the step counts as the fixed mode's steps over its duration.
        let k = if cfg.reward_per == RewardPer::Time { duration / cfg.control_dt } else { 1.0 };
        let reward_forward = k * w.forward * v;
        let reward_tracking = k * cfg.task.reward(&self.task, &self.sim, v);
        let reward_ctrl = -k * w.ctrl_cost * power;
        let reward_healthy = if failure.is_none() { k * w.healthy } else { 0.0 };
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
            tick: self.tick,
            t_start: self.t_start,
            task: self.task.clone(),
            last: self.last,
        }
    }

    /// The end of the episode's time (`max_episode_time` after its reset; infinite without one).
    fn time_limit(&self) -> f64 {
        let t = self.cfg.max_episode_time;
        if t > 0.0 {
            self.t_start + t
        } else {
            f64::INFINITY
        }
    }

    /// Whether the episode has run its `max_episode_time` (never without one): the episode is
    /// truncated there, as Gymnasium's `TimeLimit` truncates after `max_episode_steps`. A fall
    /// is a termination, not a truncation.
    pub fn time_limit_reached(&self) -> bool {
        let t = self.cfg.max_episode_time;
        // The control_dt ticks are sums of control_dt: within rounding of the limit counts.
        t > 0.0 && self.sim.failure().is_none() && self.sim.time() - self.t_start >= t - 1e-9 * t.max(1.0)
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
        if self.cfg.time_grid == TimeGrid::ControlDt
            && !(s.tick <= s.sim.t && s.sim.t - s.tick <= self.cfg.control_dt)
        {
            return Err(EnvError::State("invalid state: its time and control_dt tick disagree".into()));
        }
        if self.cfg.max_episode_time > 0.0 && !(s.t_start.is_finite() && s.t_start <= s.sim.t) {
            return Err(EnvError::State("invalid state: its episode starts after its time".into()));
        }
        self.cfg.task.check_state(&s.task)?;
        // Apply to a copy of the engine, then commit: nothing changes if a step fails.
        let mut sim = self.sim.clone();
        self.cfg.task.restore(&s.task, &mut sim)?;
        sim.restore(&s.sim);
        if s.sim.failure.is_none() {
            check_geometry(&self.cfg.params, &sim)?;
        }
        self.sim = sim;
        self.rng = s.rng;
        self.ff = s.ff;
        self.x_start = s.x_start;
        self.work_start = s.work_start;
        self.steps = s.steps;
        self.tick = s.tick;
        self.t_start = s.t_start;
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
        s.clone().fields(&self.cfg, &mut w, &mut None);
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
        s.fields(&self.cfg, &mut r, &mut bad);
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

/// What an event mode's stop at `last` (the step's last event, `elapsed` after its start) makes
/// of the step: its end, or None for an apex in the first eighth of the stride `period`, which
/// the step passes.
fn decision_end(last: Option<&Event>, elapsed: f64, period: f64) -> Option<StepEnd> {
    match last {
        Some(Event { kind: EventKind::Touchdown, leg: Some(leg), .. }) => {
            Some(StepEnd::Touchdown(leg.tripod() as u8))
        }
        Some(Event { kind: EventKind::Apex, .. }) if elapsed < 0.125 * period => None,
        _ => Some(StepEnd::Apex),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::orbit::paper_params;
    use crate::task::{FlatTask, SpeedTask, Streams, Task, TerrainObservation, TerrainTask};
    use hexrun_core::{Leg, Simulator};
    use std::f64::consts::PI;

    fn env(task: Task) -> HexEnv {
        HexEnv::new(EnvConfig::new(paper_params(), task)).unwrap()
    }

    #[test]
    fn zero_action_is_the_open_loop_gait() {
        let mut e = env(Task::Flat(FlatTask));
        let mut cfg = EnvConfig::new(paper_params(), Task::Flat(FlatTask));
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
        for task in
            [Task::Flat(FlatTask), Task::Terrain(TerrainTask::default()), Task::Speed(SpeedTask::default())]
        {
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
        let mut cfg = EnvConfig::new(paper_params(), Task::Flat(FlatTask));
        cfg.decision = Decision::HalfStride;
        let mut e = HexEnv::new(cfg).unwrap();
        for _ in 0..10 {
            let info = *e.step(&[0.0f64; 8]).unwrap();
            assert!((info.duration - 1.0).abs() < 0.05, "{}", info.duration);
            assert!(e.sim().body().zd <= 0.0 && e.sim().body().zd > -1e-6);
        }
    }

    /// A zero-action run of `time` in decision mode `d` on the control_dt grid: every event, the
    /// frames every 0.05, the state at every step end, and the final task state.
    fn zero_action_run(
        task: &Task,
        d: Decision,
        time: f64,
    ) -> (Vec<Event>, Vec<hexrun_core::Frame>, Vec<SimState>, TaskState) {
        let mut cfg = EnvConfig::new(paper_params(), task.clone());
        cfg.decision = d;
        cfg.time_grid = TimeGrid::ControlDt;
        let mut e = HexEnv::new(cfg).unwrap();
        e.reset(Some(21), None).unwrap();
        e.record_frames(Some(0.05)).unwrap();
        let (mut events, mut frames, mut ends) = (Vec::new(), Vec::new(), Vec::new());
        while e.sim().time() < time {
            let info = *e.step(&[0.0f64; 8]).unwrap();
            events.extend_from_slice(e.events());
            frames.extend(e.take_frames());
            ends.push(e.sim().snapshot());
            if info.terminated {
                break;
            }
        }
        (events, frames, ends, e.task.clone())
    }

    #[test]
    fn a_constant_action_runs_the_same_trajectory_in_every_decision_mode() {
        let pushed =
            TerrainTask { streams: Streams::Split, impulse_interval: (1.0, 3.0), ..TerrainTask::default() };
        for task in [Task::Flat(FlatTask), Task::Terrain(pushed)] {
            let runs: Vec<_> = Decision::ALL.iter().map(|&d| zero_action_run(&task, d, 40.0)).collect();
            let (events, frames, ends, ground) = &runs[0];
            assert!(frames.len() > 700, "{}", frames.len());
            for (d, (ev, fr, en, gr)) in Decision::ALL.iter().zip(&runs).skip(1) {
                let n = ev.len().min(events.len());
                assert!(n > 200, "{d:?}: {n} events");
                assert_eq!(ev[..n], events[..n], "{d:?}: events");
                let n = fr.len().min(frames.len());
                for (a, b) in fr[..n].iter().zip(&frames[..n]) {
                    assert_eq!(a.state, b.state, "{d:?}: the frame at {}", a.state.t);
                }
                // The step ends of the event modes are on the fixed mode's trajectory: each is an
                // event of it, and the fixed mode's steps end at the ticks the others pass.
                assert!(en.len() < ends.len() / 4, "{d:?}: {} steps", en.len());
                if let (TaskState::Terrain(a), TaskState::Terrain(b)) = (gr, ground) {
                    let k = a.edges.len().min(b.edges.len());
                    assert!(k > 20 && a.edges[..k] == b.edges[..k] && a.heights[..k] == b.heights[..k]);
                    assert!(a.impulse.is_some());
                }
            }
            // Touchdown steps end at the apexes and at the landings between.
            let (hs, td) = (runs[1].2.len(), runs[2].2.len());
            assert!(td > hs * 3 / 2, "{hs} half-stride steps, {td} touchdown steps");
        }
    }

    /// Every decision mode and time grid with a time limit and rewards per time: the episode is
    /// truncated when its time is up (its last step ending there), the fall-free returns' terms
    /// add up to the same totals whatever the decisions' lengths: forward · distance / control_dt
    /// and healthy · time / control_dt.
    #[test]
    fn a_time_limit_truncates_every_decision_mode_and_rewards_per_time_add_up() {
        let limit = 12.0;
        let mut totals = Vec::new();
        for d in Decision::ALL {
            for grid in [TimeGrid::PerStep, TimeGrid::ControlDt] {
                let mut cfg = EnvConfig::new(paper_params(), Task::Flat(FlatTask));
                (cfg.decision, cfg.time_grid) = (d, grid);
                (cfg.max_episode_time, cfg.reward_per) = (limit, RewardPer::Time);
                let mut e = HexEnv::new(cfg.clone()).unwrap();
                e.reset(Some(3), None).unwrap();
                let (t0, x0) = (e.sim().time(), e.sim().body().x);
                let (mut forward, mut healthy, mut steps) = (0.0, 0.0, 0);
                while !e.time_limit_reached() {
                    assert!(e.sim().time() - t0 < limit, "{d:?} {grid:?}: ran past the limit");
                    let info = *e.step(&[0.0f64; 8]).unwrap();
                    assert!(!info.terminated);
                    (forward, healthy, steps) =
                        (forward + info.reward_forward, healthy + info.reward_healthy, steps + 1);
                }
                let elapsed = e.sim().time() - t0;
                // The last step ends at the limit (the control_dt grid: at its tick there).
                assert!((elapsed - limit).abs() < 1e-9, "{d:?} {grid:?}: {elapsed}");
                let dt = cfg.control_dt;
                let distance = e.sim().body().x - x0;
                assert!(
                    (forward - cfg.reward.forward * distance / dt).abs() < 1e-9 * forward.abs(),
                    "{d:?} {grid:?}"
                );
                assert!(
                    (healthy - cfg.reward.healthy * elapsed / dt).abs() < 1e-9 * healthy,
                    "{d:?} {grid:?}"
                );
                totals.push((d, grid, steps, forward));
                // The state saves the episode's start: a restored env is as far into its time.
                let mut f = HexEnv::new(cfg.clone()).unwrap();
                f.set_state_bytes(&e.get_state_bytes()).unwrap();
                assert!(f.time_limit_reached());
                // Reset starts the time again; without a limit nothing is ever truncated.
                e.reset(None, None).unwrap();
                assert!(!e.time_limit_reached());
                cfg.max_episode_time = 0.0;
                let mut g = HexEnv::new(cfg).unwrap();
                for _ in 0..30 {
                    g.step(&[0.0f64; 8]).unwrap();
                }
                assert!(!g.time_limit_reached());
            }
        }
        // The same distance in every mode within the integration error; the decision counts differ.
        let f0 = totals[0].3;
        assert!(totals.iter().all(|t| (t.3 - f0).abs() < 1e-3 * f0), "{totals:?}");
        assert!(totals.iter().map(|t| t.2).max() > totals.iter().map(|t| t.2).min());
    }

    #[test]
    fn touchdown_decisions_end_at_a_tripods_first_touchdown_or_an_apex() {
        let mut cfg = EnvConfig::new(paper_params(), Task::Flat(FlatTask));
        cfg.decision = Decision::Touchdown;
        for grid in [TimeGrid::PerStep, TimeGrid::ControlDt] {
            cfg.time_grid = grid;
            let mut e = HexEnv::new(cfg.clone()).unwrap();
            let (mut apexes, mut landings) = (0, [0; 2]);
            for _ in 0..40 {
                let info = *e.step(&[0.0f64; 8]).unwrap();
                assert!(info.duration > 0.05 && info.duration < 1.0, "{grid:?}: {}", info.duration);
                let last = *e.events().last().unwrap();
                match last.kind {
                    EventKind::Apex => apexes += 1,
                    EventKind::Touchdown => {
                        let leg = last.leg.unwrap();
                        landings[leg.tripod()] += 1;
                        let down = e.sim().contacts();
                        let tripod = Leg::ALL.iter().filter(|l| l.tripod() == leg.tripod());
                        assert_eq!(tripod.filter(|l| down[l.index()].in_stance()).count(), 1);
                    }
                    k => panic!("{grid:?}: a step ended at {k:?}"),
                }
            }
            // Two decisions per half stride: the apex and the other tripod's landing.
            assert_eq!(apexes, 20, "{grid:?}");
            assert_eq!(landings, [10, 10], "{grid:?}");
        }
    }

    #[test]
    fn the_touchdown_observation_reports_where_the_feet_landed() {
        let t = TerrainTask {
            observation: TerrainObservation::Touchdown,
            streams: Streams::Split,
            ..TerrainTask::default()
        };
        let mut cfg = EnvConfig::new(paper_params(), Task::Terrain(t.clone()));
        cfg.decision = Decision::Touchdown;
        cfg.time_grid = TimeGrid::ControlDt;
        let mut e = HexEnv::new(cfg).unwrap();
        let names = e.config().observation_names();
        assert_eq!(names.len(), BASE_OBS + t.terrain_scan.len() + 16);
        let k = BASE_OBS + t.terrain_scan.len();
        assert_eq!(names[k], "landed_LF");
        assert_eq!(names[k + 6], "compression_LF");
        assert_eq!(
            names[k + 12..],
            ["since_landing_left", "since_landing_right", "ended_at_touchdown", "ended_at_apex"]
        );
        let mut o = vec![0.0; e.obs_dim()];
        let mut off_level = false;
        for _ in 0..120 {
            let info = *e.step(&[0.0f64; 8]).unwrap();
            if info.terminated {
                break;
            }
            e.write_obs(&mut o);
            let last = *e.events().last().unwrap();
            let zg = e.sim().terrain().height(e.sim().body().x);
            if last.kind == EventKind::Touchdown {
                let leg = last.leg.unwrap();
                let (_, z) = last.foot.unwrap();
                assert_eq!(o[k + leg.index()], z - zg);
                assert_eq!(o[k + 12 + leg.tripod()], 0.0);
                assert_eq!((o[k + 14], o[k + 15]), (1.0, 0.0));
                off_level |= (z - zg).abs() > 0.05;
            } else {
                assert_eq!((o[k + 14], o[k + 15]), (0.0, 1.0));
            }
            let down = e.sim().contacts();
            for i in 0..NUM_LEGS {
                if down[i].in_stance() {
                    assert_eq!(o[k + i], e.sim().state().foot_z[i] - zg, "a stance foot is where it landed");
                    assert!(o[k + 6 + i] > -0.05, "compression {}", o[k + 6 + i]);
                } else {
                    assert_eq!(o[k + 6 + i], 0.0);
                }
            }
        }
        assert!(off_level, "no foot landed off the level under the body");
        // Saved states carry the landings and the streams.
        let s = e.get_state();
        let b = e.state_from_bytes(&e.state_to_bytes(&s)).unwrap();
        assert_eq!(b, s);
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
    fn a_failed_reset_changes_nothing() {
        let mut e = env(Task::Terrain(TerrainTask::default()));
        e.reset(Some(7), None).unwrap();
        e.step(&[0.0f64; 8]).unwrap();
        let before = e.get_state_bytes();
        let fallen = BodyState { z: 0.05, ..Default::default() };
        assert!(e.reset(Some(3), Some((fallen, 0.0))).is_err());
        assert_eq!(e.get_state_bytes(), before);
    }

    #[test]
    fn terrain_that_can_start_fallen_is_refused_and_the_rest_always_resets() {
        let rough =
            TerrainTask { flat_start: 0.0, max_step_height: 1.0, max_level: 1.0, ..TerrainTask::default() };
        let e = HexEnv::new(EnvConfig::new(paper_params(), Task::Terrain(rough.clone()))).unwrap_err();
        assert!(matches!(e, EnvError::Config(_)) && e.to_string().contains("flat_start > "), "{e}");
        // Edges beyond the hips' reach, or steps too low to matter: every reset succeeds.
        for t in [
            TerrainTask { flat_start: 0.9, ..rough.clone() },
            TerrainTask { flat_start: 0.0, ..TerrainTask::default() },
        ] {
            let mut e = env(Task::Terrain(t));
            for s in 0..300 {
                e.reset(Some(s), None).unwrap();
            }
        }
    }

    #[test]
    fn initial_state_and_errors() {
        let mut e = env(Task::Speed(SpeedTask::default()));
        let body = BodyState { z: 1.05, xd: 0.9, ..Default::default() };
        e.reset(Some(1), Some((body, 2.5))).unwrap();
        assert_eq!(e.sim().body(), body);
        let low = BodyState { z: 0.1, ..Default::default() };
        assert!(e.reset(None, Some((low, 0.0))).is_err());
        let mut cfg = EnvConfig::new(paper_params(), Task::Flat(FlatTask));
        cfg.control_dt = -1.0;
        assert!(matches!(HexEnv::new(cfg), Err(EnvError::Config(_))));
        let t = e.target_speed();
        assert!((0.6..1.2).contains(&t));
        let _ = PI;
    }
}
