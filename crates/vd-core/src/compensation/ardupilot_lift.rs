//! ArduPilot lift compensation (ArduPilot `libraries/AP_Motors/AP_MotorsMulticopter.cpp`).
//!
//! * `update_lift_max_from_batt_voltage`: resting voltage `V_rest = V + I R̂ n` (the
//!   [`ResistanceEstimator`](super::ResistanceEstimator)'s `R̂`, Ω per cell, `n` cells; upstream's
//!   `voltage_resting_estimate`), constrained to `[V_min, V_max]` with
//!   `V_min = max(MOT_BAT_VOLT_MIN, 0.6 V_max)`, `v = lowpass(V_rest / V_max)` with cut-off `f_c`
//!   (0.5 Hz; `LowPassFilterFloat`, `v ← v + α (x − v)`, `α = dt / (dt + 1/(2π f_c))`), `lift_max = v (1 − e) + e v²` with the thrust-curve exponent `e`
//!   (`MOT_THST_EXPO`, default 0.65).
//! * `get_compensation_gain`: `1 / lift_max`, which multiplies the throttle, roll and pitch
//!   inputs (`AP_MotorsMatrix::output_armed_stabilizing`), so every rotor's thrust `t` becomes
//!   `t / lift_max`.
//! * `apply_thrust_curve_and_volt_scaling` (via `thr_lin.thrust_to_actuator`): the output is
//!   `clamp(curve⁻¹(lift_max · t_in) / v, 0, 1)` with `curve(x) = (1 − e) x + e x²`, i.e.
//!   `curve⁻¹(t) / v` net, which holds the rotor speed `∝ x V` across a resting-voltage drop for
//!   any `e`.
//!
//! The rotor's thrust `t` before compensation is ArduPilot's thrust of the nominal command `u`
//! (the allocation's, at `V_ref`): `t = curve(u)`, so the stack's thrust model is used only for
//! the compensation, as if `MOT_THST_EXPO` had been identified for the unscaled path. The
//! `MOT_SPIN_MIN`/`MOT_SPIN_MAX` range is taken as `[0, 1]` (the cascade clamps to
//! `[u_min, u_max]`), and the air-density factor of `get_compensation_gain` is 1.

use crate::check::{self, Interval, Named};
use crate::error::Result;
use crate::scalar::{Real, lit};

use super::{SagCompensation, SagLaw};

/// ArduPilot lift-compensation parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct LiftCompensationParams<T: Real> {
    /// `V_max`, `MOT_BAT_VOLT_MAX` (V, whole pack). `0` turns the compensation off, as upstream
    /// (`Thrust_Linearization::update_lift_max_from_batt_voltage`,
    /// `AP_Motors_Thrust_Linearization.cpp` line 160 at `90700977c5`: `batt_voltage_max <= 0` resets
    /// the filtered ratio to 1 and `lift_max = 1`), so the output is the nominal command.
    pub max_voltage: T,
    /// `MOT_BAT_VOLT_MIN` (V, whole pack; default 0): the resting voltage is constrained to at
    /// least `max(min_voltage, 0.6 V_max)`.
    pub min_voltage: T,
    /// Thrust-curve exponent `e`, `MOT_THST_EXPO` (dimensionless, in [0, 1]; default 0.65).
    pub thrust_expo: T,
    /// Low-pass cut-off `f_c` of `V_rest / V_max` (Hz; ArduPilot `AP_MOTORS_BATT_VOLT_FILT_HZ`
    /// 0.5 Hz).
    pub filter_hz: T,
}

impl<T: Real> Default for LiftCompensationParams<T> {
    fn default() -> Self {
        Self {
            max_voltage: lit(25.2),
            min_voltage: T::zero(),
            thrust_expo: lit(0.65),
            filter_hz: lit(0.5),
        }
    }
}

impl<T: Real> LiftCompensationParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::non_negative(self.max_voltage).named("ardupilot_lift.max_voltage")?;
        check::non_negative(self.min_voltage).named("ardupilot_lift.min_voltage")?;
        check::that(
            self.min_voltage,
            !self.enabled() || self.min_voltage < self.max_voltage,
            "< ardupilot_lift.max_voltage",
        )
        .named("ardupilot_lift.min_voltage")?;
        check::in_range(self.thrust_expo, Interval::closed(0.0, 1.0))
            .named("ardupilot_lift.thrust_expo")?;
        check::positive(self.filter_hz).named("ardupilot_lift.filter_hz")
    }

    /// Whether the compensation acts (`max_voltage > 0`; `MOT_BAT_VOLT_MAX 0` turns it off).
    pub fn enabled(&self) -> bool {
        self.max_voltage > T::zero()
    }

    /// `lift_max = v (1 − e) + e v²` for the filtered ratio `v`.
    pub fn lift_max(&self, v: T) -> T {
        let e = self.thrust_expo;
        v * (T::one() - e) + e * v * v
    }

    /// ArduPilot's thrust curve `curve(x) = (1 − e) x + e x²` of actuator `x` (at `V_max`).
    pub fn thrust_curve(&self, x: T) -> T {
        let e = self.thrust_expo;
        (T::one() - e) * x + e * x * x
    }

    /// `apply_thrust_curve_and_volt_scaling(t)` at ratio `v`:
    /// `clamp(curve⁻¹(lift_max t) / v, 0, 1)` (`lift_max t / v` for `e = 0`).
    pub fn thrust_to_actuator(&self, v: T, thrust: T) -> T {
        let e = self.thrust_expo;
        let lift_max = self.lift_max(v);
        let battery_scale = if v > T::zero() {
            T::one() / v
        } else {
            T::one()
        };
        let ratio = if e <= T::zero() {
            lift_max * thrust
        } else {
            let b = e - T::one();
            let disc = (b * b + lit::<T>(4.0) * e * lift_max * thrust).max(T::zero());
            (b + disc.sqrt()) / (lit::<T>(2.0) * e)
        };
        (ratio * battery_scale).max(T::zero()).min(T::one())
    }
}

/// ArduPilot lift compensation with its state: the resistance estimate and the filtered voltage
/// ratio.
pub type ArduPilotLift<T> = SagCompensation<T, LiftCompensationParams<T>>;

impl<T: Real> SagLaw<T> for LiftCompensationParams<T> {
    fn validate(&self) -> Result<()> {
        LiftCompensationParams::validate(self)
    }

    /// `1 / (2π f_c)` (s).
    fn time_constant(&self) -> T {
        T::one() / (T::two_pi() * self.filter_hz)
    }

    /// ArduPilot's `LowPassFilterFloat::apply`: `α = dt / (dt + 1/(2π f_c))`.
    fn filter_gain(&self, dt: T) -> T {
        dt / (dt + SagLaw::time_constant(self))
    }

    /// `clamp(V_rest, V_min, V_max) / V_max` with `V_rest = V + I R̂ n` (dimensionless); 1 when
    /// the compensation is off (`max_voltage = 0`).
    fn measured(&self, voltage: T, current: T, resistance: T, cells: T) -> T {
        if !self.enabled() {
            return T::one();
        }
        let floor = self.min_voltage.max(self.max_voltage * lit(0.6));
        (voltage + current * resistance * cells)
            .max(floor)
            .min(self.max_voltage)
            / self.max_voltage
    }

    /// The compensation gain `1 / lift_max` (`get_compensation_gain`).
    fn scale(&self, v: T) -> T {
        let lift_max = self.lift_max(v);
        if lift_max > T::zero() {
            T::one() / lift_max
        } else {
            T::one()
        }
    }

    /// `thrust_to_actuator(curve(u) / lift_max)`.
    fn command(&self, v: T, nominal: T) -> T {
        let gain = SagLaw::scale(self, v);
        self.thrust_to_actuator(v, self.thrust_curve(nominal) * gain)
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
        // net command curve⁻¹(curve(u)) / v = u / v
        assert!((next.command(0.45) - 0.45 / 0.9).abs() < 1e-12);
    }

    #[test]
    fn max_voltage_zero_turns_it_off_as_upstream() {
        // upstream: `batt_voltage_max <= 0` → filtered ratio 1, lift_max 1: the nominal command
        let p = LiftCompensationParams::<f64> {
            max_voltage: 0.0,
            min_voltage: 19.8,
            ..Default::default()
        };
        p.validate().unwrap();
        let mut c = ArduPilotLift::new(p, ResistanceParams::default()).unwrap();
        for (v, i) in [(25.0, 10.0), (21.0, 40.0), (18.0, 60.0)] {
            let (t, next) = c
                .evaluate(&PowerInput {
                    bus_voltage: v,
                    current: i,
                    dt: 0.01,
                })
                .unwrap();
            assert_eq!(t.scale, 1.0);
            for u in [0.1, 0.45, 0.9] {
                assert!((next.command(u) - u).abs() < 1e-12, "{u}");
            }
            c = next;
        }
        // enabled, the floor below `V_max` is still checked
        let bad = LiftCompensationParams::<f64> {
            max_voltage: 19.0,
            min_voltage: 19.8,
            ..Default::default()
        };
        assert!(bad.validate().is_err());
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
