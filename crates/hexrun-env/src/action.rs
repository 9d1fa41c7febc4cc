//! Actions: normalised modulations of the feedforward pattern around a nominal gait.
//!
//! An action component `a ∈ [-1, 1]` sets one feedforward parameter to `nominal + a · half_range`;
//! out-of-range components are clipped. The zero action is the nominal gait exactly.

use hexrun_core::{Feedforward, ModelParams};
use std::f64::consts::PI;
use std::fmt;

/// Number of feedforward parameters an action can modulate.
pub const NUM_FEEDFORWARD: usize = 8;

/// Names of the feedforward parameters, in the order of [`FeedforwardVec`].
pub const FEEDFORWARD_NAMES: [&str; NUM_FEEDFORWARD] = [
    "frequency",
    "phi0",
    "delta_l0_front",
    "delta_l0_middle",
    "delta_l0_hind",
    "delta_theta0_front",
    "delta_theta0_middle",
    "delta_theta0_hind",
];

/// Default half ranges: frequency ± 0.25, φ0 ± 0.15π rad, Δl0 ± 0.1 (÷ h0), Δθ0 ± 10° (rad).
pub const DEFAULT_HALF_RANGES: [f64; NUM_FEEDFORWARD] =
    [0.25, 0.15 * PI, 0.1, 0.1, 0.1, 10.0 * PI / 180.0, 10.0 * PI / 180.0, 10.0 * PI / 180.0];

/// The feedforward pattern as a flat vector: frequency, φ0, Δl0 (front, middle, hind),
/// Δθ0 (front, middle, hind).
pub type FeedforwardVec = [f64; NUM_FEEDFORWARD];

/// Flattens a feedforward pattern.
pub fn to_vec(ff: &Feedforward) -> FeedforwardVec {
    let [l0, l1, l2] = ff.delta_l0;
    let [t0, t1, t2] = ff.delta_theta0;
    [ff.frequency, ff.phi0, l0, l1, l2, t0, t1, t2]
}

/// Rebuilds a feedforward pattern from its flat vector.
pub fn from_vec(v: &FeedforwardVec) -> Feedforward {
    Feedforward {
        frequency: v[0],
        phi0: v[1],
        delta_l0: [v[2], v[3], v[4]],
        delta_theta0: [v[5], v[6], v[7]],
    }
}

/// A bad action or action specification.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionError(pub String);

impl fmt::Display for ActionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ActionError {}

/// Which feedforward parameters the action exposes, and their ranges.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionSpec {
    /// Indices into [`FEEDFORWARD_NAMES`] of the exposed parameters, in action order.
    pub dims: Vec<usize>,
    /// Half range of every feedforward parameter (used for exposed ones and for normalising the
    /// observation of all eight).
    pub half_ranges: FeedforwardVec,
    /// The nominal pattern (the zero action).
    pub nominal: FeedforwardVec,
}

impl ActionSpec {
    /// All eight parameters with the default ranges around the feedforward pattern of `params`.
    pub fn all(params: &ModelParams) -> Self {
        ActionSpec {
            dims: (0..NUM_FEEDFORWARD).collect(),
            half_ranges: DEFAULT_HALF_RANGES,
            nominal: to_vec(&params.feedforward()),
        }
    }

    /// A subset by name (in the given order), with optional half-range overrides by name.
    pub fn new(
        params: &ModelParams,
        names: &[&str],
        half_ranges: &[(&str, f64)],
    ) -> Result<Self, ActionError> {
        let find = |n: &str| {
            FEEDFORWARD_NAMES.iter().position(|&m| m == n).ok_or_else(|| {
                ActionError(format!("unknown action {n:?}: allowed {}", FEEDFORWARD_NAMES.join(", ")))
            })
        };
        let mut spec = ActionSpec::all(params);
        spec.dims.clear();
        for n in names {
            let k = find(n)?;
            if spec.dims.contains(&k) {
                return Err(ActionError(format!("action {n:?} is listed twice")));
            }
            spec.dims.push(k);
        }
        for &(n, hr) in half_ranges {
            let k = find(n)?;
            if !(hr.is_finite() && hr >= 0.0) {
                return Err(ActionError(format!("half range of {n:?} = {hr} must be finite and >= 0")));
            }
            spec.half_ranges[k] = hr;
        }
        spec.validate()?;
        Ok(spec)
    }

    /// Checks that both ends of every exposed range are valid feedforward parameters.
    pub fn validate(&self) -> Result<(), ActionError> {
        for sign in [-1.0, 1.0] {
            let mut v = self.nominal;
            for &k in &self.dims {
                v[k] += sign * self.half_ranges[k];
            }
            from_vec(&v).validate().map_err(|e| {
                ActionError(format!("the action range reaches an invalid feedforward parameter: {e}"))
            })?;
        }
        from_vec(&self.nominal).validate().map_err(|e| ActionError(e.to_string()))
    }

    /// Number of action components.
    pub fn len(&self) -> usize {
        self.dims.len()
    }

    /// Whether no parameter is exposed.
    pub fn is_empty(&self) -> bool {
        self.dims.is_empty()
    }

    /// Names of the action components.
    pub fn names(&self) -> Vec<&'static str> {
        self.dims.iter().map(|&k| FEEDFORWARD_NAMES[k]).collect()
    }

    /// The feedforward vector an action asks for (components clipped to [-1, 1]). Rejects a
    /// wrong length and non-finite components.
    pub fn apply<A: Copy + Into<f64>>(&self, action: &[A]) -> Result<FeedforwardVec, ActionError> {
        if action.len() != self.dims.len() {
            return Err(ActionError(format!(
                "action has {} components, expected {}",
                action.len(),
                self.dims.len()
            )));
        }
        let mut v = self.nominal;
        for (&k, &a) in self.dims.iter().zip(action) {
            let a: f64 = a.into();
            if !a.is_finite() {
                return Err(ActionError(format!("action component {} is {a}", FEEDFORWARD_NAMES[k])));
            }
            v[k] = self.nominal[k] + a.clamp(-1.0, 1.0) * self.half_ranges[k];
        }
        Ok(v)
    }

    /// A feedforward vector normalised back to action units ((value − nominal) / half range; 0
    /// where the half range is 0).
    pub fn normalise(&self, v: &FeedforwardVec, out: &mut [f64]) {
        for k in 0..NUM_FEEDFORWARD {
            let hr = self.half_ranges[k];
            out[k] = if hr > 0.0 { ((v[k] - self.nominal[k]) / hr).clamp(-1.0, 1.0) } else { 0.0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> ModelParams {
        ModelParams::with(0.5, 0.175 * PI, 0.0)
    }

    #[test]
    fn zero_action_is_nominal_and_clipping() {
        let spec = ActionSpec::all(&paper());
        let v = spec.apply(&[0.0f32; 8]).unwrap();
        assert_eq!(from_vec(&v), paper().feedforward());
        let v = spec.apply(&[5.0f64, -5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(v[0], 0.75);
        assert!((v[1] - 0.025 * PI).abs() < 1e-15);
        let mut n = [0.0; 8];
        spec.normalise(&v, &mut n);
        assert_eq!(n[0], 1.0);
    }

    #[test]
    fn rejects_bad_actions_and_specs() {
        let spec = ActionSpec::all(&paper());
        assert!(spec.apply(&[0.0f64; 7]).is_err());
        assert!(spec.apply(&[f64::NAN, 0., 0., 0., 0., 0., 0., 0.]).is_err());
        let sub = ActionSpec::new(&paper(), &["frequency", "phi0"], &[]).unwrap();
        assert_eq!(sub.len(), 2);
        assert_eq!(sub.apply(&[1.0f64, 0.0]).unwrap()[2], 0.25);
        assert!(ActionSpec::new(&paper(), &["speed"], &[]).is_err());
        assert!(ActionSpec::new(&paper(), &["frequency"], &[("frequency", 0.6)]).is_err());
    }
}
