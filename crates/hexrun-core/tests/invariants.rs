//! Invariants: the integrator's order, event location, the energy balance, no chatter,
//! and recovery from steps and impulses.

use hexrun_core::analysis::{find_fixed_point, settle, Apex, FixedPointOptions, PeriodicOrbit};
use hexrun_core::{
    BodyState, EventKind, EventLocation, Feedforward, Impulse, ModelParams, SimConfig, SimState, Simulator,
    Terrain,
};
use std::f64::consts::PI;

const PHI0_SLIP: f64 = 0.175 * PI;

fn paper_orbit(d_l: f64) -> (ModelParams, PeriodicOrbit) {
    let p = ModelParams::with(0.5, PHI0_SLIP, d_l);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    (p, o)
}

fn sim_with_h(p: ModelParams, h: f64) -> Simulator {
    Simulator::with_config(p, Terrain::Flat, SimConfig { h, ..Default::default() }).unwrap()
}

/// The state after `t` from `start` with step h, as (x, z, θ, ẋ, ż, θ̇).
fn flow(p: ModelParams, start: &SimState, h: f64, t: f64) -> [f64; 6] {
    let mut sim = sim_with_h(p, h);
    sim.restore(start);
    sim.step(t);
    let b = sim.body();
    [b.x, b.z, b.th, b.xd, b.zd, b.thd]
}

fn err(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn rk4_converges_with_order_four_through_events() {
    // Two strides of the paper gait, with 14 touchdowns and lift-offs located inside steps.
    let (p, o) = paper_orbit(0.0);
    let t = 4.0;
    let reference = flow(p, &o.state, 0.025 / 64.0, t);
    let hs = [0.05, 0.025, 0.0125];
    let errors: Vec<f64> = hs.iter().map(|&h| err(&flow(p, &o.state, h, t), &reference)).collect();
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!((3.5..4.8).contains(&order), "observed order {order:.2}; errors {errors:?}");
    }
    // The default step's accuracy over two strides.
    assert!(errors[1] < 1e-6, "{errors:?}");
}

#[test]
fn default_step_fixed_points_are_converged() {
    // At the default step the apex fixed point is within 1e-6 of the h → 0 limit.
    for d_l in [0.0, 0.1] {
        let p = ModelParams::with(0.5, PHI0_SLIP, d_l);
        let at = |h: f64| {
            let opts =
                FixedPointOptions { config: SimConfig { h, ..Default::default() }, ..Default::default() };
            find_fixed_point(&p, &opts).unwrap().apex
        };
        let d = at(SimConfig::default().h).distance(&at(0.025 / 16.0));
        assert!(d < 1e-6, "d_l = {d_l}: {d:.2e}");
    }
}

#[test]
fn apex_events_are_located_to_1e9() {
    let (p, o) = paper_orbit(0.0);
    let mut sim = Simulator::new(p).unwrap();
    sim.restore(&o.state);
    for _ in 0..10 {
        assert!(sim.run_to_apex(sim.time() + 5.0));
        // ż at the located apex, over ż's rate (≈ −g in flight): the time error.
        let dt_err = sim.body().zd.abs();
        assert!(dt_err < 1e-9, "apex located to {dt_err:.1e}");
    }
}

#[test]
fn events_come_in_time_order_and_never_chatter() {
    // A large step puts several events in one step.
    let p = ModelParams::with(0.5, PHI0_SLIP, 0.0);
    let mut sim = sim_with_h(p, 0.1);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    sim.restore(&o.state);
    let mut multi = 0;
    let mut last_lo = [f64::NEG_INFINITY; 6];
    for _ in 0..100 {
        sim.step(0.1);
        let ev = sim.events();
        assert!(ev.windows(2).all(|w| w[0].t <= w[1].t), "{ev:?}");
        multi += usize::from(ev.iter().filter(|e| e.kind != EventKind::Apex).count() > 1);
        for e in ev {
            let i = e.leg.map(|l| l.index());
            match e.kind {
                EventKind::Liftoff => last_lo[i.unwrap()] = e.t,
                EventKind::Touchdown => {
                    let gap = e.t - last_lo[i.unwrap()];
                    assert!(gap > 0.1, "touchdown {gap:.2e} after lift-off: chatter");
                }
                _ => {}
            }
        }
    }
    assert!(multi > 0, "some steps held several events");
    // On the orbit, exactly 3 touchdowns, 3 lift-offs and one apex per half stride.
    let mut sim = Simulator::new(p).unwrap();
    sim.restore(&o.state);
    for _ in 0..10 {
        assert!(sim.run_to_apex(sim.time() + 5.0));
        let count = |k| sim.events().iter().filter(|e| e.kind == k).count();
        assert_eq!(
            (count(EventKind::Touchdown), count(EventKind::Liftoff), count(EventKind::Apex)),
            (3, 3, 1)
        );
    }
}

fn energy_drift(p: ModelParams, start: BodyState, phase: f64, h: f64, t: f64) -> (f64, f64) {
    let mut sim = sim_with_h(p, h);
    sim.reset(start, phase);
    let e0 = sim.energy().total();
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    while sim.time() < t {
        sim.step(0.5);
        assert!(sim.failure().is_none(), "{:?}", sim.failure());
        let acc = sim.energy();
        worst = worst.max((acc.total() - e0).abs());
        scale = scale.max(acc.positive_work);
    }
    (worst, scale)
}

#[test]
fn energy_balance_holds_over_50_strides() {
    // E + spring − actuator work + damper loss + lift-off loss is constant, undamped and damped.
    let start = BodyState { z: 1.05, xd: 0.9, th: -0.12, ..Default::default() };
    for d_l in [0.0, 0.1] {
        let p = ModelParams::with(0.5, PHI0_SLIP, d_l);
        let (drift, work) = energy_drift(p, start, 2.5, SimConfig::default().h, 100.0);
        assert!(drift < 1e-5, "d_l = {d_l}: drift {drift:.2e} against {work:.1} of positive work");
        // It is integration error: halving the step shrinks it about 16-fold (order 4).
        let (fine, _) = energy_drift(p, start, 2.5, SimConfig::default().h / 2.0, 100.0);
        assert!(fine < drift / 8.0, "drift {drift:.2e} -> {fine:.2e}");
    }
}

#[test]
fn energy_balance_holds_with_slip_damping_and_impulses() {
    // Fig. 7's start: apex states with zero velocities, d_l = 0.1, slip on.
    let mut p = ModelParams::with(0.5, PHI0_SLIP, 0.1);
    p.slip.enabled = true;
    p.legs.iter_mut().for_each(|l| l.d_h = 0.05);
    let mut sim = Simulator::new(p).unwrap();
    sim.add_impulse(Impulse { magnitude: 0.5, direction: 0.3, start: 7.3, duration: 0.2 }).unwrap();
    sim.reset(BodyState { z: 1.0511, th: -0.1211, ..Default::default() }, 2.5);
    let e0 = sim.energy().total();
    let mut slips = 0;
    for _ in 0..200 {
        sim.step(0.1);
        assert!(sim.failure().is_none(), "{:?}", sim.failure());
        slips += sim.events().iter().filter(|e| e.kind == EventKind::SlipStart).count();
    }
    let acc = sim.energy();
    assert!(slips > 0 && sim.state().slipped, "the feet slip in the transient");
    assert!(acc.friction_loss > 0.0 && acc.external_work != 0.0);
    let drift = (acc.total() - e0).abs();
    assert!(drift < 1e-5, "drift {drift:.2e}");
}

/// Apex coordinates relative to the terrain under the body.
fn apex_rel(sim: &Simulator) -> Apex {
    let mut a = Apex::of(&hexrun_core::analysis::canonical(sim.state()));
    a.z -= sim.terrain().height(sim.body().x);
    a
}

#[test]
fn recovers_from_25_percent_step_up_and_down() {
    let (p, o) = paper_orbit(0.1);
    for dh in [0.25, -0.25] {
        let terrain = Terrain::step(2.0, dh);
        let mut sim = Simulator::with_config(p, terrain, SimConfig::default()).unwrap();
        sim.restore(&o.state);
        let mut d = f64::INFINITY;
        for _ in 0..60 {
            assert!(sim.run_to_apex(sim.time() + 5.0), "apex");
            assert!(sim.failure().is_none(), "dh = {dh}: {:?}", sim.failure());
            d = apex_rel(&sim).distance(&o.apex);
        }
        assert!(sim.body().x > 20.0);
        assert!(d < 1e-4, "dh = {dh}: back to the orbit within {d:.1e}");
    }
}

#[test]
fn recovers_from_a_force_impulse() {
    let (p, o) = paper_orbit(0.1);
    let mut sim = Simulator::new(p).unwrap();
    sim.add_impulse(Impulse { magnitude: 1.0, direction: PI, start: 3.2, duration: 0.1 }).unwrap();
    sim.restore(&o.state);
    sim.step(3.0);
    let before = sim.body().xd;
    sim.step(0.5);
    assert!(sim.body().xd < before - 0.05, "the push slowed the body");
    let now = sim.snapshot();
    let settled = settle(&mut sim, &now, 1e-6, 3, 200).unwrap();
    assert!(Apex::of(&settled.state).distance(&o.apex) < 1e-5);
}

#[test]
fn touchdown_uses_the_terrain_under_the_foot() {
    let (p, o) = paper_orbit(0.1);
    let xs: Vec<f64> = (0..200).map(|k| k as f64 * 0.25).collect();
    let zs: Vec<f64> = xs.iter().map(|x| 0.03 * (1.7 * x).sin()).collect();
    let terrain = Terrain::Profile { xs, zs };
    let mut sim = Simulator::with_config(p, terrain.clone(), SimConfig::default()).unwrap();
    sim.restore(&o.state);
    let mut n = 0;
    for _ in 0..200 {
        let before = sim.contacts();
        sim.step(0.05);
        assert!(sim.failure().is_none());
        for e in sim.events().iter().filter(|e| e.kind == EventKind::Touchdown) {
            let i = e.leg.unwrap().index();
            if !before[i].in_stance() && sim.contacts()[i].in_stance() {
                let s = sim.state();
                let x = s.y[hexrun_core::model::idx::FOOT_X + i];
                assert!((s.foot_z[i] - terrain.height(x)).abs() < 1e-8, "foot on the terrain");
                n += 1;
            }
        }
    }
    assert!(n > 10);
}

#[test]
fn falls_are_values_not_panics() {
    let p = ModelParams::with(0.5, 0.0, 0.0);
    let mut sim = Simulator::new(p).unwrap();
    // No forward speed, nose far down: it falls.
    sim.reset(BodyState { z: 0.6, th: 0.9, ..Default::default() }, 0.0);
    let mut failure = None;
    for _ in 0..400 {
        if let Some(f) = sim.step(0.05) {
            failure = Some(f);
            break;
        }
    }
    assert!(failure.is_some(), "a failure is reported");
    // Non-finite input state.
    sim.reset(BodyState { z: f64::NAN, ..Default::default() }, 0.0);
    assert_eq!(sim.failure(), Some(hexrun_core::Failure::NonFinite));
    assert_eq!(sim.step(0.1), Some(hexrun_core::Failure::NonFinite));
}

#[test]
fn invalid_parameters_are_rejected_with_their_name() {
    let mut p = ModelParams::default();
    p.legs[0].d_l = -0.1;
    let e = Simulator::new(p).unwrap_err();
    assert_eq!(e.field, "legs.front.d_l");
    assert!(e.to_string().contains("[0, 1000]"));
    let mut sim = Simulator::new(ModelParams::default()).unwrap();
    let mut ff = sim.params().feedforward();
    ff.frequency = f64::INFINITY;
    assert_eq!(sim.set_feedforward(ff).unwrap_err().field, "frequency");
    let bad = Terrain::Steps { edges: vec![1.0], heights: vec![] };
    assert!(sim.set_terrain(bad).is_err());
    let imp = Impulse { magnitude: 1.0, direction: 0.0, start: 0.0, duration: 0.0 };
    assert_eq!(sim.add_impulse(imp).unwrap_err().field, "impulse.duration");
}

#[test]
fn feedforward_changes_keep_the_phase_continuous() {
    let (p, o) = paper_orbit(0.0);
    let mut sim = Simulator::new(p).unwrap();
    sim.restore(&o.state);
    sim.step(0.3);
    let phi = sim.phase();
    let mut ff = sim.params().feedforward();
    ff.frequency = 0.8;
    sim.set_feedforward(ff).unwrap();
    assert_eq!(sim.phase(), phi);
    sim.step(0.1);
    let expected = (phi + 2.0 * PI * 0.8 * 0.1).rem_euclid(2.0 * PI);
    assert!((sim.phase() - expected).abs() < 1e-12);
}

#[test]
fn a_feedforward_jump_that_puts_a_swing_foot_into_the_ground_touches_it_down() {
    let (p, o) = paper_orbit(0.0);
    let mut sim = Simulator::new(p).unwrap();
    // Just before the right tripod lands its feet are a few hundredths above the ground.
    sim.restore(&o.state);
    sim.step(0.1);
    assert!(sim.contacts().iter().all(|c| !c.in_stance()));
    let unchanged = sim.params().feedforward();
    sim.set_feedforward(unchanged).unwrap();
    assert!(sim.events().is_empty(), "no change, no event");
    // Δl0 → 0 or 0.5: one of them lengthens the right tripod's rest legs into the ground.
    let mut planted = Vec::new();
    for dl0 in [0.0, 0.5] {
        sim.restore(&o.state);
        sim.step(0.1);
        let mut ff = unchanged;
        ff.delta_l0 = [dl0; 3];
        sim.set_feedforward(ff).unwrap();
        for e in sim.events().iter().filter(|e| e.kind == EventKind::Touchdown) {
            let i = e.leg.unwrap().index();
            assert!(sim.contacts()[i].in_stance());
            assert!(sim.state().foot_z[i].abs() < 1e-12, "on the ground");
            assert!(sim.leg_forces()[i].dl < 0.0, "compressed");
            planted.push(e.leg.unwrap());
        }
        if !sim.events().is_empty() {
            // The touchdowns are reported by the next step, with what that step adds.
            let n = sim.events().len();
            sim.step(0.01);
            assert!(sim.events().len() >= n);
            sim.step(0.01);
            assert!(sim.events().iter().all(|e| e.t > sim.time() - 0.01 - 1e-12));
        }
    }
    assert!(!planted.is_empty(), "a foot was planted");
    assert!(planted.iter().all(|l| l.tripod() == 1), "{planted:?}");
}

/// Random feedforward patterns around `base` (a controller's actions): frequency ±20 %, φ0 ±0.2,
/// each Δl0 and Δθ0 ±50 %, from a fixed xorshift sequence.
struct RandomPatterns {
    base: Feedforward,
    state: u64,
}

impl RandomPatterns {
    fn new(base: Feedforward) -> Self {
        RandomPatterns { base, state: 0x9e37_79b9_7f4a_7c15 }
    }

    /// Uniform in [−1, 1).
    fn uniform(&mut self) -> f64 {
        let s = &mut self.state;
        *s ^= *s << 13;
        *s ^= *s >> 7;
        *s ^= *s << 17;
        (*s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    fn next(&mut self) -> Feedforward {
        let base = self.base;
        let mut ff = base;
        ff.frequency = base.frequency * (1.0 + 0.2 * self.uniform());
        ff.phi0 = base.phi0 + 0.2 * self.uniform();
        for k in 0..3 {
            ff.delta_l0[k] = base.delta_l0[k] * (1.0 + 0.5 * self.uniform());
            ff.delta_theta0[k] = base.delta_theta0[k] * (1.0 + 0.5 * self.uniform());
        }
        ff
    }
}

#[test]
fn a_feedforward_change_lifts_off_the_legs_it_makes_pull_and_books_its_work() {
    // Random feedforward changes every 0.05 (an RL env's control interval), slip and damping on.
    // No stance leg that pushed before a change pulls on the ground after it: each that would
    // lifts off at the change, reported with the next step's events (without the rule a third of
    // the stance legs pulled after such changes, most of them through the whole next step). And
    // the change's actuator work (the springs' energy change under the moved rest points, and
    // the compression of a foot planted by it) is booked: the energy account (SPEC §7) is the
    // same just before and just after each change.
    let p = ModelParams::with(0.5, PHI0_SLIP, 0.05);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let mut p = p;
    p.slip.enabled = true;
    let mut sim = Simulator::with_config(p, Terrain::Flat, dense(0.05)).unwrap();
    sim.restore(&o.state);
    let mut patterns = RandomPatterns::new(p.feedforward());
    let (mut lifted, mut pushing, mut planted, mut falls) = (0, 0, 0, 0);
    let mut worst_jump = 0.0_f64;
    for _ in 0..2000 {
        let ff = patterns.next();
        let (contacts0, forces0, e0) = (sim.contacts(), sim.leg_forces(), sim.energy().total());
        sim.set_feedforward(ff).unwrap();
        let (contacts, forces, e1) = (sim.contacts(), sim.leg_forces(), sim.energy().total());
        worst_jump = worst_jump.max((e1 - e0).abs());
        for i in 0..6 {
            planted += usize::from(!contacts0[i].in_stance() && contacts[i].in_stance());
            if !(contacts0[i].in_stance() && forces0[i].f.y > 0.0) {
                continue;
            }
            pushing += 1;
            if contacts[i].in_stance() {
                assert!(forces[i].f.y > 0.0, "leg {i} pulls after the change: {}", forces[i].f.y);
            } else {
                lifted += 1;
                let t = sim.time();
                let reported = sim
                    .events()
                    .iter()
                    .any(|e| e.kind == EventKind::Liftoff && e.leg.map(|l| l.index()) == Some(i) && e.t == t);
                assert!(reported, "leg {i}'s lift-off is reported");
            }
        }
        sim.step(0.05);
        if sim.failure().is_some() {
            // Random gaits fall now and then: start again.
            falls += 1;
            sim.restore(&o.state);
        }
    }
    assert!(falls < 100, "{falls} falls");
    assert!(
        lifted > pushing / 50 && planted > 10,
        "the rules fired: {lifted} of {pushing} lifted, {planted} planted"
    );
    assert!(worst_jump < 1e-12, "the energy account jumps by {worst_jump:e} at a change");
}

#[test]
fn an_apex_does_not_fire_again_after_a_pattern_change() {
    // Half-stride decisions: run to the apex, change the pattern, run to the next apex. At a
    // located apex ż is a rounding from 0; if it were left above 0, anything that recomputes the
    // guards there (the change, a contact event it causes, the phase's wrap) would fire the apex
    // again at once: a decision of ~1e-13 (24 of 20,000 before the state took ż ≤ 0).
    let p = ModelParams::with(0.5, PHI0_SLIP, 0.0);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let mut sim = Simulator::with_config(p, Terrain::Flat, dense(0.05)).unwrap();
    sim.restore(&o.state);
    let mut patterns = RandomPatterns::new(p.feedforward());
    let (mut shortest, mut decisions) = (f64::INFINITY, 0);
    for _ in 0..20_000 {
        let ff = patterns.next();
        sim.set_feedforward(ff).unwrap();
        let t0 = sim.time();
        if !sim.run_to_apex(t0 + 5.0) || sim.failure().is_some() {
            sim.restore(&o.state);
            continue;
        }
        assert!(sim.body().zd <= 0.0, "ż = {} at an apex", sim.body().zd);
        shortest = shortest.min(sim.time() - t0);
        decisions += 1;
    }
    assert!(decisions > 15_000, "{decisions} decisions");
    assert!(shortest > 1e-3, "a decision of {shortest:e}");
}

/// The RL envs' event location ([`EventLocation::DenseOutput`]) at step h.
fn dense(h: f64) -> SimConfig {
    SimConfig { h, events: EventLocation::DenseOutput, ..Default::default() }
}

#[test]
fn dense_output_events_keep_order_four() {
    // Events located on the dense output (no RK4 probe, the grid restarting at each event): the
    // error is still the integrator's order.
    let (p, o) = paper_orbit(0.0);
    let t = 4.0;
    let reference = flow(p, &o.state, 0.025 / 64.0, t);
    let run = |h| {
        let mut sim = Simulator::with_config(p, Terrain::Flat, dense(h)).unwrap();
        sim.restore(&o.state);
        sim.step(t);
        let b = sim.body();
        err(&[b.x, b.z, b.th, b.xd, b.zd, b.thd], &reference)
    };
    let errors: Vec<f64> = [0.05, 0.025, 0.0125].iter().map(|&h| run(h)).collect();
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!((3.5..5.5).contains(&order), "observed order {order:.2}; errors {errors:?}");
    }
}

#[test]
fn dense_output_events_are_located_and_ordered() {
    let (p, o) = paper_orbit(0.0);
    let mut sim = Simulator::with_config(p, Terrain::Flat, dense(0.05)).unwrap();
    sim.restore(&o.state);
    for _ in 0..10 {
        assert!(sim.run_to_apex(sim.time() + 5.0));
        let dt_err = sim.body().zd.abs();
        assert!(dt_err < 1e-9, "apex located to {dt_err:.1e}");
        let count = |k| sim.events().iter().filter(|e| e.kind == k).count();
        assert_eq!(
            (count(EventKind::Touchdown), count(EventKind::Liftoff), count(EventKind::Apex)),
            (3, 3, 1)
        );
        let ev = sim.events();
        assert!(ev.windows(2).all(|w| w[0].t <= w[1].t), "{ev:?}");
        // At a touchdown the leg is at rest: no force.
        for (i, c) in sim.contacts().iter().enumerate() {
            if c.in_stance()
                && ev.iter().any(|e| e.kind == EventKind::Touchdown && e.leg.unwrap().index() == i)
            {
                assert!(sim.state().foot_z[i].abs() < 1e-7, "foot z {}", sim.state().foot_z[i]);
            }
        }
    }
}

#[test]
fn dense_output_events_keep_the_energy_balance() {
    // The event state is the dense output of every state, the work integrals included: the
    // balance drifts at the integrator's order. Over 50 strides at h = 0.05 (measured): 9.5e-4
    // against 24 of positive work (events on the RK4 map: 1.2e-4); at 0.025, 2.6e-5.
    let start = BodyState { z: 1.05, xd: 0.9, th: -0.12, ..Default::default() };
    for d_l in [0.0, 0.1] {
        let p = ModelParams::with(0.5, PHI0_SLIP, d_l);
        let drift = |h| {
            let mut sim = Simulator::with_config(p, Terrain::Flat, dense(h)).unwrap();
            sim.reset(start, 2.5);
            let e0 = sim.energy().total();
            let mut worst: f64 = 0.0;
            while sim.time() < 100.0 {
                sim.step(0.5);
                assert!(sim.failure().is_none(), "{:?}", sim.failure());
                worst = worst.max((sim.energy().total() - e0).abs());
            }
            worst
        };
        let (coarse, fine) = (drift(0.05), drift(0.025));
        assert!(coarse < 2e-3, "d_l = {d_l}: drift {coarse:.2e}");
        assert!(fine < coarse / 8.0, "drift {coarse:.2e} -> {fine:.2e}");
    }
}
