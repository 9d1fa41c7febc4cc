//! Prints the apex fixed points of SPEC §9 and their Floquet multipliers.
//!
//! `cargo run --release -p hexrun-core --example fixed_points -- [h] [--rounded | --rounded-l0 |
//! --rounded-radians]`: h is the RK4 step (default: `SimConfig`'s, 0.025). `--rounded` uses
//! Table II as printed (4-digit radians and l0, `ModelParams::table_ii_rounded`) instead of SPEC
//! §3's exact parameters; `--rounded-l0` only its printed l0 (exact radians), `--rounded-radians`
//! only its radians (l0 = 1 / sin θ0 of the rounded θ0).
use hexrun_core::analysis::{find_fixed_point, half_stride_energetics, FixedPointOptions};
use hexrun_core::{ModelParams, SimConfig};
use std::f64::consts::PI;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let h = args.iter().find_map(|a| a.parse::<f64>().ok()).unwrap_or(SimConfig::default().h);
    let (exact, printed) = (ModelParams::default(), ModelParams::table_ii_rounded());
    let mut base = exact;
    let mut name = "SPEC §3 (exact)";
    for a in &args {
        match a.as_str() {
            "--rounded" => (base, name) = (printed, "Table II as printed"),
            "--rounded-l0" => {
                for (l, r) in base.legs.iter_mut().zip(&printed.legs) {
                    l.l0_override = r.l0_override;
                }
                name = "SPEC §3 with Table II's printed l0";
            }
            "--rounded-radians" => {
                base = printed;
                for l in &mut base.legs {
                    l.l0_override = None;
                }
                name = "Table II's printed radians, l0 = 1 / sin θ0";
            }
            _ => {}
        }
    }
    let cfg = SimConfig { h, ..Default::default() };
    println!("h = {h}, parameters: {name}");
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
