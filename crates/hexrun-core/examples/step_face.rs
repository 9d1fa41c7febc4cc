//! Fig. 9's 25 % steps under the two conventions for a swing foot that meets the vertical face
//! (riser) of a step ([`RiserContact`]), for step edges at x = 1.00, 1.05, …, 3.00 ahead of the
//! orbit's apex at x = 0 (a stride is about 1.7 long, so every phase of the gait meets the edge):
//! how many edges a foot meets on its face, the lowest apex ẋ of the transients that do not fall, the most strides
//! until every later apex is within 1e-2 and 1e-3 of the orbit, falls, and what the face contacts
//! demand of the face (f_x > 0 needs the face to pull the foot; f_z / |f_x| is the friction
//! coefficient that holds it up, f_z < 0 friction that holds it down). The line "x = 2" is `hexrun paper`'s Fig. 9 edge.
//!
//! `cargo run --release -p hexrun-core --example step_face [-- --edges]` (`--edges`: one line per
//! edge position as well).
use hexrun_core::analysis::{canonical, find_fixed_point, FixedPointOptions, PeriodicOrbit};
use hexrun_core::{Apex, EventKind, ModelParams, RiserContact, SimConfig, Simulator, Terrain, NUM_LEGS};
use std::f64::consts::PI;

const HALF_STRIDES: usize = 60;

/// Full strides after which every later apex is within `tol` (as `hexrun paper`'s Fig. 9).
fn strides_to(dist: &[f64], tol: f64) -> Option<usize> {
    match dist.iter().rposition(|&d| d > tol) {
        None => Some(0),
        Some(k) if k + 4 >= dist.len() => None,
        Some(k) => Some((k + 3) / 2),
    }
}

/// One transient over a step of height `dh` at `edge`.
struct Run {
    min_xd: f64,
    to_1e2: Option<usize>,
    to_1e3: Option<usize>,
    fell: Option<&'static str>,
    /// Swing feet that met a riser (touched down on it, or passed through it).
    risers: usize,
    /// Largest f_x, smallest f_z and largest f_z / |f_x| of feet in stance on a face.
    max_fx: f64,
    min_fz: f64,
    max_ratio: f64,
}

fn run(p: ModelParams, o: &PeriodicOrbit, edge: f64, dh: f64, riser: RiserContact) -> Run {
    let terrain = Terrain::step(edge, dh);
    let mut sim =
        Simulator::with_config(p, terrain.clone(), SimConfig { riser, ..Default::default() }).unwrap();
    sim.restore(&o.state);
    let mut r = Run {
        min_xd: f64::INFINITY,
        to_1e2: None,
        to_1e3: None,
        fell: None,
        risers: 0,
        max_fx: f64::NEG_INFINITY,
        min_fz: f64::INFINITY,
        max_ratio: 0.0,
    };
    let mut dist = Vec::new();
    let mut on_face = [false; NUM_LEGS];
    let mut feet_before = sim.foot_positions();
    let (t0, mut k) = (sim.time(), 0);
    while dist.len() < HALF_STRIDES && sim.failure().is_none() {
        // On the grid t0 + k 0.01, stopping at each apex, as `hexrun paper`'s Fig. 9 records.
        let apex = sim.run_to_apex(t0 + (k + 1) as f64 * 0.01);
        k += usize::from(!apex);
        let feet = sim.foot_positions();
        let contacts = sim.contacts();
        for e in sim.events() {
            let Some(leg) = e.leg else { continue };
            match e.kind {
                EventKind::Touchdown => {
                    let f = feet[leg.index()];
                    on_face[leg.index()] = terrain.on_riser(f.x, f.y);
                    r.risers += usize::from(on_face[leg.index()]);
                }
                EventKind::Liftoff => on_face[leg.index()] = false,
                _ => {}
            }
        }
        for i in 0..NUM_LEGS {
            // A swing foot that went from above the terrain to inside the step across the edge,
            // above the lower tread, passed through the riser.
            let (a, b) = (feet_before[i], feet[i]);
            let outside_then_inside = a.y >= terrain.height(a.x) && b.y < terrain.height(b.x);
            let across = (a.x < edge) != (b.x < edge) && b.y > dh.min(0.0);
            if outside_then_inside && across && !contacts[i].in_stance() {
                r.risers += 1;
            }
        }
        feet_before = feet;
        for (i, f) in sim.leg_forces().iter().enumerate() {
            if on_face[i] && contacts[i].in_stance() {
                r.max_fx = r.max_fx.max(f.f.x);
                r.min_fz = r.min_fz.min(f.f.y);
                r.max_ratio = r.max_ratio.max(f.f.y / f.f.x.abs());
            }
        }
        if apex {
            let mut a = Apex::of(&canonical(sim.state()));
            a.z -= sim.terrain().height(sim.body().x);
            r.min_xd = r.min_xd.min(a.xd);
            dist.push(a.distance(&o.apex));
        }
    }
    r.fell = sim.failure().map(|f| f.reason());
    if r.fell.is_none() {
        r.to_1e2 = strides_to(&dist, 1e-2);
        r.to_1e3 = strides_to(&dist, 1e-3);
    }
    r
}

fn show(s: Option<usize>) -> String {
    s.map_or("never".into(), |v| v.to_string())
}

fn main() {
    let verbose = std::env::args().any(|a| a == "--edges");
    println!(
        "{:<5} {:<6} {:<12} {:<9} {:>7} {:>9} {:>8} {:>8} {:>5} {:>8} {:>8} {:>11}",
        "d_l",
        "step",
        "riser",
        "edges",
        "risers",
        "min ẋ",
        "to 1e-2",
        "to 1e-3",
        "fell",
        "max f_x",
        "min f_z",
        "max fz/|fx|"
    );
    let edges: Vec<f64> = (0..=40).map(|k| 1.0 + 0.05 * k as f64).collect();
    for d_l in [0.1, 0.0] {
        let p = ModelParams::with(0.5, 0.175 * PI, d_l);
        let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
        for dh in [0.25, -0.25] {
            for riser in [RiserContact::Face, RiserContact::PassThrough] {
                for (label, xs) in [("x = 2", vec![2.0]), ("1 … 3", edges.clone())] {
                    let runs: Vec<Run> = xs.iter().map(|&x| run(p, &o, x, dh, riser)).collect();
                    let min_xd = runs
                        .iter()
                        .filter(|r| r.fell.is_none())
                        .map(|r| r.min_xd)
                        .fold(f64::INFINITY, f64::min);
                    let worst = |f: fn(&Run) -> Option<usize>| {
                        runs.iter()
                            .filter(|r| r.fell.is_none())
                            .map(f)
                            .max_by_key(|s| s.unwrap_or(usize::MAX))
                            .flatten()
                    };
                    let with_riser = runs.iter().filter(|r| r.risers > 0).count();
                    let max_fx = runs.iter().map(|r| r.max_fx).fold(f64::NEG_INFINITY, f64::max);
                    let max_ratio = runs.iter().map(|r| r.max_ratio).fold(0.0, f64::max);
                    let min_fz = runs.iter().map(|r| r.min_fz).fold(f64::INFINITY, f64::min);
                    let face = riser == RiserContact::Face && max_fx > f64::NEG_INFINITY;
                    println!(
                        "{d_l:<5} {dh:<6} {:<12} {label:<9} {:>7} {min_xd:>9.4} {:>8} {:>8} {:>5} {:>8} {:>8} {:>11}",
                        format!("{riser:?}"),
                        format!("{with_riser}/{}", runs.len()),
                        show(worst(|r| r.to_1e2)),
                        show(worst(|r| r.to_1e3)),
                        runs.iter().filter(|r| r.fell.is_some()).count(),
                        if face { format!("{max_fx:.3}") } else { "-".into() },
                        if face { format!("{min_fz:.3}") } else { "-".into() },
                        if face { format!("{max_ratio:.0}") } else { "-".into() },
                    );
                    if verbose && xs.len() > 1 {
                        for (x, r) in xs.iter().zip(&runs) {
                            println!(
                                "    edge {x:.2}: risers {} min ẋ {:.4} to 1e-2 {} to 1e-3 {} {}",
                                r.risers,
                                r.min_xd,
                                show(r.to_1e2),
                                show(r.to_1e3),
                                r.fell.map_or(String::new(), |f| format!("fell: {f}"))
                            );
                        }
                    }
                }
            }
        }
    }
}
