//! Prints the apex fixed points of SPEC §9 and their Floquet multipliers.
//!
//! `cargo run --release -p hexrun-core --example fixed_points -- [h] [--rounded]`: h is the RK4
//! step (default: `SimConfig`'s, 0.025); `--rounded` uses Table II as printed (4-digit radians and
//! l0, `ModelParams::table_ii_rounded`) instead of SPEC §3's exact parameters.
use hexrun_core::analysis::{find_fixed_point, half_stride_energetics, FixedPointOptions};
use hexrun_core::{ModelParams, SimConfig};
use std::f64::consts::PI;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let rounded = args.iter().any(|a| a == "--rounded");
    let h = args.iter().find_map(|a| a.parse::<f64>().ok()).unwrap_or(SimConfig::default().h);
    let base = if rounded { ModelParams::table_ii_rounded() } else { ModelParams::default() };
    let cfg = SimConfig { h, ..Default::default() };
    println!("h = {h}, parameters: {}", if rounded { "Table II as printed" } else { "SPEC §3 (exact)" });
    for d_l in [0.01, 0.0, 0.1] {
        let p = base.at(0.5, 0.175 * PI, d_l);
        let o = find_fixed_point(&p, &FixedPointOptions { config: cfg, ..Default::default() }).unwrap();
        let a = o.apex.as_spec_tuple();
        println!(
            "d_l={d_l:<5} apex=({:.9}, {:.0}, {:.9}, {:.9}, {:.9}, {:.9}) speed={:.5} newton={} res={:.1e} \
             settle={} |λ|max={:.4}",
            a[0],
            a[1],
            a[2],
            a[3],
            a[4],
            a[5],
            o.mean_speed,
            o.newton,
            o.residual,
            o.settle_half_strides,
            o.spectral_radius()
        );
        println!("   floquet {:?}", o.floquet);
        if d_l == 0.0 {
            let e = half_stride_energetics(&p, &o, cfg, 1e-3).unwrap();
            println!(
                "   body energy fluctuation {:.4} %, positive motor work {:.4} % of max body energy",
                100.0 * e.body_energy_fluctuation,
                100.0 * e.positive_work_ratio
            );
            println!("   energetics {e:?}");
        }
    }
}
