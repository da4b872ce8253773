//! PX4 battery scaling (PX4 `MC_BAT_SCALE_EN`).
//!
//! * Scale (PX4 `src/lib/battery/battery.cpp`, `Battery::computeScale`): the cell voltage with
//!   the sag added back, `V_cell = V/n + R̂ I` (the
//!   [`ResistanceEstimator`](super::ResistanceEstimator)'s `R̂`, Ω per cell), low-passed with time
//!   constant `τ` (1 s); upstream's voltage-based state of charge floors it at `V_empty`
//!   (`BAT_V_EMPTY`), so `s = clamp(V_charged / max(V̄_cell, V_empty), 1, s_max)`, `s_max = 1.3`.
//! * Where it acts (PX4 `mc_rate_control` / `MulticopterPositionControl` multiply the normalised
//!   thrust and torque set-points by `s`; the mixer, `ActuatorEffectivenessRotors` /
//!   `FunctionMotors::updateValues`, then inverts the thrust model `THR_MDL_FAC`): the relative
//!   thrust of actuator output `x` is `r(x) = fac x² + (1 − fac) x`, so a rotor whose unscaled
//!   output is `x` gets `x' = r⁻¹(s r(x))`. With PX4's default `fac = 0` the scale multiplies the
//!   motor command itself; `fac = 1` (the value matching this plant, whose thrust ∝ ω² ∝ u²) moves
//!   it by `√s`.
//!
//! The unscaled output is the nominal allocation's command `u` (the cascade's thrust model is
//! the plant's at `V_ref`, as if the user had identified it); only the battery scale goes through
//! `THR_MDL_FAC`. `V_charged` (PX4's `BAT_V_CHARGED`, default 4.05 V) is 4.2 V here, the voltage
//! at which the ESC map was calibrated, so the scale is 1 at `V_ref`.

use crate::check::{self, Interval, Named};
use crate::error::Result;
use crate::scalar::{Real, lit};

use super::{SagCompensation, SagLaw};

/// PX4 battery scaling parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct BatteryScalingParams<T: Real> {
    /// `V_charged`, the cell voltage at which the scale is 1 (V). PX4's `BAT_V_CHARGED` defaults to
    /// 4.05 V; ours is the 4.2 V at which the ESC map was calibrated, so the scale is 1 at `V_ref`.
    pub charged_cell_voltage: T,
    /// `V_empty`, the floor of the cell voltage in the scale (V; PX4 `BAT_V_EMPTY`, default 3.6 V).
    pub empty_cell_voltage: T,
    /// Low-pass time constant `τ` of the compensated cell voltage (s).
    pub time_constant: T,
    /// Largest scale `s_max` (dimensionless, ≥ 1; PX4 1.3).
    pub max_scale: T,
    /// Thrust-model factor `fac` (PX4 `THR_MDL_FAC`, dimensionless in [0, 1], default 0):
    /// relative thrust `fac x² + (1 − fac) x` of actuator output `x`. 1 matches this plant.
    pub thrust_model_factor: T,
}

impl<T: Real> Default for BatteryScalingParams<T> {
    fn default() -> Self {
        Self {
            charged_cell_voltage: lit(4.2),
            empty_cell_voltage: lit(3.6),
            time_constant: lit(1.0),
            max_scale: lit(1.3),
            thrust_model_factor: T::zero(),
        }
    }
}

impl<T: Real> BatteryScalingParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.charged_cell_voltage).named("px4_scaling.charged_cell_voltage")?;
        check::positive(self.empty_cell_voltage).named("px4_scaling.empty_cell_voltage")?;
        check::that(
            self.empty_cell_voltage,
            self.empty_cell_voltage < self.charged_cell_voltage,
            "< px4_scaling.charged_cell_voltage",
        )
        .named("px4_scaling.empty_cell_voltage")?;
        check::positive(self.time_constant).named("px4_scaling.time_constant")?;
        check::at_least(self.max_scale, 1.0).named("px4_scaling.max_scale")?;
        check::in_range(self.thrust_model_factor, Interval::closed(0.0, 1.0))
            .named("px4_scaling.thrust_model_factor")
    }

    /// PX4's relative thrust `r(x) = fac x² + (1 − fac) x` of actuator output `x`.
    pub fn relative_thrust(&self, x: T) -> T {
        let fac = self.thrust_model_factor;
        fac * x * x + (T::one() - fac) * x
    }

    /// The actuator output of relative thrust `r ≥ 0`: `r⁻¹`, i.e. `r` for `fac = 0`, else
    /// `(−(1 − fac) + √((1 − fac)² + 4 fac r)) / (2 fac)`.
    pub fn actuator_output(&self, r: T) -> T {
        let fac = self.thrust_model_factor;
        if fac <= T::zero() {
            return r;
        }
        let b = T::one() - fac;
        let disc = (b * b + lit::<T>(4.0) * fac * r).max(T::zero());
        (disc.sqrt() - b) / (lit::<T>(2.0) * fac)
    }
}

/// PX4 battery scaling with its state: the resistance estimate and the filtered cell voltage.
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

    /// `clamp(V_charged / max(V̄_cell, V_empty), 1, s_max)`.
    fn scale(&self, cell_voltage: T) -> T {
        (self.charged_cell_voltage / cell_voltage.max(self.empty_cell_voltage))
            .max(T::one())
            .min(self.max_scale)
    }

    /// `r⁻¹(s r(u))`.
    fn command(&self, cell_voltage: T, nominal: T) -> T {
        let s = SagLaw::scale(self, cell_voltage);
        self.actuator_output(s * self.relative_thrust(nominal))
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
        // below V_empty = 3.6 V the floor holds the scale at 4.2/3.6; s_max caps it with a lower
        // floor
        assert!((at(6.0 * 3.0) - 4.2 / 3.6).abs() < 1e-12);
        let floorless = BatteryScalingParams {
            empty_cell_voltage: 1.0,
            ..Default::default()
        };
        let c = Px4BatteryScaling::new(floorless, without_resistance()).unwrap();
        let (t, _) = c
            .evaluate(&PowerInput {
                bus_voltage: 18.0,
                current: 0.0,
                dt: 0.01,
            })
            .unwrap();
        assert!((t.scale - 1.3).abs() < 1e-12);
    }

    #[test]
    fn follows_the_estimator_contract() {
        let c =
            Px4BatteryScaling::new(BatteryScalingParams::default(), Default::default()).unwrap();
        let accepted = contract::check(c, test_inputs::power(300), |c, out| c.scale() == out.scale);
        assert!(accepted > 200 && accepted < 300, "{accepted}");
    }

    #[test]
    fn thrust_model_inverse_is_exact() {
        for fac in [0.0f64, 0.3, 1.0] {
            let p = BatteryScalingParams {
                thrust_model_factor: fac,
                ..Default::default()
            };
            for x in [0.0f64, 0.05, 0.4, 1.0] {
                assert!((p.actuator_output(p.relative_thrust(x)) - x).abs() < 1e-12);
            }
        }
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
