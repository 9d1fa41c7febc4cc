//! Frame recording: states at a fixed frame rate from the dense output, without changing the
//! rollout.

use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::{
    Contact, Event, EventKind, Frame, Impulse, ModelParams, SimConfig, SimState, Simulator, Terrain,
};
use std::f64::consts::PI;

const EVERY: f64 = 1.0 / 30.0;

/// The paper gait from its apex, pushed at t = 1.3, on steps or on flat ground.
fn paper_sim(steps: bool) -> Simulator {
    let p = ModelParams::with(0.5, 0.175 * PI, 0.0);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let terrain = if steps {
        Terrain::Steps { edges: vec![2.0, 3.5], heights: vec![0.1, -0.05] }
    } else {
        Terrain::Flat
    };
    let mut sim = Simulator::with_config(p, terrain, SimConfig::default()).unwrap();
    sim.restore(&o.state);
    sim.add_impulse(Impulse { magnitude: 0.5, direction: 2.0, start: 1.3, duration: 0.1 }).unwrap();
    sim
}

/// Runs the same sequence of calls (fixed intervals, then apex to apex) and returns the states and
/// events after each call, and the frames recorded.
fn rollout(record: bool, steps: bool) -> (Vec<(SimState, Vec<Event>)>, Vec<Frame>) {
    let mut sim = paper_sim(steps);
    if record {
        sim.record_frames(Some(EVERY)).unwrap();
    }
    let mut out = Vec::new();
    let mut frames = Vec::new();
    for k in 0..30 {
        if k < 20 {
            sim.step(0.05);
        } else {
            let t = sim.time();
            sim.run_to_apex(t + 2.0);
        }
        out.push((sim.snapshot(), sim.events().to_vec()));
        frames.extend(sim.take_frames());
    }
    (out, frames)
}

#[test]
fn recording_does_not_change_the_rollout() {
    let (plain, none) = rollout(false, true);
    let (recorded, frames) = rollout(true, true);
    assert!(none.is_empty());
    assert_eq!(plain, recorded, "a recorded rollout must be bit for bit the unrecorded one");
    assert!(plain.iter().any(|(_, e)| e.iter().any(|e| e.kind == EventKind::Touchdown)));
    assert!(!frames.is_empty());
}

#[test]
fn frames_lie_on_the_grid_and_follow_the_trajectory() {
    // Flat ground: on steps, a foot near a riser can make the two runs (1e-7 apart) part ways.
    let (states, frames) = rollout(true, false);
    let t_end = states.last().unwrap().0.t;
    // The first frame is the start state; then one per grid time passed.
    assert_eq!(frames.len(), 1 + (t_end / EVERY).floor() as usize);
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.state.t, k as f64 * EVERY);
    }
    // Against a run that steps exactly to each frame time (its own, slightly different, step grid):
    // the dense output is accurate to the integrator's error.
    let mut reference = paper_sim(false);
    let mut pushed = 0;
    for f in &frames[1..] {
        reference.step(f.state.t - reference.time());
        let d = (f.state.y - reference.state().y).fixed_rows::<6>(0).abs().max();
        assert!(d < 1e-5, "frame at t = {} is {d} from the trajectory", f.state.t);
        // The contact mode is the one in force at that time (events are located to 1e-9; a frame
        // this close to an event may show either side).
        let near_event = reference.events().iter().any(|e| (e.t - f.state.t).abs() < 1e-6);
        if !near_event {
            assert_eq!(f.state.contact, reference.contacts(), "contacts at t = {}", f.state.t);
        }
        if f.ext_force.norm() > 0.0 {
            assert!(f.state.t >= 1.3 && f.state.t <= 1.4 + 1e-12);
            pushed += 1;
        }
    }
    assert_eq!(pushed, 3, "the 0.1-long push spans three frames at 30 per time unit");
    assert!(frames.iter().any(|f| f.state.contact.contains(&Contact::Stick)));
}

#[test]
fn restore_restarts_and_none_stops() {
    let mut sim = paper_sim(true);
    let start = sim.snapshot();
    sim.record_frames(Some(0.25)).unwrap();
    sim.step(1.0);
    assert_eq!(sim.take_frames().len(), 5);
    assert!(sim.take_frames().is_empty());
    sim.step(0.6);
    sim.restore(&start);
    let f = sim.take_frames();
    assert_eq!(f.len(), 1, "restore drops the frames not taken and records the new start");
    assert_eq!(f[0].state, start);
    sim.record_frames(None).unwrap();
    sim.step(1.0);
    assert!(sim.take_frames().is_empty());
    assert!(sim.record_frames(Some(0.0)).is_err());
    assert!(sim.record_frames(Some(f64::NAN)).is_err());
}
