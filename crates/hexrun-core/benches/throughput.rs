//! The RK4 step against SPEC §9 (the distance of the fixed points from SPEC's column at each
//! candidate step), then the throughput of the engine on the paper gait (ω/2π = 0.5,
//! φ0 = 0.175π, d_l = 0), one core: half strides per second and RK4 steps per second, at the
//! default step, at the largest step (halving from the default) whose apex fixed point is within
//! 1e-8 of the h → 0 limit, and with the RL envs' numerics (h = 0.05, events on the dense
//! output), and at the RL envs' numerics once per instruction-set level the engine is compiled
//! for (the runs interleaved, so that a shared machine's drift falls on every level alike).
//! Prints figures; asserts nothing (`-- candidates`: the candidates only; `-- isa`: the levels
//! only).
//!
//! Run: `cargo bench -p hexrun-core --bench throughput`
use hexrun_core::analysis::{find_fixed_point, FixedPointOptions, PeriodicOrbit};
use hexrun_core::isa::{self, Isa};
use hexrun_core::{EventLocation, ModelParams, SimConfig, Simulator, Terrain};
use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Instant;

fn orbit(params: &ModelParams, config: SimConfig) -> PeriodicOrbit {
    let opts = FixedPointOptions { config, ..Default::default() };
    find_fixed_point(params, &opts).expect("the paper's orbit")
}

/// SPEC §9's right column (an independent adaptive integration, converged to about 1e-10):
/// (ẋ, ż, θ̇_b, z, θ_b, φ) at the apex, for d_l = 0.01, 0, 0.1.
const SPEC: [(f64, [f64; 6]); 3] = [
    (0.01, [0.9243050, 0.0, 0.0024345, 1.0514019, -0.1211371, 2.5137766]),
    (0.0, [0.9310538, 0.0, 0.0022223, 1.0510922, -0.1211162, 2.5237045]),
    (0.1, [0.8667198, 0.0, 0.0048550, 1.0550183, -0.1205686, 2.4297069]),
];

/// The largest distance of the three SPEC §9 fixed points from SPEC's column.
fn spec_error(config: SimConfig) -> f64 {
    let mut worst: f64 = 0.0;
    for (d_l, spec) in SPEC {
        let a = orbit(&ModelParams::with(0.5, 0.175 * PI, d_l), config).apex.as_spec_tuple();
        worst = worst.max(a.iter().zip(spec).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max));
    }
    worst
}

/// The RK4 step and event location of the RL envs: at each candidate step, the largest distance
/// of the three SPEC §9 fixed points from SPEC's column with either event location (the research
/// default keeps h = 0.025 and the RK4 map).
fn step_candidates() {
    println!("RK4 step candidates: max |apex - SPEC 9| over d_l = 0.01, 0, 0.1 (SPEC quotes 7 digits)");
    println!("  h        steps per half stride   events on the RK4 map   on the dense output");
    for h in [0.025, 1.0 / 32.0, 0.04, 0.05, 1.0 / 16.0, 0.08, 0.1] {
        let at = |events| spec_error(SimConfig { h, events, ..Default::default() });
        println!(
            "  {h:<8} {:>10.0} {:>25.1e} {:>21.1e}",
            1.0 / h,
            at(EventLocation::Rk4Map),
            at(EventLocation::DenseOutput)
        );
    }
}

/// Seconds for `half_strides` half strides of the paper gait from its fixed point, in steps of 0.1.
fn run(sim: &mut Simulator, o: &PeriodicOrbit, half_strides: f64) -> (f64, usize) {
    sim.restore(&o.state);
    let t0 = Instant::now();
    let mut n_events = 0;
    for _ in 0..(half_strides * o.half_period / 0.1).round() as usize {
        sim.step(0.1);
        n_events += sim.events().len();
    }
    black_box(sim.body());
    assert!(sim.failure().is_none());
    (t0.elapsed().as_secs_f64(), n_events)
}

/// The RL envs' numerics on the paper gait at every instruction-set level this CPU has: the
/// median of 7 interleaved runs each.
fn isa_levels() {
    let params = ModelParams::with(0.5, 0.175 * PI, 0.0);
    let rl = SimConfig { h: 0.05, events: EventLocation::DenseOutput, ..Default::default() };
    let o = orbit(&params, rl);
    let mut sim = Simulator::with_config(params, Terrain::Flat, rl).unwrap();
    let levels: Vec<Isa> = Isa::ALL.into_iter().filter(|&l| isa::force(Some(l)) == l).collect();
    let half_strides = 2000.0;
    let mut times = vec![Vec::new(); levels.len()];
    for _ in 0..7 {
        for (k, &l) in levels.iter().enumerate() {
            isa::force(Some(l));
            times[k].push(run(&mut sim, &o, half_strides).0);
        }
    }
    isa::force(None);
    println!("instruction-set levels (h = 0.05, dense output; detected: {}):", Isa::detected().name());
    for (k, l) in levels.iter().enumerate() {
        let t = &mut times[k];
        t.sort_by(f64::total_cmp);
        let med = t[t.len() / 2];
        let steps = half_strides * o.half_period / 0.05;
        println!(
            "  {:<9} {:>7.0} half strides/s, {:.0} ns per RK4 step (median of 7)",
            l.name(),
            half_strides / med,
            med / steps * 1e9
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "isa") {
        isa_levels();
        return;
    }
    step_candidates();
    if std::env::args().any(|a| a == "candidates") {
        return;
    }
    let at = |h| SimConfig { h, ..Default::default() };
    let params = ModelParams::with(0.5, 0.175 * PI, 0.0);
    let h0 = SimConfig::default().h;
    let limit = orbit(&params, at(h0 / 64.0)).apex;
    let mut h_fine = h0;
    while orbit(&params, at(h_fine)).apex.distance(&limit) >= 1e-8 {
        h_fine /= 2.0;
    }
    let o = orbit(&params, at(h0));
    println!("paper gait: f = 0.5, phi0 = 0.175 pi, d_l = 0; half stride = {:.4} time units", o.half_period);
    // The research default, the 1e-8 step, and the RL envs' numerics.
    let rl = SimConfig { h: 0.05, events: EventLocation::DenseOutput, ..Default::default() };
    for cfg in [at(h0), at(h_fine), rl] {
        let h = cfg.h;
        let err = orbit(&params, cfg).apex.distance(&limit);
        let mut sim = Simulator::with_config(params, Terrain::Flat, cfg).unwrap();
        let half_strides = 2000.0;
        let t_end = half_strides * o.half_period;
        // Several repeats; the best is the figure (the others are the machine's noise).
        let mut best = f64::INFINITY;
        let mut events = 0;
        for _ in 0..5 {
            let (t, n) = run(&mut sim, &o, half_strides);
            best = best.min(t);
            events = n;
        }
        let steps = t_end / h;
        println!(
            "h = {h:<9} events {:<12} (fixed point within {err:.0e} of h -> 0): {:>7.0} half strides/s, \
             {:>9.0} RK4 steps/s, {:.0} ns/step, {:.1} events/half stride",
            cfg.events.name(),
            half_strides / best,
            steps / best,
            best / steps * 1e9,
            events as f64 / half_strides
        );
    }
    isa_levels();
}
