//! SPEC §9: the numbers and qualitative results this model must reproduce.

use hexrun_core::analysis::{find_fixed_point, half_stride_energetics, FixedPointOptions, PeriodicOrbit};
use hexrun_core::{
    EventKind, EventLocation, Leg, LegPosition, ModelParams, RiserContact, SimConfig, Simulator, Terrain,
};
use std::f64::consts::PI;

const PHI0_SLIP: f64 = 0.175 * PI;

fn orbit_at(p: ModelParams, h: f64) -> PeriodicOrbit {
    let opts = FixedPointOptions { config: SimConfig { h, ..Default::default() }, ..Default::default() };
    find_fixed_point(&p, &opts).expect("a periodic orbit")
}

fn orbit(frequency: f64, phi0: f64, d_l: f64) -> PeriodicOrbit {
    orbit_at(ModelParams::with(frequency, phi0, d_l), SimConfig::default().h)
}

/// SPEC §9's "this model" column, as (ẋ, ż, θ̇_b, z, θ_b, φ): an independent adaptive integration
/// with the parameters exactly as SPEC §3 defines them, printed to 7 decimals.
const SPEC_D001: [f64; 6] = [0.9243050, 0.0, 0.0024345, 1.0514019, -0.1211371, 2.5137766];
const SPEC_D0: [f64; 6] = [0.9310538, 0.0, 0.0022223, 1.0510922, -0.1211162, 2.5237045];
const SPEC_D01: [f64; 6] = [0.8667198, 0.0, 0.0048550, 1.0550183, -0.1205686, 2.4297069];
const SPEC_CASES: [(f64, [f64; 6]); 3] = [(0.01, SPEC_D001), (0.0, SPEC_D0), (0.1, SPEC_D01)];
/// The earlier 5-digit column of SPEC §9, computed with Table II as printed (4-digit radians and
/// l0): what [`ModelParams::table_ii_rounded`] reproduces.
const OLD_SPEC_CASES: [(f64, [f64; 6]); 3] = [
    (0.01, [0.92433, 0.0, 0.00244, 1.05139, -0.12114, 2.5138]),
    (0.0, [0.93108, 0.0, 0.00223, 1.05108, -0.12112, 2.5237]),
    (0.1, [0.86674, 0.0, 0.00486, 1.05500, -0.12058, 2.4297]),
];
/// Half a unit of the old column's last printed digit, per coordinate (φ has one digit fewer).
const OLD_SPEC_HALF_UNIT: [f64; 6] = [5e-6, 0.0, 5e-6, 5e-6, 5e-6, 5e-5];
/// The paper's own values (Fig. 8 caption, left column: d_l = 0.01).
const PAPER_D001: [f64; 6] = [0.9309, 0.0, 0.0023, 1.0511, -0.1211, 2.5477];

fn max_diff(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// At the default step (40 per half stride) hexrun's orbits lie within 2e-7 of the SPEC column
/// (measured: 1.3e-7, in ẋ at d_l = 0.01). A wrong sign or convention moves them by 1e-3 or more;
/// Table II's rounding alone by 2.4e-5 to 2.8e-5 (see `table_ii_rounded_reproduces_the_old_column`).
const SPEC_TOL_DEFAULT_STEP: f64 = 2e-7;
/// The column is rounded to 7 decimals, so the exact orbit lies within 5e-8 of it; at h = 0.005
/// hexrun is within 1e-9 of its h → 0 limit (`fixed_points_converge_in_the_step`), so within
/// 5e-8 + 1e-9 of the column: it reproduces every printed digit.
const SPEC_TOL_SMALL_STEP: f64 = 5e-8 + 1e-9;

#[test]
fn fixed_points_match_spec() {
    for (d_l, spec) in SPEC_CASES {
        let o = orbit(0.5, PHI0_SLIP, d_l);
        assert!(o.newton, "Newton converged");
        let got = o.apex.as_spec_tuple();
        let d = max_diff(&got, &spec);
        assert!(d <= SPEC_TOL_DEFAULT_STEP, "d_l = {d_l}: {got:?} vs SPEC {spec:?} (max diff {d:.2e})");
        // A half stride lasts 1/(2 f) (period 1 at twice the actuation frequency).
        assert!((o.half_period - 1.0).abs() < 1e-9, "half period {}", o.half_period);
        // Stable: every Floquet multiplier inside the unit circle.
        assert!(o.spectral_radius() < 1.0, "{:?}", o.floquet);
    }
}

#[test]
fn fixed_points_match_spec_to_its_printed_digits_at_a_small_step() {
    for (d_l, spec) in SPEC_CASES {
        let got = orbit_at(ModelParams::with(0.5, PHI0_SLIP, d_l), 0.005).apex.as_spec_tuple();
        let d = max_diff(&got, &spec);
        assert!(d <= SPEC_TOL_SMALL_STEP, "d_l = {d_l}: {got:?} vs SPEC {spec:?} (max diff {d:.2e})");
    }
}

#[test]
fn fixed_points_converge_in_the_step() {
    // h = 0.005 is within 1e-9 of the h → 0 limit: halving it again changes nothing at that level.
    for d_l in [0.0, 0.1] {
        let p = ModelParams::with(0.5, PHI0_SLIP, d_l);
        let d = orbit_at(p, 0.005).apex.distance(&orbit_at(p, 0.0025).apex);
        assert!(d < 1e-9, "d_l = {d_l}: {d:.2e}");
    }
}

#[test]
fn table_ii_rounded_reproduces_the_old_column() {
    // Table II's 4-digit radians and l0 (the old column's parameters): every printed digit of the
    // old column comes back, and ẋ moves by +2.4e-5 … +2.8e-5 from the exact parameters' orbit,
    // the whole gap between the old column and an engine that follows SPEC §3.
    for (d_l, old) in OLD_SPEC_CASES {
        let rounded =
            orbit_at(ModelParams::table_ii_rounded().at(0.5, PHI0_SLIP, d_l), SimConfig::default().h);
        let got = rounded.apex.as_spec_tuple();
        for k in 0..6 {
            assert!((got[k] - old[k]).abs() <= OLD_SPEC_HALF_UNIT[k], "d_l = {d_l}, {k}: {got:?} vs {old:?}");
        }
        let exact = orbit(0.5, PHI0_SLIP, d_l).apex.as_spec_tuple();
        let shift = got[0] - exact[0];
        assert!((2.3e-5..2.9e-5).contains(&shift), "d_l = {d_l}: ẋ shift {shift:.2e}");
        // And the exact parameters do not reproduce the old column's ẋ.
        assert!((exact[0] - old[0]).abs() > 2.0 * OLD_SPEC_HALF_UNIT[0], "d_l = {d_l}: {exact:?}");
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
    // SPEC: 8.1646 % and 15.9256 %, to half a unit of the last printed digit (5e-5 %).
    assert!((e.body_energy_fluctuation - 0.081646).abs() <= 5e-7, "{e:?}");
    assert!((e.positive_work_ratio - 0.159256).abs() <= 5e-7, "{e:?}");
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

/// From the d_l = 0.1 orbit's apex at x = 0 over a 25 % step up at `edge`, for up to 60 half
/// strides, in control intervals of 0.01: (touchdowns on a riser, touchdowns on the tread, swing
/// feet that crossed the edge into the step, last apex distance to the orbit, failure).
fn step_up(edge: f64, riser: RiserContact) -> (usize, usize, usize, f64, Option<&'static str>) {
    let p = ModelParams::with(0.5, PHI0_SLIP, 0.1);
    let o = orbit(0.5, PHI0_SLIP, 0.1);
    let terrain = Terrain::step(edge, 0.25);
    let mut sim =
        Simulator::with_config(p, terrain.clone(), SimConfig { riser, ..Default::default() }).unwrap();
    sim.restore(&o.state);
    let (mut face, mut tread, mut passed, mut apexes, mut d) = (0, 0, 0, 0, f64::INFINITY);
    let mut before = sim.foot_positions();
    while apexes < 60 && sim.failure().is_none() {
        let apex = sim.run_to_apex(sim.time() + 0.01);
        let feet = sim.foot_positions();
        for e in sim.events().iter().filter(|e| e.kind == EventKind::Touchdown) {
            let f = feet[e.leg.unwrap().index()];
            if terrain.on_riser(f.x, f.y) {
                face += 1;
            } else if f.x >= edge {
                assert!((f.y - 0.25).abs() < 1e-9, "a touchdown past the edge is on the tread: {f:?}");
                tread += 1;
            }
        }
        for ((c, a), b) in sim.contacts().iter().zip(before).zip(feet) {
            passed += usize::from(!c.in_stance() && a.x < edge && b.x >= edge && b.y > 0.0 && b.y < 0.25);
        }
        before = feet;
        if apex {
            apexes += 1;
            let mut a = hexrun_core::Apex::of(&hexrun_core::analysis::canonical(sim.state()));
            a.z -= 0.25;
            d = a.distance(&o.apex);
        }
    }
    (face, tread, passed, d, sim.failure().map(|f| f.reason()))
}

#[test]
fn a_swing_foot_that_meets_a_riser_touches_down_on_its_face_by_default() {
    assert_eq!(SimConfig::default().riser, RiserContact::Face);
    // Fig. 9's edge (x = 2): no foot meets the riser, so the conventions agree (and on flat
    // ground there is no riser at all).
    assert_eq!(step_up(2.0, RiserContact::Face), step_up(2.0, RiserContact::PassThrough));
    // At x = 2.3 the front feet meet the riser. On its face they touch down and the gait recovers
    // (back on the orbit, on the tread); passing through it they are left inside the step, the
    // body pitches onto the step and a hip goes below the tread.
    let (face, tread, passed, d, fell) = step_up(2.3, RiserContact::Face);
    assert!(face >= 1 && passed == 0 && tread > 50 && fell.is_none(), "{face} {passed} {tread} {fell:?}");
    assert!(d < 1e-4, "back on the orbit: {d:.1e}");
    let (face, _, passed, _, fell) = step_up(2.3, RiserContact::PassThrough);
    assert!(face == 0 && passed > 0, "{face} {passed}");
    assert_eq!(fell, Some("hip_below_ground"));
    // At x = 1.7 a foot passes through the riser, comes up out of the step and touches down on
    // the tread from above; the gait recovers.
    let (face, tread, passed, d, fell) = step_up(1.7, RiserContact::PassThrough);
    assert!(face == 0 && passed > 0 && tread > 50 && fell.is_none(), "{face} {passed} {tread} {fell:?}");
    assert!(d < 1e-4, "back on the orbit: {d:.1e}");
}

#[test]
fn with_slip_on_every_stance_slips_just_before_lift_off() {
    // At lift-off f_z falls through zero while f_x does not (there the whole leg force is
    // horizontal), so |f_x| / f_z grows without bound and leaves any friction cone first: on the
    // steady gait each stance ends with a short slide (SPEC §6 defaults μ_s = μ_k = 0.8).
    for d_l in [0.01, 0.1] {
        let mut p = ModelParams::with(0.5, PHI0_SLIP, d_l);
        p.slip.enabled = true;
        let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
        let mut sim = Simulator::new(p).unwrap();
        sim.restore(&o.state);
        let mut slip_from: [Option<f64>; 6] = [None; 6];
        let mut liftoffs = 0;
        while sim.time() < 4.0 * o.half_period {
            sim.step(0.01);
            for e in sim.events() {
                let i = e.leg.map(|l| l.index());
                match (e.kind, i) {
                    (EventKind::SlipStart, Some(i)) => slip_from[i] = Some(e.t),
                    (EventKind::SlipStop, _) => panic!("d_l = {d_l}: a slip stopped before lift-off: {e:?}"),
                    (EventKind::Liftoff, Some(i)) => {
                        let s = slip_from[i]
                            .take()
                            .unwrap_or_else(|| panic!("d_l = {d_l}: no slip before {e:?}"));
                        // Shortly before: a few hundredths of the half stride (1 time unit).
                        assert!(e.t - s > 0.0 && e.t - s < 0.05, "d_l = {d_l}: slid for {}", e.t - s);
                        liftoffs += 1;
                    }
                    _ => {}
                }
            }
        }
        assert!(liftoffs >= 12, "every leg twice in two strides: {liftoffs}");
    }
}

/// The RL envs' numerics (h = 0.05, events on the dense output): SPEC §9's fixed points within
/// 1e-5, a tenth of the paper's last printed digit (measured: 7.0e-6, in ẋ at d_l = 0.01), the
/// orbits still stable (`cargo bench -p hexrun-core --bench throughput` prints the other steps).
#[test]
fn rl_env_numerics_keep_fixed_points_within_1e5_of_spec() {
    let config = |h| SimConfig { h, events: EventLocation::DenseOutput, ..Default::default() };
    for (d_l, spec) in SPEC_CASES {
        let opts = FixedPointOptions { config: config(0.05), ..Default::default() };
        let o = find_fixed_point(&ModelParams::with(0.5, PHI0_SLIP, d_l), &opts).unwrap();
        assert!(o.newton, "Newton converged");
        let d = max_diff(&o.apex.as_spec_tuple(), &spec);
        assert!(d <= 1e-5 && d > SPEC_TOL_DEFAULT_STEP, "d_l = {d_l}: max diff {d:.2e}");
        assert!(o.spectral_radius() < 1.0, "{:?}", o.floquet);
    }
}
