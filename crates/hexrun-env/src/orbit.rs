//! The starting state of every episode: the apex of the gait's periodic orbit, found once per
//! parameter set with [`hexrun_core::find_fixed_point`] and cached for the process.

use hexrun_core::analysis::{find_fixed_point, FixedPointOptions};
use hexrun_core::{BodyState, ModelParams, ParamError, SimConfig, SimState, Simulator, Terrain};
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
// with the same parameters and step shares one result. The cache keeps the most recent
// CACHE_SIZE parameter sets (a sweep over many parameters must not grow it without bound).
type CacheEntry = (ModelParams, SimConfig, Start);
static CACHE: Mutex<Vec<CacheEntry>> = Mutex::new(Vec::new());
const CACHE_SIZE: usize = 64;

/// The apex state of the periodic orbit of `params` on flat ground with the settings of
/// `config`. If no orbit is found (the gait falls or does not settle), the state the core starts
/// its search from (z = 1.05, ẋ = 0.9, θ_b = −0.1, φ = 2.5), with `periodic = false`. Errors only
/// on invalid parameters or settings.
pub fn start_state(params: &ModelParams, config: &SimConfig) -> Result<Start, ParamError> {
    let mut sim = Simulator::with_config(*params, Terrain::Flat, *config)?;
    {
        let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(k) = cache.iter().position(|(p, c, _)| p == params && c == config) {
            // Most recently used last.
            let e = cache.remove(k);
            let s = e.2.clone();
            cache.push(e);
            return Ok(s);
        }
    }
    let opts = FixedPointOptions { config: *config, ..FixedPointOptions::default() };
    let start = match find_fixed_point(params, &opts) {
        Ok(orbit) => Start { state: orbit.state, periodic: true },
        Err(_) => {
            sim.reset(BodyState { z: 1.05, th: -0.1, xd: 0.9, ..Default::default() }, 2.5);
            Start { state: sim.snapshot(), periodic: false }
        }
    };
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    if cache.len() >= CACHE_SIZE {
        cache.remove(0);
    }
    cache.push((*params, *config, start.clone()));
    Ok(start)
}

/// Number of parameter sets in the orbit cache (at most 64).
pub fn cache_len() -> usize {
    CACHE.lock().unwrap_or_else(|e| e.into_inner()).len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use hexrun_core::analysis::Apex;

    #[test]
    fn paper_apex() {
        let s = start_state(&paper_params(), &SimConfig::default()).unwrap();
        assert!(s.periodic);
        let a = Apex::of(&s.state);
        let want = Apex { xd: 0.931054, thd: 0.002222, z: 1.051092, th: -0.121116, phase: 2.523704 };
        assert!(a.distance(&want) < 1e-4, "{a:?}");
    }

    #[test]
    fn the_cache_is_bounded() {
        for k in 0..CACHE_SIZE + 6 {
            let p = ModelParams::with(0.5 + 0.001 * k as f64, 0.175 * PI, 0.0);
            start_state(&p, &SimConfig::default()).unwrap();
        }
        assert_eq!(cache_len(), CACHE_SIZE);
        assert!(start_state(&paper_params(), &SimConfig { h: -1.0, ..SimConfig::default() }).is_err());
    }
}
