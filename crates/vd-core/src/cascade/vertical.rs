//! The vertical law of the translational tick: the paper's (the `z` row of §4.2), or ArduCopter's
//! position P → velocity P(I) → acceleration PID (`AC_PosControl::update_z_controller`).
//!
//! # ArduCopter's vertical loop, in SI (upstream units in brackets)
//!
//! Upstream: ArduPilot `libraries/AC_AttitudeControl/AC_PosControl.cpp` (`update_z_controller`,
//! the Copter defaults `POSCONTROL_*` and the constructor of `_pid_vel_z` / `_pid_accel_z`),
//! `libraries/AC_PID/AC_PID.cpp` (`update_all`, `update_i`, `get_filt_alpha`),
//! `AC_AttitudeControl_Multi.cpp` (`set_throttle_out`, `get_throttle_boosted`) and
//! `AP_MotorsMulticopter.cpp` (`update_throttle_filter`). Everything is "up" positive (NEU),
//! as upstream.
//!
//! 1. `v_t = K_pz (p_d − p) + v_d` (`_p_pos_z`, `PSC_POSZ_P` = 1 s⁻¹).
//! 2. `_pid_vel_z` (`AC_PID_Basic`, `PSC_VELZ_P` = 5 s⁻¹, `PSC_VELZ_I` = 0, `PSC_VELZ_IMAX` =
//!    1000 cm/s² = 10 m/s², error filter `PSC_VELZ_FLTE` = 5 Hz):
//!    `ē_v ← ē_v + α_v ((v_t − v) − ē_v)`, `I_v ← clamp(I_v + K_iv ē_v dt, ±I_v,max)` (only
//!    towards zero while the motors are limited), `a_t = K_vz ē_v + I_v + a_d`.
//! 3. `_pid_accel_z` (`AC_PID`, output in throttle × 1000 of an error in cm/s²): with
//!    `ē_a ← ē_a + α_a ((a_t − a_meas) − ē_a)` (`PSC_ACCZ_FLTE` = 20 Hz) and its derivative
//!    `ḋ ← ḋ + α_d ((ē_a − ē_a,prev)/dt − ḋ)` (`PSC_ACCZ_FLTD` = 0: unfiltered),
//!    `thr = T_h + K_pa ē_a + I_a + K_da ḋ`, `I_a ← clamp(I_a + K_ia ē_a dt, ±max(I_max, T_h))`
//!    (upstream raises `IMAX` to at least the hover throttle; while `limit` is set the
//!    integrator may only shrink). `a_meas` is the measured earth-frame kinematic vertical
//!    acceleration (`get_z_accel_cmss`: `−(a_z,NED + g)` of the AHRS, gravity removed).
//!    **Unit conversion**: upstream's `thr = 0.001 · PID(e in cm/s²)`, so a gain `K` there is
//!    `0.001 · 100 · K = 0.1 K` throttle per m/s² here: `PSC_ACCZ_P` 0.5 → `K_pa` = 0.05 per
//!    m/s², `PSC_ACCZ_I` 1.0 → `K_ia` = 0.1 per m/s (per m/s² s), `PSC_ACCZ_D` 0 → `K_da` = 0
//!    per m/s³ (per m/s² /s); `PSC_ACCZ_IMAX` 800 → 0.8.
//! 4. Angle boost (`get_throttle_boosted`): `thr · clamp(10 cos_tilt, 0, 1) / clamp(cos_tilt, 0.1,
//!    1)`, `cos_tilt = cos φ cos θ` of the current attitude (upstream's divisor uses the angle of
//!    the thrust vector `_thrust_angle`, taken here as the current tilt: from memory of upstream,
//!    not verified).
//! 5. The motors' throttle low-pass (`set_throttle_out(…, POSCONTROL_THROTTLE_CUTOFF_FREQ_HZ =
//!    2 Hz)`, applied by `update_throttle_filter` and constrained to `[0, 1]`): the throttle the
//!    motors fly, `get_throttle()`. The collective is `f = f_max · throttle`.
//!
//! Filters are ArduPilot's `α = dt/(dt + 1/(2π f_c))` (`f_c = 0`: no filter). The first update
//! resets the filters to their inputs (`_reset_filter`), as upstream after initialisation.
//! The attitude follows ArduCopter too: the lean angles come from the horizontal acceleration
//! against gravity alone (`accel_to_lean_angles`), so the Hopf reference is fed
//! `F = m̂ (a_x, a_y, −g)` (NED) and its rate `m̂ (j_x, j_y, 0)`.
//!
//! Not ported: the sqrt controller and speed/acceleration limits of the position stage (linear P
//! throughout: the ports track large errors harder than upstream), `AHRS getControlScaleZ`, the
//! target filter `FLTT` (0 by default), the slew-rate limiter `SMAX` (0: off), the vibration
//! fallback, and the throttle filter running at the motors' 400 Hz (here at the tick rate).
//! The filters, the accelerometer and the update all run at the translational tick's rate
//! (ArduCopter runs `update_z_controller` at the 400 Hz main loop).

use crate::check::{self, Named};
use crate::error::{Error, Result};
use crate::estimator::Estimator;
use crate::input;
use crate::scalar::{Real, lit};

/// The vertical law of the translational tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum VerticalLaw<T: Real> {
    /// The `z` row of the translational law (§4.2): `F_d,z` from `K_p`, `K_v`, `K_i` (default;
    /// the paper and every scheme but `ardupilot`).
    #[default]
    Paper,
    /// ArduCopter's position P → velocity P(I) → acceleration PID with the gains given (already
    /// scaled to the airframe), the throttle the collective command.
    ArduCopterAccelPid(VerticalGains<T>),
}

impl<T: Real> VerticalLaw<T> {
    /// Checks the chosen law's gains (nothing for `Paper`).
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::Paper => Ok(()),
            Self::ArduCopterAccelPid(g) => g.validate(),
        }
    }
}

/// ArduCopter's acceleration PID, its filters and the velocity stage's filter and limit, in SI;
/// `Default` is ArduCopter's Copter defaults converted (module docs), not time-scaled.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct AccelPidParams<T: Real> {
    /// `K_pa` (throttle per m/s²; `PSC_ACCZ_P` 0.5 × 0.1 = 0.05).
    pub p: T,
    /// `K_ia` (throttle per m/s, i.e. per m/s² and second; `PSC_ACCZ_I` 1.0 × 0.1 = 0.1).
    pub i: T,
    /// `K_da` (throttle per m/s³, i.e. per m/s² per second; `PSC_ACCZ_D` 0).
    pub d: T,
    /// Integrator limit `I_max` (throttle; `PSC_ACCZ_IMAX` 800 / 1000 = 0.8), raised to the hover
    /// throttle if lower, as upstream.
    pub imax: T,
    /// Error filter cut-off (Hz; `PSC_ACCZ_FLTE` 20; 0 = none).
    pub error_cutoff: T,
    /// Derivative filter cut-off (Hz; `PSC_ACCZ_FLTD` 0 = none).
    pub derivative_cutoff: T,
    /// The motors' throttle low-pass cut-off (Hz; `POSCONTROL_THROTTLE_CUTOFF_FREQ_HZ` 2; 0 = none).
    pub throttle_cutoff: T,
    /// Velocity-error filter cut-off of `_pid_vel_z` (Hz; `PSC_VELZ_FLTE` 5; 0 = none).
    pub velocity_error_cutoff: T,
    /// Velocity integrator limit (m/s²; `PSC_VELZ_IMAX` 1000 cm/s² = 10).
    pub velocity_imax: T,
}

impl<T: Real> Default for AccelPidParams<T> {
    fn default() -> Self {
        Self {
            p: lit(0.05),
            i: lit(0.1),
            d: T::zero(),
            imax: lit(0.8),
            error_cutoff: lit(20.0),
            derivative_cutoff: T::zero(),
            throttle_cutoff: lit(2.0),
            velocity_error_cutoff: lit(5.0),
            velocity_imax: lit(10.0),
        }
    }
}

impl<T: Real> AccelPidParams<T> {
    /// Checks every field (`p` > 0, the rest ≥ 0).
    pub fn validate(&self) -> Result<()> {
        check::positive(self.p).named("ardupilot_gains.accel_z.p")?;
        check::non_negative(self.i).named("ardupilot_gains.accel_z.i")?;
        check::non_negative(self.d).named("ardupilot_gains.accel_z.d")?;
        check::non_negative(self.imax).named("ardupilot_gains.accel_z.imax")?;
        check::non_negative(self.error_cutoff).named("ardupilot_gains.accel_z.error_cutoff")?;
        check::non_negative(self.derivative_cutoff)
            .named("ardupilot_gains.accel_z.derivative_cutoff")?;
        check::non_negative(self.throttle_cutoff)
            .named("ardupilot_gains.accel_z.throttle_cutoff")?;
        check::non_negative(self.velocity_error_cutoff)
            .named("ardupilot_gains.accel_z.velocity_error_cutoff")?;
        check::non_negative(self.velocity_imax).named("ardupilot_gains.accel_z.velocity_imax")
    }

    /// The same PID time-scaled by `k` (every rate × `k`): `i k`, `d / k`, every cut-off × `k`;
    /// `p` (a static throttle per acceleration) and the limits are kept.
    pub fn time_scaled(&self, k: T) -> Self {
        Self {
            i: self.i * k,
            d: self.d / k,
            error_cutoff: self.error_cutoff * k,
            derivative_cutoff: self.derivative_cutoff * k,
            throttle_cutoff: self.throttle_cutoff * k,
            velocity_error_cutoff: self.velocity_error_cutoff * k,
            ..*self
        }
    }
}

/// The gains of ArduCopter's vertical loop as flown (scaled to the airframe).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct VerticalGains<T: Real> {
    /// `K_pz` (s⁻¹).
    pub position_p: T,
    /// `K_vz` (s⁻¹).
    pub velocity_p: T,
    /// `K_iv` (s⁻²).
    pub velocity_i: T,
    /// The acceleration PID and filters.
    pub accel: AccelPidParams<T>,
}

impl<T: Real> VerticalGains<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.position_p).named("vertical.position_p")?;
        check::positive(self.velocity_p).named("vertical.velocity_p")?;
        check::non_negative(self.velocity_i).named("vertical.velocity_i")?;
        self.accel.validate()
    }
}

/// ArduPilot's low-pass gain `α = dt/(dt + 1/(2π f_c))`, 1 for `f_c = 0` (`get_filt_alpha`).
#[inline]
pub fn filter_alpha<T: Real>(cutoff: T, dt: T) -> T {
    if cutoff == T::zero() {
        T::one()
    } else {
        dt / (dt + T::one() / (lit::<T>(core::f64::consts::TAU) * cutoff))
    }
}

/// What one update of ArduCopter's vertical loop needs (up positive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerticalInput<T: Real> {
    /// Altitude error `p_d − p` (m, up).
    pub position_error: T,
    /// Desired climb rate `v_d` (m/s, up): the velocity feed-forward.
    pub desired_velocity: T,
    /// Measured climb rate `v` (m/s, up).
    pub velocity: T,
    /// Desired vertical acceleration `a_d` (m/s², up): the acceleration feed-forward.
    pub desired_acceleration: T,
    /// Measured vertical kinematic acceleration (m/s², up, gravity removed).
    pub measured_acceleration: T,
    /// Hover throttle `T_h` (dimensionless): `get_throttle_hover()`.
    pub throttle_hover: T,
    /// `cos φ cos θ` of the current attitude (dimensionless).
    pub cos_tilt: T,
    /// Whether the motors were limited (collective saturated) over the last interval:
    /// `limit.throttle_lower || limit.throttle_upper`.
    pub limited: bool,
    /// Time since the previous update (s).
    pub dt: T,
}

/// Every term of one update of ArduCopter's vertical loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerticalTerms<T: Real> {
    /// Velocity target `v_t` (m/s, up).
    pub velocity_target: T,
    /// Filtered velocity error `ē_v` (m/s).
    pub velocity_error: T,
    /// Acceleration target `a_t` (m/s², up).
    pub acceleration_target: T,
    /// Filtered acceleration error `ē_a` (m/s²).
    pub acceleration_error: T,
    /// Proportional throttle `K_pa ē_a` (dimensionless).
    pub p: T,
    /// Integrator `I_a` (throttle, dimensionless).
    pub i: T,
    /// Derivative throttle `K_da ḋ` (dimensionless).
    pub d: T,
    /// `thr = T_h + P + I + D`, the vertical throttle before the angle boost (dimensionless).
    pub throttle_out: T,
    /// The throttle after the angle boost (dimensionless).
    pub boosted: T,
    /// The throttle the motors fly after the 2 Hz low-pass, in `[0, 1]` (dimensionless).
    pub throttle: T,
}

/// ArduCopter's vertical loop with its state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArduCopterVertical<T: Real> {
    gains: VerticalGains<T>,
    /// `ē_v` (m/s).
    velocity_error: T,
    /// `I_v` (m/s²).
    velocity_integrator: T,
    /// `ē_a` (m/s²).
    acceleration_error: T,
    /// `ḋ` (m/s³).
    derivative: T,
    /// `I_a` (throttle).
    integrator: T,
    /// The motors' filtered throttle (dimensionless).
    throttle: T,
    /// The filters take their first input as it is.
    reset: bool,
}

impl<T: Real> ArduCopterVertical<T> {
    /// A loop at rest: integrators 0, filters reset on the first update.
    pub fn new(gains: VerticalGains<T>) -> Result<Self> {
        gains.validate()?;
        Ok(Self {
            gains,
            velocity_error: T::zero(),
            velocity_integrator: T::zero(),
            acceleration_error: T::zero(),
            derivative: T::zero(),
            integrator: T::zero(),
            throttle: T::zero(),
            reset: true,
        })
    }

    /// The gains.
    pub fn gains(&self) -> &VerticalGains<T> {
        &self.gains
    }

    /// The acceleration integrator `I_a` (throttle).
    pub fn integrator(&self) -> T {
        self.integrator
    }
}

/// `AC_PID::update_i`: integrate unless limited, where only a shrinking step is taken; clamp.
#[inline]
fn integrate<T: Real>(integrator: T, error: T, gain: T, limit: T, limited: bool, dt: T) -> T {
    if gain == T::zero() {
        return T::zero();
    }
    let zero = T::zero();
    let shrinks = (integrator > zero && error < zero) || (integrator < zero && error > zero);
    if !limited || shrinks {
        (integrator + error * gain * dt).max(-limit).min(limit)
    } else {
        integrator
    }
}

impl<T: Real> Estimator for ArduCopterVertical<T> {
    type Input = VerticalInput<T>;
    type Output = VerticalTerms<T>;
    type State = Self;

    fn evaluate(&self, x: &VerticalInput<T>) -> Result<(VerticalTerms<T>, Self)> {
        input::time_step(x.dt)?;
        for (name, v) in [
            ("position_error", x.position_error),
            ("desired_velocity", x.desired_velocity),
            ("velocity", x.velocity),
            ("desired_acceleration", x.desired_acceleration),
            ("acceleration", x.measured_acceleration),
            ("throttle_hover", x.throttle_hover),
            ("cos_tilt", x.cos_tilt),
        ] {
            input::finite(name, v)?;
        }
        let g = &self.gains;
        let a = &g.accel;
        let dt = x.dt;
        let mut next = *self;
        // position P → velocity target
        let velocity_target = g.position_p * x.position_error + x.desired_velocity;
        // velocity PID (AC_PID_Basic): filtered error, P + I
        let raw_velocity_error = velocity_target - x.velocity;
        next.velocity_error = if self.reset {
            raw_velocity_error
        } else {
            self.velocity_error
                + filter_alpha(a.velocity_error_cutoff, dt)
                    * (raw_velocity_error - self.velocity_error)
        };
        next.velocity_integrator = integrate(
            self.velocity_integrator,
            next.velocity_error,
            g.velocity_i,
            a.velocity_imax,
            x.limited,
            dt,
        );
        let acceleration_target =
            g.velocity_p * next.velocity_error + next.velocity_integrator + x.desired_acceleration;
        // acceleration PID (AC_PID)
        let raw_error = acceleration_target - x.measured_acceleration;
        if self.reset {
            next.acceleration_error = raw_error;
            next.derivative = T::zero();
        } else {
            next.acceleration_error = self.acceleration_error
                + filter_alpha(a.error_cutoff, dt) * (raw_error - self.acceleration_error);
            let derivative = (next.acceleration_error - self.acceleration_error) / dt;
            next.derivative = self.derivative
                + filter_alpha(a.derivative_cutoff, dt) * (derivative - self.derivative);
        }
        let imax = a.imax.max(x.throttle_hover);
        next.integrator = integrate(
            self.integrator,
            next.acceleration_error,
            a.i,
            imax,
            x.limited,
            dt,
        );
        let p = a.p * next.acceleration_error;
        let d = a.d * next.derivative;
        let throttle_out = x.throttle_hover + p + next.integrator + d;
        // angle boost, then the motors' throttle filter
        let one = T::one();
        let inverted = (lit::<T>(10.0) * x.cos_tilt).max(T::zero()).min(one);
        let boosted = throttle_out * inverted / x.cos_tilt.max(lit(0.1)).min(one);
        let filtered = if self.reset {
            boosted
        } else {
            self.throttle + filter_alpha(a.throttle_cutoff, dt) * (boosted - self.throttle)
        };
        next.throttle = filtered.max(T::zero()).min(one);
        next.reset = false;
        if !(next.throttle.is_finite()
            && next.integrator.is_finite()
            && next.derivative.is_finite()
            && next.velocity_integrator.is_finite()
            && boosted.is_finite())
        {
            return Err(Error::NonFinite {
                field: "vertical_law",
            });
        }
        Ok((
            VerticalTerms {
                velocity_target,
                velocity_error: next.velocity_error,
                acceleration_target,
                acceleration_error: next.acceleration_error,
                p,
                i: next.integrator,
                d,
                throttle_out,
                boosted,
                throttle: next.throttle,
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

    fn gains() -> VerticalGains<f64> {
        VerticalGains {
            position_p: 1.0,
            velocity_p: 5.0,
            velocity_i: 0.0,
            accel: AccelPidParams::default(),
        }
    }

    fn hover(k: usize) -> VerticalInput<f64> {
        VerticalInput {
            position_error: 0.1 * (k as f64 * 0.05).sin(),
            desired_velocity: 0.0,
            velocity: -0.05,
            desired_acceleration: 0.0,
            measured_acceleration: 0.2 * (k as f64 * 0.3).cos(),
            throttle_hover: 0.4,
            cos_tilt: 0.99,
            limited: k.is_multiple_of(11),
            dt: 0.01,
        }
    }

    #[test]
    fn first_update_is_the_unfiltered_pid_with_boost() {
        let v = ArduCopterVertical::new(gains()).unwrap();
        let x = VerticalInput {
            position_error: 0.2,
            velocity: 0.1,
            measured_acceleration: 0.3,
            ..hover(1)
        };
        let (t, _) = v.evaluate(&x).unwrap();
        // hand values: v_t = 0.2, e_v = 0.1, a_t = 0.5, e_a = 0.2, P = 0.01,
        // I = 0.1 · 0.2 · 0.01 = 2e-4, thr = 0.4102, boosted = thr / 0.99
        assert!((t.acceleration_target - 0.5).abs() < 1e-15);
        assert!((t.p - 0.01).abs() < 1e-15);
        assert!((t.i - 2e-4).abs() < 1e-15);
        assert!((t.throttle - 0.4102 / 0.99).abs() < 1e-15);
    }

    #[test]
    fn the_integrator_only_shrinks_while_limited_and_respects_imax() {
        // hand values: shrinking steps are taken, growing ones not
        assert_eq!(integrate(0.5, 1.0, 0.1, 0.8, true, 0.01), 0.5);
        assert_eq!(integrate(0.5, -1.0, 0.1, 0.8, true, 0.01), 0.5 - 0.001);
        assert_eq!(integrate(0.79999, 1.0, 0.1, 0.8, false, 0.01), 0.8);
        assert_eq!(integrate(0.5, 1.0, 0.0, 0.8, false, 0.01), 0.0);
    }

    #[test]
    fn follows_the_estimator_contract() {
        let v = ArduCopterVertical::new(gains()).unwrap();
        let inputs = (0..300).map(|k| match k % 23 {
            5 => VerticalInput {
                measured_acceleration: f64::NAN,
                ..hover(k)
            },
            9 => VerticalInput {
                dt: 0.0,
                ..hover(k)
            },
            _ => hover(k),
        });
        let accepted = contract::check(v, inputs, |v, out| v.throttle == out.throttle);
        assert!(accepted > 250 && accepted < 300, "{accepted}");
    }

    #[test]
    fn gains_are_validated_with_their_keys() {
        let bad = VerticalGains {
            accel: AccelPidParams {
                p: 0.0,
                ..Default::default()
            },
            ..gains()
        };
        assert!(matches!(
            bad.validate(),
            Err(Error::InvalidParameter {
                field: "ardupilot_gains.accel_z.p",
                ..
            })
        ));
        assert_eq!(filter_alpha(0.0, 0.01), 1.0);
        // hand value: 0.01 / (0.01 + 1/(2π 20))
        let alpha = filter_alpha(20.0, 0.01);
        assert!((alpha - 0.01 / (0.01 + 1.0 / (2.0 * core::f64::consts::PI * 20.0))).abs() < 1e-15);
    }
}
