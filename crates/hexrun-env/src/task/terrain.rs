//! HexRunTerrain-v0: rough ground and pushes. After `flat_start` of flat ground, step edges
//! every `step_gap` change the ground level by up to ±`max_step_height` (within ±`max_level`),
//! generated ahead of the body as it runs; force impulses of random magnitude and direction push
//! the body every `impulse_interval`. The observation adds a height scan of the ground ahead.

use super::logic::{table_default, TaskLogic};
use crate::error::EnvError;
use crate::rng::SplitMix64;
use crate::setting::{num, pair, Init, Interval, Range, Setting, Value};
use crate::wire::Fields;
use hexrun_core::terrain::TerrainHint;
use hexrun_core::{Impulse, Simulator, Terrain};
use std::f64::consts::TAU;

/// The terrain task's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct TerrainTask {
    /// Largest height change at one step edge (÷ h0).
    pub max_step_height: f64,
    /// Range of the distance between edges (÷ h0).
    pub step_gap: (f64, f64),
    /// Flat ground ahead of the start position (÷ h0).
    pub flat_start: f64,
    /// Largest |ground level| (÷ h0); a step that would leave it goes the other way.
    pub max_level: f64,
    /// Largest impulse force (÷ m g); magnitudes uniform in [0, this), directions uniform; zero
    /// turns the impulses off.
    pub impulse_force: f64,
    /// Duration of an impulse.
    pub impulse_duration: f64,
    /// Range of the time between impulses.
    pub impulse_interval: (f64, f64),
    /// Horizontal offsets ahead of the COM where the observation samples the ground (÷ h0).
    pub terrain_scan: Vec<f64>,
}

/// The generated ground and the pending impulse.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TerrainState {
    /// Step edges so far.
    pub edges: Vec<f64>,
    /// Ground level after each edge.
    pub heights: Vec<f64>,
    /// Position of the next edge to generate.
    pub next_edge: f64,
    /// Ground level after the last edge.
    pub level: f64,
    /// The scheduled push, if any.
    pub impulse: Option<Impulse>,
}

/// Ground is generated this far ahead of the body (÷ h0), in chunks of this length.
const GROUND_AHEAD: f64 = 25.0;
const GROUND_CHUNK: f64 = 25.0;
/// Default scan offsets: 0.2, 0.4, …, 2.0.
const DEFAULT_SCAN: [f64; 10] = [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0];

impl TerrainTask {
    fn extend_ground(
        &self,
        g: &mut TerrainState,
        rng: &mut SplitMix64,
        sim: &mut Simulator,
        to: f64,
    ) -> Result<(), EnvError> {
        while g.next_edge < to {
            let mut dh = rng.range(-self.max_step_height, self.max_step_height);
            if (g.level + dh).abs() > self.max_level {
                dh = -dh;
            }
            g.level += dh;
            g.edges.push(g.next_edge);
            g.heights.push(g.level);
            g.next_edge += rng.range(self.step_gap.0, self.step_gap.1);
        }
        sim.set_terrain(Terrain::Steps { edges: g.edges.clone(), heights: g.heights.clone() })?;
        Ok(())
    }

    /// Replaces the pending impulse by the next one, starting `interval` after `after`.
    fn schedule_impulse(
        &self,
        g: &mut TerrainState,
        rng: &mut SplitMix64,
        sim: &mut Simulator,
        after: f64,
    ) -> Result<(), EnvError> {
        let start = after + rng.range(self.impulse_interval.0, self.impulse_interval.1);
        let magnitude = rng.range(0.0, self.impulse_force);
        let direction = rng.range(0.0, TAU);
        let imp = Impulse { magnitude, direction, start, duration: self.impulse_duration };
        sim.clear_impulses();
        sim.add_impulse(imp)?;
        g.impulse = Some(imp);
        Ok(())
    }
}

impl Default for TerrainTask {
    /// The defaults of [`TerrainTask::SETTINGS`].
    fn default() -> Self {
        table_default()
    }
}

macro_rules! terrain_pair {
    ($name:ident, $default:expr, $range:expr, $doc:literal) => {
        Setting {
            name: stringify!($name),
            default: Init::Pair($default.0, $default.1),
            range: Range::Pair($range, false),
            doc: $doc,
            get: |t| Some(Value::Pair(t.$name.0, t.$name.1)),
            set: |t, v| {
                t.$name = pair(v);
                true
            },
        }
    };
}

impl TaskLogic for TerrainTask {
    type State = TerrainState;
    const NAME: &'static str = "terrain";
    const SETTINGS: &'static [Setting<Self>] = &[
        Setting {
            name: "max_step_height",
            default: Init::Float(0.25),
            range: Range::Number(Interval::closed(0.0, 1.0)),
            doc: "largest level change at an edge (h0); 0.25 is the disturbance of the paper's Fig. 9",
            get: |t| Some(Value::Float(t.max_step_height)),
            set: |t, v| {
                t.max_step_height = num(v);
                true
            },
        },
        terrain_pair!(
            step_gap,
            (1.0, 3.0),
            Interval::closed(0.1, 100.0),
            "range of the distance between edges (h0)"
        ),
        Setting {
            name: "flat_start",
            default: Init::Float(2.0),
            range: Range::Number(Interval::closed(0.0, 100.0)),
            doc: "flat ground ahead of the start (h0)",
            get: |t| Some(Value::Float(t.flat_start)),
            set: |t, v| {
                t.flat_start = num(v);
                true
            },
        },
        Setting {
            name: "max_level",
            default: Init::Float(0.75),
            range: Range::Number(Interval::closed(0.0, 10.0)),
            doc: "largest |ground level| (h0); at least max_step_height",
            get: |t| Some(Value::Float(t.max_level)),
            set: |t, v| {
                t.max_level = num(v);
                true
            },
        },
        Setting {
            name: "impulse_force",
            default: Init::Float(1.0),
            range: Range::Number(Interval::closed(0.0, 10.0)),
            doc: "largest push force (m g); 0: no pushes",
            get: |t| Some(Value::Float(t.impulse_force)),
            set: |t, v| {
                t.impulse_force = num(v);
                true
            },
        },
        Setting {
            name: "impulse_duration",
            default: Init::Float(0.1),
            range: Range::Number(Interval::left_open(0.0, 10.0)),
            doc: "push duration",
            get: |t| Some(Value::Float(t.impulse_duration)),
            set: |t, v| {
                t.impulse_duration = num(v);
                true
            },
        },
        terrain_pair!(
            impulse_interval,
            (2.0, 6.0),
            Interval::closed(0.1, 1e6),
            "range of the time between pushes"
        ),
        Setting {
            name: "terrain_scan",
            default: Init::List(&DEFAULT_SCAN),
            range: Range::List(Interval::closed(-20.0, 20.0), 64),
            doc: "offsets ahead of the COM of the height scan (h0)",
            get: |t| Some(Value::List(t.terrain_scan.clone())),
            set: |t, v| {
                if let Value::List(xs) = v {
                    t.terrain_scan = xs.clone();
                }
                true
            },
        },
    ];

    fn blank() -> Self {
        TerrainTask {
            max_step_height: 0.0,
            step_gap: (0.0, 0.0),
            flat_start: 0.0,
            max_level: 0.0,
            impulse_force: 0.0,
            impulse_duration: 0.0,
            impulse_interval: (0.0, 0.0),
            terrain_scan: Vec::new(),
        }
    }
    fn validate(&self) -> Result<(), EnvError> {
        if self.max_level < self.max_step_height {
            return Err(EnvError::Config(format!(
                "max_level = {} must be >= max_step_height = {}",
                self.max_level, self.max_step_height
            )));
        }
        Ok(())
    }
    fn start_grounds(&self, x0: f64, reach: f64) -> Option<(Vec<Terrain>, String)> {
        let first = x0 + self.flat_start;
        let rise = self.max_step_height.min(self.max_level);
        if first > x0 + reach || rise == 0.0 {
            return None;
        }
        // The highest ground: a rise of max_step_height at every edge, the edges as close as
        // step_gap allows, capped at max_level; the lowest is its mirror image.
        let gap = self.step_gap.0;
        let n = ((x0 + reach - first) / gap).floor().min(64.0) as usize + 1;
        let edges: Vec<f64> = (0..n).map(|k| first + k as f64 * gap).collect();
        let up: Vec<f64> = (1..=n).map(|k| (k as f64 * self.max_step_height).min(self.max_level)).collect();
        let down = up.iter().map(|h| -h).collect();
        let grounds = vec![
            Terrain::Steps { edges: edges.clone(), heights: up },
            Terrain::Steps { edges, heights: down },
        ];
        let why = format!(
            "flat_start = {}, max_step_height = {}, max_level = {} (step_gap low = {gap}) put step edges of up to \
             ±{rise} within the hips' reach ({reach}) of the start, where the start state can begin fallen; \
             allowed: flat_start > {reach}, or a lower max_step_height or max_level",
            self.flat_start, self.max_step_height, self.max_level
        );
        Some((grounds, why))
    }
    fn observations(&self) -> Vec<(String, f64, f64)> {
        // Flat ground (max_level = 0) scans only zeros; a Box needs high > low all the same.
        let m = if self.max_level > 0.0 { 2.0 * self.max_level } else { 1.0 };
        self.terrain_scan.iter().map(|d| (format!("terrain_{d:.2}"), -m, m)).collect()
    }
    fn write_obs(&self, _state: &TerrainState, sim: &Simulator, out: &mut [f64]) {
        let terrain = sim.terrain();
        let x = sim.body().x;
        // One search, then short walks from where the last look-up landed.
        let hint = TerrainHint::default();
        let zg = terrain.height_near(x, &hint);
        for (o, d) in out.iter_mut().zip(&self.terrain_scan) {
            *o = terrain.height_near(x + d, &hint) - zg;
        }
    }
    fn reset(
        &self,
        g: &mut TerrainState,
        rng: &mut SplitMix64,
        sim: &mut Simulator,
        x0: f64,
    ) -> Result<(), EnvError> {
        *g = TerrainState { next_edge: x0 + self.flat_start, ..TerrainState::default() };
        sim.clear_impulses();
        // Always replaces the terrain (also when the flat start reaches beyond the first chunk).
        self.extend_ground(g, rng, sim, x0 + GROUND_AHEAD)?;
        if self.impulse_force > 0.0 {
            self.schedule_impulse(g, rng, sim, 0.0)?;
        }
        Ok(())
    }
    fn before_step(
        &self,
        g: &mut TerrainState,
        rng: &mut SplitMix64,
        sim: &mut Simulator,
    ) -> Result<(), EnvError> {
        let x = sim.body().x;
        if x + GROUND_AHEAD > g.next_edge {
            self.extend_ground(g, rng, sim, x + GROUND_AHEAD + GROUND_CHUNK)?;
        }
        if let Some(imp) = g.impulse {
            if sim.time() >= imp.start + imp.duration {
                self.schedule_impulse(g, rng, sim, imp.start + imp.duration)?;
            }
        }
        Ok(())
    }
    fn check_state(&self, g: &TerrainState) -> Result<(), EnvError> {
        let bad = |what: &str| Err(EnvError::State(format!("saved terrain state: {what}")));
        if g.edges.len() != g.heights.len() {
            return bad("edges and heights differ in length");
        }
        if !g.edges.iter().chain(&g.heights).chain([&g.next_edge, &g.level]).all(|v| v.is_finite()) {
            return bad("not finite");
        }
        if g.edges.windows(2).any(|w| w[0] >= w[1]) || g.edges.last().is_some_and(|&e| e > g.next_edge) {
            return bad("edges not increasing");
        }
        if g.heights.iter().chain([&g.level]).any(|h| h.abs() > self.max_level + 1e-12) {
            return bad("a level beyond max_level");
        }
        if let Some(i) = g.impulse {
            let ok = [i.magnitude, i.direction, i.start, i.duration].iter().all(|v| v.is_finite())
                && (0.0..=self.impulse_force).contains(&i.magnitude)
                && i.duration == self.impulse_duration;
            if !ok {
                return bad("an impulse these settings cannot schedule");
            }
        } else if self.impulse_force > 0.0 {
            return bad("no pending impulse although impulse_force > 0");
        }
        Ok(())
    }
    fn restore(&self, g: &TerrainState, sim: &mut Simulator) -> Result<(), EnvError> {
        sim.set_terrain(Terrain::Steps { edges: g.edges.clone(), heights: g.heights.clone() })?;
        sim.clear_impulses();
        if let Some(imp) = g.impulse {
            sim.add_impulse(imp)?;
        }
        Ok(())
    }
    fn fields(g: &mut TerrainState, f: &mut dyn Fields) {
        f.f64s(&mut g.edges);
        f.f64s(&mut g.heights);
        f.f64(&mut g.next_edge);
        f.f64(&mut g.level);
        let mut some = u8::from(g.impulse.is_some());
        f.u8(&mut some);
        if some != 0 {
            let mut i =
                g.impulse.unwrap_or(Impulse { magnitude: 0.0, direction: 0.0, start: 0.0, duration: 0.0 });
            f.f64(&mut i.magnitude);
            f.f64(&mut i.direction);
            f.f64(&mut i.start);
            f.f64(&mut i.duration);
            g.impulse = Some(i);
        } else {
            g.impulse = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scan_bounds_are_a_valid_box_on_flat_ground_too() {
        for max_level in [0.0, 0.25] {
            let t = TerrainTask { max_level, ..TerrainTask::default() };
            let obs = t.observations();
            assert_eq!(obs.len(), t.terrain_scan.len());
            assert!(obs.iter().all(|(_, lo, hi)| lo < hi), "{max_level}: {obs:?}");
        }
    }
}
