//! sin/cos and atan2 for the vector field, inlined: the right-hand side needs a sine and cosine
//! of the pitch and an atan2 per stance leg at every stage, and libm's calls were 35 % of a
//! step. Cephes' minimax polynomials (S. Moshier), accurate to a few units in the last place —
//! 1e-15 rad, eight orders below the integrator's error — and pure functions of their
//! arguments, so that a run and its restored copy stay bit-identical. Arguments outside the
//! reduced range the polynomials are made for go to the standard library.

// The coefficients as Cephes prints them (more digits than an f64 holds; the compiler rounds).
#![allow(clippy::excessive_precision)]

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

const SIN: [f64; 6] = [
    1.589_623_015_765_465_680_60E-10,
    -2.505_074_776_285_780_728_66E-8,
    2.755_731_362_138_572_452_13E-6,
    -1.984_126_982_958_953_859_96E-4,
    8.333_333_333_322_118_588_78E-3,
    -1.666_666_666_666_663_072_95E-1,
];
const COS: [f64; 6] = [
    -1.135_853_652_138_768_173_00E-11,
    2.087_570_084_197_473_167_78E-9,
    -2.755_731_417_929_673_881_12E-7,
    2.480_158_728_885_170_453_48E-5,
    -1.388_888_888_887_305_641_16E-3,
    4.166_666_666_666_659_292_18E-2,
];
// π/4 split in three parts for an exact reduction.
const DP1: f64 = 7.853_981_256_484_985_351_56E-1;
const DP2: f64 = 3.774_894_707_930_798_176_68E-8;
const DP3: f64 = 2.695_151_429_079_059_526_45E-15;

#[inline(always)]
fn poly(x: f64, c: &[f64; 6]) -> f64 {
    ((((c[0] * x + c[1]) * x + c[2]) * x + c[3]) * x + c[4]) * x + c[5]
}

/// (sin x, cos x).
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    let a = x.abs();
    if a >= 1e5 || a.is_nan() {
        return x.sin_cos();
    }
    // Octant: j = ⌊a / (π/4)⌋ rounded up to even; z = a − j π/4 in [−π/4, π/4].
    let mut j = (a * (4.0 / PI)) as u64;
    j += j & 1;
    let y = j as f64;
    let z = ((a - y * DP1) - y * DP2) - y * DP3;
    let zz = z * z;
    let s = z + z * zz * poly(zz, &SIN);
    let c = 1.0 - 0.5 * zz + zz * zz * poly(zz, &COS);
    let (sa, ca) = match (j >> 1) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    };
    (if x < 0.0 { -sa } else { sa }, ca)
}

const ATAN_P: [f64; 5] = [
    -8.750_608_600_031_904_122_785E-1,
    -1.615_753_718_733_365_076_637E1,
    -7.500_855_792_314_704_667_340E1,
    -1.228_866_684_490_136_173_410E2,
    -6.485_021_904_942_025_371_773E1,
];
const ATAN_Q: [f64; 5] = [
    2.485_846_490_142_306_297_962E1,
    1.650_270_098_316_988_542_046E2,
    4.328_810_604_912_902_668_951E2,
    4.853_903_996_359_136_964_868E2,
    1.945_506_571_482_613_964_425E2,
];
/// tan(3π/8).
const T3P8: f64 = 2.414_213_562_373_095_048_80;
/// The part of π/2 that f64 misses.
const MOREBITS: f64 = 6.123_233_995_736_765_886_130E-17;

/// atan x for finite x.
#[inline(always)]
fn atan(x: f64) -> f64 {
    let a = x.abs();
    let (base, r, extra) = if a > T3P8 {
        (FRAC_PI_2, -1.0 / a, MOREBITS)
    } else if a <= 0.66 {
        (0.0, a, 0.0)
    } else {
        (FRAC_PI_4, (a - 1.0) / (a + 1.0), 0.5 * MOREBITS)
    };
    let z = r * r;
    let p = (((ATAN_P[0] * z + ATAN_P[1]) * z + ATAN_P[2]) * z + ATAN_P[3]) * z + ATAN_P[4];
    let q = ((((z + ATAN_Q[0]) * z + ATAN_Q[1]) * z + ATAN_Q[2]) * z + ATAN_Q[3]) * z + ATAN_Q[4];
    let t = base + (r * (z * p / q) + r + extra);
    if x < 0.0 {
        -t
    } else {
        t
    }
}

/// atan2(y, x): the angle of (x, y) in (−π, π].
#[inline(always)]
pub(crate) fn atan2(y: f64, x: f64) -> f64 {
    if !(x != 0.0 && y != 0.0 && x.is_finite() && y.is_finite()) || (y / x).abs() > 1e300 {
        return y.atan2(x);
    }
    let t = atan(y / x);
    if x > 0.0 {
        t
    } else if y > 0.0 {
        t + PI
    } else {
        t - PI
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Error in units of f64 epsilon, relative to max(1, |want|).
    fn err(got: f64, want: f64) -> f64 {
        (got - want).abs() / (f64::EPSILON * want.abs().max(1.0))
    }

    #[test]
    fn sin_cos_matches_libm_to_a_few_ulp() {
        let mut worst: f64 = 0.0;
        let mut x = -40.0;
        while x < 40.0 {
            let (s, c) = sin_cos(x);
            worst = worst.max(err(s, x.sin())).max(err(c, x.cos()));
            x += 0.000_713_1;
        }
        for x in [0.0, -0.0, 1e-300, FRAC_PI_4, FRAC_PI_2, PI, 1e4 + 0.3, -99_999.9] {
            let (s, c) = sin_cos(x);
            worst = worst.max(err(s, x.sin())).max(err(c, x.cos()));
        }
        assert!(worst <= 4.0, "{worst} ulp");
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::INFINITY).1.is_nan());
        assert_eq!(sin_cos(1e10), 1e10f64.sin_cos());
    }

    #[test]
    fn atan2_matches_libm_to_a_few_ulp() {
        let mut worst: f64 = 0.0;
        for i in 0..20_000 {
            let a = i as f64 * 0.000_314_3 - PI;
            for r in [1e-8, 0.3, 1.0, 7.0, 1e9] {
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max(err(atan2(y, x), y.atan2(x)));
            }
        }
        for (y, x) in [(1.0, 1e-310), (-1e-310, -1.0), (0.0, -1.0), (-0.0, -1.0), (1.0, 0.0), (f64::NAN, 1.0)]
        {
            let (g, w) = (atan2(y, x), y.atan2(x));
            assert!(g == w || (g.is_nan() && w.is_nan()), "atan2({y}, {x}) = {g}, want {w}");
        }
        assert!(worst <= 4.0, "{worst} ulp");
    }
}
