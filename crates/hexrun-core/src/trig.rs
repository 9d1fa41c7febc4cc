//! The trigonometric kernels the engine uses, over lanes (`[f64; 8]`) and for one value.
//!
//! TEMPORARY: glibc per lane, until the vectorisable kernels land in `crate::lanes`.

/// sin and cos of each lane.
#[inline(always)]
pub(crate) fn sin_cos(x: [f64; 8]) -> ([f64; 8], [f64; 8]) {
    let mut s = [0.0; 8];
    let mut c = [0.0; 8];
    for i in 0..8 {
        (s[i], c[i]) = x[i].sin_cos();
    }
    (s, c)
}

/// atan2(y, x) of each lane.
#[inline(always)]
pub(crate) fn atan2(y: [f64; 8], x: [f64; 8]) -> [f64; 8] {
    let mut a = [0.0; 8];
    for i in 0..8 {
        a[i] = y[i].atan2(x[i]);
    }
    a
}

/// sin and cos of one value, bit for bit a lane of [`sin_cos`].
#[inline(always)]
pub(crate) fn sin_cos1(x: f64) -> (f64, f64) {
    x.sin_cos()
}

/// atan2 of one pair, bit for bit a lane of [`atan2`].
#[inline(always)]
pub(crate) fn atan2_1(y: f64, x: f64) -> f64 {
    y.atan2(x)
}
