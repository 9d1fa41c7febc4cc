//! Throughput of the task layer, in the settings the project trains in. Prints figures; asserts
//! nothing.
//!
//! - Decisions: half-stride decisions (each step runs to the next apex) with random actions drawn
//!   beforehand, on the terrain task and beside HexRun-v0's zero action: µs per decision (wall and
//!   process CPU), events, RK4 steps and event probes per decision, single env and native batch.
//! - Fixed steps: control_dt 0.05 with a new random action every step (HexRun-v0), single env
//!   and batch.
//! - Pauses: two batch cases with the calling thread busy for `PAUSE_US` before each batch step,
//!   as a policy's forward pass keeps it in training (the batch's other threads fall asleep).
//!
//! Each figure is the median of `REPEATS` runs (the machine may be shared; CPU time per decision
//! is less sensitive to that than wall time).
//!
//! Run: `cargo bench -p hexrun-env --bench batch` (`-- quick` for shorter runs; `-- h=0.1` runs
//! every case at another RK4 step than the envs' default, the `h` setting).
use hexrun_env::{
    orbit::paper_params,
    settings::{Range, Value, H_RANGE},
    Autoreset, Decision, EnvConfig, FlatTask, HexEnv, SplitMix64, Task, TerrainTask, VecEnv, SCALAR_FIELDS,
};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const REPEATS: usize = 5;
/// The calling thread's busy time between batch steps in the paused cases (a policy's forward
/// pass on a batch).
const PAUSE_US: u64 = 500;
/// Episodes are truncated as the registered envs do.
const MAX_EPISODE_STEPS: u64 = 1000;

/// Process CPU time (user + system, all threads) in seconds, from /proc (Linux); None elsewhere.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    // USER_HZ is 100 on every Linux configuration in use.
    Some((utime + stime) / 100.0)
}

/// CPU seconds of each thread of the process (Linux), by thread id.
fn thread_cpu() -> Vec<(u64, f64)> {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else { return Vec::new() };
    let mut out = Vec::new();
    for e in dir.flatten() {
        let Some(tid) = e.file_name().to_str().and_then(|s| s.parse::<u64>().ok()) else { continue };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else { continue };
        let Some(close) = stat.rfind(')') else { continue };
        let f: Vec<&str> = stat[close + 2..].split_whitespace().collect();
        let t = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
        out.push((tid, (t(11) + t(12)) / 100.0));
    }
    out
}

/// The shares of the CPU time spent between two [`thread_cpu`] readings, largest first.
fn thread_shares(before: &[(u64, f64)], after: &[(u64, f64)]) -> Vec<f64> {
    let mut d: Vec<f64> = after
        .iter()
        .map(|(tid, c)| c - before.iter().find(|(t, _)| t == tid).map_or(0.0, |(_, b)| *b))
        .collect();
    let total: f64 = d.iter().sum();
    d.sort_by(|a, b| b.total_cmp(a));
    d.into_iter().filter(|v| *v > 0.0).map(|v| v / total.max(1e-12)).collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

#[derive(Clone, Copy)]
struct Case {
    label: &'static str,
    terrain: bool,
    half_stride: bool,
    random: bool,
}

/// The RK4 step of every case if `h=<step>` is given, else the envs' default.
static STEP: OnceLock<Option<f64>> = OnceLock::new();

fn config(case: Case) -> EnvConfig {
    let task = if case.terrain { Task::Terrain(TerrainTask::default()) } else { Task::Flat(FlatTask) };
    let mut cfg = EnvConfig::new(paper_params(), task);
    if case.half_stride {
        cfg.decision = Decision::HalfStride;
    }
    if let Some(h) = STEP.get().copied().flatten() {
        cfg.sim.h = h;
    }
    cfg
}

/// Figures of one run: seconds (wall), seconds (CPU), decisions, events, RK4 steps, probes.
struct Run {
    wall: f64,
    cpu: Option<f64>,
    /// Shares of the CPU time by thread (batch runs), largest first.
    shares: Vec<f64>,
    decisions: u64,
    events: u64,
    rk4: u64,
    probes: u64,
}

fn single(case: Case, decisions: usize, acts: &[f32]) -> Run {
    let mut env = HexEnv::new(config(case)).unwrap();
    env.reset(Some(0), None).unwrap();
    let ad = env.act_dim();
    let zero = vec![0.0f32; ad];
    let mut obs = vec![0.0; env.obs_dim()];
    let n_acts = acts.len() / ad;
    let (mut events, mut steps) = (0u64, 0u64);
    let c0 = env.sim().counters();
    let cpu0 = cpu_seconds();
    let t0 = Instant::now();
    for k in 0..decisions {
        let a = if case.random { &acts[(k % n_acts) * ad..(k % n_acts + 1) * ad] } else { &zero[..] };
        let info = *env.step(a).unwrap();
        events += info.num_events as u64;
        steps += 1;
        env.write_obs(&mut obs);
        if info.terminated || steps >= MAX_EPISODE_STEPS {
            env.reset(None, None).unwrap();
            steps = 0;
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = cpu_seconds().zip(cpu0).map(|(a, b)| a - b);
    let c1 = env.sim().counters();
    Run {
        wall,
        cpu,
        shares: Vec::new(),
        decisions: decisions as u64,
        events,
        rk4: c1.rk4_steps - c0.rk4_steps,
        probes: c1.event_probes - c0.event_probes,
    }
}

/// With `pause`, the calling thread spins that long before each batch step, as a policy's forward
/// pass keeps it busy while the batch's other threads idle, and only the steps are timed (wall
/// time; the CPU time would count the pauses).
fn batch(case: Case, n: usize, decisions: usize, acts: &[f32], pause: Option<Duration>) -> Run {
    let mut v = VecEnv::new(config(case), n, Autoreset::NextStep, Some(MAX_EPISODE_STEPS)).unwrap();
    let (od, ad) = (v.obs_dim(), v.act_dim());
    let mut obs = vec![0.0; n * od];
    let mut sc = vec![0.0; n * SCALAR_FIELDS];
    let seeds: Vec<Option<u64>> = (0..n as u64).map(Some).collect();
    v.reset(Some(&seeds), None, &mut obs, &mut sc).unwrap();
    let zero = vec![0.0f32; n * ad];
    let n_batches = (acts.len() / (n * ad)).max(1);
    let k = (decisions / n).max(4);
    let counters = |v: &VecEnv| {
        (0..n).fold((0, 0), |(r, p), i| {
            let c = v.env(i).unwrap().sim().counters();
            (r + c.rk4_steps, p + c.event_probes)
        })
    };
    let (r0, p0) = counters(&v);
    let num_events = 3 + hexrun_env::INFO_FIELDS.iter().position(|f| f.name == "num_events").unwrap();
    let mut events = 0.0;
    let threads0 = thread_cpu();
    let cpu0 = cpu_seconds();
    let mut wall = 0.0;
    for s in 0..k {
        if let Some(p) = pause {
            let t = Instant::now();
            while t.elapsed() < p {
                std::hint::spin_loop();
            }
        }
        let b = s % n_batches;
        let a = if case.random { &acts[b * n * ad..(b + 1) * n * ad] } else { &zero[..] };
        let t0 = Instant::now();
        v.step(a, &mut obs, &mut sc, None).unwrap();
        wall += t0.elapsed().as_secs_f64();
        events += sc.chunks(SCALAR_FIELDS).map(|r| r[num_events]).sum::<f64>();
    }
    let cpu = cpu_seconds().zip(cpu0).map(|(a, b)| a - b).filter(|_| pause.is_none());
    let shares = if pause.is_none() { thread_shares(&threads0, &thread_cpu()) } else { Vec::new() };
    let (r1, p1) = counters(&v);
    Run { wall, cpu, shares, decisions: (n * k) as u64, events: events as u64, rk4: r1 - r0, probes: p1 - p0 }
}

fn report(what: &str, runs: Vec<Run>) {
    let d = runs[0].decisions as f64;
    let wall = median(runs.iter().map(|r| r.wall / r.decisions as f64 * 1e6).collect());
    let cpu = runs
        .iter()
        .all(|r| r.cpu.is_some())
        .then(|| median(runs.iter().map(|r| r.cpu.unwrap() / r.decisions as f64 * 1e6).collect()));
    let r = &runs[0];
    let shares = if r.shares.is_empty() {
        String::new()
    } else {
        let s: Vec<String> = r.shares.iter().take(3).map(|v| format!("{:.0}%", 100.0 * v)).collect();
        format!(" | CPU by thread {}", s.join("/"))
    };
    println!(
        "{what:<58} {:>9.0} /s {:>8.2} us wall {:>8} us CPU | {:>5.2} events {:>6.2} RK4 steps {:>5.2} probes per decision{shares}",
        1e6 / wall,
        wall,
        cpu.map_or("-".into(), |c| format!("{c:.2}")),
        r.events as f64 / d,
        r.rk4 as f64 / d,
        r.probes as f64 / d,
    );
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let args: Vec<String> = std::env::args().collect();
    let step = args.iter().find_map(|a| a.strip_prefix("h=")).map(|v| {
        let h = v.parse::<f64>().unwrap_or_else(|_| panic!("h=<step>: a number, not {v:?}"));
        // The env's own check of its `h` setting, with its message.
        if let Err(e) = Range::Number(H_RANGE).check("h", &Value::Float(h)) {
            panic!("{e}");
        }
        h
    });
    STEP.set(step).expect("set once");
    if let Some(k) = args.iter().position(|a| a.starts_with("profile")) {
        // One case, short, for an instruction-count profiler (valgrind --tool=callgrind):
        // `profile` terrain half-stride decisions with random actions (default 2,000),
        // `profile-fixed` HexRun-v0 control_dt steps with random actions (default 40,000),
        // `profile-batch` control_dt steps of a batch of 1,024 HexRun-v0 members with random
        // actions (default 40 batch steps; RAYON_NUM_THREADS=1 gives counts independent of the
        // scheduling), `profile-batch-terrain` terrain half-stride decisions of a batch of 1,024
        // (default 10 batch steps). An optional count follows the mode: two runs of different
        // lengths give the cost per decision without the setup's.
        let count = args.get(k + 1).and_then(|c| c.parse::<usize>().ok());
        let mut rng = SplitMix64::new(1);
        let acts: Vec<f32> = (0..65_536 * 8).map(|_| rng.range(-1.0, 1.0) as f32).collect();
        let fixed = Case { label: "", terrain: false, half_stride: false, random: true };
        let terrain = Case { label: "", terrain: true, half_stride: true, random: true };
        let r = match args[k].as_str() {
            "profile-batch" => batch(fixed, 1024, 1024 * count.unwrap_or(40), &acts, None),
            "profile-batch-terrain" => batch(terrain, 1024, 1024 * count.unwrap_or(10), &acts, None),
            "profile-fixed" => single(fixed, count.unwrap_or(40_000), &acts),
            _ => single(terrain, count.unwrap_or(2000), &acts),
        };
        println!("{} decisions, {} RK4 steps, {} events", r.decisions, r.rk4, r.events);
        return;
    }
    let scale = if quick { 0.2 } else { 1.0 };
    let threads = rayon::current_num_threads();
    let mut rng = SplitMix64::new(1);
    // Random actions, drawn beforehand (a pool of 65,536 action vectors, cycled).
    let acts: Vec<f32> = (0..65_536 * 8).map(|_| rng.range(-1.0, 1.0) as f32).collect();
    let half = [
        Case {
            label: "HexRun-v0, half stride, zero action",
            terrain: false,
            half_stride: true,
            random: false,
        },
        Case {
            label: "HexRun-v0, half stride, random actions",
            terrain: false,
            half_stride: true,
            random: true,
        },
        Case {
            label: "HexRunTerrain-v0, half stride, zero action",
            terrain: true,
            half_stride: true,
            random: false,
        },
        Case {
            label: "HexRunTerrain-v0, half stride, random actions",
            terrain: true,
            half_stride: true,
            random: true,
        },
    ];
    // The step the cases run at (`config`'s, with `h=<step>` or without).
    let h = config(half[0]).sim.h;
    println!("median of {REPEATS} runs; machine may be shared; batch on {threads} threads; h = {h}");
    let fixed = Case {
        label: "HexRun-v0, control_dt 0.05, random actions",
        terrain: false,
        half_stride: false,
        random: true,
    };
    let fixed_terrain = Case {
        label: "HexRunTerrain-v0, control_dt 0.05, random actions",
        terrain: true,
        half_stride: false,
        random: true,
    };
    let n_half = (20_000.0 * scale) as usize;
    let n_fixed = (400_000.0 * scale) as usize;
    for case in half {
        report(
            &format!("single env, {}", case.label),
            (0..REPEATS).map(|_| single(case, n_half, &acts)).collect(),
        );
    }
    for case in [fixed, fixed_terrain] {
        report(
            &format!("single env, {}", case.label),
            (0..REPEATS).map(|_| single(case, n_fixed, &acts)).collect(),
        );
    }
    let terrain_random = half[3];
    for n in [32usize, 256, 1024] {
        let runs = (0..REPEATS)
            .map(|_| batch(terrain_random, n, (40_000.0 * scale) as usize, &acts, None))
            .collect();
        report(&format!("batch N={n}, {}", terrain_random.label), runs);
    }
    let runs = (0..REPEATS).map(|_| batch(half[0], 1024, (40_000.0 * scale) as usize, &acts, None)).collect();
    report(&format!("batch N=1024, {}", half[0].label), runs);
    for n in [32usize, 1024, 4096] {
        let runs = (0..REPEATS).map(|_| batch(fixed, n, (800_000.0 * scale) as usize, &acts, None)).collect();
        report(&format!("batch N={n}, {}", fixed.label), runs);
    }
    // As in training: the policy's forward pass between batch steps lets the batch's other
    // threads fall asleep, and waking them is part of each step.
    let pause = Some(Duration::from_micros(PAUSE_US));
    let runs =
        (0..REPEATS).map(|_| batch(terrain_random, 32, (8_000.0 * scale) as usize, &acts, pause)).collect();
    report(&format!("batch N=32, {}, {PAUSE_US} us pauses", terrain_random.label), runs);
    let runs = (0..REPEATS).map(|_| batch(fixed, 256, (200_000.0 * scale) as usize, &acts, pause)).collect();
    report(&format!("batch N=256, {}, {PAUSE_US} us pauses", fixed.label), runs);
}
