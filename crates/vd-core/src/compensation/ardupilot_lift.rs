//! ArduPilot-style lift compensation (ArduPilot `MOT_THST_EXPO` / `MOT_BAT_VOLT_MAX`).
//!
//! Resting voltage `V_rest = V + I R̂ n` (the [`ResistanceEstimator`](super::ResistanceEstimator)'s
//! `R̂`, Ω per cell, `n` cells),
//! `v = lowpass(clamp(V_rest / V_max, 0.5, 1))` with cut-off `f_c` (0.5 Hz, ArduPilot's),
//! `lift_max = v (1 − e) + e v²` with the thrust-curve exponent `e = 0.65`; the cascade multiplies
//! its thrust and torque set-points by `1 / max(lift_max, 0.25)`.

use crate::check::{self, Interval, Named};
use crate::error::Result;
use crate::scalar::{Real, lit};

use super::{SagCompensation, SagLaw};

/// ArduPilot-style lift compensation parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct LiftCompensationParams<T: Real> {
    /// `V_max`, `MOT_BAT_VOLT_MAX` (V, whole pack).
    pub max_voltage: T,
    /// Thrust-curve exponent `e`, `MOT_THST_EXPO` (dimensionless, in [0, 1]).
    pub thrust_expo: T,
    /// Low-pass cut-off `f_c` of `V_rest / V_max` (Hz; ArduPilot uses 0.5 Hz).
    pub filter_hz: T,
}

impl<T: Real> Default for LiftCompensationParams<T> {
    fn default() -> Self {
        Self {
            max_voltage: lit(25.2),
            thrust_expo: lit(0.65),
            filter_hz: lit(0.5),
        }
    }
}

impl<T: Real> LiftCompensationParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.max_voltage).named("ardupilot_lift.max_voltage")?;
        check::in_range(self.thrust_expo, Interval::closed(0.0, 1.0))
            .named("ardupilot_lift.thrust_expo")?;
        check::positive(self.filter_hz).named("ardupilot_lift.filter_hz")
    }
}

/// ArduPilot-style lift compensation with its state: the resistance estimate and the filtered
/// voltage ratio.
pub type ArduPilotLift<T> = SagCompensation<T, LiftCompensationParams<T>>;

impl<T: Real> SagLaw<T> for LiftCompensationParams<T> {
    fn validate(&self) -> Result<()> {
        LiftCompensationParams::validate(self)
    }

    /// `1 / (2π f_c)` (s).
    fn time_constant(&self) -> T {
        T::one() / (T::two_pi() * self.filter_hz)
    }

    /// `clamp(V_rest / V_max, 0.5, 1)` with `V_rest = V + I R̂ n` (dimensionless).
    fn measured(&self, voltage: T, current: T, resistance: T, cells: T) -> T {
        ((voltage + current * resistance * cells) / self.max_voltage)
            .max(lit(0.5))
            .min(T::one())
    }

    /// `1 / max(v (1 − e) + e v², 0.25)`.
    fn scale(&self, v: T) -> T {
        let e = self.thrust_expo;
        let lift_max = v * (T::one() - e) + e * v * v;
        // ArduPilot bounds the filtered ratio to its valid range before this; so do we
        T::one() / lift_max.max(lit(0.25))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compensation::test_inputs;
    use crate::compensation::{PowerInput, ResistanceParams};
    use crate::estimator::Estimator;
    use crate::estimator::contract;

    #[test]
    fn lift_matches_its_formula() {
        let c = ArduPilotLift::new(
            LiftCompensationParams::<f64>::default(),
            ResistanceParams {
                online: false,
                resistance: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(c.scale(), 1.0);
        let (t, next) = c
            .evaluate(&PowerInput {
                bus_voltage: 0.9 * 25.2,
                current: 0.0,
                dt: 0.01,
            })
            .unwrap();
        let lift = 0.9 * 0.35 + 0.65 * 0.81;
        assert!((t.scale - 1.0 / lift).abs() < 1e-12);
        assert_eq!(next.scale(), t.scale);
    }

    #[test]
    fn follows_the_estimator_contract() {
        let c = ArduPilotLift::new(LiftCompensationParams::default(), Default::default()).unwrap();
        let accepted = contract::check(c, test_inputs::power(300), |c, out| c.scale() == out.scale);
        assert!(accepted > 200 && accepted < 300, "{accepted}");
    }

    #[test]
    fn thrust_expo_is_in_the_unit_interval() {
        for bad in [-0.1, 1.1, f64::NAN] {
            let p = LiftCompensationParams {
                thrust_expo: bad,
                ..Default::default()
            };
            assert!(matches!(
                p.validate(),
                Err(crate::Error::InvalidParameter {
                    field: "ardupilot_lift.thrust_expo",
                    ..
                })
            ));
        }
    }
}
