//! Recording a run for analysis and plots: the state, leg forces, actuator powers, contacts and
//! energy every `dt`, and the apex states of half strides. The loop of the research API's
//! `Simulator.run`; its size is checked before it starts and a caller's `interrupted` hook runs
//! between bounded engine calls, so no call is unbounded. Samples come from the steps' dense
//! output: the sampling interval does not change the integration.

use crate::model::{idx, Contact};
use crate::sim::{Event, Failure, Simulator};

/// The most samples one recording may hold (about 430 bytes each: 0.43 GB).
pub const MAX_SAMPLES: usize = 1_000_000;
/// Time allowed per half stride when recording half strides, in periods 1/f of the pattern in
/// force (an apex comes every half period on a gait; a transient can skip one).
pub const HALF_STRIDE_TIME: f64 = 2.5;

/// Why a recording stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// Reached `t_end`.
    TimeEnd,
    /// Recorded the asked number of half strides.
    HalfStrides,
    /// The body fell.
    Fell,
    /// No apex came within [`HALF_STRIDE_TIME`] periods per asked half stride.
    NoApex,
}

impl Stop {
    /// Short machine-readable name.
    pub fn name(self) -> &'static str {
        match self {
            Stop::TimeEnd => "t_end",
            Stop::HalfStrides => "half_strides",
            Stop::Fell => "fell",
            Stop::NoApex => "no_apex",
        }
    }
}

/// A recording, one row per sample (row-major flat arrays).
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// Time (n).
    pub t: Vec<f64>,
    /// Body state x, z, θ_b, ẋ, ż, θ̇_b (n × 6).
    pub body: Vec<f64>,
    /// Phase φ (n).
    pub phase: Vec<f64>,
    /// Ground reaction force per leg, (f_x, f_z) (n × 6 × 2).
    pub force: Vec<f64>,
    /// Radial leg force (n × 6).
    pub f_r: Vec<f64>,
    /// Hip torque (n × 6).
    pub tau: Vec<f64>,
    /// Leg actuator power (n × 6).
    pub p_leg: Vec<f64>,
    /// Hip actuator power (n × 6).
    pub p_hip: Vec<f64>,
    /// Contact mode per leg (n × 6).
    pub contacts: Vec<Contact>,
    /// Positive actuator work since the reset (n).
    pub positive_work: Vec<f64>,
    /// Body mechanical energy (n).
    pub body_energy: Vec<f64>,
    /// Whether the sample is an apex (n).
    pub is_apex: Vec<bool>,
    /// Engine events in time order.
    pub events: Vec<Event>,
    /// The failure if the body fell.
    pub failure: Option<Failure>,
    /// Why the recording stopped (None if interrupted).
    pub stop: Option<Stop>,
}

impl Recording {
    fn sample(&mut self, sim: &Simulator, apex: bool) {
        let y = &sim.state().y;
        self.t.push(sim.time());
        self.body.extend([y[idx::X], y[idx::Z], y[idx::TH], y[idx::XD], y[idx::ZD], y[idx::THD]]);
        // A state inside a run (a dense-output sample) may carry φ unwrapped.
        self.phase.push(y[idx::PHI].rem_euclid(std::f64::consts::TAU));
        for (lf, c) in sim.leg_forces().iter().zip(sim.contacts()) {
            self.force.extend([lf.f.x, lf.f.y]);
            self.f_r.push(lf.f_r);
            self.tau.push(lf.tau);
            self.p_leg.push(lf.p_leg);
            self.p_hip.push(lf.p_hip);
            self.contacts.push(c);
        }
        let e = sim.energy();
        self.positive_work.push(e.positive_work);
        self.body_energy.push(e.body);
        self.is_apex.push(apex);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// What to record: every `dt` until `t_end` (absolute time) and/or `half_strides` apexes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordSpec {
    /// Sampling interval (> 0).
    pub dt: f64,
    /// Absolute end time.
    pub t_end: Option<f64>,
    /// Number of apex-to-apex half strides.
    pub half_strides: Option<usize>,
}

/// A request that cannot be recorded (too many samples, or nothing asked).
#[derive(Clone, Debug, PartialEq)]
pub struct RecordError(pub String);

impl std::fmt::Display for RecordError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RecordError {}

impl RecordSpec {
    /// The simulated time the recording may take from `t0` with the pattern frequency `f`.
    pub fn time_limit(&self, t0: f64, frequency: f64) -> f64 {
        let by_strides =
            self.half_strides.map_or(f64::INFINITY, |n| t0 + n as f64 * HALF_STRIDE_TIME / frequency);
        self.t_end.unwrap_or(f64::INFINITY).min(by_strides)
    }

    /// Checks the request up front: dt > 0 and finite, something to stop at, and at most
    /// [`MAX_SAMPLES`] samples.
    pub fn check(&self, t0: f64, frequency: f64) -> Result<(), RecordError> {
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return Err(RecordError(format!("dt = {}: allowed (0, inf)", self.dt)));
        }
        match (self.t_end, self.half_strides) {
            (None, None) => return Err(RecordError("give t_end or half_strides".into())),
            (Some(t), _) if !t.is_finite() => {
                return Err(RecordError(format!("t_end = {t}: must be finite")))
            }
            (_, Some(0)) => return Err(RecordError("half_strides = 0: allowed >= 1".into())),
            _ => {}
        }
        let span = (self.time_limit(t0, frequency) - t0).max(0.0);
        let samples = span / self.dt + 1.0 + self.half_strides.unwrap_or(0) as f64;
        if samples > MAX_SAMPLES as f64 {
            return Err(RecordError(format!(
                "the run asks for {samples:.3e} samples (time {span:.4e} / dt {}); at most {MAX_SAMPLES:e} per \
                 run: raise dt or shorten the run",
                self.dt
            )));
        }
        Ok(())
    }
}

/// Most RK4 grid steps per engine call of a recording (the `interrupted` hook runs between
/// calls); fewer when `dt` is short, so one call holds at most about this many samples.
pub const STEPS_PER_CALL: u64 = 4096;

/// Records a run of `sim` (see [`RecordSpec`]); `interrupted` is asked between bounded engine
/// calls and ends the recording early (with `stop = None`) when it returns true.
///
/// Sampling does not change the dynamics: the run integrates on the RK4 grid of `h` as one
/// [`Simulator::step`] call to the end would (with half strides, as [`Simulator::run_to_apex`]
/// calls from apex to apex), and the samples every `dt` come from the steps' dense output, as
/// the renderer's frames do; the last sample (the end, a fall) and the apexes are the engine's
/// own states. Frame recording the caller had on is restarted at the end.
pub fn record(
    sim: &mut Simulator,
    spec: RecordSpec,
    interrupted: &mut dyn FnMut() -> bool,
) -> Result<Recording, RecordError> {
    let t0 = sim.time();
    spec.check(t0, sim.params().frequency)?;
    let frames_before = sim.frame_interval();
    // The read-outs (leg forces, energy) of a sampled state come from a copy set to it.
    let mut probe = sim.clone();
    let set = |sim: &mut Simulator, every: Option<f64>| {
        sim.record_frames(every).map_err(|e| RecordError(e.to_string()))
    };
    set(&mut probe, None)?;
    set(sim, Some(spec.dt))?;
    sim.take_frames(); // the grid's first frame: the current state, sampled next
    let mut rec = Recording::default();
    rec.sample(sim, false);
    let mut apexes = 0;
    let t_stop = spec.time_limit(t0, sim.params().frequency);
    let steps_per_call = ((STEPS_PER_CALL as f64 * spec.dt / sim.config().h) as u64).clamp(1, STEPS_PER_CALL);
    loop {
        if sim.failure().is_some() {
            rec.stop = Some(Stop::Fell);
            break;
        }
        if spec.half_strides.is_some_and(|n| apexes >= n) {
            rec.stop = Some(Stop::HalfStrides);
            break;
        }
        if sim.time() >= t_stop {
            rec.stop =
                Some(if spec.t_end.is_some_and(|t| t <= t_stop) { Stop::TimeEnd } else { Stop::NoApex });
            break;
        }
        if interrupted() {
            sim.wrap_phase();
            break;
        }
        let apex = sim.advance_steps(t_stop, steps_per_call, spec.half_strides.is_some());
        rec.events.extend_from_slice(sim.events());
        for f in sim.take_frames() {
            // A frame at the end is the state there, sampled below as the engine has it.
            if f.state.t < t_stop {
                probe.restore(&f.state);
                rec.sample(&probe, false);
            }
        }
        if apex {
            apexes += 1;
            rec.sample(sim, true);
        } else if sim.time() >= t_stop || sim.failure().is_some() {
            rec.sample(sim, false);
        }
    }
    rec.failure = sim.failure();
    set(sim, frames_before)?;
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::NUM_LEGS;
    use crate::params::ModelParams;
    use crate::sim::BodyState;

    fn sim() -> Simulator {
        let mut s = Simulator::new(ModelParams::with(0.5, 0.175 * std::f64::consts::PI, 0.0)).unwrap();
        s.reset(BodyState { z: 1.05, th: -0.1, xd: 0.9, ..Default::default() }, 2.5);
        s
    }

    #[test]
    fn records_to_t_end_and_half_strides() {
        let mut s = sim();
        let r = record(&mut s, RecordSpec { dt: 0.01, t_end: Some(1.0), half_strides: None }, &mut || false)
            .unwrap();
        assert_eq!(r.stop, Some(Stop::TimeEnd));
        assert_eq!(r.len(), 101);
        assert!((r.t[100] - 1.0).abs() < 1e-12);
        let mut s = sim();
        let r = record(&mut s, RecordSpec { dt: 0.01, t_end: None, half_strides: Some(3) }, &mut || false)
            .unwrap();
        assert_eq!(r.stop, Some(Stop::HalfStrides));
        assert_eq!(r.is_apex.iter().filter(|a| **a).count(), 3);
        assert_eq!(r.contacts.len(), r.len() * NUM_LEGS);
    }

    #[test]
    fn sizes_are_checked_up_front_and_interrupts_stop_it() {
        let mut s = sim();
        let e = record(&mut s, RecordSpec { dt: 1e-9, t_end: Some(10.0), half_strides: None }, &mut || false);
        assert!(e.unwrap_err().0.contains("samples"));
        assert!(
            record(&mut s, RecordSpec { dt: 0.1, t_end: None, half_strides: None }, &mut || false).is_err()
        );
        let mut calls = 0;
        let r = record(&mut s, RecordSpec { dt: 0.01, t_end: Some(1e3), half_strides: None }, &mut || {
            calls += 1;
            calls > 5
        })
        .unwrap();
        assert_eq!(r.stop, None);
        assert!(r.len() > 6 && s.time() < 1e3);
        assert!(s.phase() >= 0.0 && s.phase() < std::f64::consts::TAU);
    }

    #[test]
    fn sampling_does_not_change_the_dynamics() {
        // One step call to the end is the reference; every dt samples it (and h matters).
        let mut a = sim();
        a.step(3.0);
        for dt in [0.001, 0.01, 0.1, 0.7, 3.0] {
            let mut s = sim();
            let r = record(&mut s, RecordSpec { dt, t_end: Some(3.0), half_strides: None }, &mut || false)
                .unwrap();
            assert_eq!(s.state(), a.state(), "dt = {dt}");
            let b = a.body();
            assert_eq!(r.body[r.body.len() - 6..], [b.x, b.z, b.th, b.xd, b.zd, b.thd]);
            assert!(r.t.windows(2).all(|w| w[0] < w[1]));
        }
        let mut coarse = Simulator::with_config(
            *sim().params(),
            crate::terrain::Terrain::Flat,
            crate::sim::SimConfig { h: 0.1, ..Default::default() },
        )
        .unwrap();
        coarse.reset(BodyState { z: 1.05, th: -0.1, xd: 0.9, ..Default::default() }, 2.5);
        record(&mut coarse, RecordSpec { dt: 0.001, t_end: Some(3.0), half_strides: None }, &mut || false)
            .unwrap();
        assert_ne!(coarse.state().y, a.state().y);
    }
}
