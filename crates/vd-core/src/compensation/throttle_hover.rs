//! ArduCopter's hover-throttle learning (`MOT_THST_HOVER`, `MOT_HOVER_LEARN`), ported from
//! ArduPilot `libraries/AP_Motors/AP_MotorsMulticopter.cpp` `update_throttle_hover` and its caller
//! `ArduCopter/Attitude.cpp` `Copter::update_throttle_hover` (100 Hz):
//!
//! * the update: `T_h ← clamp(T_h + dt/(dt + τ) · (throttle − T_h), T_min, T_max)` with
//!   `τ = AP_MOTORS_THST_HOVER_TC` = 10 s and `[T_min, T_max]` =
//!   `[AP_MOTORS_THST_HOVER_MIN, AP_MOTORS_THST_HOVER_MAX]` = `[0.125, 0.6875]`
//!   (`AP_MotorsMulticopter.h`); skipped when `MOT_HOVER_LEARN` = 0 (default 2: learn and save);
//! * the gate of the caller, in its order: no update while the position controller's desired
//!   climb rate is non-zero (`!is_zero(pos_control->get_vel_desired…z)`), and only when
//!   `throttle > 0`, `|v_z| < 0.6 m/s` (60 cm/s) and `|roll|, |pitch| < 5°`;
//! * `throttle` is `motors->get_throttle()`: the motors' throttle input after the position
//!   controller's 2 Hz throttle low-pass and angle boost, *before* the lift compensation gain
//!   (`AP_MotorsMatrix::output_armed_stabilizing` multiplies it by `get_compensation_gain()`
//!   afterwards). In the cascade it is the collective thrust command the rotational ticks flew over
//!   the last interval, `f / f_max` with `f_max = 8 T_max` (unscaled by the battery compensation).
//!
//! The upstream caller passes a fixed `dt = 0.01` s (it runs at 100 Hz); the port uses the tick's
//! `dt`, which is the same at the cascade's 100 Hz translational rate. The closed form of the
//! discrete filter: after a throttle step from `T_h` the estimate covers the fraction
//! `1 − (τ/(dt + τ))ⁿ` of it in `n` updates, so 63.2 % (`1 − e⁻¹`) takes `⌈1/ln(1 + dt/τ)⌉`
//! updates: 1001 at `dt = 0.01 s`, `τ = 10 s`, i.e. 10.01 s.
//!
//! Not ported: the armed / landed / standby / manual-throttle / Drift gates (the vehicle is always
//! armed, flying and in an automatic mode here) and the `get_velocity_D` validity check.

use crate::check::{self, Named};
use crate::error::{Error, Result};
use crate::estimator::Estimator;
use crate::input;
use crate::scalar::{Real, lit};

/// `MOT_HOVER_LEARN`: whether the hover throttle is learnt in flight.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum HoverLearn {
    /// 0: never learnt, `MOT_THST_HOVER` stays at its initial value.
    Disabled,
    /// 1: learnt in flight, not saved.
    Learn,
    /// 2 (ArduCopter's default): learnt and saved to `MOT_THST_HOVER` on disarm. Within one
    /// flight it behaves as `Learn`; the saved value is what [`ThrottleHoverStart::Nominal`]
    /// models.
    #[default]
    LearnAndSave,
}

/// Where `MOT_THST_HOVER` starts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ThrottleHoverStart<T: Real> {
    /// The nominal hover fraction `m g / f_max` (default): what `MOT_HOVER_LEARN = 2` has saved
    /// after earlier flights of this vehicle at full charge. With the lift compensation the learnt
    /// value does not depend on the pack voltage, so a user flies with it from the first second.
    #[default]
    Nominal,
    /// A given value (dimensionless; ArduPilot's out-of-the-box default `MOT_THST_HOVER` = 0.35),
    /// clamped to `[min, max]`.
    Value(T),
}

/// ArduCopter hover-throttle learning parameters; `Default` is ArduCopter's.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ThrottleHoverParams<T: Real> {
    /// Learning time constant `τ` (s; `AP_MOTORS_THST_HOVER_TC` = 10).
    pub time_constant: T,
    /// Lower bound `T_min` of the learnt hover throttle (dimensionless;
    /// `AP_MOTORS_THST_HOVER_MIN` = 0.125).
    pub min: T,
    /// Upper bound `T_max` (dimensionless, in (`min`, 1]; `AP_MOTORS_THST_HOVER_MAX` = 0.6875).
    pub max: T,
    /// Where the learnt value starts (default: the nominal hover fraction).
    pub initial: ThrottleHoverStart<T>,
    /// Measured climb rate `|v_z|` at or above which nothing is learnt (m/s; ArduCopter 0.6).
    pub climb_rate_threshold: T,
    /// Roll or pitch `|φ|, |θ|` at or above which nothing is learnt (rad; ArduCopter 5°).
    pub tilt_threshold: T,
    /// `MOT_HOVER_LEARN` (default 2, learn and save).
    pub learn: HoverLearn,
}

impl<T: Real> Default for ThrottleHoverParams<T> {
    fn default() -> Self {
        Self {
            time_constant: lit(10.0),
            min: lit(0.125),
            max: lit(0.6875),
            initial: ThrottleHoverStart::Nominal,
            climb_rate_threshold: lit(0.6),
            tilt_threshold: lit(5.0f64.to_radians()),
            learn: HoverLearn::LearnAndSave,
        }
    }
}

impl<T: Real> ThrottleHoverParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.time_constant).named("throttle_hover.time_constant")?;
        check::positive(self.min).named("throttle_hover.min")?;
        check::in_range(self.max, check::Interval::left_open(0.0, 1.0))
            .named("throttle_hover.max")?;
        check::that(self.max, self.min < self.max, "> throttle_hover.min")
            .named("throttle_hover.max")?;
        if let ThrottleHoverStart::Value(x) = self.initial {
            check::positive(x).named("throttle_hover.initial")?;
        }
        check::positive(self.climb_rate_threshold).named("throttle_hover.climb_rate_threshold")?;
        check::positive(self.tilt_threshold).named("throttle_hover.tilt_threshold")
    }
}

/// What one hover-throttle update needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrottleHoverInput<T: Real> {
    /// `get_throttle()`: the collective throttle the motors flew over the interval, before the
    /// lift compensation (dimensionless, fraction of `f_max`).
    pub throttle: T,
    /// Measured vertical speed `v_z` (m/s, either sign).
    pub climb_rate: T,
    /// The position controller's desired vertical speed (m/s, either sign): learning pauses
    /// unless it is exactly zero.
    pub desired_climb_rate: T,
    /// Measured roll `φ` (rad).
    pub roll: T,
    /// Measured pitch `θ` (rad).
    pub pitch: T,
    /// Length of the interval (s).
    pub dt: T,
}

/// Why an update did or did not learn, in the order upstream checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HoverGate {
    /// The estimate moved towards the throttle.
    Learned,
    /// `MOT_HOVER_LEARN = 0`.
    Disabled,
    /// The desired climb rate is not zero.
    Climbing,
    /// The throttle is not positive.
    NoThrottle,
    /// `|v_z|` at or above the threshold.
    VerticalSpeed,
    /// `|φ|` or `|θ|` at or above the threshold.
    Tilted,
}

/// Terms of one hover-throttle update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrottleHoverTerms<T: Real> {
    /// The learnt hover throttle `T_h` after the update (dimensionless).
    pub estimate: T,
    /// The throttle it was fed (dimensionless).
    pub throttle: T,
    /// The filter gain `dt/(dt + τ)` of this update (dimensionless; 0 when not learnt).
    pub gain: T,
    /// Why it learnt or not.
    pub gate: HoverGate,
}

/// ArduCopter's hover-throttle learning with its state `T_h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrottleHover<T: Real> {
    params: ThrottleHoverParams<T>,
    estimate: T,
}

impl<T: Real> ThrottleHover<T> {
    /// A learner starting at `params.initial`, where [`ThrottleHoverStart::Nominal`] is `nominal`
    /// (dimensionless, `m g / f_max`); the start is clamped to `[min, max]`.
    pub fn new(params: ThrottleHoverParams<T>, nominal: T) -> Result<Self> {
        params.validate()?;
        let start = match params.initial {
            ThrottleHoverStart::Nominal => {
                check::positive(nominal).named("throttle_hover.nominal")?;
                nominal
            }
            ThrottleHoverStart::Value(x) => x,
        };
        Ok(Self {
            estimate: start.max(params.min).min(params.max),
            params,
        })
    }

    /// The learnt hover throttle `T_h` (dimensionless): `get_throttle_hover()`.
    pub fn estimate(&self) -> T {
        self.estimate
    }

    /// The parameters.
    pub fn params(&self) -> &ThrottleHoverParams<T> {
        &self.params
    }

    /// The gate of `Copter::update_throttle_hover` for `input`.
    fn gate(&self, input: &ThrottleHoverInput<T>) -> HoverGate {
        let p = &self.params;
        if p.learn == HoverLearn::Disabled {
            HoverGate::Disabled
        } else if input.desired_climb_rate != T::zero() {
            HoverGate::Climbing
        } else if input.throttle <= T::zero() {
            HoverGate::NoThrottle
        } else if input.climb_rate.abs() >= p.climb_rate_threshold {
            HoverGate::VerticalSpeed
        } else if input.roll.abs() >= p.tilt_threshold || input.pitch.abs() >= p.tilt_threshold {
            HoverGate::Tilted
        } else {
            HoverGate::Learned
        }
    }
}

impl<T: Real> Estimator for ThrottleHover<T> {
    type Input = ThrottleHoverInput<T>;
    type Output = ThrottleHoverTerms<T>;
    type State = Self;

    fn evaluate(&self, input: &ThrottleHoverInput<T>) -> Result<(ThrottleHoverTerms<T>, Self)> {
        input::time_step(input.dt)?;
        input::finite("throttle", input.throttle)?;
        input::finite("climb_rate", input.climb_rate)?;
        input::finite("desired_climb_rate", input.desired_climb_rate)?;
        input::finite("roll", input.roll)?;
        input::finite("pitch", input.pitch)?;
        let gate = self.gate(input);
        let mut next = *self;
        let gain = if gate == HoverGate::Learned {
            let p = &self.params;
            let gain = input.dt / (input.dt + p.time_constant);
            next.estimate = (self.estimate + gain * (input.throttle - self.estimate))
                .max(p.min)
                .min(p.max);
            gain
        } else {
            T::zero()
        };
        if !next.estimate.is_finite() {
            return Err(Error::NonFinite {
                field: "throttle_hover",
            });
        }
        Ok((
            ThrottleHoverTerms {
                estimate: next.estimate,
                throttle: input.throttle,
                gain,
                gate,
            },
            next,
        ))
    }

    fn commit(&mut self, state: Self) {
        *self = state;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::contract;

    fn level(throttle: f64) -> ThrottleHoverInput<f64> {
        ThrottleHoverInput {
            throttle,
            climb_rate: 0.1,
            desired_climb_rate: 0.0,
            roll: 0.02,
            pitch: -0.03,
            dt: 0.01,
        }
    }

    #[test]
    fn one_update_is_the_upstream_filter_step() {
        let mut h = ThrottleHover::new(ThrottleHoverParams::<f64>::default(), 0.4).unwrap();
        let out = h.update(&level(0.5)).unwrap();
        // hand value: 0.4 + 0.01/10.01 · 0.1
        assert_eq!(out.estimate, 0.4 + 0.01 / 10.01 * 0.1);
        assert_eq!(out.gate, HoverGate::Learned);
    }

    #[test]
    fn the_gate_follows_upstream_order() {
        let h = ThrottleHover::new(ThrottleHoverParams::<f64>::default(), 0.4).unwrap();
        let gate = |i: ThrottleHoverInput<f64>| h.evaluate(&i).unwrap().0;
        let climbing = gate(ThrottleHoverInput {
            desired_climb_rate: 1e-9,
            ..level(0.5)
        });
        assert_eq!(
            (climbing.gate, climbing.estimate),
            (HoverGate::Climbing, 0.4)
        );
        let moving = gate(ThrottleHoverInput {
            climb_rate: -0.6,
            ..level(0.5)
        });
        assert_eq!(moving.gate, HoverGate::VerticalSpeed);
        let tilted = gate(ThrottleHoverInput {
            pitch: 5.0f64.to_radians(),
            ..level(0.5)
        });
        assert_eq!(tilted.gate, HoverGate::Tilted);
        assert_eq!(gate(level(0.0)).gate, HoverGate::NoThrottle);
        let off = ThrottleHover::new(
            ThrottleHoverParams {
                learn: HoverLearn::Disabled,
                ..Default::default()
            },
            0.4,
        )
        .unwrap();
        assert_eq!(
            off.evaluate(&level(0.5)).unwrap().0.gate,
            HoverGate::Disabled
        );
    }

    #[test]
    fn the_estimate_stays_within_the_upstream_bounds() {
        let mut h = ThrottleHover::new(ThrottleHoverParams::<f64>::default(), 0.4).unwrap();
        for _ in 0..20_000 {
            h.update(&level(1.0)).unwrap();
        }
        assert_eq!(h.estimate(), 0.6875);
        for _ in 0..20_000 {
            h.update(&level(0.01)).unwrap();
        }
        assert_eq!(h.estimate(), 0.125);
        let start = ThrottleHover::new(
            ThrottleHoverParams {
                initial: ThrottleHoverStart::Value(0.35),
                ..Default::default()
            },
            0.9,
        )
        .unwrap();
        assert_eq!(start.estimate(), 0.35);
        assert_eq!(
            ThrottleHover::new(ThrottleHoverParams::<f64>::default(), 0.9)
                .unwrap()
                .estimate(),
            0.6875
        );
    }

    #[test]
    fn follows_the_estimator_contract() {
        let h = ThrottleHover::new(ThrottleHoverParams::<f64>::default(), 0.4).unwrap();
        let inputs = (0..300).map(|k| match k % 17 {
            3 => ThrottleHoverInput {
                throttle: f64::NAN,
                ..level(0.5)
            },
            8 => ThrottleHoverInput {
                dt: 0.0,
                ..level(0.5)
            },
            _ => level(0.45 + 0.05 * (k as f64 * 0.1).sin()),
        });
        let accepted = contract::check(h, inputs, |h, out| h.estimate() == out.estimate);
        assert!(accepted > 250 && accepted < 300, "{accepted}");
    }

    #[test]
    fn parameters_are_validated_with_their_keys() {
        let bad = |p: ThrottleHoverParams<f64>| match p.validate() {
            Err(Error::InvalidParameter { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        let d = ThrottleHoverParams::<f64>::default();
        assert_eq!(
            bad(ThrottleHoverParams {
                time_constant: 0.0,
                ..d
            }),
            "throttle_hover.time_constant"
        );
        assert_eq!(
            bad(ThrottleHoverParams { max: 0.1, ..d }),
            "throttle_hover.max"
        );
        assert_eq!(
            bad(ThrottleHoverParams {
                initial: ThrottleHoverStart::Value(-0.1),
                ..d
            }),
            "throttle_hover.initial"
        );
        assert_eq!(
            bad(ThrottleHoverParams {
                tilt_threshold: f64::NAN,
                ..d
            }),
            "throttle_hover.tilt_threshold"
        );
    }
}
