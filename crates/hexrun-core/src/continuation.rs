//! Orbit sweeps with one start per point (continuation along a parameter path: each point starts
//! from its neighbour's apex) and a single orbit with its energetics: the compositions the
//! research API asks for, beside [`crate::sweep::orbits`].

use crate::analysis::{
    find_fixed_point_with, half_stride_energetics, FixedPointOptions, HalfStrideEnergetics, PeriodicOrbit,
};
use crate::params::ModelParams;
use crate::pool::{self, never, Cancel};
use crate::sweep::{orbit_point, OrbitPoint};
use rayon::prelude::*;

/// Sample interval of the half-stride energetics (as [`crate::sweep::orbits`]).
pub const ENERGETICS_DT: f64 = 1e-3;

/// The periodic orbit of `params` and its half-stride energetics.
pub fn orbit_with_energetics(
    params: &ModelParams,
    opts: &FixedPointOptions,
    cancel: Cancel<'_>,
) -> Result<(PeriodicOrbit, HalfStrideEnergetics), String> {
    let orbit = find_fixed_point_with(params, opts, cancel).map_err(|e| e.to_string())?;
    let en = half_stride_energetics(params, &orbit, opts.config, ENERGETICS_DT).map_err(|e| e.to_string())?;
    Ok((orbit, en))
}

/// Like [`crate::sweep::orbits`], with options (a start apex) per point; in parallel, results
/// in input order.
pub fn orbits_each(jobs: &[(ModelParams, FixedPointOptions)]) -> Vec<OrbitPoint> {
    orbits_each_with(jobs, &never)
}

/// [`orbits_each`] on this process's pool, asking `cancel` between half strides (as
/// [`crate::sweep::orbits_with`]).
pub fn orbits_each_with(jobs: &[(ModelParams, FixedPointOptions)], cancel: Cancel<'_>) -> Vec<OrbitPoint> {
    pool::run(None, cancel, || jobs.par_iter().map(|(p, o)| orbit_point(p, o, cancel)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::orbits;
    use std::f64::consts::PI;

    #[test]
    fn per_point_options_equal_the_sweep() {
        let ps: Vec<ModelParams> =
            [0.5, 0.6].iter().map(|&f| ModelParams::with(f, 0.175 * PI, 0.0)).collect();
        let opts = FixedPointOptions::default();
        let a = orbits(&ps, &opts);
        let jobs: Vec<_> = ps.iter().map(|p| (*p, opts.clone())).collect();
        let b = orbits_each(&jobs);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.orbit.as_ref().unwrap().apex, y.orbit.as_ref().unwrap().apex);
        }
        let (o, e) = orbit_with_energetics(&ps[0], &opts, &never).unwrap();
        assert_eq!(o.apex, a[0].orbit.as_ref().unwrap().apex);
        assert_eq!(Some(e), a[0].energetics);
    }
}
