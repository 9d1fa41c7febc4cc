//! A batch of environments stepped in parallel (rayon) into caller-provided buffers, with
//! automatic resets inside the batch. Each member is a [`HexEnv`]: a batch member seeded with s
//! gives exactly the rollout of a single env seeded with s.

use crate::config::EnvConfig;
use crate::env::HexEnv;
use crate::error::EnvError;
use crate::info::INFO_FIELDS;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

/// How the batch resets a finished member (Gymnasium's `AutoresetMode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Autoreset {
    /// The step that ends an episode returns its last observation; the next step resets that
    /// member (ignoring its action) and returns the first observation, reward 0, not done.
    NextStep,
    /// The step that ends an episode resets at once and returns the new episode's first
    /// observation; the last one goes to `final_obs`.
    SameStep,
    /// No automatic reset: the caller resets finished members with [`VecEnv::reset`].
    Disabled,
}

impl Autoreset {
    /// The mode called `name`: "next_step", "same_step" or "disabled".
    pub fn from_name(name: &str) -> Result<Self, EnvError> {
        match name {
            "next_step" => Ok(Autoreset::NextStep),
            "same_step" => Ok(Autoreset::SameStep),
            "disabled" => Ok(Autoreset::Disabled),
            _ => Err(EnvError::Config(format!("autoreset {name:?}: allowed next_step, same_step, disabled"))),
        }
    }
}

/// The largest batch (each member holds an engine and event buffers, about 10 kB; larger
/// batches are refused before anything is allocated).
pub const MAX_ENVS: usize = 1 << 16;
/// The most RK4 steps (summed over the members) one batch step may take: about a minute of
/// work on two cores.
pub const MAX_STEPS_PER_BATCH_CALL: f64 = 1e8;

/// Scalars per member and step, in the row of the `scalars` buffer: reward, terminated,
/// truncated, then [`INFO_FIELDS`], then the episode's step count and whether this row is the
/// first of an episode (a reset happened in this step).
pub const SCALAR_FIELDS: usize = 3 + INFO_FIELDS.len() + 2;

/// The batch.
#[derive(Debug)]
pub struct VecEnv {
    envs: Vec<Member>,
    cfg: Arc<EnvConfig>,
    autoreset: Autoreset,
    max_episode_steps: Option<u64>,
    /// Where final observations go when the caller does not want them (kept: a fresh buffer of
    /// this size per step is an mmap and a page-zeroing per step).
    final_scratch: Vec<f64>,
    /// How a batch step runs (see [`split`]).
    split: Split,
}

#[derive(Clone, Debug)]
struct Member {
    env: HexEnv,
    steps: u64,
    /// NextStep mode: the episode ended at the last step.
    done: bool,
}

/// RK4 steps of work a thread takes from a shared batch step at a time, at the least (members of
/// fewer RK4 steps are taken several at once): a take costs a lock, about a tenth of an RK4 step.
const CLAIM_STEPS: usize = 8;

/// Members stepped between two asks of a batch step's cancellation hook ([`VecEnv::step_with`]).
pub const CANCEL_EVERY: usize = 16;

/// RK4 steps of a whole batch step below which the batch runs on the calling thread: waking
/// rayon's threads costs tens of microseconds (about 70 µs on the 2-core machine), more than
/// sharing a batch that small saves.
const SERIAL_BELOW_STEPS: f64 = 96.0;

/// How a batch step runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Split {
    /// Member by member on the calling thread.
    Serial,
    /// Shared among the calling thread and rayon's threads, which take this many members at a
    /// time (at most [`CLAIM_STEPS`]; see [`run_shared`]).
    Shared(usize),
}

/// The threads that share batch steps with the calling thread: one fewer than the process's
/// default pool has (`RAYON_NUM_THREADS` or the cores), so that the batch runs on as many threads
/// as there are cores, the caller one of them. Kept per process (`hexrun_core::pool::pool`): a
/// `fork`ed child that steps a batch builds its own.
fn helpers() -> std::sync::Arc<rayon::ThreadPool> {
    let n = (hexrun_core::pool::default_threads() - 1).max(1);
    hexrun_core::pool::pool(n).or_else(|_| hexrun_core::pool::pool(1)).expect("a thread pool")
}

/// Runs `body` on every item of `items` (a batch's members, with their index, in batch order)
/// on the calling thread and on the [`helpers`], each thread taking the next `claim` items not
/// taken yet, until none is left; returns the error of the lowest index.
///
/// The calling thread works from the start instead of waiting for the pool: on a virtual
/// machine an idle core takes tens of microseconds to wake (about 70 µs on the 2-core machine,
/// after a policy's forward pass has let rayon's threads fall asleep), as long as a whole small
/// batch step. A late thread takes what is left. At the end the calling thread waits for the
/// others' last members by spinning (a sleeping thread would take as long to wake again).
fn run_shared<T: Send>(
    items: impl Iterator<Item = (usize, T)> + Send,
    claim: usize,
    body: impl Fn(usize, T) -> Result<(), EnvError> + Sync,
) -> Result<(), EnvError> {
    let claim = claim.clamp(1, CLAIM_STEPS);
    let source = Mutex::new(items.fuse());
    // Claims being worked on: counted while the source is locked, so that "nothing left and
    // nothing in flight" means the batch step is done.
    let in_flight = AtomicUsize::new(0);
    let first_error: Mutex<Option<(usize, EnvError)>> = Mutex::new(None);
    struct Claimed<'a>(&'a AtomicUsize);
    impl Drop for Claimed<'_> {
        fn drop(&mut self) {
            // Also when `body` unwinds: the calling thread's wait ends, and the scope re-raises.
            self.0.fetch_sub(1, Ordering::Release);
        }
    }
    let work = || loop {
        let mut taken: [Option<(usize, T)>; CLAIM_STEPS] = std::array::from_fn(|_| None);
        let claimed = {
            let mut src = source.lock().unwrap_or_else(PoisonError::into_inner);
            for slot in &mut taken[..claim] {
                *slot = src.next();
            }
            in_flight.fetch_add(1, Ordering::Relaxed);
            Claimed(&in_flight)
        };
        if taken[0].is_none() {
            return;
        }
        for (i, item) in taken.into_iter().flatten() {
            if let Err(e) = body(i, item) {
                let mut first = first_error.lock().unwrap_or_else(PoisonError::into_inner);
                if first.as_ref().is_none_or(|(j, _)| i < *j) {
                    *first = Some((i, e));
                }
            }
        }
        drop(claimed);
    };
    let pool = helpers();
    pool.in_place_scope(|s| {
        for _ in 0..pool.current_num_threads() {
            s.spawn(|_| work());
        }
        work();
        while in_flight.load(Ordering::Acquire) != 0 {
            std::hint::spin_loop();
        }
    });
    match first_error.into_inner().unwrap_or_else(PoisonError::into_inner) {
        Some((_, e)) => Err(e),
        None => Ok(()),
    }
}

/// Runs `$body` for every member (`$pat` binds its index and its zipped rows of the buffers, each
/// `$buf` cut in rows of `$len`) as `$split` says, on the calling thread or shared with rayon's
/// threads ([`run_shared`]), and folds the results into the first error in member order.
macro_rules! for_members {
    ($split:expr, $envs:expr, [$($buf:expr => $len:expr),*], |$pat:pat_param| $body:expr) => {
        match $split {
            Split::Serial => $envs
                .iter_mut()
                $(.zip($buf.chunks_mut($len)))*
                .enumerate()
                .map(|$pat| $body)
                .fold(Ok(()), first_error),
            Split::Shared(claim) => run_shared(
                $envs.iter_mut()$(.zip($buf.chunks_mut($len)))*.enumerate(),
                claim,
                |i, item| {
                    let $pat = (i, item);
                    $body
                },
            ),
        }
    };
}

/// How a batch of `n` runs: split by work, not by a fixed member count. A member's step is
/// `dt / h` RK4 steps (a control interval, or a half stride of the nominal gait). Below
/// [`SERIAL_BELOW_STEPS`] for the whole batch it runs on the calling thread; else the threads
/// share it, taking members worth at least [`CLAIM_STEPS`] RK4 steps at a time (one half-stride
/// member, eight `control_dt` members), and at least two takes per thread.
fn split(cfg: &EnvConfig, n: usize) -> Split {
    let steps_per_member = (cfg.dt() / cfg.sim.h).ceil().max(1.0);
    let threads = hexrun_core::pool::default_threads();
    if threads <= 1 || n as f64 * steps_per_member < SERIAL_BELOW_STEPS {
        return Split::Serial;
    }
    let by_work = (CLAIM_STEPS as f64 / steps_per_member).ceil() as usize;
    let by_threads = n / (2 * threads);
    Split::Shared(by_work.min(by_threads).max(1))
}

impl VecEnv {
    /// Checks a batch's size before anything is allocated: at most [`MAX_ENVS`] members, and
    /// one batch step (which cannot be interrupted) within [`MAX_STEPS_PER_BATCH_CALL`] RK4 steps
    /// over all members.
    pub fn check_size(cfg: &EnvConfig, num_envs: usize) -> Result<(), EnvError> {
        if num_envs > MAX_ENVS {
            return Err(EnvError::Config(format!("num_envs = {num_envs}: allowed [1, {MAX_ENVS}]")));
        }
        let per_member = cfg.max_step_time() / cfg.sim.h;
        let work = per_member * num_envs as f64;
        if work > MAX_STEPS_PER_BATCH_CALL {
            return Err(EnvError::Config(format!(
                "num_envs = {num_envs} members x {per_member:.3e} RK4 steps per decision = {work:.3e} per step call; at \
                 most {MAX_STEPS_PER_BATCH_CALL:e} (fewer members, a smaller control_dt or a larger h)"
            )));
        }
        Ok(())
    }

    /// `n` members sharing `cfg`; each is seeded with 0 until [`VecEnv::reset`].
    /// `max_episode_steps` truncates episodes (as Gymnasium's `TimeLimit`: truncated is set when
    /// the count is reached, whether or not the step also terminated).
    pub fn new(
        cfg: EnvConfig,
        n: usize,
        autoreset: Autoreset,
        max_episode_steps: Option<u64>,
    ) -> Result<Self, EnvError> {
        if n == 0 {
            return Err(EnvError::Config("num_envs must be >= 1".into()));
        }
        if max_episode_steps == Some(0) {
            return Err(EnvError::Config("max_episode_steps must be >= 1".into()));
        }
        let split = split(&cfg, n);
        let cfg = Arc::new(cfg);
        let env = HexEnv::shared(Arc::clone(&cfg))?;
        let envs = (0..n).map(|_| Member { env: env.with_own_config(), steps: 0, done: false }).collect();
        Ok(VecEnv { envs, cfg, autoreset, max_episode_steps, final_scratch: Vec::new(), split })
    }

    /// Number of members.
    pub fn len(&self) -> usize {
        self.envs.len()
    }
    /// Always false (a batch has at least one member).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }
    /// The shared configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }
    /// Observation length.
    pub fn obs_dim(&self) -> usize {
        self.envs[0].env.obs_dim()
    }
    /// Action length.
    pub fn act_dim(&self) -> usize {
        self.envs[0].env.act_dim()
    }
    /// The autoreset mode.
    pub fn autoreset(&self) -> Autoreset {
        self.autoreset
    }
    /// A member.
    pub fn env(&self, i: usize) -> Option<&HexEnv> {
        self.envs.get(i).map(|m| &m.env)
    }
    /// A member, mutable (resets and state changes; the batch's step counters stay).
    pub fn env_mut(&mut self, i: usize) -> Option<&mut HexEnv> {
        self.envs.get_mut(i).map(|m| &mut m.env)
    }

    /// Restores member `i` from bytes of [`HexEnv::get_state_bytes`] (a single env's or a
    /// member's, with the same settings): the member continues from that state with its step
    /// count, and a pending next-step autoreset is dropped unless the state itself has ended.
    /// On an error nothing changes.
    pub fn set_state_bytes(&mut self, i: usize, bytes: &[u8]) -> Result<(), EnvError> {
        let n = self.envs.len();
        let max = self.max_episode_steps;
        let m =
            self.envs.get_mut(i).ok_or_else(|| EnvError::Config(format!("no env {i} in a batch of {n}")))?;
        m.env.set_state_bytes(bytes)?;
        m.steps = m.env.episode_steps();
        m.done = self.autoreset == Autoreset::NextStep
            && (m.env.terminated() || max.is_some_and(|k| m.steps >= k));
        Ok(())
    }

    /// Resets the members where `mask` is true (all if `mask` is `None`), member i with
    /// `seeds[i]` if given, and writes their observations and scalar rows (reward 0).
    pub fn reset(
        &mut self,
        seeds: Option<&[Option<u64>]>,
        mask: Option<&[bool]>,
        obs: &mut [f64],
        scalars: &mut [f64],
    ) -> Result<(), EnvError> {
        let n = self.envs.len();
        let (od, ad) = (self.obs_dim(), self.act_dim());
        let _ = ad;
        check_len("obs", obs.len(), n * od)?;
        check_len("scalars", scalars.len(), n * SCALAR_FIELDS)?;
        if let Some(s) = seeds {
            check_len("seeds", s.len(), n)?;
        }
        if let Some(m) = mask {
            check_len("reset mask", m.len(), n)?;
        }
        let reset = |i: usize, m: &mut Member, o: &mut [f64], s: &mut [f64]| {
            if mask.is_some_and(|m| !m[i]) {
                return Ok(());
            }
            m.env.reset(seeds.and_then(|s| s[i]), None)?;
            m.steps = 0;
            m.done = false;
            m.env.write_obs(o);
            write_scalars(m, s, false, false, true);
            Ok(())
        };
        for_members!(self.split, self.envs, [obs => od, scalars => SCALAR_FIELDS], |(i, ((m, o), s))| {
            reset(i, m, o, s)
        })
    }

    /// [`VecEnv::reset`], member i also taking the task settings `task_settings[i]` if given (its
    /// configuration from this reset on, its autoresets included, until set again:
    /// [`HexEnv::reset_with_config`] on the batch's configuration with them changed). The member
    /// then runs bit for bit as a single env built with those settings. Its observation must stay
    /// within the batch's bounds (the batch's observation space); errors name `what[i]` and
    /// change nothing.
    pub fn reset_with_task_settings(
        &mut self,
        seeds: Option<&[Option<u64>]>,
        mask: Option<&[bool]>,
        task_settings: &[Option<Vec<(String, crate::settings::Value)>>],
        what: &str,
        obs: &mut [f64],
        scalars: &mut [f64],
    ) -> Result<(), EnvError> {
        let n = self.envs.len();
        let od = self.obs_dim();
        check_len("obs", obs.len(), n * od)?;
        check_len("scalars", scalars.len(), n * SCALAR_FIELDS)?;
        check_len(what, task_settings.len(), n)?;
        if let Some(s) = seeds {
            check_len("seeds", s.len(), n)?;
        }
        if let Some(m) = mask {
            check_len("reset mask", m.len(), n)?;
        }
        let (blo, bhi) = self.cfg.obs_bounds();
        let mut fresh = Vec::new();
        for (i, values) in task_settings.iter().enumerate() {
            let Some(values) = values else { continue };
            let label = |e: EnvError| EnvError::Config(format!("{what}[{i}]: {e}"));
            if mask.is_some_and(|m| !m[i]) {
                return Err(EnvError::Config(format!(
                    "{what}[{i}] is given for a member the mask does not reset"
                )));
            }
            let cfg = self.cfg.with_task_settings(values).map_err(label)?;
            let (lo, hi) = cfg.obs_bounds();
            let names = cfg.observation_names();
            if let Some(k) = (0..lo.len()).find(|&k| k >= blo.len() || lo[k] < blo[k] || hi[k] > bhi[k]) {
                return Err(label(EnvError::Config(format!(
                    "observation {} would range over [{}, {}], outside the batch's [{}, {}] (the observation space)",
                    names.get(k).map_or("?", String::as_str),
                    lo[k],
                    hi[k],
                    blo.get(k).copied().unwrap_or(f64::NAN),
                    bhi.get(k).copied().unwrap_or(f64::NAN)
                ))));
            }
            let mut env = self.envs[i].env.clone();
            env.reset_with_config(cfg, seeds.and_then(|s| s[i])).map_err(label)?;
            fresh.push((i, env));
        }
        let mut rest: Vec<bool> = (0..n).map(|i| mask.is_none_or(|m| m[i])).collect();
        for (i, _) in &fresh {
            rest[*i] = false;
        }
        self.reset(seeds, Some(&rest), obs, scalars)?;
        for (i, env) in fresh {
            let m = &mut self.envs[i];
            m.env = env;
            m.steps = 0;
            m.done = false;
            m.env.write_obs(&mut obs[i * od..(i + 1) * od]);
            write_scalars(m, &mut scalars[i * SCALAR_FIELDS..(i + 1) * SCALAR_FIELDS], false, false, true);
        }
        Ok(())
    }

    /// Steps every member with its row of `actions` (length n × act_dim) and writes the
    /// observations (n × obs_dim), the scalar rows (n × [`SCALAR_FIELDS`]) and, in
    /// [`Autoreset::SameStep`] mode, the last observation of each finished episode into
    /// `final_obs` (n × obs_dim; rows of members that did not finish are left as they are).
    pub fn step<A: Copy + Into<f64> + Send + Sync>(
        &mut self,
        actions: &[A],
        obs: &mut [f64],
        scalars: &mut [f64],
        final_obs: Option<&mut [f64]>,
    ) -> Result<(), EnvError> {
        self.step_with(actions, obs, scalars, final_obs, &hexrun_core::pool::never)
    }

    /// [`VecEnv::step`], asking `cancel` before the members' steps (every
    /// [`CANCEL_EVERY`] members, on each thread): once it says so, the members not stepped yet
    /// are left as they are and the call returns an error. The batch is then part-stepped (each
    /// member consistent on its own, the buffers part-written): reset it.
    pub fn step_with<A: Copy + Into<f64> + Send + Sync>(
        &mut self,
        actions: &[A],
        obs: &mut [f64],
        scalars: &mut [f64],
        final_obs: Option<&mut [f64]>,
        cancel: hexrun_core::pool::Cancel<'_>,
    ) -> Result<(), EnvError> {
        let n = self.envs.len();
        let (od, ad) = (self.obs_dim(), self.act_dim());
        check_len("actions", actions.len(), n * ad)?;
        check_len("obs", obs.len(), n * od)?;
        check_len("scalars", scalars.len(), n * SCALAR_FIELDS)?;
        // Validate every action first so that an error leaves the batch untouched: one
        // branch-free pass (it vectorises), the position only when something is wrong.
        let all_finite = actions.iter().fold(true, |ok, v| ok & (*v).into().is_finite());
        if !all_finite {
            if let Some(j) = actions.iter().position(|v| !(*v).into().is_finite()) {
                let (i, k) = (j / ad, j % ad);
                return Err(EnvError::Action(crate::action::ActionError(format!(
                    "action of env {i}, component {k} is not finite"
                ))));
            }
        }
        let mode = self.autoreset;
        let max_steps = self.max_episode_steps;
        // Every error a member's step can raise is checked here, before any member moves: a
        // failing batch call changes nothing.
        if mode == Autoreset::Disabled {
            if let Some(i) =
                self.envs.iter().position(|m| m.env.terminated() || max_steps.is_some_and(|k| m.steps >= k))
            {
                return Err(EnvError::State(format!(
                    "step() on finished member {i} with autoreset disabled; reset it"
                )));
            }
        }
        let final_dummy = &mut self.final_scratch;
        let (final_obs, has_final) = match final_obs {
            Some(f) => {
                check_len("final_obs", f.len(), n * od)?;
                (f, true)
            }
            None => {
                final_dummy.resize(n * od, 0.0);
                (&mut final_dummy[..], false)
            }
        };
        if mode == Autoreset::SameStep && !has_final {
            return Err(EnvError::Config("same-step autoreset needs a final_obs buffer".into()));
        }
        // Nothing is allocated per member: member i's action row is sliced in place (an empty row
        // when there are no actions) and the results fold into the first error.
        let stopped = AtomicBool::new(false);
        for_members!(
            self.split,
            self.envs,
            [obs => od, scalars => SCALAR_FIELDS, final_obs => od],
            |(i, (((m, o), s), f))| {
                if stopped.load(Ordering::Relaxed) || (i % CANCEL_EVERY == 0 && cancel()) {
                    stopped.store(true, Ordering::Relaxed);
                    return Err(EnvError::State("the batch step was interrupted".into()));
                }
                step_member(m, &actions[i * ad..(i + 1) * ad], o, s, f, mode, max_steps)
            }
        )
    }
}

/// The first error of two results in batch order.
fn first_error(a: Result<(), EnvError>, b: Result<(), EnvError>) -> Result<(), EnvError> {
    a.and(b)
}

fn check_len(what: &str, got: usize, want: usize) -> Result<(), EnvError> {
    if got == want {
        Ok(())
    } else {
        Err(EnvError::Config(format!("{what} has {got} elements, expected {want}")))
    }
}

fn step_member<A: Copy + Into<f64>>(
    m: &mut Member,
    action: &[A],
    obs: &mut [f64],
    scalars: &mut [f64],
    final_obs: &mut [f64],
    mode: Autoreset,
    max_steps: Option<u64>,
) -> Result<(), EnvError> {
    if m.done {
        // NextStep: this step is the reset.
        m.env.reset(None, None)?;
        m.steps = 0;
        m.done = false;
        m.env.write_obs(obs);
        write_scalars(m, scalars, false, false, true);
        return Ok(());
    }
    let timed_out = |m: &Member| max_steps.is_some_and(|k| m.steps >= k) || m.env.time_limit_reached();
    if mode == Autoreset::Disabled && (m.env.terminated() || timed_out(m)) {
        return Err(EnvError::State("step() on a finished member with autoreset disabled; reset it".into()));
    }
    let info = *m.env.step(action)?;
    m.steps += 1;
    let terminated = info.terminated;
    let truncated = timed_out(m);
    m.env.write_obs(obs);
    write_scalars(m, scalars, terminated, truncated, false);
    if terminated || truncated {
        match mode {
            Autoreset::NextStep => m.done = true,
            Autoreset::SameStep => {
                final_obs.copy_from_slice(obs);
                m.env.reset(None, None)?;
                m.steps = 0;
                m.env.write_obs(obs);
            }
            Autoreset::Disabled => {}
        }
    }
    Ok(())
}

fn write_scalars(m: &Member, s: &mut [f64], terminated: bool, truncated: bool, first: bool) {
    let info = m.env.last_info();
    s[0] = if first { 0.0 } else { info.reward };
    s[1] = f64::from(u8::from(terminated));
    s[2] = f64::from(u8::from(truncated));
    info.write_row(&mut s[3..3 + INFO_FIELDS.len()]);
    s[3 + INFO_FIELDS.len()] = m.steps as f64;
    s[4 + INFO_FIELDS.len()] = f64::from(u8::from(first));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::orbit::paper_params;
    use crate::rng::SplitMix64;
    use crate::task::{FlatTask, SpeedTask, Task, TerrainTask};

    #[test]
    fn batch_equals_single_envs() {
        for task in
            [Task::Flat(FlatTask), Task::Terrain(TerrainTask::default()), Task::Speed(SpeedTask::default())]
        {
            let cfg = EnvConfig::new(paper_params(), task);
            let n = 5;
            let max = 40;
            let mut v = VecEnv::new(cfg.clone(), n, Autoreset::NextStep, Some(max)).unwrap();
            let (od, ad) = (v.obs_dim(), v.act_dim());
            let mut obs = vec![0.0; n * od];
            let mut sc = vec![0.0; n * SCALAR_FIELDS];
            let seeds: Vec<Option<u64>> = (0..n as u64).map(|i| Some(100 + i)).collect();
            v.reset(Some(&seeds), None, &mut obs, &mut sc).unwrap();
            let mut singles: Vec<HexEnv> = (0..n)
                .map(|i| {
                    let mut e = HexEnv::new(cfg.clone()).unwrap();
                    e.reset(Some(100 + i as u64), None).unwrap();
                    e
                })
                .collect();
            let mut done = vec![false; n];
            let mut steps = vec![0u64; n];
            let mut rng = SplitMix64::new(5);
            let mut o1 = vec![0.0; od];
            for _ in 0..100 {
                let acts: Vec<f32> = (0..n * ad).map(|_| rng.range(-1.5, 1.5) as f32).collect();
                v.step(&acts, &mut obs, &mut sc, None).unwrap();
                for i in 0..n {
                    let e = &mut singles[i];
                    let row = &sc[i * SCALAR_FIELDS..(i + 1) * SCALAR_FIELDS];
                    if done[i] {
                        e.reset(None, None).unwrap();
                        done[i] = false;
                        steps[i] = 0;
                        assert_eq!(row[0], 0.0);
                    } else {
                        let info = *e.step(&acts[i * ad..(i + 1) * ad]).unwrap();
                        steps[i] += 1;
                        assert_eq!(row[0], info.reward);
                        assert_eq!(row[1] != 0.0, info.terminated);
                        done[i] = info.terminated || steps[i] >= max;
                        assert_eq!(row[2] != 0.0, steps[i] >= max);
                    }
                    e.write_obs(&mut o1);
                    assert_eq!(&obs[i * od..(i + 1) * od], &o1[..]);
                }
            }
        }
    }

    #[test]
    fn a_member_with_its_own_terrain_level_is_the_single_env_with_it() {
        use crate::settings::Value;
        let level = |h: f64| TerrainTask {
            max_step_height: h,
            max_level: (3.0 * h).max(0.75),
            ..TerrainTask::default()
        };
        let cfg = EnvConfig::new(paper_params(), Task::Terrain(level(0.55)));
        let n = 3;
        let mut v = VecEnv::new(cfg.clone(), n, Autoreset::SameStep, Some(30)).unwrap();
        let (od, ad) = (v.obs_dim(), v.act_dim());
        let mut obs = vec![0.0; n * od];
        let mut sc = vec![0.0; n * SCALAR_FIELDS];
        let mut fin = vec![0.0; n * od];
        let pair = |h: f64, l: f64| {
            Some(vec![
                ("max_step_height".to_string(), Value::Float(h)),
                ("max_level".to_string(), Value::Float(l)),
            ])
        };
        let seeds = [Some(4), Some(5), Some(6)];
        let settings = [pair(0.25, 0.75), None, pair(0.45, 1.35)];
        v.reset_with_task_settings(Some(&seeds), None, &settings, "terrain", &mut obs, &mut sc).unwrap();
        let mut singles: Vec<HexEnv> =
            [level(0.25), level(0.55), TerrainTask { max_level: 1.35, ..level(0.45) }]
                .into_iter()
                .zip(seeds)
                .map(|(t, s)| {
                    let mut e = HexEnv::new(EnvConfig { task: Task::Terrain(t), ..cfg.clone() }).unwrap();
                    e.reset(s, None).unwrap();
                    e
                })
                .collect();
        let mut rng = SplitMix64::new(1);
        let mut o1 = vec![0.0; od];
        let mut steps = [0; 3];
        for _ in 0..120 {
            let acts: Vec<f64> = (0..n * ad).map(|_| rng.range(-1.0, 1.0)).collect();
            v.step(&acts, &mut obs, &mut sc, Some(&mut fin)).unwrap();
            for (i, e) in singles.iter_mut().enumerate() {
                let info = *e.step(&acts[i * ad..(i + 1) * ad]).unwrap();
                steps[i] += 1;
                if info.terminated || steps[i] == 30 {
                    e.reset(None, None).unwrap(); // the member's autoreset keeps its level
                    steps[i] = 0;
                }
                e.write_obs(&mut o1);
                assert_eq!(&obs[i * od..(i + 1) * od], &o1[..]);
            }
        }
        // Refused levels name the member and change nothing.
        let before: Vec<_> = (0..n).map(|i| v.env(i).unwrap().get_state_bytes()).collect();
        for (bad, msg) in [
            ([None, pair(0.5, 2.0), None], "terrain[1]: observation terrain_0.20 would range over [-4, 4]"),
            ([pair(1.5, 1.5), None, None], "terrain[0]: max_step_height = 1.5: allowed [0, 1]"),
            ([None, None, pair(0.3, 0.2)], "terrain[2]: max_level = 0.2 must be >= max_step_height = 0.3"),
        ] {
            let e = v.reset_with_task_settings(None, None, &bad, "terrain", &mut obs, &mut sc).unwrap_err();
            assert!(e.to_string().contains(msg), "{e}");
        }
        let after: Vec<_> = (0..n).map(|i| v.env(i).unwrap().get_state_bytes()).collect();
        assert_eq!(before, after);
    }

    #[test]
    fn a_bad_action_names_its_member_and_changes_nothing() {
        let cfg = EnvConfig::new(paper_params(), Task::Flat(FlatTask));
        let mut v = VecEnv::new(cfg, 4, Autoreset::NextStep, None).unwrap();
        let od = v.obs_dim();
        let mut obs = vec![0.0; 4 * od];
        let mut sc = vec![0.0; 4 * SCALAR_FIELDS];
        v.reset(None, None, &mut obs, &mut sc).unwrap();
        let before = v.env(2).unwrap().get_state_bytes();
        let mut acts = vec![0.0f32; 4 * 8];
        acts[2 * 8 + 5] = f32::NAN;
        let e = v.step(&acts, &mut obs, &mut sc, None).unwrap_err();
        assert!(e.to_string().contains("env 2, component 5"), "{e}");
        assert_eq!(v.env(2).unwrap().get_state_bytes(), before);
    }

    /// A member's worth of work, so that the pool's threads join the shared run.
    fn busy(i: usize) -> f64 {
        (0..2_000).fold(i as f64, |a, k| std::hint::black_box(a * 0.999 + k as f64))
    }

    #[test]
    fn a_shared_run_takes_every_member_once_and_keeps_the_first_error() {
        for claim in [1, 3, CLAIM_STEPS, 100] {
            let mut hits = vec![0u32; 1001];
            let r = run_shared(hits.iter_mut().enumerate(), claim, |i, h| {
                *h += 1;
                busy(i);
                if i % 7 == 5 {
                    Err(EnvError::State(format!("member {i}")))
                } else {
                    Ok(())
                }
            });
            assert!(hits.iter().all(|&h| h == 1), "claim {claim}");
            assert_eq!(r.unwrap_err().to_string(), "member 5");
        }
        assert!(run_shared((0..64).map(|i| (i, ())), 4, |i, ()| {
            busy(i);
            Ok(())
        })
        .is_ok());
    }

    #[test]
    fn a_panic_in_a_shared_run_reaches_the_caller() {
        // On any thread: the run ends (nothing waits for the lost member) and the panic surfaces.
        for at in [0, 37, 63] {
            let r = std::panic::catch_unwind(|| {
                run_shared((0..64).map(|i| (i, ())), 2, |i, ()| {
                    busy(i);
                    assert!(i != at, "member {i} fails");
                    Ok(())
                })
            });
            assert!(r.is_err(), "panic at {at}");
        }
    }

    #[test]
    fn batches_split_by_work() {
        let threads = rayon::current_num_threads();
        let shared = |g: usize| if threads > 1 { Split::Shared(g) } else { Split::Serial };
        let mut cfg = EnvConfig::new(paper_params(), Task::Flat(FlatTask));
        // One RK4 step per member: eight members a take, and at least two takes per thread; a
        // batch of fewer than 96 steps on the calling thread.
        assert_eq!(split(&cfg, 4096), shared(8));
        assert_eq!(split(&cfg, 128), shared((128 / (2 * threads)).clamp(1, 8)));
        assert_eq!(split(&cfg, 95), Split::Serial);
        assert_eq!(split(&cfg, 32), Split::Serial);
        cfg.decision = crate::config::Decision::HalfStride;
        // 20 RK4 steps per half stride: one member a take.
        assert_eq!(split(&cfg, 4096), shared(1));
        assert_eq!(split(&cfg, 32), shared(1));
        assert_eq!(split(&cfg, 4), Split::Serial);
        assert_eq!(split(&cfg, 1), Split::Serial);
    }

    #[test]
    fn same_step_autoreset_writes_final_obs() {
        let cfg = EnvConfig::new(paper_params(), Task::Flat(FlatTask));
        let mut v = VecEnv::new(cfg, 3, Autoreset::SameStep, Some(5)).unwrap();
        let od = v.obs_dim();
        let mut obs = vec![0.0; 3 * od];
        let mut fin = vec![f64::NAN; 3 * od];
        let mut sc = vec![0.0; 3 * SCALAR_FIELDS];
        v.reset(None, None, &mut obs, &mut sc).unwrap();
        let first = obs.clone();
        for k in 1..=5 {
            v.step(&[0.0f64; 3 * 8], &mut obs, &mut sc, Some(&mut fin)).unwrap();
            assert_eq!(sc[2] != 0.0, k == 5);
        }
        assert!(fin.iter().all(|x| x.is_finite()));
        // Seed 0 everywhere and the stream continues: the new episode starts elsewhere.
        assert_ne!(obs, first);
        assert!(v.step(&[0.0f64; 3], &mut obs, &mut sc, Some(&mut fin)).is_err());
    }
}
