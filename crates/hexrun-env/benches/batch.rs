//! Throughput of the task layer: single env steps per second (zero and random actions) and the
//! parallel batch's env steps per second at several batch sizes. Prints figures; asserts nothing.
//!
//! Run: `cargo bench -p hexrun-env --bench batch`
use hexrun_env::{
    orbit::paper_params, Autoreset, EnvConfig, HexEnv, SplitMix64, Task, VecEnv, SCALAR_FIELDS,
};
use std::time::Instant;

fn main() {
    let cfg = EnvConfig::new(paper_params(), Task::Flat);
    let mut env = HexEnv::new(cfg.clone()).unwrap();
    let mut rng = SplitMix64::new(1);
    let steps = 200_000;
    let acts: Vec<f32> = (0..steps * 8).map(|_| rng.range(-1.0, 1.0) as f32).collect();
    {
        // The engine alone, for comparison: step(0.05) from the start state.
        let start = env.start_state().clone();
        let mut sim = hexrun_core::Simulator::new(paper_params()).unwrap();
        sim.restore(&start);
        let t0 = Instant::now();
        for _ in 0..steps {
            sim.step(0.05);
        }
        let s = t0.elapsed().as_secs_f64();
        println!("engine alone, step(0.05): {:.2} us/step", s / steps as f64 * 1e6);
    }
    for (label, random) in [("zero actions", false), ("random actions", true)] {
        env.reset(Some(0), None).unwrap();
        let zero = [0.0f32; 8];
        let mut obs = vec![0.0; env.obs_dim()];
        let mut events = 0;
        let t0 = Instant::now();
        for k in 0..steps {
            let a = if random { &acts[k * 8..k * 8 + 8] } else { &zero[..] };
            let info = *env.step(a).unwrap();
            events += info.num_events;
            env.write_obs(&mut obs);
            if info.terminated {
                env.reset(None, None).unwrap();
            }
        }
        let s = t0.elapsed().as_secs_f64();
        println!(
            "single env, {label}: {:.0} steps/s ({:.2} us/step, {:.2} events/step)",
            steps as f64 / s,
            s / steps as f64 * 1e6,
            events as f64 / steps as f64
        );
    }
    for n in [64usize, 256, 1024, 4096] {
        let mut v = VecEnv::new(cfg.clone(), n, Autoreset::NextStep, Some(1000)).unwrap();
        let mut obs = vec![0.0; n * v.obs_dim()];
        let mut sc = vec![0.0; n * SCALAR_FIELDS];
        v.reset(None, None, &mut obs, &mut sc).unwrap();
        let a: Vec<f32> = (0..n * 8).map(|_| rng.range(-1.0, 1.0) as f32).collect();
        let k = (400_000 / n).max(10);
        let t0 = Instant::now();
        for _ in 0..k {
            v.step(&a, &mut obs, &mut sc, None).unwrap();
        }
        let s = t0.elapsed().as_secs_f64();
        println!(
            "batch of {n}: {:.0} env steps/s on {} threads",
            (n * k) as f64 / s,
            rayon::current_num_threads()
        );
    }
}
