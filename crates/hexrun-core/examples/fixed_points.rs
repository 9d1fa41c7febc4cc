//! Prints the apex fixed points of SPEC §9 and their Floquet multipliers.
use hexrun_core::analysis::{find_fixed_point, half_stride_energetics, FixedPointOptions};
use hexrun_core::{ModelParams, SimConfig};
use std::f64::consts::PI;

fn main() {
    let h: f64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(0.01);
    let cfg = SimConfig { h, ..Default::default() };
    for d_l in [0.01, 0.0, 0.1] {
        let p = ModelParams::with(0.5, 0.175 * PI, d_l);
        let o = find_fixed_point(&p, &FixedPointOptions { config: cfg, ..Default::default() }).unwrap();
        let a = o.apex.as_spec_tuple();
        println!(
            "d_l={d_l:<5} apex=({:.6}, {:.0}, {:.6}, {:.6}, {:.6}, {:.6}) speed={:.5} newton={} res={:.1e} settle={} |λ|max={:.4}",
            a[0], a[1], a[2], a[3], a[4], a[5], o.mean_speed, o.newton, o.residual, o.settle_half_strides, o.spectral_radius()
        );
        println!("   floquet {:?}", o.floquet);
        if d_l == 0.0 {
            let e = half_stride_energetics(&p, &o, cfg, 1e-3).unwrap();
            println!("   energetics {:?}", e);
        }
    }
}
