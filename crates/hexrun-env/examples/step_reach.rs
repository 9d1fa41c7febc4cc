//! How high a step the paper gait's legs reach: the leg angle and length at touchdown, the swing
//! feet's highest point above the ground, and on the terrain ladder's levels how many touchdowns
//! land on a riser's face instead of a tread.
//!
//!     cargo run --release -p hexrun-env --example step_reach
//!
//! Flat ground, the zero action (the paper gait), no reset noise: every touchdown's leg (the
//! touchdown mode ends each step at a tripod's first landing, the state exactly there), and the
//! swing feet sampled every 0.005 (fixed mode). Then the terrain task at max_step_height = h,
//! max_level = max(0.75, 3 h), 200 seeds, 100 touchdown-mode decisions each.

use hexrun_core::{EventKind, Leg, NUM_LEGS};
use hexrun_env::orbit::paper_params;
use hexrun_env::{Decision, EnvConfig, FlatTask, HexEnv, Task, TerrainTask};

fn main() {
    let zero = [0.0f64; 8];
    // The touchdowns: angle from the vertical (positive: the foot ahead of the hip) and length.
    let mut cfg = EnvConfig::new(paper_params(), Task::Flat(FlatTask));
    cfg.reset_noise_scale = 0.0;
    cfg.decision = Decision::Touchdown;
    let mut e = HexEnv::new(cfg.clone()).unwrap();
    e.reset(Some(0), None).unwrap();
    let mut at_touchdown: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new(); NUM_LEGS];
    for k in 0..200 {
        e.step(&zero).unwrap();
        let last = *e.events().last().unwrap();
        if k < 100 || last.kind != EventKind::Touchdown {
            continue; // past the start's transient
        }
        let i = last.leg.unwrap().index();
        let (fx, fz) = last.foot.unwrap();
        let hip = e.sim().hip_positions()[i];
        let (dx, dz) = (fx - hip.x, hip.y - fz);
        at_touchdown[i].push((dx.atan2(dz).to_degrees(), dx.hypot(dz), hip.y));
    }
    // The swing feet's highest point above the (flat) ground.
    cfg.decision = Decision::Fixed;
    cfg.control_dt = 0.005;
    let mut e = HexEnv::new(cfg).unwrap();
    e.reset(Some(0), None).unwrap();
    let mut peak = [f64::NEG_INFINITY; NUM_LEGS];
    for k in 0..8000 {
        e.step(&zero).unwrap();
        if k < 4000 {
            continue;
        }
        let feet = e.sim().foot_positions();
        for (i, c) in e.sim().contacts().iter().enumerate() {
            if !c.in_stance() {
                peak[i] = peak[i].max(feet[i].y);
            }
        }
    }
    println!("paper gait, flat ground: the tripod's first touchdowns (mean over the last 100 decisions) and the swing feet");
    println!(
        "leg | touchdowns | angle from vertical (deg) | leg length | hip height | swing foot's highest point"
    );
    for leg in Leg::ALL {
        let v = &at_touchdown[leg.index()];
        let mean = |f: fn(&(f64, f64, f64)) -> f64| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().map(f).sum::<f64>() / v.len() as f64
            }
        };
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
    println!();
    println!("terrain ladder, zero action, touchdown decisions: 200 seeds x 100 decisions");
    println!("h | max_level | touchdowns | on a riser's face | falls");
    for h in [0.25f64, 0.35, 0.45, 0.55] {
        let t = TerrainTask { max_step_height: h, max_level: (3.0 * h).max(0.75), ..TerrainTask::default() };
        let mut cfg = EnvConfig::new(paper_params(), Task::Terrain(t.clone()));
        cfg.decision = Decision::Touchdown;
        let mut e = HexEnv::new(cfg).unwrap();
        let (mut tds, mut face, mut falls) = (0usize, 0usize, 0usize);
        for seed in 0..200 {
            e.reset(Some(1_000_000 + seed), None).unwrap();
            for _ in 0..100 {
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
            "{h} | {} | {tds} | {face} ({:.1} %) | {falls} of 200",
            t.max_level,
            100.0 * face as f64 / tds as f64
        );
    }
}
