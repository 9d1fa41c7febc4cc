//! Every instruction-set clone of the engine's hot paths gives the same bits: rollouts on the
//! x86-64 baseline, AVX2 and AVX-512 paths (those this CPU has) are identical, with events on
//! the RK4 map and on the dense output, the slip model on, terrain and a changing pattern.

use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::isa::{self, Isa};
use hexrun_core::{EventLocation, ModelParams, SimConfig, SimState, Simulator, Terrain};
use std::f64::consts::PI;

/// The states after every control step and apex of a rollout that visits every kind of event.
fn rollout(events: EventLocation, slip: bool, terrain: Terrain) -> Vec<SimState> {
    let p0 = ModelParams::with(0.5, 0.175 * PI, 0.1);
    let start = find_fixed_point(&p0, &FixedPointOptions::default()).unwrap().state;
    let mut p = p0;
    p.slip.enabled = slip;
    p.slip.mu_static = 0.5;
    p.slip.mu_kinetic = 0.4;
    let cfg = SimConfig { h: 0.04, events, ..Default::default() };
    let mut sim = Simulator::with_config(p, terrain, cfg).unwrap();
    sim.restore(&start);
    let ff0 = sim.params().feedforward();
    let mut out = Vec::new();
    for k in 0..300 {
        let mut f = ff0;
        f.phi0 += 0.01 * ((k * 7) % 5) as f64;
        f.delta_theta0[0] += 0.02 * ((k * 3) % 4) as f64;
        f.frequency += 0.005 * ((k * 5) % 3) as f64;
        sim.set_feedforward(f).unwrap();
        sim.step(0.05);
        out.push(sim.snapshot());
        if sim.failure().is_some() {
            return out;
        }
    }
    for _ in 0..5 {
        sim.run_to_apex(sim.time() + 2.0);
        out.push(sim.snapshot());
    }
    out
}

#[test]
fn every_isa_clone_gives_the_same_bits() {
    let detected = Isa::detected();
    let cases = [
        (EventLocation::Rk4Map, true, Terrain::Flat),
        (
            EventLocation::DenseOutput,
            false,
            Terrain::Steps { edges: vec![3.0, 6.0], heights: vec![0.1, 0.0] },
        ),
        (
            EventLocation::DenseOutput,
            true,
            Terrain::Profile { xs: vec![0.0, 2.0, 4.0, 8.0], zs: vec![0.0, 0.05, -0.03, 0.02] },
        ),
    ];
    for (events, slip, terrain) in cases {
        assert_eq!(isa::force(None), detected);
        let reference = rollout(events, slip, terrain.clone());
        assert!(reference.len() > 100, "the rollout ran");
        for level in Isa::ALL {
            let used = isa::force(Some(level));
            if used != level {
                continue;
            }
            let r = rollout(events, slip, terrain.clone());
            // Bit for bit: PartialEq on f64 would let −0 = 0 pass, so compare the bits.
            let bits = |v: &[SimState]| -> Vec<u64> {
                v.iter().flat_map(|s| s.y.iter().map(|x| x.to_bits())).collect()
            };
            assert_eq!(bits(&r), bits(&reference), "{} vs {} ({events:?})", level.name(), detected.name());
            assert_eq!(r, reference, "{}", level.name());
        }
        isa::force(None);
    }
    // Asking for more than the CPU has gives what it has.
    assert!(Isa::ALL.contains(&isa::force(Some(Isa::Avx512))));
    assert_eq!(isa::force(Some(Isa::Baseline)), Isa::Baseline);
    assert_eq!(isa::current(), Isa::Baseline);
    isa::force(None);
}
