//! Lane-wise, branch-free `f64` math kernels (sin/cos, atan2) that LLVM auto-vectorises.
//!
//! A lane array (`[f64; N]`, the engine's six legs plus spare lanes in [`Lanes`]) is processed by
//! straight-line code per lane: comparisons become masks that blend already computed values
//! (bit-mask blends, never branches), so a caller compiled with `#[target_feature(enable = "avx2,fma")]` (or
//! `"avx512f,..."`) gets ymm/zmm code and the baseline x86_64 target gets SSE2 xmm code.
//!
//! Only IEEE basic operations (`+ − × ÷`, `sqrt`, comparisons, blends, bit casts) are used, and
//! Rust never contracts `a * b + c` into an FMA, so the results are bit-identical on every ISA
//! (the tests check SSE2 against AVX2 and AVX-512 clones). The algorithms and coefficients are
//! fdlibm's (Sun Microsystems, 1993; as kept in FreeBSD's msun): `e_rem_pio2.c` (Cody–Waite
//! reduction by π/2 in three parts), `k_sin.c`, `k_cos.c`, `s_atan.c` and `e_atan2.c`; atan2
//! also carries the rounding error of y/x (Dekker's exact product). Errors against the C library
//! are at most one ulp in the tests (which print the measured maxima).

// The coefficients are fdlibm's decimal literals digit for digit (21 significant digits, each the
// exact value of the intended double), so that they can be checked against its sources.
#![allow(clippy::excessive_precision)]

use std::f64::consts::{FRAC_2_PI, FRAC_PI_2, FRAC_PI_4, PI};

/// The number of lanes the engine uses: six legs and two spare lanes (the body pitch and the
/// phase can ride in them).
pub const LANES: usize = 8;

/// One value per lane: the engine's lane array.
pub type Lanes = [f64; LANES];

/// The largest |x| that [`sin_cos`] reduces itself: 2^19·π/2 ≈ 8.2e5, fdlibm's "medium" range
/// (the quadrant count n then has at most 20 bits, so n times the 33-bit first part of π/2 is
/// exact). Lanes beyond it, ±inf and NaN are computed by `f64::sin_cos` instead.
pub const SIN_COS_RANGE: f64 = 524_288.0 * FRAC_PI_2;

/// 1.5·2^52: adding it to |v| < 2^51 rounds v to the nearest integer (ties to even) and leaves
/// that integer in the low bits of the sum's mantissa.
const ROUND: f64 = 6_755_399_441_055_744.0;

// e_rem_pio2.c: 2/π and π/2 in three 33-bit parts plus a tail (pio2_k + pio2_kt = the rest of
// π/2 after the first k − 1 parts).
const INV_PIO2: f64 = FRAC_2_PI; // 6.36619772367581382433e-01, 0x3FE45F30_6DC9C883
const PIO2_1: f64 = 1.570_796_326_734_125_614_17; // 0x3FF921FB_54400000
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11; // 0x3DD0B461_1A600000
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21; // 0x3BA3198A_2E000000
const PIO2_3T: f64 = 8.478_427_660_368_899_569_97e-32; // 0x397B839A_252049C1

// k_sin.c: sin(x) ≈ x + S1·x³ + … + S6·x¹³ on |x| ≤ π/4.
const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

// k_cos.c (the branch-free FreeBSD form): cos(x) ≈ 1 − x²/2 + C1·x⁴ + … + C6·x¹⁴ on |x| ≤ π/4.
const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

// s_atan.c: atan of the break points 0.5, 1, 1.5, ∞ (high and low parts) and the odd
// polynomial atan(x) ≈ x − x·(aT0·x² + aT1·x⁴ + … + aT10·x²²) on |x| ≤ 7/16.
const ATAN_HI: [f64; 4] = [
    4.636_476_090_008_060_935_15e-1,
    FRAC_PI_4, // 7.85398163397448278999e-01
    9.827_937_232_473_290_540_82e-1,
    FRAC_PI_2, // 1.57079632679489655800e+00
];
const ATAN_LO: [f64; 4] = [
    2.269_877_745_296_168_709_24e-17,
    3.061_616_997_868_383_017_93e-17,
    1.390_331_103_123_099_845_16e-17,
    6.123_233_995_736_766_035_87e-17,
];
const AT: [f64; 11] = [
    3.333_333_333_333_293_180_27e-1,
    -1.999_999_999_987_648_324_76e-1,
    1.428_571_427_250_346_637_11e-1,
    -1.111_111_040_546_235_578_80e-1,
    9.090_887_133_436_506_561_96e-2,
    -7.691_876_205_044_829_994_95e-2,
    6.661_073_137_387_531_206_69e-2,
    -5.833_570_133_790_573_486_45e-2,
    4.976_877_994_615_932_360_17e-2,
    -3.653_157_274_421_691_552_70e-2,
    1.628_582_011_536_578_236_23e-2,
];

// e_atan2.c: the low part of π (π − PI as a double).
const PI_LO: f64 = 1.224_646_799_147_353_177_2e-16;

/// Above this |y/x| the quotient's 1/|y/x| is below a quarter ulp of π/2, so atan2 is ±π/2 (the
/// double nearest π/2) for either sign of x; fdlibm's e_atan2.c does the same for an exponent
/// gap above 60 (here the bound is tight enough to stay exact for x < 0 too).
const ATAN2_BIG: f64 = 2.01e16;

const SIGN: u64 = 1 << 63;

/// a + b as a double and its exact rounding error (Knuth's TwoSum: no condition on magnitudes).
#[inline(always)]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// sin and cos of one lane for |x| ≤ SIN_COS_RANGE (other lanes give garbage, never a trap).
#[inline(always)]
fn sin_cos_lane(x: f64) -> (f64, f64) {
    // n = nearest integer to x·2/π, and n mod 4 from the sum's mantissa.
    let t = x * INV_PIO2 + ROUND;
    let n = t - ROUND;
    let q = t.to_bits();
    // x − n·π/2 as a double-double (y0, y1): the first product and difference are exact
    // (n < 2^20, Sterbenz), the two others carry their rounding errors along.
    let r0 = x - n * PIO2_1;
    let (r1, e1) = two_sum(r0, -(n * PIO2_2));
    let (r2, e2) = two_sum(r1, -(n * PIO2_3));
    let w = n * PIO2_3T - (e1 + e2);
    let y0 = r2 - w;
    let y1 = (r2 - y0) - w;
    // k_sin.c / k_cos.c on |y0 + y1| ≤ π/4 (+ a rounding).
    let z = y0 * y0;
    let zz = z * z;
    let v = z * y0;
    let rs = S2 + z * (S3 + z * S4) + z * zz * (S5 + z * S6);
    let s = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * S1);
    let rc = z * (C1 + z * (C2 + z * C3)) + zz * zz * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let wc = 1.0 - hz;
    let c = wc + (((1.0 - wc) - hz) + (z * rc - y0 * y1));
    // Quadrant: odd n swaps sin and cos; the sign flips follow n mod 4.
    let odd = q & 1 != 0;
    let (sv, cv) = (if odd { c } else { s }, if odd { s } else { c });
    let sin = f64::from_bits(sv.to_bits() ^ ((q & 2) << 62));
    let cos = f64::from_bits(cv.to_bits() ^ ((q.wrapping_add(1) & 2) << 62));
    (sin, cos)
}

/// Lane-wise sine and cosine, `(sin x, cos x)`, within about one ulp of `f64::sin_cos`.
///
/// Lanes with |x| ≤ [`SIN_COS_RANGE`] (≈ 8.2e5) are computed branch-free (fdlibm's Cody–Waite
/// reduction by π/2 and its sin/cos kernels). If any lane is beyond it, ±inf or NaN, those lanes
/// alone are recomputed by `f64::sin_cos` in a cold path, so every input gives a finite result
/// or std's NaN and a lane's result never depends on the other lanes.
#[inline(always)]
pub fn sin_cos<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    let mut s = [0.0; N];
    let mut c = [0.0; N];
    let mut outside = false;
    for k in 0..N {
        (s[k], c[k]) = sin_cos_lane(x[k]);
        // Inside is `|x| <= range`, false for NaN.
        let inside = x[k].abs() <= SIN_COS_RANGE;
        outside |= !inside;
    }
    if outside {
        sin_cos_outside(&x, &mut s, &mut c);
    }
    (s, c)
}

/// The rare path of [`sin_cos`]: std's values for the lanes beyond its range.
#[cold]
#[inline(never)]
fn sin_cos_outside<const N: usize>(x: &[f64; N], s: &mut [f64; N], c: &mut [f64; N]) {
    for k in 0..N {
        let inside = x[k].abs() <= SIN_COS_RANGE;
        if !inside {
            (s[k], c[k]) = x[k].sin_cos();
        }
    }
}

/// `a` where `m`, else `b`, for four values at once.
#[inline(always)]
fn blend4(m: bool, a: (f64, f64, f64, f64), b: (f64, f64, f64, f64)) -> (f64, f64, f64, f64) {
    (blend(m, a.0, b.0), blend(m, a.1, b.1), blend(m, a.2, b.2), blend(m, a.3, b.3))
}

/// `a` where `m`, else `b`, for two values at once.
#[inline(always)]
fn blend2(m: bool, a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (blend(m, a.0, b.0), blend(m, a.1, b.1))
}

/// `a` where `m`, else `b`, without a branch: a blend instruction in the lane loops (a masked
/// move on AVX-512), a conditional move in scalar code.
#[inline(always)]
fn blend(m: bool, a: f64, b: f64) -> f64 {
    std::hint::select_unpredictable(m, a, b)
}

/// (hi, lo) of π − (hi + lo) for a break point's atan, as a double-double (const TwoSum).
const fn pi_minus(hi: f64, lo: f64) -> (f64, f64) {
    let s = PI - hi;
    let bb = s - PI;
    let err = (PI - (s - bb)) + (-hi - bb);
    (s, err + (PI_LO - lo))
}

/// π − atan of the break points (0.5, 1, 1.5, ∞), high and low parts: the x < 0 half-plane.
const PI_MINUS: [(f64, f64); 4] = [
    pi_minus(ATAN_HI[0], ATAN_LO[0]),
    pi_minus(ATAN_HI[1], ATAN_LO[1]),
    pi_minus(ATAN_HI[2], ATAN_LO[2]),
    pi_minus(ATAN_HI[3], ATAN_LO[3]),
];

/// Veltkamp's split of a (|a| < 2^995) into a 26-bit high part and the rest.
#[inline(always)]
fn split(a: f64) -> (f64, f64) {
    let c = 134_217_729.0 * a; // 2^27 + 1
    let hi = c - (c - a);
    (hi, a - hi)
}

/// atan2 of one lane (every input; e_atan2.c's special cases as blends).
///
/// Where fdlibm takes atan of the rounded |y/x| and then π − that for x < 0, this adds the
/// quotient's rounding error to first order and folds π into the break point's (hi, lo), so that
/// neither rounding reaches the result: that cuts the share of results off the C library's
/// (correctly rounded) atan2 from 17.8 % to 4.2 % (leg vectors) for one more division.
#[inline(always)]
fn atan2_lane<const CORRECT: bool>(y: f64, x: f64) -> f64 {
    let (ay, ax) = (y.abs(), x.abs());
    let q = ay / ax;
    // x's sign bit, as fdlibm's quadrant m: −0 counts as negative.
    let x_neg = x.to_bits() & SIGN != 0;

    // The rounding error of q to first order, corr ≈ (|y|/|x| − q)/(1 + q²), from the exact
    // residual |y| − q·|x| (Dekker's product, no FMA) on copies scaled by a power of two that
    // brings |x| to [1, 4): nothing over- or underflows for 2^-30 ≤ q ≤ 2^30, and outside that
    // range the correction is below the result's rounding anyway (it is then set to 0).
    let mut corr = 0.0;
    if CORRECT {
        let e = ((ax.to_bits() >> 52) & 0x7ff).clamp(1, 2045);
        let scale = f64::from_bits((2046 - e) << 52);
        let (bx, by) = (ax * scale, ay * scale);
        let ((qh, ql), (xh, xl)) = (split(q), split(bx));
        let ph = q * bx;
        let pl = ((qh * xh - ph) + qh * xl + ql * xh) + ql * xl;
        let rho = (by - ph) - pl;
        let c = rho / (bx + q * by);
        corr = blend((9.313_225_746_154_785e-10..=1_073_741_824.0).contains(&q), c, 0.0);
        // 2^∓30
    }

    // s_atan.c on q: the break points 7/16, 11/16, 19/16, 39/16 pick q itself or the reduced
    // argument around 0.5, 1, 1.5 or ∞ with atan of that point in (hi, lo), or π minus it for
    // x < 0. Sequential blends, not an if-chain, so that every lane runs the same code.
    let point = |i: usize| blend2(x_neg, PI_MINUS[i], (ATAN_HI[i], ATAN_LO[i]));
    let (mut num, mut den, mut hi, mut lo) = (q, 1.0, blend(x_neg, PI, 0.0), blend(x_neg, PI_LO, 0.0));
    let m = q >= 0.4375;
    (num, den, hi, lo) = blend4(m, (2.0 * q - 1.0, 2.0 + q, point(0).0, point(0).1), (num, den, hi, lo));
    let m = q >= 0.6875;
    (num, den, hi, lo) = blend4(m, (q - 1.0, q + 1.0, point(1).0, point(1).1), (num, den, hi, lo));
    let m = q >= 1.1875;
    (num, den, hi, lo) = blend4(m, (q - 1.5, 1.0 + 1.5 * q, point(2).0, point(2).1), (num, den, hi, lo));
    let m = q >= 2.4375;
    (num, den, hi, lo) = blend4(m, (-1.0, q, point(3).0, point(3).1), (num, den, hi, lo));
    // For x < 0 the angle is (hi + lo) − atan(r) − corr = (hi + lo) + atan(−r) − corr.
    let r = num / den;
    let (r, corr) = (blend(x_neg, -r, r), blend(x_neg, -corr, corr));
    let z = r * r;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    // With hi = lo = corr = 0 this is s_atan.c's r − r·(s1 + s2) exactly (rounding is symmetric).
    let mut a = hi - ((r * (s1 + s2) - (lo + corr)) - r);

    // |y/x| huge, y = ±inf with x finite, or x = ±0 with y ≠ 0: π/2.
    a = blend(q > ATAN2_BIG, FRAC_PI_2, a);
    // Both infinite: π/4 or 3π/4 (the quotient was NaN).
    let both_inf = (ay == f64::INFINITY) & (ax == f64::INFINITY);
    a = blend(both_inf, blend(x_neg, 3.0 * FRAC_PI_4, FRAC_PI_4), a);
    // y = ±0 (also with x = ±0): 0 or π.
    a = blend(ay == 0.0, blend(x_neg, PI, 0.0), a);
    // a ≥ +0 here; the result takes y's sign.
    let out = f64::from_bits(a.to_bits() | (y.to_bits() & SIGN));
    blend(x.is_nan() | y.is_nan(), x + y, out)
}

/// Lane-wise `atan2(y, x)` (the angle of the point (x, y) in (−π, π]), within about one ulp of
/// `f64::atan2` over the whole IEEE domain, branch-free; ±0, ±inf and NaN give std's values.
#[inline(always)]
pub fn atan2<const N: usize>(y: [f64; N], x: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for k in 0..N {
        out[k] = atan2_lane::<true>(y[k], x[k]);
    }
    out
}

/// Lane-wise `atan2(y, x)` as [`atan2`] but without the first-order correction of y/x's
/// rounding: one division and ~30 flops fewer (about 30 % faster), still within one ulp of
/// `f64::atan2` in the tests, with 11–17 % of results off std's bits instead of 4–5 %.
#[inline(always)]
pub fn atan2_fast<const N: usize>(y: [f64; N], x: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for k in 0..N {
        out[k] = atan2_lane::<false>(y[k], x[k]);
    }
    out
}

/// Lane-wise square root (IEEE, correctly rounded on every ISA).
#[inline(always)]
pub fn sqrt<const N: usize>(x: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for k in 0..N {
        out[k] = x[k].sqrt();
    }
    out
}

/// Lane-wise blend: `a[k]` where `mask[k]`, else `b[k]` (both already computed; a bit-mask
/// blend, never a branch).
#[inline(always)]
pub fn select<const N: usize>(mask: [bool; N], a: [f64; N], b: [f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for k in 0..N {
        out[k] = blend(mask[k], a[k], b[k]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// splitmix64: a deterministic stream of 64-bit words.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [lo, hi).
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
        }
        /// Random sign, mantissa and binary exponent in [e_lo, e_hi].
        fn log_uniform(&mut self, e_lo: i32, e_hi: i32) -> f64 {
            let b = self.next();
            let e = e_lo + (b % (e_hi - e_lo + 1) as u64) as i32;
            let m = 1.0 + ((b >> 12) as f64 / (1u64 << 52) as f64);
            let v = m * 2f64.powi(e);
            if b & SIGN != 0 {
                -v
            } else {
                v
            }
        }
    }

    /// Distance in ulps (steps between adjacent doubles, ±0 one apart); NaN against NaN is 0.
    fn ulps(a: f64, b: f64) -> u64 {
        if a.is_nan() && b.is_nan() {
            return 0;
        }
        if a.is_nan() || b.is_nan() {
            return u64::MAX;
        }
        let key = |v: f64| {
            let i = v.to_bits() as i64;
            if i < 0 {
                -(i & i64::MAX) - 1
            } else {
                i
            }
        };
        key(a).abs_diff(key(b))
    }

    const CALLS: usize = 1 << 17; // 8 lanes each: ~1.05e6 arguments per range

    /// The largest share of results that may differ from std's bits in a range (measured at most
    /// 3.3 % for sin_cos and 5.0 % for atan2; fdlibm's atan2, without the quotient's correction,
    /// is at 17.8 %).
    const DIFFER_SIN_COS: f64 = 0.05;
    const DIFFER_ATAN2: f64 = 0.075;
    const DIFFER_FAST: f64 = 0.25;

    /// The error of a kernel against std over a range: the largest (in ulps) and the share of
    /// results that are not std's bits (fdlibm and the C library round differently now and then).
    struct Error {
        max: u64,
        differ: f64,
    }

    /// sin and cos against std over `CALLS` calls of `draw`.
    fn sin_cos_error(name: &str, mut draw: impl FnMut() -> f64) -> Error {
        let (mut max, mut differ, mut worst) = ([0; 2], 0, 0.0);
        for _ in 0..CALLS {
            let x: Lanes = std::array::from_fn(|_| draw());
            let (s, c) = sin_cos(x);
            for k in 0..LANES {
                let (s0, c0) = x[k].sin_cos();
                let d = [ulps(s[k], s0), ulps(c[k], c0)];
                if d[0].max(d[1]) > max[0].max(max[1]) {
                    worst = x[k];
                }
                differ += (d[0] != 0) as usize + (d[1] != 0) as usize;
                max = [max[0].max(d[0]), max[1].max(d[1])];
            }
        }
        let differ = differ as f64 / (2 * CALLS * LANES) as f64;
        println!(
            "sin_cos {name}: max {} ulp (sin), {} ulp (cos), worst at x = {worst:e}; {:.3} % not std's bits",
            max[0],
            max[1],
            100.0 * differ
        );
        Error { max: max[0].max(max[1]), differ }
    }

    #[test]
    fn sin_cos_within_two_ulp() {
        let mut r = Rng(1);
        let half_pi = FRAC_PI_2;
        let tau = std::f64::consts::TAU;
        let worst = [
            sin_cos_error("|x| < pi/2 (body pitch)", || r.uniform(-half_pi, half_pi)),
            sin_cos_error("[-1, 2 pi + 1] (phase, th0 + th_b)", || r.uniform(-1.0, tau + 1.0)),
            sin_cos_error("|x| < 100", || r.uniform(-100.0, 100.0)),
            sin_cos_error("|x| < range", || r.uniform(-SIN_COS_RANGE, SIN_COS_RANGE)),
            sin_cos_error("2^-40 <= |x| < 2^20 (log-uniform)", || r.log_uniform(-40, 19)),
            sin_cos_error("all exponents (std fallback above range)", || r.log_uniform(-1074, 1023)),
            // x near multiples of π/2 (the reduction's hard case): n·π/2 ± a few ulps.
            sin_cos_error("near n pi/2, |n| < 2^19", || {
                let n = (r.next() % (1 << 19)) as f64 - (1 << 18) as f64;
                let base = n * half_pi;
                let steps = (r.next() % 64) as i64 - 32;
                f64::from_bits((base.to_bits() as i64 + steps) as u64)
            }),
        ];
        for e in worst {
            assert!(
                e.max <= 2 && e.differ < DIFFER_SIN_COS,
                "sin_cos: {} ulp, {} not std's bits",
                e.max,
                e.differ
            );
        }
    }

    /// atan2 against std over `CALLS` calls of `draw`.
    fn atan2_error(
        kernel: (&str, fn(Lanes, Lanes) -> Lanes),
        name: &str,
        mut draw: impl FnMut() -> (f64, f64),
    ) -> Error {
        let (kernel, f) = kernel;
        let (mut max, mut differ, mut worst) = (0, 0, (0.0, 0.0));
        for _ in 0..CALLS {
            let p: [(f64, f64); LANES] = std::array::from_fn(|_| draw());
            let out = f(p.map(|v| v.0), p.map(|v| v.1));
            for k in 0..LANES {
                let d = ulps(out[k], p[k].0.atan2(p[k].1));
                differ += (d != 0) as usize;
                if d > max {
                    (max, worst) = (d, p[k]);
                }
            }
        }
        let differ = differ as f64 / (CALLS * LANES) as f64;
        println!(
            "{kernel} {name}: max {max} ulp, worst at (y, x) = ({:e}, {:e}); {:.3} % not std's bits",
            worst.0,
            worst.1,
            100.0 * differ
        );
        Error { max, differ }
    }

    /// `kernel` against std over the engine's ranges and wider ones.
    fn atan2_check(kernel: &str, f: fn(Lanes, Lanes) -> Lanes, bound: f64) {
        let f = (kernel, f);
        let mut r = Rng(2);
        let worst = [
            atan2_error(f, "|y|, |x| < 1.5 (leg vectors)", || (r.uniform(-1.5, 1.5), r.uniform(-1.5, 1.5))),
            atan2_error(f, "|y| < 1.5, 0 < x < 1.5 (stance legs)", || {
                (r.uniform(-1.5, 1.5), r.uniform(0.0, 1.5))
            }),
            atan2_error(f, "exponents -60..60", || (r.log_uniform(-60, 60), r.log_uniform(-60, 60))),
            atan2_error(f, "all exponents", || (r.log_uniform(-1074, 1023), r.log_uniform(-1074, 1023))),
            atan2_error(f, "|y/x| near 2^54 (the pi/2 switch)", || {
                let x = r.log_uniform(-20, 20);
                (x.abs() * r.uniform(1e16, 5e16) * if r.next() & 1 == 0 { 1.0 } else { -1.0 }, x)
            }),
        ];
        for e in worst {
            assert!(e.max <= 2 && e.differ < bound, "{kernel}: {} ulp, {} not std's bits", e.max, e.differ);
        }
    }

    #[test]
    fn atan2_within_two_ulp() {
        atan2_check("atan2", atan2, DIFFER_ATAN2);
    }

    #[test]
    fn atan2_fast_within_two_ulp() {
        atan2_check("atan2_fast", atan2_fast, DIFFER_FAST);
    }

    /// Values whose results std defines exactly.
    fn specials() -> Vec<f64> {
        let mut v = vec![
            0.0,
            f64::MIN_POSITIVE,
            5e-324,
            1e-300,
            1e-8,
            0.5,
            1.0,
            1.5,
            2.0,
            FRAC_PI_4,
            FRAC_PI_2,
            PI,
            2.4375,
            0.4375,
            0.6875,
            1.1875,
            SIN_COS_RANGE,
            SIN_COS_RANGE * (1.0 + f64::EPSILON),
            1e6,
            1e22,
            f64::MAX,
            f64::INFINITY,
            f64::NAN,
        ];
        v.extend(v.clone().iter().map(|x| -x));
        v
    }

    #[test]
    fn special_values_match_std() {
        let sp = specials();
        for &x in &sp {
            let (s, c) = sin_cos([x; 4]);
            let (s0, c0) = x.sin_cos();
            assert!(ulps(s[0], s0) <= 1 && ulps(c[0], c0) <= 1, "sin_cos({x:e}) = ({}, {})", s[0], c[0]);
            // Signed zeros and NaN exactly.
            assert_eq!(s[0].is_nan(), s0.is_nan(), "sin({x:e})");
            if s0 == 0.0 {
                assert_eq!(s[0].to_bits(), s0.to_bits(), "sin({x:e}) sign");
            }
            for &y in &sp {
                let (a, af) = (atan2([y; 8], [x; 8])[3], atan2_fast([y; 4], [x; 4])[1]);
                let a0 = y.atan2(x);
                assert!(ulps(af, a0) <= 1, "atan2_fast({y:e}, {x:e}) = {af:e}, std {a0:e}");
                assert_eq!(a.is_nan(), a0.is_nan(), "atan2({y:e}, {x:e}) = {a}, std {a0}");
                if !a0.is_nan() {
                    assert!(ulps(a, a0) <= 1, "atan2({y:e}, {x:e}) = {a:e}, std {a0:e}");
                }
                let exact = a0 == 0.0 || a0.abs() == PI || a0.abs() == FRAC_PI_2;
                if exact || x.is_infinite() || y.is_infinite() {
                    assert_eq!(a.to_bits(), a0.to_bits(), "atan2({y:e}, {x:e}) = {a:e}, std {a0:e}");
                    assert_eq!(af.to_bits(), a0.to_bits(), "atan2_fast({y:e}, {x:e}) = {af:e}, std {a0:e}");
                }
            }
        }
    }

    #[test]
    fn out_of_range_lanes_leave_the_others_alone() {
        let x: Lanes = [0.3, f64::NAN, 1e300, -2.0, f64::NEG_INFINITY, 7.0, 1e7, 0.0];
        let (s, c) = sin_cos(x);
        for k in [0, 3, 5, 7] {
            let (s1, c1) = sin_cos([x[k]; LANES]);
            assert_eq!((s[k].to_bits(), c[k].to_bits()), (s1[0].to_bits(), c1[0].to_bits()));
        }
        for k in [1, 2, 4, 6] {
            let (s0, c0) = x[k].sin_cos();
            assert_eq!((s[k].to_bits(), c[k].to_bits()), (s0.to_bits(), c0.to_bits()), "lane {k}");
        }
    }

    #[test]
    fn helpers() {
        let x = [4.0, 2.0, 0.25, -1.0];
        let r = sqrt(x);
        assert_eq!(&r[..3], &[2.0, 2f64.sqrt(), 0.5]);
        assert!(r[3].is_nan());
        assert_eq!(select([true, false, true, false], [1.0; 4], x), [1.0, 2.0, 1.0, -1.0]);
    }

    /// The kernels compiled for an ISA: the inputs' sin, cos and atan2 bits.
    type Clone = unsafe fn(&[Lanes], &[Lanes]) -> Vec<u64>;

    #[inline(always)]
    fn all_bits(x: &[Lanes], y: &[Lanes]) -> Vec<u64> {
        let mut out = Vec::with_capacity(x.len() * 4 * LANES);
        for (a, b) in x.iter().zip(y) {
            let (s, c) = sin_cos(*a);
            let (t, f) = (atan2(*a, *b), atan2_fast(*a, *b));
            out.extend(s.iter().chain(&c).chain(&t).chain(&f).map(|v| v.to_bits()));
        }
        out
    }

    fn baseline(x: &[Lanes], y: &[Lanes]) -> Vec<u64> {
        all_bits(x, y)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn avx2(x: &[Lanes], y: &[Lanes]) -> Vec<u64> {
        all_bits(x, y)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
    unsafe fn avx512(x: &[Lanes], y: &[Lanes]) -> Vec<u64> {
        all_bits(x, y)
    }

    #[test]
    fn bit_identical_on_every_isa() {
        let mut r = Rng(3);
        let sp = specials();
        let mut x: Vec<Lanes> = (0..20_000)
            .map(|i| {
                std::array::from_fn(|k| match (i + k) % 4 {
                    0 => r.uniform(-4.0, 8.0),
                    1 => r.log_uniform(-30, 19),
                    2 => r.log_uniform(-1074, 1023),
                    _ => sp[(r.next() % sp.len() as u64) as usize],
                })
            })
            .collect();
        x.extend((0..sp.len()).map(|i| std::array::from_fn(|k| sp[(i + k) % sp.len()])));
        let y: Vec<Lanes> = x.iter().rev().copied().collect();
        let reference = baseline(&x, &y);
        let mut clones: Vec<(&str, Clone)> = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
                clones.push(("avx2", avx2));
            }
            if is_x86_feature_detected!("avx512f")
                && is_x86_feature_detected!("avx512dq")
                && is_x86_feature_detected!("avx512vl")
            {
                clones.push(("avx512", avx512));
            }
        }
        for (name, f) in clones {
            // SAFETY: the clone's target features were detected just above.
            let bits = unsafe { f(&x, &y) };
            let diff = bits.iter().zip(&reference).filter(|(a, b)| a != b).count();
            println!("{name}: {} results, {diff} differ from the baseline build", bits.len());
            assert_eq!(diff, 0, "{name} differs from the baseline build");
        }
    }
}
