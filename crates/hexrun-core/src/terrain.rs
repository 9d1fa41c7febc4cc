//! Terrain under the feet: flat ground, piecewise steps, or a general height profile.

use crate::params::{check, ParamError};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Where the last terrain query landed (the index of its piece), so that the next query nearby
/// starts there: the engine asks for heights under the feet, hips and body, all within a leg
/// length of each other, many times per step. A hint changes the cost, never the value.
#[derive(Debug, Default)]
pub struct TerrainHint(AtomicUsize);

impl Clone for TerrainHint {
    fn clone(&self) -> Self {
        TerrainHint(AtomicUsize::new(self.0.load(Ordering::Relaxed)))
    }
}

/// Number of entries of the strictly increasing `xs` at or before x (`partition_point(e <= x)`),
/// found by walking from the hint; a binary search when the hint is far off.
#[inline(always)]
fn count_at_or_before(xs: &[f64], x: f64, hint: &TerrainHint) -> usize {
    let n = xs.len();
    let mut k = hint.0.load(Ordering::Relaxed).min(n);
    if !x.is_nan() {
        for _ in 0..4 {
            if k < n && xs[k] <= x {
                k += 1;
            } else if k > 0 && xs[k - 1] > x {
                k -= 1;
            } else {
                hint.0.store(k, Ordering::Relaxed);
                return k;
            }
        }
    }
    let k = xs.partition_point(|&e| e <= x);
    hint.0.store(k, Ordering::Relaxed);
    k
}

/// The ground height z_g(x). Touchdown uses the terrain height under the foot.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Terrain {
    /// z_g = 0 everywhere (the paper's setting).
    #[default]
    Flat,
    /// Piecewise constant: height 0 before `edges[0]`, then `heights[k]` on
    /// `[edges[k], edges[k+1])`. A step up of 0.25 at x = 5 is `edges = [5], heights = [0.25]`.
    Steps {
        /// Edge positions x_k, strictly increasing.
        edges: Vec<f64>,
        /// Height after each edge.
        heights: Vec<f64>,
    },
    /// Piecewise linear through the points (xs, zs), constant beyond the ends.
    Profile {
        /// Abscissae, strictly increasing.
        xs: Vec<f64>,
        /// Heights at `xs`.
        zs: Vec<f64>,
    },
}

/// What a swing foot does when its rest path meets the vertical face (riser) of a
/// [`Terrain::Steps`] edge: a foot below the higher tread crosses the edge sideways, so its height
/// above the terrain under it jumps from positive to negative without its ever coming down onto a
/// surface. SPEC §5 is silent on it; both readings keep the foot's path continuous and the leg at
/// rest at touchdown (Δl = Δθ = 0). Flat ground and height profiles have no risers: there the two
/// are the same. Chosen in [`crate::SimConfig::riser`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum RiserContact {
    /// The riser is solid: the foot touches down on the face, at the point where its rest path
    /// meets it, and stays pinned there (a stick contact like any other; lift-off when f_z falls
    /// through zero). The default: a massless foot moving along its rest-leg arc reaches the
    /// riser before it could reach the tread, and a step does not let it through. The pin is the
    /// model's ground contact unchanged, which on a vertical face means friction along the face
    /// carries the vertical load and the face may pull the foot; with the slip model on, the foot
    /// slides horizontally, across the face. docs/paper.md (Fig. 9) measures what it demands.
    #[default]
    Face,
    /// The riser does not stop a swing foot: the foot passes through it and stays in swing until
    /// it has come up above the tread and comes down onto it from above (SPEC §5 read
    /// literally: touchdown only from above, as for a foot left below the ground at lift-off).
    /// A model of a foot that clears the edge, which the rest-leg swing does not represent.
    PassThrough,
}

/// Distance in x within which a located touchdown counts as being at an edge, and in height
/// below the higher tread within which it counts as landing on the tread (the corner) rather than
/// on the face. The event is located to ~1e-9 in time, so the foot is within ~1e-8 of the edge.
const RISER_TOL: f64 = 1e-6;

impl Terrain {
    /// Whether a foot at (x, y) that has just reached the terrain is on the vertical face of a
    /// step: an edge within 1e-6 of x with y strictly between the heights on its two sides (and
    /// more than 1e-6 below the higher one: a foot at the corner is on the tread). Only steps have
    /// faces.
    pub fn on_riser(&self, x: f64, y: f64) -> bool {
        let Terrain::Steps { edges, heights } = self else { return false };
        let k = edges.partition_point(|&e| e < x - RISER_TOL);
        match edges.get(k) {
            Some(&e) if e <= x + RISER_TOL => {
                let before = if k == 0 { 0.0 } else { heights[k - 1] };
                let (lo, hi) = (before.min(heights[k]), before.max(heights[k]));
                y > lo && y < hi - RISER_TOL
            }
            _ => false,
        }
    }

    /// One step of height `dh` (negative for a step down) at x = `at`.
    pub fn step(at: f64, dh: f64) -> Self {
        Terrain::Steps { edges: vec![at], heights: vec![dh] }
    }

    /// Height of the ground at x.
    #[inline]
    pub fn height(&self, x: f64) -> f64 {
        self.height_near(x, &TerrainHint::default())
    }

    /// Height of the ground at x, the search for x's piece starting where the last query with
    /// this hint landed: O(1) for a query near the last one, the value of [`Terrain::height`].
    #[inline]
    pub fn height_near(&self, x: f64, hint: &TerrainHint) -> f64 {
        match self {
            Terrain::Flat => 0.0,
            Terrain::Steps { edges, heights } => {
                // Number of edges at or behind x.
                let k = count_at_or_before(edges, x, hint);
                if k == 0 {
                    0.0
                } else {
                    heights[k - 1]
                }
            }
            Terrain::Profile { xs, zs } => {
                let k = count_at_or_before(xs, x, hint);
                if k == 0 {
                    zs[0]
                } else if k == xs.len() {
                    zs[k - 1]
                } else {
                    let w = (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
                    zs[k - 1] + w * (zs[k] - zs[k - 1])
                }
            }
        }
    }

    /// The highest ground on [a, b] (a ≤ b), the search starting from the hint.
    pub fn max_height_near(&self, a: f64, b: f64, hint: &TerrainHint) -> f64 {
        match self {
            Terrain::Flat => 0.0,
            Terrain::Steps { edges, heights } => {
                let mut k = count_at_or_before(edges, a, hint);
                let mut m = if k == 0 { 0.0 } else { heights[k - 1] };
                while k < edges.len() && edges[k] <= b {
                    m = f64::max(m, heights[k]);
                    k += 1;
                }
                m
            }
            Terrain::Profile { xs, zs } => {
                // Piecewise linear: the ends of [a, b] and the vertices inside it.
                let mut m = self.height_near(a, hint).max(self.height_near(b, hint));
                let mut k = count_at_or_before(xs, a, hint);
                while k < xs.len() && xs[k] <= b {
                    m = m.max(zs[k]);
                    k += 1;
                }
                m
            }
        }
    }

    /// Checks lengths, ordering and finiteness.
    pub fn validate(&self) -> Result<(), ParamError> {
        let (xs, zs, name) = match self {
            Terrain::Flat => return Ok(()),
            Terrain::Steps { edges, heights } => (edges, heights, "terrain.edges"),
            Terrain::Profile { xs, zs } => (xs, zs, "terrain.xs"),
        };
        let n = xs.len() as f64;
        let ok_len = xs.len() == zs.len() && (!matches!(self, Terrain::Profile { .. }) || !xs.is_empty());
        check(|| format!("{name} length"), n, ok_len, "as many heights as abscissae (a profile needs one)")?;
        for w in xs.windows(2) {
            check(|| name.to_string(), w[1], w[1] > w[0], "strictly increasing")?;
        }
        for &x in xs.iter() {
            check(|| name.to_string(), x, true, "finite")?;
        }
        for &z in zs.iter() {
            check(|| "terrain height".into(), z, z.abs() <= 100.0, "[-100, 100]")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights() {
        assert_eq!(Terrain::Flat.height(3.0), 0.0);
        let s = Terrain::Steps { edges: vec![1.0, 2.0], heights: vec![0.25, -0.1] };
        assert_eq!(s.height(0.5), 0.0);
        assert_eq!(s.height(1.0), 0.25);
        assert_eq!(s.height(2.5), -0.1);
        let p = Terrain::Profile { xs: vec![0.0, 1.0], zs: vec![0.0, 0.5] };
        assert_eq!(p.height(-1.0), 0.0);
        assert!((p.height(0.5) - 0.25).abs() < 1e-15);
        assert_eq!(p.height(3.0), 0.5);
    }

    #[test]
    fn hinted_heights_equal_searched_ones() {
        let edges: Vec<f64> = (0..200).map(|k| 0.7 * k as f64 + 0.01 * (k % 7) as f64).collect();
        let heights: Vec<f64> = (0..200).map(|k| 0.1 * ((k * 37) % 11) as f64).collect();
        let s = Terrain::Steps { edges: edges.clone(), heights };
        let p = Terrain::Profile { xs: edges.clone(), zs: (0..200).map(|k| (k as f64).sin()).collect() };
        let hint = TerrainHint::default();
        let mut x = -3.0;
        for k in 0..5000 {
            // Small moves, a jump now and then, the edges themselves.
            x += if k % 97 == 0 { 40.0 * ((k as f64).sin()) } else { 0.05 * ((k as f64) * 0.3).cos() };
            for q in [x, edges[k % 200], f64::NAN, 1e9, -1e9] {
                for t in [&s, &p] {
                    let searched = match t {
                        Terrain::Steps { edges, heights } => {
                            let k = edges.partition_point(|&e| e <= q);
                            if k == 0 {
                                0.0
                            } else {
                                heights[k - 1]
                            }
                        }
                        _ => t.height(q),
                    };
                    let hinted = t.height_near(q, &hint);
                    assert!(hinted.to_bits() == searched.to_bits() || (hinted.is_nan() && searched.is_nan()));
                    assert_eq!(hinted.to_bits(), t.height(q).to_bits());
                }
            }
        }
    }

    #[test]
    fn max_height_bounds_every_height_in_the_interval() {
        let s = Terrain::Steps { edges: vec![1.0, 2.0, 2.5], heights: vec![0.25, -0.1, 0.4] };
        let p = Terrain::Profile { xs: vec![0.0, 1.0, 2.0], zs: vec![0.0, 0.5, -0.2] };
        let hint = TerrainHint::default();
        for t in [&s, &p, &Terrain::Flat] {
            for k in 0..400 {
                let a = -1.0 + 0.01 * k as f64;
                let b = a + 0.6;
                let m = t.max_height_near(a, b, &hint);
                let sampled =
                    (0..=600).map(|i| t.height(a + 0.001 * i as f64)).fold(f64::NEG_INFINITY, f64::max);
                // An upper bound, attained up to the sampling (0.001 × slope ≤ 0.7).
                assert!(m >= sampled && m - sampled <= 1e-3, "[{a}, {b}]: {m} vs {sampled}");
            }
        }
    }

    #[test]
    fn risers() {
        let s = Terrain::Steps { edges: vec![1.0, 2.0], heights: vec![0.25, -0.1] };
        // On the face of the step up at x = 1, from either side of the edge, not on the treads.
        assert!(s.on_riser(1.0 + 1e-9, 0.1) && s.on_riser(1.0 - 1e-9, 0.1));
        assert!(!s.on_riser(1.0, 0.0) && !s.on_riser(1.0, 0.25) && !s.on_riser(1.1, 0.1));
        // The step down at x = 2 has its face between −0.1 and 0.25.
        assert!(s.on_riser(2.0, 0.0) && !s.on_riser(2.0, -0.1));
        assert!(!Terrain::Flat.on_riser(0.0, 0.0));
        let p = Terrain::Profile { xs: vec![0.0, 1.0], zs: vec![0.0, 0.5] };
        assert!(!p.on_riser(1.0, 0.25));
    }

    #[test]
    fn validation() {
        assert!(Terrain::Steps { edges: vec![2.0, 1.0], heights: vec![0.0, 0.0] }.validate().is_err());
        assert!(Terrain::Profile { xs: vec![], zs: vec![] }.validate().is_err());
        assert!(Terrain::step(1.0, 0.25).validate().is_ok());
    }
}
