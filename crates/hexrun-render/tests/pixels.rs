//! What a frame shows, checked at known pixels: stance legs solid, swing legs dashed, the ground
//! and its steps, scan points, pushes, slips; and the same bytes for the same state.

use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::{Contact, Leg, ModelParams, SimConfig, Simulator, Terrain, NUM_LEGS};
use hexrun_render::{Overlay, Renderer, Rgb, GROUND, PUSH, SCAN, SKY, SLIP, TRIPOD_COLOURS};
use nalgebra::Vector2;

const SCAN_OFFSETS: [f64; 3] = [0.5, 1.0, 1.5];

/// The paper gait on a step up at x = 1.2, advanced to t.
fn sim_at(t: f64) -> Simulator {
    let p = ModelParams::with(0.5, 0.175 * std::f64::consts::PI, 0.0);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let mut sim = Simulator::with_config(p, Terrain::step(1.2, 0.2), SimConfig::default()).unwrap();
    sim.restore(&o.state);
    sim.step(t);
    sim
}

fn pixel(r: &Renderer, x: f64, z: f64) -> Rgb {
    let (u, v) = r.camera().to_pixel(x, z);
    let (u, v) = (u.floor() as usize, v.floor() as usize);
    let i = 4 * (v * r.width() as usize + u);
    let d = r.rgba();
    [d[i], d[i + 1], d[i + 2]]
}

fn near(a: Rgb, b: Rgb, tol: i32) -> bool {
    a.iter().zip(b).all(|(&x, y)| (i32::from(x) - i32::from(y)).abs() <= tol)
}

fn draw(sim: &Simulator) -> Renderer {
    let mut r = Renderer::new(480, 480).unwrap();
    r.draw(sim, &Overlay { label: "test", scan: &SCAN_OFFSETS });
    r
}

#[test]
fn same_state_same_bytes() {
    let sim = sim_at(0.7);
    let a = draw(&sim);
    let mut b = draw(&sim_at(0.7));
    assert_eq!(a.rgba(), b.rgba());
    b.draw(&sim, &Overlay { label: "test", scan: &SCAN_OFFSETS });
    assert_eq!(a.rgba(), b.rgba(), "redrawing into a used buffer gives the same bytes");
    let c = draw(&sim_at(0.75));
    assert_ne!(a.rgba(), c.rgba());
    let mut rgb = vec![0u8; 480 * 480 * 3];
    a.write_rgb(&mut rgb);
    assert_eq!(&rgb[..3], &a.rgba()[..3]);
    assert_eq!(&rgb[rgb.len() - 3..], &a.rgba()[a.rgba().len() - 4..a.rgba().len() - 1]);
}

/// Along the lower part of leg i (the last quarter to the foot, where the spring is straight and
/// apart from its mirror leg at the same hip): the fractions of samples whose pixel is (nearly)
/// the leg's colour and the sky.
fn leg_samples(r: &Renderer, sim: &Simulator, i: usize) -> (f64, f64) {
    let (hip, foot) = (sim.hip_positions()[i], sim.foot_positions()[i]);
    let colour = TRIPOD_COLOURS[Leg::from_index(i).tripod()];
    let n = 60;
    let (mut leg, mut sky) = (0, 0);
    for k in 0..n {
        let s = 0.77 + 0.17 * f64::from(k) / f64::from(n);
        let p = hip + (foot - hip) * s;
        let c = pixel(r, p.x, p.y);
        // Anti-aliased edges and the swing legs' 75 % opacity: count the pixel as the leg's when it
        // is at least half way from the sky to the colour.
        let t: f64 = (0..3)
            .map(|j| (f64::from(c[j]) - f64::from(SKY[j])) / (f64::from(colour[j]) - f64::from(SKY[j])))
            .sum::<f64>()
            / 3.0;
        if t > 0.5 {
            leg += 1;
        } else if near(c, SKY, 6) {
            sky += 1;
        }
    }
    (f64::from(leg) / f64::from(n), f64::from(sky) / f64::from(n))
}

#[test]
fn stance_solid_swing_dashed() {
    let sim = sim_at(0.7);
    let r = draw(&sim);
    let contacts = sim.contacts();
    assert!(contacts.iter().any(|c| c.in_stance()) && contacts.iter().any(|c| !c.in_stance()));
    // Legs behind the body bar or each other are skipped: keep the front tripod's visible ones.
    for (i, contact) in contacts.iter().enumerate() {
        if Leg::from_index(i).tripod() != 0 {
            continue;
        }
        let (f, gaps) = leg_samples(&r, &sim, i);
        if contact.in_stance() {
            assert!(f > 0.9, "stance leg {i} should be solid, {f} of it coloured");
            let foot = sim.foot_positions()[i];
            assert!(
                near(pixel(&r, foot.x, foot.y), TRIPOD_COLOURS[0], 8),
                "stance foot {i} is a filled disc"
            );
        } else {
            assert!(f > 0.3 && gaps > 0.1, "swing leg {i} should be dashed: {f} coloured, {gaps} gaps");
        }
    }
}

#[test]
fn ground_steps_and_scan_points() {
    let sim = sim_at(0.7);
    let r = draw(&sim);
    let x = sim.body().x;
    // Under and over the surface, away from the legs.
    for dx in [-1.0, 0.5, 1.3] {
        let xg = x + dx;
        let zg = sim.terrain().height(xg);
        assert!(near(pixel(&r, xg + 0.07, zg - 0.25), GROUND, 2), "ground at x = {xg}");
    }
    assert!(near(pixel(&r, x + 1.8, 0.45), SKY, 2));
    // The riser at x = 1.2: between the levels, ground after the edge, sky before it.
    assert!(x + 1.6 < 1.2 + 2.0 && x - 1.5 < 1.2, "the edge is in view");
    assert!(near(pixel(&r, 1.2 + 0.05, 0.1), GROUND, 2));
    assert!(near(pixel(&r, 1.2 - 0.05, 0.1), SKY, 2));
    for d in SCAN_OFFSETS {
        let xs = x + d;
        assert!(near(pixel(&r, xs, sim.terrain().height(xs)), SCAN, 8), "scan point at {xs}");
    }
}

#[test]
fn pushes_and_slips_are_marked() {
    let sim = sim_at(0.7);
    let mut r = Renderer::new(480, 480).unwrap();
    let mut frame = sim.frame();
    let com = Vector2::new(sim.body().x, sim.body().z);
    // A push straight down: the arrow comes from above the COM.
    frame.ext_force = Vector2::new(0.0, -1.0);
    r.draw_frame(&sim, &frame, &Overlay::default());
    assert!(near(pixel(&r, com.x, com.y + 0.35), PUSH, 8), "push arrow above the COM");
    frame.ext_force = Vector2::zeros();
    r.draw_frame(&sim, &frame, &Overlay::default());
    assert!(!near(pixel(&r, com.x, com.y + 0.35), PUSH, 8));
    // A stance foot made to slide: a ring around it.
    let i = (0..NUM_LEGS).find(|&i| sim.contacts()[i].in_stance()).unwrap();
    let foot = sim.foot_positions()[i];
    let ring = |r: &Renderer| {
        (0..16).any(|k| {
            let a = f64::from(k) * std::f64::consts::TAU / 16.0;
            near(pixel(r, foot.x + 0.06 * a.cos(), foot.y + 0.06 * a.sin()), SLIP, 20)
        })
    };
    assert!(!ring(&r));
    frame.state.contact[i] = Contact::Slip { dir: 1 };
    r.draw_frame(&sim, &frame, &Overlay::default());
    assert!(ring(&r), "a slipping foot is ringed");
}

#[test]
fn sizes_are_checked() {
    assert!(Renderer::new(8, 480).is_err());
    assert!(Renderer::new(480, 5000).is_err());
    let e = Renderer::new(0, 0).unwrap_err().to_string();
    assert!(e.contains("[16, 4096]"), "{e}");
    assert!(Renderer::new(16, 4096).is_ok());
}
