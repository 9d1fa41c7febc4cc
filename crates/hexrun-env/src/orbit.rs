//! The starting state of every episode: the apex of the gait's periodic orbit, found once per
//! parameter set with [`hexrun_core::find_fixed_point`] and cached for the process.

use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::{BodyState, ModelParams, SimConfig, SimState, Simulator, Terrain};
use std::f64::consts::PI;
use std::sync::Mutex;

/// The paper's gait (Fig. 8, SLIP-like): ω/2π = 0.5, φ0 = 0.175π, d_l = 0, Table II otherwise.
pub fn paper_params() -> ModelParams {
    ModelParams::with(0.5, 0.175 * PI, 0.0)
}

/// A start state and whether it is the orbit's apex (false: the fallback of [`start_state`]).
#[derive(Clone, Debug)]
pub struct Start {
    /// The full engine state at the start (x = 0, t = 0).
    pub state: SimState,
    /// True if `state` is the apex of a periodic orbit of these parameters.
    pub periodic: bool,
}

// Orbits are found with Newton's method on the apex map (tens of milliseconds each); every env
// with the same parameters and step shares one result.
type CacheEntry = (ModelParams, f64, Start);
static CACHE: Mutex<Vec<CacheEntry>> = Mutex::new(Vec::new());

/// The apex state of the periodic orbit of `params` on flat ground at the integration step of
/// `config`. If no orbit is found (the gait falls or does not settle), the state the core starts
/// its search from (z = 1.05, ẋ = 0.9, θ_b = −0.1, φ = 2.5), with `periodic = false`.
pub fn start_state(params: &ModelParams, config: &SimConfig) -> Start {
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, _, s)) = cache.iter().find(|(p, h, _)| p == params && *h == config.h) {
        return s.clone();
    }
    let opts = FixedPointOptions { config: *config, ..FixedPointOptions::default() };
    let start = match find_fixed_point(params, &opts) {
        Ok(orbit) => Start { state: orbit.state, periodic: true },
        Err(_) => {
            let mut sim = Simulator::with_config(*params, Terrain::Flat, *config)
                .expect("start_state needs validated parameters");
            sim.reset(BodyState { z: 1.05, th: -0.1, xd: 0.9, ..Default::default() }, 2.5);
            Start { state: sim.snapshot(), periodic: false }
        }
    };
    cache.push((*params, config.h, start.clone()));
    start
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexrun_core::analysis::Apex;

    #[test]
    fn paper_apex() {
        let s = start_state(&paper_params(), &SimConfig::default());
        assert!(s.periodic);
        let a = Apex::of(&s.state);
        let want = Apex { xd: 0.931054, thd: 0.002222, z: 1.051092, th: -0.121116, phase: 2.523704 };
        assert!(a.distance(&want) < 1e-4, "{a:?}");
    }
}
