//! How high a step the paper gait's legs reach: the leg angle and length at touchdown, the swing
//! feet's highest point above the ground, and on the terrain ladder's levels how many touchdowns
//! land on a riser's face instead of a tread.
//!
//!     cargo run --release -p hexrun-env --example step_reach
//!
//! Flat ground, the zero action (the paper gait), no reset noise, sampled every 0.001: every
//! touchdown's leg and the swing feet (also with the rest-length actions at their extremes). Then
//! the terrain task at max_step_height = h, max_level = max(0.75, 3 h), 200 seeds, 50 time units
//! each in touchdown mode (the terrain task's setting).

use hexrun_core::{EventKind, Leg, NUM_LEGS};
use hexrun_env::orbit::paper_params;
use hexrun_env::{Decision, EnvConfig, FlatTask, HexEnv, Task, TerrainTask, TimeGrid};

/// A touchdown's leg angle from the vertical (degrees), leg length and hip height.
type Touchdown = (f64, f64, f64);

/// The zero action (or `action`) on flat ground, sampled every 0.001 after 20 time units: per leg
/// its touchdowns' angle from the vertical (positive: the foot ahead of the hip), leg length and
/// hip height, and its swing foot's highest point.
fn flat_geometry(action: &[f64; 8]) -> ([Vec<Touchdown>; NUM_LEGS], [f64; NUM_LEGS]) {
    let mut cfg = EnvConfig::new(paper_params(), Task::Flat(FlatTask));
    cfg.reset_noise_scale = 0.0;
    cfg.control_dt = 0.001;
    let mut e = HexEnv::new(cfg).unwrap();
    e.reset(Some(0), None).unwrap();
    let mut at_touchdown: [Vec<Touchdown>; NUM_LEGS] = Default::default();
    let mut peak = [f64::NEG_INFINITY; NUM_LEGS];
    for k in 0..40_000 {
        assert!(!e.step(action).unwrap().terminated, "fell");
        if k < 20_000 {
            continue;
        }
        // A touchdown in this 0.001: the hip now is within 0.001 of the hip then.
        let hips = e.sim().hip_positions();
        for ev in e.events().iter().filter(|ev| ev.kind == EventKind::Touchdown) {
            let i = ev.leg.unwrap().index();
            let (fx, fz) = ev.foot.unwrap();
            let (dx, dz) = (fx - hips[i].x, hips[i].y - fz);
            at_touchdown[i].push((dx.atan2(dz).to_degrees(), dx.hypot(dz), hips[i].y));
        }
        let feet = e.sim().foot_positions();
        for (i, c) in e.sim().contacts().iter().enumerate() {
            if !c.in_stance() {
                peak[i] = peak[i].max(feet[i].y);
            }
        }
    }
    (at_touchdown, peak)
}

fn main() {
    let zero = [0.0f64; 8];
    let (at_touchdown, peak) = flat_geometry(&zero);
    println!("paper gait, flat ground, 20 time units after 20 of settling, sampled every 0.001");
    println!(
        "leg | touchdowns | angle from vertical (deg) | leg length | hip height | swing foot's highest point"
    );
    for leg in Leg::ALL {
        let v = &at_touchdown[leg.index()];
        let mean = |f: fn(&Touchdown) -> f64| v.iter().map(f).sum::<f64>() / v.len() as f64;
        println!(
            "{} | {} | {:.1} | {:.3} | {:.3} | {:.3}",
            leg.name(),
            v.len(),
            mean(|t| t.0),
            mean(|t| t.1),
            mean(|t| t.2),
            peak[leg.index()]
        );
    }
    // The swing feet's highest point at the corners of the rest-length actions.
    for (name, a) in [("delta_l0_* = -1", -1.0), ("delta_l0_* = +1", 1.0)] {
        let mut act = zero;
        act[2..5].fill(a);
        let (_, peak) = flat_geometry(&act);
        let p: Vec<String> = peak.iter().map(|p| format!("{p:.3}")).collect();
        println!("{name}: swing feet's highest points (LF RM LH RF LM RH) {}", p.join(" "));
    }
    println!();
    println!("terrain ladder, zero action, touchdown decisions: 200 seeds x 50 time units");
    println!("h | max_level | touchdowns | on a riser's face | falls");
    for h in [0.25f64, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95] {
        let t = TerrainTask { max_step_height: h, max_level: (3.0 * h).max(0.75), ..TerrainTask::default() };
        let mut cfg = EnvConfig::new(paper_params(), Task::Terrain(t.clone()));
        (cfg.decision, cfg.time_grid, cfg.max_episode_time) =
            (Decision::Touchdown, TimeGrid::ControlDt, 50.0);
        let mut e = HexEnv::new(cfg).unwrap();
        let (mut tds, mut face, mut falls) = (0usize, 0usize, 0usize);
        for seed in 0..200 {
            e.reset(Some(1_000_000 + seed), None).unwrap();
            while !e.time_limit_reached() {
                let info = *e.step(&zero).unwrap();
                for ev in e.events().iter().filter(|ev| ev.kind == EventKind::Touchdown) {
                    let (x, z) = ev.foot.unwrap();
                    tds += 1;
                    // A tread's foot is at the ground's height there; a face's between two levels.
                    if (z - e.sim().terrain().height(x)).abs() > 1e-6 {
                        face += 1;
                    }
                }
                if info.terminated {
                    falls += 1;
                    break;
                }
            }
        }
        println!(
            "{h} | {:.2} | {tds} | {face} ({:.1} %) | {falls} of 200",
            t.max_level,
            100.0 * face as f64 / tds as f64
        );
    }
}
