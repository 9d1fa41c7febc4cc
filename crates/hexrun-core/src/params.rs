//! Model parameters: Table II of the paper, dimensionless (m = g = h0 = 1), with validation.

use std::f64::consts::PI;
use std::fmt;

/// A leg position along the body. Left and right legs at one position share every parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LegPosition {
    /// Front legs (LF, RF).
    Front = 0,
    /// Middle legs (RM, LM).
    Middle = 1,
    /// Hind legs (LH, RH).
    Hind = 2,
}

impl LegPosition {
    /// The three positions in the order used by every per-position array: front, middle, hind.
    pub const ALL: [LegPosition; 3] = [LegPosition::Front, LegPosition::Middle, LegPosition::Hind];

    /// Lower-case name, as used in error messages and field paths.
    pub fn name(self) -> &'static str {
        match self {
            LegPosition::Front => "front",
            LegPosition::Middle => "middle",
            LegPosition::Hind => "hind",
        }
    }
}

/// Parameters of the legs at one position (one column of Table II).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegParams {
    /// r_h: signed distance of the hip from the COM along the body axis, positive in front
    /// (dimensionless, ÷ h0). Table II: 0.8333 front, 0.1667 middle, −0.8333 hind.
    pub r_h: f64,
    /// θ0: fixed part of the hip spring's rest angle, clockwise from the forward body axis (rad).
    /// Table II: 60°, 80°, 100°. The fixed rest length follows from it: l0 = h0 / sin θ0.
    pub theta0: f64,
    /// Δl0: amplitude of the feedforward rest-length modulation (÷ h0). Table II: 0.25.
    pub delta_l0: f64,
    /// Δθ0: peak-to-peak amplitude of the feedforward rest-angle modulation (rad).
    /// Table II: 35°, 35°, 45°.
    pub delta_theta0: f64,
    /// k_l: leg spring stiffness (÷ m g / h0). Table II: 2.9358.
    pub k_l: f64,
    /// d_l: leg damping (÷ m sqrt(g / h0)). Table II: 0.
    pub d_l: f64,
    /// k_h: hip spring stiffness (÷ m g h0). Table II: 0.6796.
    pub k_h: f64,
    /// d_h: hip damping (÷ m sqrt(g h0³)). Table II: 0.
    pub d_h: f64,
    /// A fixed rest length l0 in place of the derived h0 / sin θ0 (÷ h0). Default `None`: derived,
    /// as SPEC §3 defines it. [`ModelParams::table_ii_rounded`] sets Table II's printed 4-digit
    /// values here.
    pub l0_override: Option<f64>,
}

impl LegParams {
    /// The fixed rest length: l0 = h0 / sin θ0 (SPEC §3), so that the foot touches the ground at
    /// COM height h0 = 1, zero pitch and θ = θ0 (Table II prints 1.1547, 1.0154, 1.0154), unless
    /// [`LegParams::l0_override`] fixes it.
    pub fn l0(&self) -> f64 {
        self.l0_override.unwrap_or_else(|| 1.0 / self.theta0.sin())
    }

    /// Table II's column for one leg position.
    pub fn table_ii(position: LegPosition) -> Self {
        let (r_h, theta0_deg, delta_theta0_deg) = match position {
            LegPosition::Front => (0.8333, 60.0, 35.0),
            LegPosition::Middle => (0.1667, 80.0, 35.0),
            LegPosition::Hind => (-0.8333, 100.0, 45.0),
        };
        LegParams {
            r_h,
            theta0: f64::to_radians(theta0_deg),
            delta_l0: 0.25,
            delta_theta0: f64::to_radians(delta_theta0_deg),
            k_l: 2.9358,
            d_l: 0.0,
            k_h: 0.6796,
            d_h: 0.0,
            l0_override: None,
        }
    }

    /// Table II's column exactly as the paper prints it: the angles as its 4-digit radians
    /// (θ0 = 1.0472, 1.3963, 1.7453; Δθ0 = 0.6109, 0.6109, 0.7854) and l0 = 1.1547, 1.0154,
    /// 1.0154 fixed rather than derived. See [`ModelParams::table_ii_rounded`].
    // The rounded radians are the point: clippy's approx_constant would have them be π/3 and π/4.
    #[allow(clippy::approx_constant)]
    pub fn table_ii_rounded(position: LegPosition) -> Self {
        let (theta0, delta_theta0, l0) = match position {
            LegPosition::Front => (1.0472, 0.6109, 1.1547),
            LegPosition::Middle => (1.3963, 0.6109, 1.0154),
            LegPosition::Hind => (1.7453, 0.7854, 1.0154),
        };
        LegParams { theta0, delta_theta0, l0_override: Some(l0), ..Self::table_ii(position) }
    }
}

/// The second-order foot slip model (SPEC §6). The paper gives no numbers; these are ours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlipParams {
    /// Whether a stance foot can slip. Default: false (the paper's steady gaits never slip).
    pub enabled: bool,
    /// m_f: mass of a stance foot (÷ m). Default 0.01.
    pub foot_mass: f64,
    /// μ_s: static friction coefficient: the foot sticks while |f_x| ≤ μ_s f_z. Default 0.8.
    pub mu_static: f64,
    /// μ_k: kinetic (Coulomb) friction coefficient while slipping, μ_k ≤ μ_s. Default 0.8.
    pub mu_kinetic: f64,
}

impl Default for SlipParams {
    fn default() -> Self {
        SlipParams { enabled: false, foot_mass: 0.01, mu_static: 0.8, mu_kinetic: 0.8 }
    }
}

/// The feedforward pattern (eqs. 5–6): everything a controller may change between steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feedforward {
    /// ω/2π: actuation frequency (÷ sqrt(g / h0)). Default 0.5; a half stride lasts 1/(2 f).
    pub frequency: f64,
    /// φ0: interleg phase within a tripod (rad): middle lags hind by φ0, front by 2 φ0. Default 0.
    pub phi0: f64,
    /// Δl0 per position (front, middle, hind); see [`LegParams::delta_l0`].
    pub delta_l0: [f64; 3],
    /// Δθ0 per position (front, middle, hind); see [`LegParams::delta_theta0`].
    pub delta_theta0: [f64; 3],
}

/// All parameters of the model. `Default` is Table II at ω/2π = 0.5, φ0 = 0, slip off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelParams {
    /// J: body pitch inertia (÷ m h0²). Table II: 0.6944.
    pub j: f64,
    /// Per-position leg parameters (front, middle, hind).
    pub legs: [LegParams; 3],
    /// ω/2π: actuation frequency. Default 0.5.
    pub frequency: f64,
    /// φ0: interleg phase within a tripod (rad). Default 0.
    pub phi0: f64,
    /// The foot slip model; off by default.
    pub slip: SlipParams,
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            j: 0.6944,
            legs: LegPosition::ALL.map(LegParams::table_ii),
            frequency: 0.5,
            phi0: 0.0,
            slip: SlipParams::default(),
        }
    }
}

/// A parameter outside its allowed range, naming the field.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    /// Dotted path of the field, e.g. `legs.front.k_l`.
    pub field: String,
    /// The rejected value.
    pub value: f64,
    /// The allowed range, in words, e.g. `(0, 10]`.
    pub allowed: &'static str,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.value;
        // Tiny and huge values in exponent form (1e-300, not three hundred digits).
        let value = if v != 0.0 && v.is_finite() && !(1e-4..1e16).contains(&v.abs()) {
            format!("{v:e}")
        } else {
            format!("{v}")
        };
        write!(f, "parameter {} = {value} is out of range: allowed {}", self.field, self.allowed)
    }
}

impl std::error::Error for ParamError {}

/// Checks `lo < value <= hi` style ranges and builds the error.
pub(crate) fn check(
    field: impl FnOnce() -> String,
    value: f64,
    ok: bool,
    allowed: &'static str,
) -> Result<(), ParamError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ParamError { field: field(), value, allowed })
    }
}

/// Allowed ranges, shared by validation and its messages.
pub mod ranges {
    /// Upper bound on stiffness and damping constants.
    pub const MAX_GAIN: f64 = 1e3;
    /// Upper bound on the rest length l0 (÷ h0), overridden or derived as 1/sin θ0.
    pub const MAX_L0: f64 = 5.0;
    /// Upper bound on the actuation frequency ω/2π.
    pub const MAX_FREQUENCY: f64 = 5.0;
}

impl Feedforward {
    /// Validates the feedforward parameters (frequency, φ0, amplitudes).
    pub fn validate(&self) -> Result<(), ParamError> {
        let f = self.frequency;
        check(|| "frequency".into(), f, f > 0.0 && f <= ranges::MAX_FREQUENCY, "(0, 5]")?;
        let p = self.phi0;
        check(|| "phi0".into(), p, (-PI..=PI).contains(&p), "[-pi, pi]")?;
        for (i, pos) in LegPosition::ALL.iter().enumerate() {
            let v = self.delta_l0[i];
            check(|| format!("legs.{}.delta_l0", pos.name()), v, (0.0..=0.5).contains(&v), "[0, 0.5]")?;
            let v = self.delta_theta0[i];
            check(
                || format!("legs.{}.delta_theta0", pos.name()),
                v,
                (0.0..=PI / 2.0).contains(&v),
                "[0, pi/2]",
            )?;
        }
        Ok(())
    }
}

impl ModelParams {
    /// Table II with a given frequency, interleg phase and leg damping (all legs): the cases of
    /// SPEC §9.
    pub fn with(frequency: f64, phi0: f64, d_l: f64) -> Self {
        ModelParams::default().at(frequency, phi0, d_l)
    }

    /// Table II as the paper prints it, 4-digit radians and l0 included
    /// ([`LegParams::table_ii_rounded`]), at ω/2π = 0.5, φ0 = 0. The default ([`ModelParams::default`])
    /// follows SPEC §3 instead (angles from degrees, l0 = h0 / sin θ0), which is what SPEC §9's
    /// 7-digit column was computed with. The rounded set reproduces the earlier 5-digit column of
    /// SPEC §9: Table II's rounding alone moves the φ0 = 0.175π orbits' ẋ by about +2.8e-5.
    pub fn table_ii_rounded() -> Self {
        ModelParams { legs: LegPosition::ALL.map(LegParams::table_ii_rounded), ..ModelParams::default() }
    }

    /// These parameters with a given frequency, interleg phase and leg damping (all legs).
    pub fn at(mut self, frequency: f64, phi0: f64, d_l: f64) -> Self {
        self.frequency = frequency;
        self.phi0 = phi0;
        for leg in &mut self.legs {
            leg.d_l = d_l;
        }
        self
    }

    /// The feedforward part of these parameters.
    pub fn feedforward(&self) -> Feedforward {
        Feedforward {
            frequency: self.frequency,
            phi0: self.phi0,
            delta_l0: self.legs.map(|l| l.delta_l0),
            delta_theta0: self.legs.map(|l| l.delta_theta0),
        }
    }

    /// Writes a feedforward pattern into these parameters.
    pub fn set_feedforward(&mut self, ff: &Feedforward) {
        self.frequency = ff.frequency;
        self.phi0 = ff.phi0;
        for (i, leg) in self.legs.iter_mut().enumerate() {
            leg.delta_l0 = ff.delta_l0[i];
            leg.delta_theta0 = ff.delta_theta0[i];
        }
    }

    /// Rejects non-finite or out-of-range values with an error naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check(|| "j".into(), self.j, self.j > 0.0 && self.j <= 100.0, "(0, 100]")?;
        for (leg, pos) in self.legs.iter().zip(LegPosition::ALL) {
            let name = |s: &str| format!("legs.{}.{}", pos.name(), s);
            check(|| name("r_h"), leg.r_h, leg.r_h.abs() <= 5.0, "[-5, 5]")?;
            check(|| name("theta0"), leg.theta0, leg.theta0 > 0.0 && leg.theta0 < PI, "(0, pi)")?;
            match leg.l0_override {
                Some(l0) => check(|| name("l0_override"), l0, l0 > 0.0 && l0 <= ranges::MAX_L0, "(0, 5]")?,
                // The derived rest length 1/sin θ0 in the same range as an override.
                None => check(
                    || name("theta0"),
                    leg.theta0,
                    leg.theta0.sin() * ranges::MAX_L0 >= 1.0,
                    "[asin(1/5), pi - asin(1/5)] = [0.2014, 2.9402] (the rest length l0 = 1/sin theta0 within (0, 5])",
                )?,
            }
            let g = ranges::MAX_GAIN;
            check(|| name("k_l"), leg.k_l, leg.k_l > 0.0 && leg.k_l <= g, "(0, 1000]")?;
            check(|| name("d_l"), leg.d_l, leg.d_l >= 0.0 && leg.d_l <= g, "[0, 1000]")?;
            check(|| name("k_h"), leg.k_h, leg.k_h >= 0.0 && leg.k_h <= g, "[0, 1000]")?;
            check(|| name("d_h"), leg.d_h, leg.d_h >= 0.0 && leg.d_h <= g, "[0, 1000]")?;
        }
        self.feedforward().validate()?;
        let s = &self.slip;
        check(|| "slip.foot_mass".into(), s.foot_mass, s.foot_mass > 0.0 && s.foot_mass <= 1.0, "(0, 1]")?;
        check(|| "slip.mu_static".into(), s.mu_static, s.mu_static > 0.0 && s.mu_static <= 10.0, "(0, 10]")?;
        check(
            || "slip.mu_kinetic".into(),
            s.mu_kinetic,
            s.mu_kinetic > 0.0 && s.mu_kinetic <= s.mu_static,
            "(0, slip.mu_static]",
        )?;
        Ok(())
    }
}

/// Physical units (Table I): the scales that turn a physical model into this dimensionless one.
/// A conversion helper on top of the engine, never a mode of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicalScale {
    /// Body mass m (kg).
    pub mass: f64,
    /// Nominal COM height h0 (m).
    pub h0: f64,
    /// Gravity g (m/s²).
    pub g: f64,
}

impl PhysicalScale {
    /// Seconds per dimensionless time unit: sqrt(h0 / g).
    pub fn time(&self) -> f64 {
        (self.h0 / self.g).sqrt()
    }
    /// Metres per dimensionless length unit: h0.
    pub fn length(&self) -> f64 {
        self.h0
    }
    /// m/s per dimensionless velocity unit: sqrt(g h0).
    pub fn velocity(&self) -> f64 {
        (self.g * self.h0).sqrt()
    }
    /// Newtons per dimensionless force unit: m g.
    pub fn force(&self) -> f64 {
        self.mass * self.g
    }
    /// N·m per dimensionless torque (and energy) unit: m g h0.
    pub fn torque(&self) -> f64 {
        self.mass * self.g * self.h0
    }
    /// W per dimensionless power unit: m g sqrt(g h0).
    pub fn power(&self) -> f64 {
        self.mass * self.g * self.velocity()
    }
    /// kg·m² per dimensionless inertia unit: m h0².
    pub fn inertia(&self) -> f64 {
        self.mass * self.h0 * self.h0
    }
    /// N/m per dimensionless leg stiffness unit: m g / h0.
    pub fn leg_stiffness(&self) -> f64 {
        self.mass * self.g / self.h0
    }
    /// N·s/m per dimensionless leg damping unit: m sqrt(g / h0).
    pub fn leg_damping(&self) -> f64 {
        self.mass * (self.g / self.h0).sqrt()
    }
    /// N·m/rad per dimensionless hip stiffness unit: m g h0.
    pub fn hip_stiffness(&self) -> f64 {
        self.torque()
    }
    /// N·m·s/rad per dimensionless hip damping unit: m sqrt(g h0³).
    pub fn hip_damping(&self) -> f64 {
        self.mass * (self.g * self.h0.powi(3)).sqrt()
    }
    /// Hz per dimensionless frequency unit: 1 / sqrt(h0 / g).
    pub fn frequency(&self) -> f64 {
        1.0 / self.time()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_ii_rest_lengths() {
        let p = ModelParams::default();
        let l0: Vec<f64> = p.legs.iter().map(LegParams::l0).collect();
        assert!((l0[0] - 1.1547).abs() < 5e-5);
        assert!((l0[1] - 1.0154).abs() < 5e-5);
        assert!((l0[2] - 1.0154).abs() < 5e-5);
        assert!(p.validate().is_ok());
    }

    #[test]
    fn rejects_named_fields() {
        let mut p = ModelParams::default();
        p.legs[1].k_l = f64::NAN;
        assert_eq!(p.validate().unwrap_err().field, "legs.middle.k_l");
        let p = ModelParams { frequency: -1.0, ..Default::default() };
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, "frequency");
        assert!(e.to_string().contains("(0, 5]"));
        let e = ModelParams { frequency: -1e-300, ..Default::default() }.validate().unwrap_err();
        assert!(e.to_string().contains("frequency = -1e-300 "), "{e}");
        let mut p = ModelParams::default();
        p.slip.mu_kinetic = 2.0;
        assert_eq!(p.validate().unwrap_err().field, "slip.mu_kinetic");
        let mut p = ModelParams::default();
        p.legs[2].theta0 = 4.0;
        assert_eq!(p.validate().unwrap_err().field, "legs.hind.theta0");
        // The derived rest length 1/sin θ0 stays within (0, 5].
        for th in [1e-300, 0.2, PI - 0.2, PI - 1e-15] {
            p.legs[2].theta0 = th;
            assert_eq!(p.validate().unwrap_err().field, "legs.hind.theta0", "{th}");
        }
        // With a fixed rest length, θ0 is only the rest angle.
        p.legs[2].l0_override = Some(1.0);
        assert!(p.validate().is_ok());
        let mut p = ModelParams::table_ii_rounded();
        p.legs[0].l0_override = Some(0.0);
        assert_eq!(p.validate().unwrap_err().field, "legs.front.l0_override");
    }

    #[test]
    fn table_ii_rounded_is_the_printed_table() {
        let exact = ModelParams::default();
        let printed = ModelParams::table_ii_rounded();
        assert!(printed.validate().is_ok());
        assert_eq!(printed.legs.map(|l| l.l0()), [1.1547, 1.0154, 1.0154]);
        for (a, b) in exact.legs.iter().zip(&printed.legs) {
            // Rounding only: every printed value is within half a unit of its 4th decimal.
            assert!((a.l0() - b.l0()).abs() <= 5e-5 && (a.theta0 - b.theta0).abs() <= 5e-5);
            assert!((a.delta_theta0 - b.delta_theta0).abs() <= 5e-5);
            assert!(a.l0() != b.l0() && a.theta0 != b.theta0);
            assert_eq!((a.r_h, a.k_l, a.k_h, a.delta_l0), (b.r_h, b.k_l, b.k_h, b.delta_l0));
        }
        assert_eq!(ModelParams::with(0.7, 0.3, 0.1), ModelParams::default().at(0.7, 0.3, 0.1));
    }

    #[test]
    fn physical_scale_round_numbers() {
        let s = PhysicalScale { mass: 2.0, h0: 0.25, g: 9.81 };
        assert!((s.time() * s.frequency() - 1.0).abs() < 1e-15);
        assert!((s.velocity() - s.length() / s.time()).abs() < 1e-12);
        assert!((s.power() - s.force() * s.velocity()).abs() < 1e-12);
    }
}
