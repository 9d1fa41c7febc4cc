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

impl Terrain {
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
    fn validation() {
        assert!(Terrain::Steps { edges: vec![2.0, 1.0], heights: vec![0.0, 0.0] }.validate().is_err());
        assert!(Terrain::Profile { xs: vec![], zs: vec![] }.validate().is_err());
        assert!(Terrain::step(1.0, 0.25).validate().is_ok());
    }
}
