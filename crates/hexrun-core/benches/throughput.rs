//! Throughput of the engine on the paper gait (ω/2π = 0.5, φ0 = 0.175π, d_l = 0), one core:
//! half strides per second and RK4 steps per second, at the default step and at the step that
//! reaches 1e-8 accuracy of the apex fixed point. Prints figures; asserts nothing.
//!
//! Run: `cargo bench -p hexrun-core --bench throughput`
use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::{ModelParams, SimConfig, Simulator, Terrain};
use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let params = ModelParams::with(0.5, 0.175 * PI, 0.0);
    let orbit = find_fixed_point(&params, &FixedPointOptions::default()).expect("the paper's orbit");
    println!(
        "paper gait: f = 0.5, phi0 = 0.175 pi, d_l = 0; half stride = {:.4} time units",
        orbit.half_period
    );
    for (label, h) in [("default step h = 0.025 ", 0.025), ("1e-8 step    h = 0.003125", 0.003125)] {
        let cfg = SimConfig { h, ..Default::default() };
        let mut sim = Simulator::with_config(params, Terrain::Flat, cfg).unwrap();
        sim.restore(&orbit.state);
        let half_strides = 2000.0;
        let t_end = half_strides * orbit.half_period;
        // Warm up, then time several repeats and keep the best.
        let mut best = f64::INFINITY;
        let mut events = 0;
        for _ in 0..5 {
            sim.restore(&orbit.state);
            let t0 = Instant::now();
            let mut n_events = 0;
            for _ in 0..(t_end / 0.1).round() as usize {
                sim.step(0.1);
                n_events += sim.events().len();
            }
            black_box(sim.body());
            best = best.min(t0.elapsed().as_secs_f64());
            events = n_events;
            assert!(sim.failure().is_none());
        }
        let steps = t_end / h;
        println!(
            "{label}: {:>9.0} half strides/s, {:>10.0} RK4 steps/s, {:.0} ns/step, {:.1} events/half stride",
            half_strides / best,
            steps / best,
            best / steps * 1e9,
            events as f64 / half_strides
        );
    }
}
