//! What the foot slip model (SPEC §6) does at lift-off on the steady gait (f = 0.5, φ0 = 0.175π).
//! Lift-off is f_z falling through zero while f_x generally does not, so |f_x| / f_z grows without
//! bound and leaves any friction cone μ shortly before lift-off: every stance ends with a slip.
//! For each leg damping and friction coefficient (μ_s = μ_k = μ) this prints, per leg position,
//! over 10 half strides on the slip-on orbit: the stances that slip, the mean slip time before
//! lift-off (and as a fraction of the stance), the foot's largest slide, the slips that end
//! before lift-off; and, on the slip-free orbit, how long before lift-off |f_x| / f_z last rose
//! above μ (sampled every 1e-4) with |f_x| there.
//!
//! `cargo run --release -p hexrun-core --example liftoff_slip`
use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::model::idx;
use hexrun_core::{EventKind, Leg, LegPosition, ModelParams, Simulator, NUM_LEGS};
use std::f64::consts::PI;

/// Per leg position: (stances, stances that slipped at lift-off, Σ slip time before lift-off,
/// Σ stance time, largest slide, slips that stopped before lift-off).
type Tally = [(usize, usize, f64, f64, f64, usize); 3];

fn slip_on(p: ModelParams) -> Tally {
    let o = find_fixed_point(&p, &FixedPointOptions::default()).expect("a slip-on orbit");
    let mut sim = Simulator::new(p).unwrap();
    sim.restore(&o.state);
    let mut tally: Tally = [(0, 0, 0.0, 0.0, 0.0, 0); 3];
    let (mut td, mut td_x) = ([f64::NAN; NUM_LEGS], [0.0; NUM_LEGS]);
    let mut slip_from: [Option<f64>; NUM_LEGS] = [None; NUM_LEGS];
    while sim.time() < 10.0 * o.half_period {
        sim.step(0.01);
        let y = sim.state().y;
        for e in sim.events() {
            let Some(leg) = e.leg else { continue };
            let i = leg.index();
            let t = &mut tally[leg.position() as usize];
            match e.kind {
                EventKind::Touchdown => {
                    td[i] = e.t;
                    td_x[i] = y[idx::FOOT_X + i];
                }
                EventKind::SlipStart => slip_from[i] = Some(e.t),
                EventKind::SlipStop => {
                    slip_from[i] = None;
                    t.5 += 1;
                }
                EventKind::Liftoff if td[i].is_finite() => {
                    t.0 += 1;
                    t.3 += e.t - td[i];
                    if let Some(s) = slip_from[i].take() {
                        t.1 += 1;
                        t.2 += e.t - s;
                    }
                    // A swing foot's x keeps its lift-off value until the next touchdown.
                    t.4 = t.4.max((y[idx::FOOT_X + i] - td_x[i]).abs());
                }
                _ => {}
            }
        }
    }
    tally
}

/// Slip-free orbit: per leg position, the mean time before lift-off at which |f_x| / f_z last
/// rose above μ, and the mean |f_x| at lift-off.
fn cone_exit(p: ModelParams, mu: f64) -> [(f64, f64); 3] {
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let mut sim = Simulator::new(p).unwrap();
    sim.restore(&o.state);
    let mut exit = [f64::NAN; NUM_LEGS];
    let mut fx_last = [0.0; NUM_LEGS];
    let mut sum = [(0.0, 0.0, 0usize); 3];
    while sim.time() < 4.0 * o.half_period {
        let (stance, forces) = (sim.contacts(), sim.leg_forces());
        for i in 0..NUM_LEGS {
            if stance[i].in_stance() {
                let f = forces[i].f;
                if f.x.abs() <= mu * f.y {
                    exit[i] = f64::NAN;
                } else if exit[i].is_nan() {
                    exit[i] = sim.time();
                }
                fx_last[i] = f.x.abs();
            }
        }
        sim.step(1e-4);
        for e in sim.events().iter().filter(|e| e.kind == EventKind::Liftoff) {
            let i = e.leg.unwrap().index();
            let s = &mut sum[Leg::from_index(i).position() as usize];
            if exit[i].is_finite() {
                *s = (s.0 + e.t - exit[i], s.1 + fx_last[i], s.2 + 1);
            }
            exit[i] = f64::NAN;
        }
    }
    sum.map(|(dt, fx, n)| (dt / n as f64, fx / n as f64))
}

fn main() {
    println!("d_l   μ     leg     slipped   slip before LO  of stance  max slide  early stops | slip-free: cone left before LO, |f_x| at LO");
    for d_l in [0.0, 0.01, 0.1] {
        for mu in [0.8, 1.6, 3.2] {
            let mut p = ModelParams::with(0.5, 0.175 * PI, d_l);
            let free = cone_exit(p, mu);
            p.slip.enabled = true;
            p.slip.mu_static = mu;
            p.slip.mu_kinetic = mu;
            let tally = slip_on(p);
            for pos in LegPosition::ALL {
                let (n, slipped, slip_t, stance_t, slide, early) = tally[pos as usize];
                let (exit, fx) = free[pos as usize];
                println!(
                    "{d_l:<5} {mu:<5} {:<7} {slipped:>3}/{n:<3}  {:>14.5}  {:>8.2} %  {slide:>9.2e}  {early:>11} | {exit:>9.5}, {fx:.4}",
                    pos.name(),
                    slip_t / slipped.max(1) as f64,
                    100.0 * slip_t / stance_t,
                );
            }
        }
    }
}
