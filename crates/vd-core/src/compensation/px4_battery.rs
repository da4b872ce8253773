//! PX4-style battery scaling (PX4 `MC_BAT_SCALE_EN`).
//!
//! `V_cell = V/n + R̂ I` (the sag added back with the
//! [`ResistanceEstimator`](super::ResistanceEstimator)'s `R̂`, Ω per cell),
//! low-passed with time constant `τ` (1 s), `scale = clamp(V_charged / V_cell, 1, s_max)` with
//! `s_max = 1.3`; the cascade multiplies its thrust and torque set-points by `scale`.
//! `V_charged` (PX4's `BAT_V_CHARGED`) is the cell voltage at which the scale is 1.

use crate::check::{self, Named};
use crate::error::Result;
use crate::scalar::{Real, lit};

use super::{SagCompensation, SagLaw};

/// PX4-style battery scaling parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct BatteryScalingParams<T: Real> {
    /// `V_charged`, the cell voltage at which the scale is 1 (V). PX4's `BAT_V_CHARGED` defaults to
    /// 4.05 V; ours is the 4.2 V at which the ESC map was calibrated, so the scale is 1 at `V_ref`.
    pub charged_cell_voltage: T,
    /// Low-pass time constant `τ` of the compensated cell voltage (s).
    pub time_constant: T,
    /// Largest scale `s_max` (dimensionless, ≥ 1).
    pub max_scale: T,
}

impl<T: Real> Default for BatteryScalingParams<T> {
    fn default() -> Self {
        Self {
            charged_cell_voltage: lit(4.2),
            time_constant: lit(1.0),
            max_scale: lit(1.3),
        }
    }
}

impl<T: Real> BatteryScalingParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.charged_cell_voltage).named("px4_scaling.charged_cell_voltage")?;
        check::positive(self.time_constant).named("px4_scaling.time_constant")?;
        check::at_least(self.max_scale, 1.0).named("px4_scaling.max_scale")
    }
}

/// PX4-style battery scaling with its state: the resistance estimate and the filtered cell
/// voltage.
pub type Px4BatteryScaling<T> = SagCompensation<T, BatteryScalingParams<T>>;

impl<T: Real> SagLaw<T> for BatteryScalingParams<T> {
    fn validate(&self) -> Result<()> {
        BatteryScalingParams::validate(self)
    }

    fn time_constant(&self) -> T {
        self.time_constant
    }

    /// `V_cell = V/n + R̂ I` (V).
    fn measured(&self, voltage: T, current: T, resistance: T, cells: T) -> T {
        voltage / cells + resistance * current
    }

    /// `clamp(V_charged / V̄_cell, 1, s_max)`.
    fn scale(&self, cell_voltage: T) -> T {
        (self.charged_cell_voltage / cell_voltage)
            .max(T::one())
            .min(self.max_scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compensation::test_inputs;
    use crate::compensation::{PowerInput, ResistanceParams};
    use crate::estimator::Estimator;
    use crate::estimator::contract;

    fn without_resistance() -> ResistanceParams<f64> {
        ResistanceParams {
            online: false,
            resistance: 0.0,
            ..Default::default()
        }
    }

    #[test]
    fn scale_is_one_at_full_charge_and_limited() {
        let c =
            Px4BatteryScaling::new(BatteryScalingParams::default(), without_resistance()).unwrap();
        assert_eq!(c.scale(), 1.0);
        let at = |v: f64| {
            c.evaluate(&PowerInput {
                bus_voltage: v,
                current: 0.0,
                dt: 0.01,
            })
            .unwrap()
            .0
            .scale
        };
        assert!((at(25.2) - 1.0).abs() < 1e-12);
        assert!((at(6.0 * 3.7) - 4.2 / 3.7).abs() < 1e-12);
        assert!((at(6.0 * 3.0) - 1.3).abs() < 1e-12);
    }

    #[test]
    fn follows_the_estimator_contract() {
        let c =
            Px4BatteryScaling::new(BatteryScalingParams::default(), Default::default()).unwrap();
        let accepted = contract::check(c, test_inputs::power(300), |c, out| c.scale() == out.scale);
        assert!(accepted > 200 && accepted < 300, "{accepted}");
    }

    #[test]
    fn max_scale_below_one_is_rejected() {
        let p = BatteryScalingParams {
            max_scale: 0.9,
            ..Default::default()
        };
        assert!(matches!(
            p.validate(),
            Err(crate::Error::InvalidParameter {
                field: "px4_scaling.max_scale",
                ..
            })
        ));
    }
}
