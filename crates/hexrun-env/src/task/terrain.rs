//! HexRunTerrain-v0: rough ground and pushes. After `flat_start` of flat ground, step edges
//! every `step_gap` change the ground level by up to ±`max_step_height` (within ±`max_level`),
//! generated ahead of the body as it runs; force impulses of random magnitude and direction push
//! the body every `impulse_interval`. The observation adds a height scan of the ground ahead.

use super::logic::{table_default, TaskLogic};
use crate::error::EnvError;
use crate::info::StepEnd;
use crate::rng::SplitMix64;
use crate::setting::{num, pair, Init, Interval, Range, Setting, Value};
use crate::wire::Fields;
use hexrun_core::terrain::TerrainHint;
use hexrun_core::{Contact, Event, EventKind, Impulse, Leg, Simulator, Terrain, NUM_LEGS};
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
    /// Where the ground and the pushes are drawn from.
    pub streams: Streams,
    /// What the observation adds after the base components.
    pub observation: TerrainObservation,
}

/// Where the terrain task draws its ground and pushes from (the `streams` setting).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Streams {
    /// The env's one stream, ground and pushes interleaved as the steps ask for them: when a step
    /// ends changes which draw comes first, so the ground depends on the decision mode.
    Shared,
    /// Each its own stream, seeded at reset from the env's stream (two draws): the ground and the
    /// pushes of an episode are the same whatever the decision mode.
    Split,
}

/// What the terrain task's observation adds (the `observation` setting).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TerrainObservation {
    /// The height scan ahead.
    Scan,
    /// The scan, then what a policy needs to react at a touchdown: per leg the height of the
    /// point where its foot last landed and its compression, per tripod the time since it last
    /// landed, and which event ended the step ([`TerrainTask::observations`]).
    Touchdown,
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
    /// The ground's stream ([`Streams::Split`]).
    pub ground_rng: Option<SplitMix64>,
    /// The pushes' stream ([`Streams::Split`]).
    pub push_rng: Option<SplitMix64>,
    /// [`TerrainObservation::Touchdown`]: the z of the point where each leg's foot last landed
    /// (at reset: of its foot, or of the ground under its rest foot).
    pub landed_z: [f64; NUM_LEGS],
    /// The time each tripod last landed (its first foot down while none was; at reset: the
    /// reset's time).
    pub landed_at: [f64; 2],
    /// The legs in stance at the end of the last step (bit i: leg i).
    pub stance: u8,
    /// What ended the last step: 0 its time (or a reset or a fall), 1 an apex, 2 a tripod's
    /// touchdown.
    pub end: u8,
}

/// Ground is generated this far ahead of the body (÷ h0), in chunks of this length.
const GROUND_AHEAD: f64 = 25.0;
const GROUND_CHUNK: f64 = 25.0;
/// Default scan offsets: 0.2, 0.4, …, 2.0.
const DEFAULT_SCAN: [f64; 10] = [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0];
/// Bounds of a leg's compression l0 − l in the observation (h0).
const COMPRESSION_BOUND: f64 = 1.0;
/// Bound of the time since a tripod landed in the observation.
const SINCE_LANDING_BOUND: f64 = 10.0;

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

impl TerrainTask {
    /// [`TerrainTask::extend_ground`] from the ground's own stream if it has one.
    fn extend_ground_from(
        &self,
        g: &mut TerrainState,
        rng: &mut SplitMix64,
        sim: &mut Simulator,
        to: f64,
    ) -> Result<(), EnvError> {
        let mut own = g.ground_rng.take();
        let r = self.extend_ground(g, own.as_mut().unwrap_or(rng), sim, to);
        g.ground_rng = own;
        r
    }

    /// [`TerrainTask::schedule_impulse`] from the pushes' own stream if they have one.
    fn schedule_impulse_from(
        &self,
        g: &mut TerrainState,
        rng: &mut SplitMix64,
        sim: &mut Simulator,
        after: f64,
    ) -> Result<(), EnvError> {
        let mut own = g.push_rng.take();
        let r = self.schedule_impulse(g, own.as_mut().unwrap_or(rng), sim, after);
        g.push_rng = own;
        r
    }

    /// The names of the reaction components ([`TerrainObservation::Touchdown`]).
    fn reaction_names() -> Vec<String> {
        let legs = Leg::ALL.iter().map(|l| l.name());
        let mut n: Vec<String> = legs.clone().map(|l| format!("landed_{l}")).collect();
        n.extend(legs.map(|l| format!("compression_{l}")));
        n.extend(
            ["since_landing_left", "since_landing_right", "ended_at_touchdown", "ended_at_apex"]
                .map(String::from),
        );
        n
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
        Setting {
            name: "streams",
            default: Init::Str("shared"),
            range: Range::Choice(&["shared", "split"]),
            doc: "\"split\": ground and pushes each from its own stream seeded at reset, the same in every \
                  decision mode; \"shared\": both from the env's stream as the steps ask",
            get: |t| Some(Value::Str(if t.streams == Streams::Split { "split" } else { "shared" }.into())),
            set: |t, v| {
                if let Value::Str(s) = v {
                    t.streams = if s == "split" { Streams::Split } else { Streams::Shared };
                }
                true
            },
        },
        Setting {
            name: "observation",
            default: Init::Str("scan"),
            range: Range::Choice(&["scan", "touchdown"]),
            doc:
                "\"touchdown\": the scan, then per leg where it last landed and its compression, per tripod \
                  the time since it landed, and which event ended the step; \"scan\": the scan",
            get: |t| {
                Some(Value::Str(
                    if t.observation == TerrainObservation::Touchdown { "touchdown" } else { "scan" }.into(),
                ))
            },
            set: |t, v| {
                if let Value::Str(s) = v {
                    t.observation = if s == "touchdown" {
                        TerrainObservation::Touchdown
                    } else {
                        TerrainObservation::Scan
                    };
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
            streams: Streams::Shared,
            observation: TerrainObservation::Scan,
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
        let mut obs: Vec<_> = self.terrain_scan.iter().map(|d| (format!("terrain_{d:.2}"), -m, m)).collect();
        if self.observation == TerrainObservation::Touchdown {
            let bounds = [(-m, m); NUM_LEGS]
                .into_iter()
                .chain([(-COMPRESSION_BOUND, COMPRESSION_BOUND); NUM_LEGS])
                .chain([(0.0, SINCE_LANDING_BOUND); 2])
                .chain([(0.0, 1.0); 2]);
            obs.extend(Self::reaction_names().into_iter().zip(bounds).map(|(n, (lo, hi))| (n, lo, hi)));
        }
        obs
    }
    fn write_obs(&self, state: &TerrainState, sim: &Simulator, out: &mut [f64]) {
        let terrain = sim.terrain();
        let x = sim.body().x;
        // One search, then short walks from where the last look-up landed.
        let hint = TerrainHint::default();
        let zg = terrain.height_near(x, &hint);
        let n = self.terrain_scan.len();
        for (o, d) in out[..n].iter_mut().zip(&self.terrain_scan) {
            *o = terrain.height_near(x + d, &hint) - zg;
        }
        if self.observation == TerrainObservation::Touchdown {
            let out = &mut out[n..];
            for (o, z) in out[..NUM_LEGS].iter_mut().zip(&state.landed_z) {
                *o = z - zg;
            }
            for (o, f) in out[NUM_LEGS..2 * NUM_LEGS].iter_mut().zip(sim.leg_forces()) {
                // Zero in swing (leg_forces is zero there).
                *o = -f.dl;
            }
            let t = sim.time();
            out[2 * NUM_LEGS] = t - state.landed_at[0];
            out[2 * NUM_LEGS + 1] = t - state.landed_at[1];
            out[2 * NUM_LEGS + 2] = f64::from(u8::from(state.end == 2));
            out[2 * NUM_LEGS + 3] = f64::from(u8::from(state.end == 1));
        }
    }
    fn after_step(&self, g: &mut TerrainState, sim: &Simulator, events: &[Event], end: Option<StepEnd>) {
        if self.observation != TerrainObservation::Touchdown {
            return;
        }
        let in_stance = |c: &[Contact; NUM_LEGS]| {
            c.iter().enumerate().fold(0u8, |m, (i, c)| if c.in_stance() { m | 1 << i } else { m })
        };
        let Some(end) = end else {
            // A reset: every foot where it is (a swing foot: the ground under it).
            let feet = sim.foot_positions();
            for (i, c) in sim.contacts().iter().enumerate() {
                g.landed_z[i] =
                    if c.in_stance() { sim.state().foot_z[i] } else { sim.terrain().height(feet[i].x) };
            }
            g.landed_at = [sim.time(); 2];
            g.stance = in_stance(&sim.contacts());
            g.end = 0;
            return;
        };
        for e in events {
            let Some(leg) = e.leg else { continue };
            let bit = 1u8 << leg.index();
            match e.kind {
                EventKind::Touchdown => {
                    let tripod = if leg.tripod() == 0 { 0b000_111 } else { 0b111_000 };
                    if g.stance & tripod == 0 {
                        g.landed_at[leg.tripod()] = e.t;
                    }
                    if let Some((_, z)) = e.foot {
                        g.landed_z[leg.index()] = z;
                    }
                    g.stance |= bit;
                }
                EventKind::Liftoff => g.stance &= !bit,
                _ => {}
            }
        }
        g.stance = in_stance(&sim.contacts());
        g.end = match end {
            StepEnd::Apex => 1,
            StepEnd::Touchdown(_) => 2,
            StepEnd::Time | StepEnd::Fall => 0,
        };
    }
    fn reset(
        &self,
        g: &mut TerrainState,
        rng: &mut SplitMix64,
        sim: &mut Simulator,
        x0: f64,
    ) -> Result<(), EnvError> {
        *g = TerrainState { next_edge: x0 + self.flat_start, ..TerrainState::default() };
        if self.streams == Streams::Split {
            g.ground_rng = Some(SplitMix64::new(rng.next_u64()));
            g.push_rng = Some(SplitMix64::new(rng.next_u64()));
        }
        sim.clear_impulses();
        // Always replaces the terrain (also when the flat start reaches beyond the first chunk).
        self.extend_ground_from(g, rng, sim, x0 + GROUND_AHEAD)?;
        if self.impulse_force > 0.0 {
            self.schedule_impulse_from(g, rng, sim, 0.0)?;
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
            self.extend_ground_from(g, rng, sim, x + GROUND_AHEAD + GROUND_CHUNK)?;
        }
        if let Some(imp) = g.impulse {
            if sim.time() >= imp.start + imp.duration {
                self.schedule_impulse_from(g, rng, sim, imp.start + imp.duration)?;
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
        if (self.streams == Streams::Split) != (g.ground_rng.is_some() && g.push_rng.is_some()) {
            return bad("its streams and the streams setting disagree");
        }
        if !g.landed_z.iter().chain(&g.landed_at).all(|v| v.is_finite())
            || g.stance >= 1 << NUM_LEGS
            || g.end > 2
        {
            return bad("landing record out of range");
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
    fn fields(&self, g: &mut TerrainState, f: &mut dyn Fields) {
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
        if self.streams == Streams::Split {
            for r in [&mut g.ground_rng, &mut g.push_rng] {
                let mut v = r.map_or(0, |r| r.state());
                f.u64(&mut v);
                *r = Some(SplitMix64::new(v));
            }
        }
        if self.observation == TerrainObservation::Touchdown {
            for v in g.landed_z.iter_mut().chain(g.landed_at.iter_mut()) {
                f.f64(v);
            }
            f.u8(&mut g.stance);
            f.u8(&mut g.end);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::EnvConfig;
    use crate::env::HexEnv;
    use crate::orbit::paper_params;
    use crate::task::Task;

    #[test]
    fn the_ladder_levels_build_and_every_reset_succeeds() {
        // Steps up to ±h with max_level = max(0.75, 3 h), at the default flat start: within the
        // settings' ranges, and no start can begin fallen.
        for h in [0.25, 0.35, 0.45, 0.55] {
            let t =
                TerrainTask { max_step_height: h, max_level: (3.0 * h).max(0.75), ..TerrainTask::default() };
            let cfg = EnvConfig::new(paper_params(), Task::Terrain(t.clone()));
            for s in crate::settings::all(cfg.task.kind()).filter(|s| s.task_only) {
                s.range.check(s.name, &s.get(&cfg).unwrap()).unwrap();
            }
            cfg.validate().unwrap();
            let mut e = HexEnv::new(EnvConfig::new(paper_params(), Task::Terrain(t))).unwrap();
            for seed in 0..300 {
                e.reset(Some(seed), None).unwrap();
            }
        }
    }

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
