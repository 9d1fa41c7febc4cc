//! The hybrid part of the engine against its contract: the friction cone holds on every stance
//! sample (SPEC §6), a healthy gait never reports an event storm however long the call.

use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::model::idx;
use hexrun_core::{
    Contact, Event, EventKind, EventLocation, Leg, ModelParams, SimConfig, SimState, Simulator, Terrain,
};
use std::f64::consts::PI;
use std::sync::OnceLock;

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

/// Steps of up to ±`dh` at random (the stream `seed`) every 0.5–0.9 from x = 1 to 80, the
/// level within ±0.3: the shape of the terrain task's ground.
fn rough_steps(seed: u64, dh: f64) -> Terrain {
    let (mut edges, mut heights) = (Vec::new(), Vec::new());
    let (mut x, mut level, mut r) = (1.0, 0.0, seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut uniform = || {
        r ^= r << 13;
        r ^= r >> 7;
        r ^= r << 17;
        (r >> 11) as f64 / (1u64 << 53) as f64
    };
    while x < 80.0 {
        level = f64::clamp(level + dh * (2.0 * uniform() - 1.0), -0.3, 0.3);
        edges.push(x);
        heights.push(level);
        x += 0.5 + 0.4 * uniform();
    }
    Terrain::Steps { edges, heights }
}

/// The undamped paper gait (f = 0.5, φ0 = 0.175π, d_l = 0: the RL envs' model) on `terrain`, at
/// its flat-ground orbit's apex (found once).
fn undamped_paper_gait(terrain: &Terrain, config: SimConfig) -> Simulator {
    static START: OnceLock<(ModelParams, SimState)> = OnceLock::new();
    let (p, start) = START.get_or_init(|| {
        let p = ModelParams::with(0.5, 0.175 * PI, 0.0);
        (p, find_fixed_point(&p, &FixedPointOptions::default()).unwrap().state)
    });
    let mut sim = Simulator::with_config(*p, terrain.clone(), config).unwrap();
    sim.restore(start);
    sim
}

#[test]
fn falls_on_steps_do_not_hang_on_rounding() {
    // The undamped paper gait on 200 step profiles: whether a run falls within 60 time units must
    // be the physics', not the rounding's, so a step 1e-7 longer (states apart by ~1e-12) gives
    // the same outcome on nearly every profile, with events refined on the RK4 map and on the
    // dense output (the RL envs'). When a touchdown's zero force (the leg at rest, no damper)
    // took its sign from rounding, a leg that would pull at once stayed in stance or lifted off
    // by that sign, and nearly a third of the runs changed their outcome.
    let fell = |terrain: &Terrain, h: f64, events: EventLocation| {
        undamped_paper_gait(terrain, SimConfig { h, events, ..Default::default() }).step(60.0).is_some()
    };
    for (h, events) in [(0.025, EventLocation::Rk4Map), (0.05, EventLocation::DenseOutput)] {
        let (mut falls, mut differ) = (0, 0);
        for seed in 0..200 {
            let terrain = rough_steps(seed, 0.25);
            let a = fell(&terrain, h, events);
            falls += usize::from(a);
            differ += usize::from(a != fell(&terrain, h * (1.0 + 1e-7), events));
        }
        eprintln!("{events:?}: {falls} falls, {differ} differ");
        assert!(falls >= 20, "{events:?}: {falls} falls in 200 runs, too few to compare");
        assert!(differ <= 2, "{events:?}: {differ} of 200 runs change their outcome with h 1e-7 longer");
    }
}

#[test]
fn stance_feet_are_on_the_ground_never_in_the_air() {
    // SPEC §5: the foot is fixed where its height above the terrain crosses zero and stays there
    // through the stance: on a tread, on the face of a step up or at the corner of a step down,
    // with events on the RK4 map and on the dense output (the RL envs').
    for (h, events) in [(0.025, EventLocation::Rk4Map), (0.05, EventLocation::DenseOutput)] {
        let (mut faces, mut worst) = (0, f64::NEG_INFINITY);
        for seed in 0..20 {
            let terrain = rough_steps(seed, 0.25);
            let mut sim = undamped_paper_gait(&terrain, SimConfig { h, events, ..Default::default() });
            // Frames every 0.01 on the dense output, in one call: the steps stay of h.
            sim.record_frames(Some(0.01)).unwrap();
            sim.step(60.0);
            for f in sim.take_frames() {
                for (i, c) in f.state.contact.iter().enumerate() {
                    let (x, y) = (f.state.y[idx::FOOT_X + i], f.state.foot_z[i]);
                    if c.in_stance() {
                        // The ground under the foot, or within the riser tolerance of it (a face or
                        // a corner: events are located to ~1e-9 in time).
                        let above = y - terrain.height(x - 1e-6).max(terrain.height(x + 1e-6));
                        worst = worst.max(above);
                        faces += usize::from(y < terrain.height(x) - 1e-6);
                    }
                }
            }
        }
        assert!(faces > 0, "{events:?}: no stance foot on a face");
        assert!(worst <= 1e-9, "{events:?}: a stance foot {worst:.3e} above the ground");
    }
}

#[test]
fn a_leg_that_would_pull_at_its_touchdown_lifts_off_at_once_whatever_the_step() {
    // An undamped leg touches down at rest (zero force); if its force then falls (ḟ_z < 0) it
    // lifts off at that instant (SPEC §5). It used to lift off only if its force was seen below
    // zero at the end of the step after the touchdown: a dip shorter than the step went unseen,
    // and the leg stayed in stance. Every such touch and go that a step of 0.003125 finds on the
    // step profiles (in their first 4 time units) is replayed with the RL envs' step (0.05, dense
    // output) from 0.002 before it, for 0.1: the same touchdown must lift off at once.
    let fine = SimConfig { h: 0.003125, events: EventLocation::Rk4Map, ..Default::default() };
    let rl = SimConfig { h: 0.05, events: EventLocation::DenseOutput, ..Default::default() };
    let touch_and_go = |e: &[Event]| -> Vec<Option<Leg>> {
        e.windows(2)
            .filter(|w| w[0].kind == EventKind::Touchdown && w[1].kind == EventKind::Liftoff)
            .filter(|w| w[0].leg == w[1].leg && w[1].t - w[0].t < 1e-9)
            .map(|w| w[0].leg)
            .collect()
    };
    let (mut checked, mut missed) = (0, 0);
    for seed in 0..200 {
        let terrain = rough_steps(seed, 0.25);
        let mut sim = undamped_paper_gait(&terrain, fine);
        let start = sim.time();
        sim.step(4.0);
        let found: Vec<(f64, Option<Leg>)> = sim
            .events()
            .windows(2)
            .filter(|w| touch_and_go(w).len() == 1)
            .map(|w| (w[0].t, w[0].leg))
            .collect();
        for (t, leg) in found {
            let mut before = undamped_paper_gait(&terrain, fine);
            if before.step(t - 0.002 - start).is_some() {
                continue;
            }
            let mut replay = undamped_paper_gait(&terrain, rl);
            replay.restore(&before.snapshot());
            replay.step(0.1);
            if replay.events().iter().any(|e| e.kind == EventKind::Touchdown && e.leg == leg) {
                checked += 1;
                missed += usize::from(!touch_and_go(replay.events()).contains(&leg));
            }
        }
    }
    eprintln!("{missed} of {checked} replayed touch-and-go touchdowns stayed in stance");
    assert!(checked >= 20, "{checked} touch-and-go touchdowns replayed: too few");
    assert_eq!(
        missed, 0,
        "{missed} of {checked} touchdowns that lift off at once at h = 0.003125 stay in stance at 0.05"
    );
}
