//! Terrain under the feet: flat ground, piecewise steps, or a general height profile.

use crate::params::{check, ParamError};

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
        match self {
            Terrain::Flat => 0.0,
            Terrain::Steps { edges, heights } => {
                // Number of edges at or behind x.
                let k = edges.partition_point(|&e| e <= x);
                if k == 0 {
                    0.0
                } else {
                    heights[k - 1]
                }
            }
            Terrain::Profile { xs, zs } => {
                let k = xs.partition_point(|&e| e <= x);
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
