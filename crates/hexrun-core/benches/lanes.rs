//! The lane kernels (`hexrun_core::lanes`) against std: ns per 8-lane call of `sin_cos`,
//! `atan2` and `atan2_fast`, compiled for the baseline target and, where the CPU has them, as AVX2 and AVX-512
//! clones (the runtime dispatch the engine uses), beside 8 scalar calls of `f64::sin_cos` and
//! `f64::atan2`. Arguments in the engine's ranges (angles in [−1, 2π + 1], leg vectors with
//! components in [−1.5, 1.5]). Prints figures; asserts nothing. The rows take turns within each
//! of 31 repeats; the median is the figure, the minimum is beside it (on a loaded machine the
//! minimum is nearer a quiet machine's figure).
//!
//! Run: `cargo bench -p hexrun-core --bench lanes`
use hexrun_core::lanes::{atan2, atan2_fast, sin_cos, Lanes, LANES};
use std::hint::black_box;
use std::time::Instant;

/// Argument sets per pass (fits in L1 with the outputs).
const SETS: usize = 256;
/// Passes over the sets per repeat.
const PASSES: usize = 100;
/// Repeats of every row, in turn.
const REPEATS: usize = 31;

/// One way of computing the kernels over all sets: returns a checksum so nothing is elided.
type Kernel = unsafe fn(&[Lanes], &[Lanes]) -> f64;

#[inline(always)]
fn lanes_sin_cos(x: &[Lanes], _: &[Lanes]) -> f64 {
    let mut acc = 0.0;
    for a in x {
        let (s, c) = sin_cos(black_box(*a));
        acc += s[0] + c[LANES - 1];
        black_box((s, c));
    }
    acc
}

#[inline(always)]
fn lanes_atan2(y: &[Lanes], x: &[Lanes]) -> f64 {
    let mut acc = 0.0;
    for (a, b) in y.iter().zip(x) {
        let t = atan2(black_box(*a), black_box(*b));
        acc += t[0];
        black_box(t);
    }
    acc
}

#[inline(always)]
fn lanes_atan2_fast(y: &[Lanes], x: &[Lanes]) -> f64 {
    let mut acc = 0.0;
    for (a, b) in y.iter().zip(x) {
        let t = atan2_fast(black_box(*a), black_box(*b));
        acc += t[0];
        black_box(t);
    }
    acc
}

fn std_sin_cos(x: &[Lanes], _: &[Lanes]) -> f64 {
    let mut acc = 0.0;
    for a in x {
        let a = black_box(*a);
        let mut s = [0.0; LANES];
        let mut c = [0.0; LANES];
        for k in 0..LANES {
            (s[k], c[k]) = a[k].sin_cos();
        }
        acc += s[0] + c[LANES - 1];
        black_box((s, c));
    }
    acc
}

fn std_atan2(y: &[Lanes], x: &[Lanes]) -> f64 {
    let mut acc = 0.0;
    for (a, b) in y.iter().zip(x) {
        let (a, b) = (black_box(*a), black_box(*b));
        let t: Lanes = std::array::from_fn(|k| a[k].atan2(b[k]));
        acc += t[0];
        black_box(t);
    }
    acc
}

fn baseline_sin_cos(x: &[Lanes], y: &[Lanes]) -> f64 {
    lanes_sin_cos(x, y)
}
fn baseline_atan2(y: &[Lanes], x: &[Lanes]) -> f64 {
    lanes_atan2(y, x)
}
fn baseline_atan2_fast(y: &[Lanes], x: &[Lanes]) -> f64 {
    lanes_atan2_fast(y, x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn avx2_sin_cos(x: &[Lanes], y: &[Lanes]) -> f64 {
    lanes_sin_cos(x, y)
}
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn avx2_atan2(y: &[Lanes], x: &[Lanes]) -> f64 {
    lanes_atan2(y, x)
}
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn avx2_atan2_fast(y: &[Lanes], x: &[Lanes]) -> f64 {
    lanes_atan2_fast(y, x)
}
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn avx512_sin_cos(x: &[Lanes], y: &[Lanes]) -> f64 {
    lanes_sin_cos(x, y)
}
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn avx512_atan2(y: &[Lanes], x: &[Lanes]) -> f64 {
    lanes_atan2(y, x)
}
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
unsafe fn avx512_atan2_fast(y: &[Lanes], x: &[Lanes]) -> f64 {
    lanes_atan2_fast(y, x)
}

/// ns per 8-lane call of one pass of `f` over the sets.
fn time(f: Kernel, a: &[Lanes], b: &[Lanes]) -> f64 {
    let start = Instant::now();
    let mut acc = 0.0;
    for _ in 0..PASSES {
        // SAFETY: `main` only passes clones whose target features it detected.
        acc += unsafe { f(black_box(a), black_box(b)) };
    }
    black_box(acc);
    start.elapsed().as_secs_f64() * 1e9 / (PASSES * a.len()) as f64
}

/// "median (min)" of a row's repeats.
fn figure(mut ns: Vec<f64>) -> String {
    ns.sort_by(f64::total_cmp);
    format!("{:.1} ({:.1})", ns[ns.len() / 2], ns[0])
}

fn main() {
    // Deterministic arguments (a linear congruential stream).
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut uniform = |lo: f64, hi: f64| {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
    };
    let angles: Vec<Lanes> =
        (0..SETS).map(|_| std::array::from_fn(|_| uniform(-1.0, std::f64::consts::TAU + 1.0))).collect();
    let ys: Vec<Lanes> = (0..SETS).map(|_| std::array::from_fn(|_| uniform(-1.5, 1.5))).collect();
    let xs: Vec<Lanes> = (0..SETS).map(|_| std::array::from_fn(|_| uniform(-1.5, 1.5))).collect();

    // Per row: sin_cos, atan2, atan2_fast (std has one atan2: it stands in both columns).
    let mut rows: Vec<(&str, [Kernel; 3])> = vec![
        ("std, 8 scalar calls", [std_sin_cos, std_atan2, std_atan2]),
        ("lanes, baseline", [baseline_sin_cos, baseline_atan2, baseline_atan2_fast]),
    ];
    #[cfg(target_arch = "x86_64")]
    {
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            rows.push(("lanes, AVX2 clone", [avx2_sin_cos, avx2_atan2, avx2_atan2_fast]));
        }
        if is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512dq")
            && is_x86_feature_detected!("avx512vl")
        {
            rows.push(("lanes, AVX-512 clone", [avx512_sin_cos, avx512_atan2, avx512_atan2_fast]));
        }
    }
    let mut ns = vec![[Vec::new(), Vec::new(), Vec::new()]; rows.len()];
    for _ in 0..REPEATS {
        for (row, (_, kernels)) in ns.iter_mut().zip(&rows) {
            row[0].push(time(kernels[0], &angles, &angles));
            row[1].push(time(kernels[1], &ys, &xs));
            row[2].push(time(kernels[2], &ys, &xs));
        }
    }
    println!("ns per call of 8 lanes, median (min) of {REPEATS} repeats, wall clock");
    println!("  {:<24} {:>16} {:>16} {:>16}", "", "sin_cos", "atan2", "atan2_fast");
    for ((name, _), [sc, at, af]) in rows.iter().zip(ns) {
        println!("  {name:<24} {:>16} {:>16} {:>16}", figure(sc), figure(at), figure(af));
    }
}
