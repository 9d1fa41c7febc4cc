//! The hybrid part of the engine against its contract: the friction cone holds on every stance
//! sample (SPEC §6), a healthy gait never reports an event storm however long the call.

use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::{Contact, EventKind, ModelParams, SimConfig, Simulator, Terrain};
use std::f64::consts::PI;

/// Steps the paper gait (d_l = 0.1) with the slip model at friction μ for `t` time units in
/// steps of `dt`, changing the feedforward pattern at `ff_change`; returns the largest
/// |f_x| − μ f_z over every sticking foot at every sample, and the number of slip starts.
fn cone_excess(mu: f64, t: f64, dt: f64, ff_change: f64) -> (f64, usize, usize) {
    let p0 = ModelParams::with(0.5, 0.175 * PI, 0.1);
    let start = find_fixed_point(&p0, &FixedPointOptions::default()).unwrap().state;
    let mut p = p0;
    p.slip.enabled = true;
    p.slip.mu_static = mu;
    p.slip.mu_kinetic = mu;
    let mut sim = Simulator::with_config(p, Terrain::Flat, SimConfig::default()).unwrap();
    sim.restore(&start);
    let (mut worst, mut slips, mut samples) = (f64::NEG_INFINITY, 0, 0);
    let mut changed = false;
    while sim.time() < t && sim.failure().is_none() {
        if !changed && sim.time() >= ff_change {
            // A pattern change in the middle of a stance phase: the rest angles jump, and with
            // them the stance forces.
            let mut ff = sim.params().feedforward();
            ff.delta_theta0 = ff.delta_theta0.map(|d| d + 0.15);
            ff.phi0 += 0.2;
            sim.set_feedforward(ff).unwrap();
            changed = true;
        }
        sim.step(dt);
        slips += sim.events().iter().filter(|e| e.kind == EventKind::SlipStart).count();
        for (i, lf) in sim.leg_forces().iter().enumerate() {
            if sim.contacts()[i] == Contact::Stick {
                samples += 1;
                worst = worst.max(lf.f.x.abs() - mu * lf.f.y);
            }
        }
    }
    (worst, slips, samples)
}

#[test]
fn sticking_feet_stay_inside_the_friction_cone() {
    for mu in [1e-300, 1e-3, 0.05, 0.2, 0.3, 0.5, 0.8, 2.0, 10.0] {
        let (worst, slips, samples) = cone_excess(mu, 12.0, 0.01, 5.03);
        assert!(samples > 0 || mu < 0.05, "mu = {mu:e}: no sticking samples");
        // Event states sit within the location tolerance of the boundary.
        assert!(worst <= 1e-7, "mu = {mu:e}: a sticking foot has |f_x| - mu f_z = {worst:.3e}");
        if mu <= 0.3 {
            assert!(slips > 0, "mu = {mu}: the paper gait needs mu ~ 0.65; no slip at all");
        }
    }
}

#[test]
fn long_calls_of_a_healthy_gait_are_not_event_storms() {
    let p = ModelParams::with(0.5, 0.175 * PI, 0.0);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let mut sim = Simulator::new(p).unwrap();
    sim.restore(&o.state);
    // 280 events in one call: more than a per-call cap of 256.
    assert_eq!(sim.step(40.0), None);
    assert!(sim.events().len() > 256, "{}", sim.events().len());
    assert!((sim.time() - 40.0 - o.state.t).abs() < 1e-9);
    // A fast gait in one long call.
    let p = ModelParams::with(2.0, 0.175 * PI, 0.1);
    let mut sim = Simulator::new(p).unwrap();
    sim.restore(&o.state);
    for _ in 0..3 {
        assert_eq!(sim.step(10.0), None, "at t = {}", sim.time());
    }
}
