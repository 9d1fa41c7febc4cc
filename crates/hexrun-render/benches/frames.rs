//! Frames per second of the rasterizer at 480×480 on one thread: the paper gait on steps with
//! pushes, 600 recorded frames (20 time units at 30 per unit), drawn and converted to RGB.
//! Prints the median of 7 passes (and the range); the machine's load shows in the spread.
//!
//!     cargo bench -p hexrun-render --bench frames

use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::{Impulse, ModelParams, SimConfig, Simulator, Terrain};
use hexrun_render::{Overlay, Renderer};
use std::time::Instant;

fn main() {
    let (w, h) = (480, 480);
    let p = ModelParams::with(0.5, 0.175 * std::f64::consts::PI, 0.0);
    let o = find_fixed_point(&p, &FixedPointOptions::default()).unwrap();
    let edges: Vec<f64> = (0..20).map(|k| 1.0 + 1.7 * k as f64).collect();
    let heights: Vec<f64> = (0..20).map(|k| if k % 2 == 0 { 0.1 } else { 0.0 }).collect();
    let mut sim = Simulator::with_config(p, Terrain::Steps { edges, heights }, SimConfig::default()).unwrap();
    sim.restore(&o.state);
    for k in 0..5 {
        let imp = Impulse { magnitude: 0.5, direction: 2.0, start: 1.0 + 4.0 * k as f64, duration: 0.1 };
        sim.add_impulse(imp).unwrap();
    }
    sim.record_frames(Some(1.0 / 30.0)).unwrap();
    sim.step(20.0);
    let frames = sim.take_frames();
    let scan: Vec<f64> = (1..=10).map(|k| 0.2 * k as f64).collect();
    let overlay = Overlay { label: "paper gait", scan: &scan };
    let mut r = Renderer::new(w, h).unwrap();
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    let mut rates = Vec::new();
    let mut checksum = 0u64;
    for _ in 0..7 {
        let t0 = Instant::now();
        for f in &frames {
            r.draw_frame(&sim, f, &overlay);
            r.write_rgb(&mut rgb);
            checksum = checksum.wrapping_add(u64::from(rgb[rgb.len() / 2]));
        }
        rates.push(frames.len() as f64 / t0.elapsed().as_secs_f64());
    }
    rates.sort_by(f64::total_cmp);
    // The RGBA → RGB conversion alone.
    let t0 = Instant::now();
    for _ in 0..frames.len() {
        r.write_rgb(&mut rgb);
        checksum = checksum.wrapping_add(u64::from(rgb[rgb.len() / 3]));
    }
    let convert = t0.elapsed().as_secs_f64() / frames.len() as f64;
    println!(
        "hexrun-render {w}x{h}: {:.0} frames/s (median of 7 passes of {} frames; range {:.0}..{:.0}; one thread; of which RGBA → RGB {:.0} µs) [{checksum}]",
        rates[3],
        frames.len(),
        rates[0],
        rates[6],
        convert * 1e6
    );
}
