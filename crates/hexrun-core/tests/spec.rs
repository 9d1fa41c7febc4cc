//! SPEC §9: the numbers and qualitative results this model must reproduce.

use hexrun_core::analysis::{find_fixed_point, half_stride_energetics, FixedPointOptions, PeriodicOrbit};
use hexrun_core::{EventKind, Leg, LegPosition, ModelParams, SimConfig, Simulator};
use std::f64::consts::PI;

const PHI0_SLIP: f64 = 0.175 * PI;

fn orbit(frequency: f64, phi0: f64, d_l: f64) -> PeriodicOrbit {
    let p = ModelParams::with(frequency, phi0, d_l);
    find_fixed_point(&p, &FixedPointOptions::default()).expect("a periodic orbit")
}

/// SPEC §9's "this model" column, as (ẋ, ż, θ̇_b, z, θ_b, φ).
const SPEC_D001: [f64; 6] = [0.92433, 0.0, 0.00244, 1.05139, -0.12114, 2.5138];
const SPEC_D0: [f64; 6] = [0.93108, 0.0, 0.00223, 1.05108, -0.12112, 2.5237];
const SPEC_D01: [f64; 6] = [0.86674, 0.0, 0.00486, 1.05500, -0.12058, 2.4297];
/// The paper's own values (Fig. 8 caption, left column: d_l = 0.01).
const PAPER_D001: [f64; 6] = [0.9309, 0.0, 0.0023, 1.0511, -0.1211, 2.5477];

fn max_diff(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// The SPEC column is quoted to 5 digits from an independent implementation; this engine's
/// orbits, converged in the step to 1e-7 (see `convergence.rs`), lie within 3e-5 of it (largest
/// in ẋ). The tolerance is that gap, not a loosened 1e-5: a wrong sign or convention moves these
/// numbers by 1e-3 or more.
const SPEC_TOL: f64 = 3e-5;

#[test]
fn fixed_points_match_spec() {
    for (d_l, spec) in [(0.01, SPEC_D001), (0.0, SPEC_D0), (0.1, SPEC_D01)] {
        let o = orbit(0.5, PHI0_SLIP, d_l);
        assert!(o.newton, "Newton converged");
        let got = o.apex.as_spec_tuple();
        let d = max_diff(&got, &spec);
        assert!(d < SPEC_TOL, "d_l = {d_l}: {got:?} vs SPEC {spec:?} (max diff {d:.2e})");
        // A half stride lasts 1/(2 f) (period 1 at twice the actuation frequency).
        assert!((o.half_period - 1.0).abs() < 1e-9, "half period {}", o.half_period);
        // Stable: every Floquet multiplier inside the unit circle.
        assert!(o.spectral_radius() < 1.0, "{:?}", o.floquet);
    }
}

#[test]
fn paper_values_lie_closer_to_the_undamped_orbit() {
    // SPEC §9: the paper's d_l = 0.01 values lie closer to this model's d_l = 0 orbit, with the
    // apex phase about 0.024 rad later.
    let d0 = orbit(0.5, PHI0_SLIP, 0.0).apex.as_spec_tuple();
    let d001 = orbit(0.5, PHI0_SLIP, 0.01).apex.as_spec_tuple();
    let no_phase = |a: &[f64; 6]| {
        max_diff(
            &[a[0], a[1], a[2], a[3], a[4], 0.0],
            &[PAPER_D001[0], 0.0, PAPER_D001[2], PAPER_D001[3], PAPER_D001[4], 0.0],
        )
    };
    assert!(no_phase(&d0) < no_phase(&d001));
    let lag = PAPER_D001[5] - d0[5];
    assert!((lag - 0.024).abs() < 0.002, "phase lag {lag}");
}

#[test]
fn energetics_match_spec() {
    let p = ModelParams::with(0.5, PHI0_SLIP, 0.0);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let e = half_stride_energetics(&p, &o, SimConfig::default(), 1e-3).unwrap();
    // SPEC: 8.16 % and 15.92 %, quoted to 0.01 %.
    assert!((e.body_energy_fluctuation - 0.0816).abs() < 1e-4, "{e:?}");
    assert!((e.positive_work_ratio - 0.1592).abs() < 1e-4, "{e:?}");
    // On the undamped orbit, the motors' net work over a half stride is what the lift-offs
    // release: small against the positive work.
    assert!(e.net_work.abs() < 0.01 * e.positive_work_ratio * e.max_body_energy);
}

/// Touchdowns (time, leg) over two strides from the apex, and whether the body was ever airborne.
fn touchdowns(frequency: f64, phi0: f64) -> (Vec<(f64, Leg)>, bool) {
    let p = ModelParams::with(frequency, phi0, 0.0);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let mut sim = Simulator::new(p).unwrap();
    sim.restore(&o.state);
    let mut td = Vec::new();
    let mut flight = false;
    while sim.time() < 4.0 * o.half_period {
        sim.step(1e-3);
        td.extend(
            sim.events().iter().filter(|e| e.kind == EventKind::Touchdown).map(|e| (e.t, e.leg.unwrap())),
        );
        flight |= sim.contacts().iter().all(|c| !c.in_stance());
    }
    (td, flight)
}

/// Asserts that within each tripod the touchdowns cycle through `order`.
fn assert_footfall_order(td: &[(f64, Leg)], order: [LegPosition; 3]) {
    for tripod in 0..2 {
        let seq: Vec<LegPosition> =
            td.iter().filter(|(_, l)| l.tripod() == tripod).map(|(_, l)| l.position()).collect();
        assert!(seq.len() >= 6, "{seq:?}");
        for w in seq.windows(2) {
            let k = order.iter().position(|&p| p == w[0]).unwrap();
            assert_eq!(w[1], order[(k + 1) % 3], "tripod {tripod}: {seq:?}");
        }
    }
}

#[test]
fn footfall_hind_middle_front_without_flight_at_phi0_zero() {
    let (td, flight) = touchdowns(0.5, 0.0);
    assert_footfall_order(&td, [LegPosition::Hind, LegPosition::Middle, LegPosition::Front]);
    assert!(!flight, "no flight phase at phi0 = 0");
}

#[test]
fn front_leg_leads_without_flight_at_larger_phi0() {
    let (td, flight) = touchdowns(0.5, 0.35 * PI);
    assert_footfall_order(&td, [LegPosition::Front, LegPosition::Middle, LegPosition::Hind]);
    assert!(!flight, "no flight phase at phi0 = 0.35 pi");
}

#[test]
fn near_simultaneous_touchdown_with_flight_at_phi0_slip() {
    let (td, flight) = touchdowns(0.5, PHI0_SLIP);
    // Touchdowns come in tripods of three; within one, the feet land within a few hundredths of
    // the half stride (1 time unit).
    assert!(td.len() >= 12);
    for group in td.chunks(3) {
        let spread = group[2].0 - group[0].0;
        assert!(group.iter().all(|(_, l)| l.tripod() == group[0].1.tripod()), "{group:?}");
        assert!(spread < 0.05, "touchdown spread {spread}");
    }
    assert!(flight, "a flight phase at phi0 = 0.175 pi");
}

#[test]
fn front_leg_brakes_hind_leg_propels() {
    // Horizontal impulse of each leg over a stride on the φ0 = 0 orbit.
    let p = ModelParams::with(0.5, 0.0, 0.0);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let mut sim = Simulator::new(p).unwrap();
    sim.restore(&o.state);
    let mut impulse = [0.0; 6];
    let dt = 1e-3;
    while sim.time() < 2.0 * o.half_period {
        sim.step(dt);
        for (i, f) in sim.leg_forces().iter().enumerate() {
            impulse[i] += f.f.x * dt;
        }
    }
    for leg in Leg::ALL {
        let j = impulse[leg.index()];
        match leg.position() {
            LegPosition::Front => assert!(j < 0.0, "{}: {j}", leg.name()),
            LegPosition::Hind => assert!(j > 0.0, "{}: {j}", leg.name()),
            LegPosition::Middle => {}
        }
    }
}

#[test]
fn speed_rises_with_frequency() {
    let speeds: Vec<f64> =
        [0.5, 0.6, 0.7, 0.8, 0.9, 1.0].iter().map(|&f| orbit(f, PHI0_SLIP, 0.0).mean_speed).collect();
    for w in speeds.windows(2) {
        assert!(w[1] > w[0], "{speeds:?}");
    }
    // SPEC: ≈ 0.90 at 0.5 and ≈ 1.67 at 1.0.
    assert!((speeds[0] - 0.90).abs() < 0.01, "{speeds:?}");
    assert!((speeds[5] - 1.67).abs() < 0.01, "{speeds:?}");
    // Almost linear: the midpoint is within 5 % of the chord.
    let chord = 0.5 * (speeds[0] + speeds[5]);
    let mid = orbit(0.75, PHI0_SLIP, 0.0).mean_speed;
    assert!((mid - chord).abs() < 0.05 * chord, "mid {mid} chord {chord}");
}

#[test]
fn leg_damping_lowers_speed() {
    let s0 = orbit(0.5, PHI0_SLIP, 0.0).mean_speed;
    let s1 = orbit(0.5, PHI0_SLIP, 0.1).mean_speed;
    assert!(s1 < s0, "{s1} < {s0}");
}

#[test]
fn orbit_is_left_right_symmetric() {
    // A half stride from the apex, then the tripod swap, returns the start: the right tripod does
    // what the left did, half a period later.
    let o = orbit(0.5, PHI0_SLIP, 0.0);
    let mut sim = Simulator::new(ModelParams::with(0.5, PHI0_SLIP, 0.0)).unwrap();
    sim.restore(&o.state);
    assert!(sim.run_to_apex(5.0));
    let m = hexrun_core::analysis::mirror(sim.state());
    let a = hexrun_core::Apex::of(&m);
    assert!(a.distance(&o.apex) < 1e-9, "{a:?} vs {:?}", o.apex);
    // And the per-leg positive work over a stride is equal for mirror legs.
    sim.restore(&o.state);
    sim.run_to_apex(5.0);
    sim.run_to_apex(5.0);
    let w = sim.leg_work();
    for leg in [Leg::LF, Leg::RM, Leg::LH] {
        let (a, b) = (w[leg.index()], w[leg.mirror().index()]);
        for k in 0..4 {
            assert!((a[k] - b[k]).abs() < 1e-8, "{}: {a:?} vs {b:?}", leg.name());
        }
    }
}
