//! Writes one raw RGB frame of the paper gait on steps (for a look): `frame OUT.rgb [T] [W H]`.

use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::{Impulse, ModelParams, SimConfig, Simulator, Terrain};
use hexrun_render::{Overlay, Renderer};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).cloned().unwrap_or_else(|| "frame.rgb".into());
    let t: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1.3);
    let w: u32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(480);
    let h: u32 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(480);
    let p = ModelParams::with(0.5, 0.175 * std::f64::consts::PI, 0.0);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let terrain = Terrain::Steps { edges: vec![1.0, 2.2], heights: vec![0.15, -0.05] };
    let mut sim = Simulator::with_config(p, terrain, SimConfig::default()).unwrap();
    sim.restore(&o.state);
    sim.add_impulse(Impulse { magnitude: 0.8, direction: 2.5, start: 1.25, duration: 0.1 }).unwrap();
    sim.step(t);
    let mut r = Renderer::new(w, h).unwrap();
    let scan: Vec<f64> = (1..=10).map(|k| 0.2 * k as f64).collect();
    r.draw(&sim, &Overlay { label: "paper gait", scan: &scan });
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    r.write_rgb(&mut rgb);
    std::fs::write(out, rgb).unwrap();
}
