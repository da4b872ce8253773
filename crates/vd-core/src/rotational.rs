//! Rotational loop (paper §III-C-1, docs/DESIGN.md §4.6), run at 500 Hz.
//!
//! `e_η = η_d − η` (each angle wrapped to (−π, π]), `q_d = ω_d + C⁻¹ K_η e_η`, `e_q = q_d − ω`,
//! `α_d = ĝ (K_pp e_q + K_ii ∫_{t0}^{t} e_q)`, `τ_d = J α_d − τ̂_dis + ω×Jω`.
//!
//! `ĝ` is the torque-authority gain (1 in the paper's law). A lift loss `Δf` of the collective `f`
//! (voltage sag, coaxial loss) removes the same fraction of every *differential* thrust, so the
//! rate
//! loop's gain is really `K_pp (f − Δf)/f`; the cascade can set `ĝ = f/(f − Δf̂)` from the force
//! observer ([`crate::TorqueAuthority`], docs/VDO_AXIS_COUPLING.md).
//!
//! `C⁻¹` is evaluated in closed form ([`crate::frames::euler_rate_matrix_inverse`]); it is regular
//! at
//! `θ = ±90°` where `C` is not. `K_η` is not given in the paper: the default `diag(12, 12, 6)` s⁻¹
//! is
//! our choice (attitude bandwidth well inside the rate loop's). The integrator is held until `t0`,
//! the SMO's convergence time, and clamped per axis to `±integral_limit` (anti-windup).

use nalgebra::{Matrix3, Vector3};

use crate::check::{self, Named};
use crate::error::Result;
use crate::frames::{EulerRateInverse, euler_with_rate_terms, wrap_angle};
use crate::input;
use crate::scalar::{Real, lit, max, min};
use crate::vehicle::Matrix3Product;

/// Gains of the rotational loop.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct RotationalParams<T: Real> {
    /// Attitude gain `K_η` (diagonal, s⁻¹).
    pub k_eta: Vector3<T>,
    /// Rate proportional gain `K_pp` (diagonal, s⁻¹).
    pub kpp: Vector3<T>,
    /// Rate integral gain `K_ii` (diagonal, s⁻²).
    pub kii: Vector3<T>,
    /// Time `t0` after the first tick before the integrator starts (s).
    pub integrator_delay: T,
    /// Per-axis bound of `∫ e_q` (rad).
    pub integral_limit: Vector3<T>,
}

impl<T: Real> Default for RotationalParams<T> {
    fn default() -> Self {
        Self {
            k_eta: Vector3::new(lit(12.0), lit(12.0), lit(6.0)),
            kpp: Vector3::new(lit(32.0), lit(32.0), lit(24.0)),
            kii: Vector3::new(lit(5.0), lit(5.0), lit(5.0)),
            integrator_delay: lit(0.5),
            integral_limit: Vector3::repeat(lit(1.0)),
        }
    }
}

impl<T: Real> RotationalParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::each(&self.k_eta, check::positive).named("rotational.k_eta")?;
        check::each(&self.kpp, check::positive).named("rotational.kpp")?;
        check::each(&self.kii, check::non_negative).named("rotational.kii")?;
        check::non_negative(self.integrator_delay).named("rotational.integrator_delay")?;
        check::each(&self.integral_limit, check::non_negative).named("rotational.integral_limit")
    }
}

/// Every term of one rotational-loop evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationalOutput<T: Real> {
    /// Measured Euler angles `η` (rad).
    pub euler: Vector3<T>,
    /// Attitude error `e_η` (rad, wrapped).
    pub attitude_error: Vector3<T>,
    /// Rate reference `q_d` (rad/s).
    pub rate_reference: Vector3<T>,
    /// Rate error `e_q` (rad/s).
    pub rate_error: Vector3<T>,
    /// Integral `∫_{t0} e_q` after this tick (rad).
    pub integral: Vector3<T>,
    /// Time since the first tick, after this tick (s).
    pub elapsed: T,
    /// Desired angular acceleration `α_d = ĝ (K_pp e_q + K_ii ∫e_q)` (rad/s²).
    pub angular_acceleration: Vector3<T>,
    /// Torque-authority gain `ĝ` used (1 = the paper's law).
    pub authority_gain: T,
    /// Gyroscopic compensation `ω×Jω` (N m).
    pub gyroscopic: Vector3<T>,
    /// Disturbance compensation used, `τ̂_dis` (N m).
    pub disturbance: Vector3<T>,
    /// Desired torque `τ_d` (N m).
    pub torque: Vector3<T>,
}

/// The rotational controller (holds the integrator and the time since start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationalController<T: Real> {
    params: RotationalParams<T>,
    inertia: Matrix3Product<T>,
    integral: Vector3<T>,
    elapsed: T,
}

/// Inputs of one rotational tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationalInput<T: Real> {
    /// Measured attitude.
    pub attitude: nalgebra::UnitQuaternion<T>,
    /// Measured body rate `ω` (rad/s).
    pub body_rate: Vector3<T>,
    /// Desired Euler angles `η_d` (rad).
    pub euler_reference: Vector3<T>,
    /// Desired body rate `ω_d` (rad/s).
    pub rate_feed_forward: Vector3<T>,
    /// Torque-disturbance estimate `τ̂_dis` (N m).
    pub disturbance: Vector3<T>,
    /// Torque-authority gain `ĝ > 0` on `α_d` (1 = the paper's law).
    pub authority_gain: T,
    /// Time since the previous tick (s).
    pub dt: T,
}

impl<T: Real> RotationalController<T> {
    /// A controller for a body of inertia `inertia` (kg m²).
    pub fn new(params: RotationalParams<T>, inertia: Matrix3<T>) -> Result<Self> {
        params.validate()?;
        crate::vehicle::VehicleParams {
            inertia,
            ..Default::default()
        }
        .inverse_inertia()?;
        Ok(Self {
            params,
            inertia: Matrix3Product::new(inertia),
            integral: Vector3::zeros(),
            elapsed: T::zero(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &RotationalParams<T> {
        &self.params
    }

    /// The integral state `∫ e_q` (rad).
    pub fn integral(&self) -> Vector3<T> {
        self.integral
    }

    /// Time accumulated over all ticks (s).
    pub fn elapsed(&self) -> T {
        self.elapsed
    }

    /// Clears the integrator and the clock.
    pub fn reset(&mut self) {
        self.integral = Vector3::zeros();
        self.elapsed = T::zero();
    }

    /// One tick.
    pub fn update(&mut self, input: &RotationalInput<T>) -> Result<RotationalOutput<T>> {
        input::time_step(input.dt)?;
        input::unit_quaternion("attitude", &input.attitude)?;
        input::finite_vec("body_rate", &input.body_rate)?;
        input::finite_vec("euler_reference", &input.euler_reference)?;
        input::finite_vec("rate_feed_forward", &input.rate_feed_forward)?;
        input::finite_vec("disturbance", &input.disturbance)?;
        check::positive(input.authority_gain).named("authority_gain")?;
        let out = self.evaluate(input)?;
        self.commit(&out);
        Ok(out)
    }

    /// Commits the integrator and clock of an output returned by
    /// [`RotationalController::evaluate`].
    pub(crate) fn commit(&mut self, out: &RotationalOutput<T>) {
        self.integral = out.integral;
        self.elapsed = out.elapsed;
    }

    /// The tick without committing it. The caller has validated `input` (as
    /// [`RotationalController::update`] does); a non-finite torque is still an error.
    #[inline]
    pub(crate) fn evaluate(&self, input: &RotationalInput<T>) -> Result<RotationalOutput<T>> {
        let out = self.evaluate_unchecked(
            input,
            &euler_with_rate_terms(&input.attitude),
            &self.gyroscopic(&input.body_rate),
        );
        input::finite_vec("rotational.torque", &out.torque)?;
        Ok(out)
    }

    /// `ω×Jω` (N m) for body rate `ω` (rad/s), with the controller's inertia.
    #[inline(always)]
    pub(crate) fn gyroscopic(&self, body_rate: &Vector3<T>) -> Vector3<T> {
        body_rate.cross(&self.inertia.mul(body_rate))
    }

    /// The tick without committing it and without the finiteness check of the torque: `input` is
    /// validated, `attitude` is [`euler_with_rate_terms`] of its attitude and `gyroscopic` is
    /// [`RotationalController::gyroscopic`] of its body rate (the cascade computes the Euler angles
    /// first, before anything is live in the vector registers that the libm calls clobber). The
    /// caller must check `torque` (the cascade checks the torque times the battery scale, which is
    /// non-finite whenever the torque is). Always inlined, so that the output is built in place.
    #[inline(always)]
    pub(crate) fn evaluate_unchecked(
        &self,
        input: &RotationalInput<T>,
        attitude: &(Vector3<T>, EulerRateInverse<T>),
        gyroscopic: &Vector3<T>,
    ) -> RotationalOutput<T> {
        let p = &self.params;
        let w = input.body_rate;
        let (euler, c_inv) = *attitude;
        let attitude_error = (input.euler_reference - euler).map(wrap_angle);
        let rate_reference =
            input.rate_feed_forward + c_inv.apply(&p.k_eta.component_mul(&attitude_error));
        let rate_error = rate_reference - w;
        let elapsed = self.elapsed + input.dt;
        let mut integral = self.integral;
        if elapsed > p.integrator_delay {
            // plain comparisons: every operand is finite
            let since = elapsed - p.integrator_delay;
            let active = min(since, input.dt);
            integral += rate_error * active;
            for (x, lim) in integral.iter_mut().zip(p.integral_limit.iter()) {
                // lim ≥ 0: the same value as clamping, but for the sign of a zero at the bound
                *x = min(max(*x, -*lim), *lim);
            }
        }
        // ĝ = 1 (the paper's law) leaves every bit as it was: x · 1 = x
        let angular_acceleration = (p.kpp.component_mul(&rate_error)
            + p.kii.component_mul(&integral))
            * input.authority_gain;
        let torque = self.inertia.mul(&angular_acceleration) - input.disturbance + gyroscopic;
        RotationalOutput {
            elapsed,
            euler,
            attitude_error,
            rate_reference,
            rate_error,
            integral,
            angular_acceleration,
            authority_gain: input.authority_gain,
            gyroscopic: *gyroscopic,
            disturbance: input.disturbance,
            torque,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::UnitQuaternion;

    fn ctrl() -> RotationalController<f64> {
        RotationalController::new(
            RotationalParams::default(),
            Matrix3::from_diagonal(&Vector3::new(0.045, 0.045, 0.08)),
        )
        .unwrap()
    }

    fn input(dt: f64) -> RotationalInput<f64> {
        RotationalInput {
            attitude: UnitQuaternion::identity(),
            body_rate: Vector3::zeros(),
            euler_reference: Vector3::new(0.1, 0.0, 0.0),
            rate_feed_forward: Vector3::zeros(),
            disturbance: Vector3::zeros(),
            authority_gain: 1.0,
            dt,
        }
    }

    #[test]
    fn authority_gain_multiplies_the_angular_acceleration_and_nothing_else() {
        let (mut a, mut b) = (ctrl(), ctrl());
        let mut i = input(0.002);
        i.body_rate = Vector3::new(0.3, -0.2, 0.1);
        i.disturbance = Vector3::new(0.01, 0.02, -0.03);
        let one = a.update(&i).unwrap();
        let two = b
            .update(&RotationalInput {
                authority_gain: 2.0,
                ..i
            })
            .unwrap();
        assert_eq!(two.angular_acceleration, one.angular_acceleration * 2.0);
        assert_eq!((one.authority_gain, two.authority_gain), (1.0, 2.0));
        assert_eq!(two.rate_error, one.rate_error);
        assert_eq!(two.integral, one.integral);
        // τ_d = J α_d − τ̂_dis + ω×Jω, with the gyroscopic and disturbance terms not scaled
        let j = Matrix3::from_diagonal(&Vector3::new(0.045, 0.045, 0.08));
        let expected = j * two.angular_acceleration - i.disturbance + two.gyroscopic;
        assert_relative_eq!(two.torque, expected, epsilon = 1e-15);
        // a non-positive gain is an input error
        for bad in [0.0, -1.0, f64::NAN] {
            let e = ctrl()
                .update(&RotationalInput {
                    authority_gain: bad,
                    ..i
                })
                .unwrap_err();
            assert!(
                matches!(
                    e,
                    crate::Error::InvalidParameter {
                        field: "authority_gain",
                        ..
                    }
                ),
                "{e:?}"
            );
        }
    }

    #[test]
    fn integrator_is_held_until_t0() {
        let mut c = ctrl();
        for _ in 0..249 {
            c.update(&input(0.002)).unwrap();
        }
        assert_eq!(c.integral(), Vector3::zeros());
        // tick 250 ends at 0.5 s: still held; tick 251 integrates one dt
        c.update(&input(0.002)).unwrap();
        assert!(c.integral().norm() < 1e-12);
        let out = c.update(&input(0.002)).unwrap();
        assert_relative_eq!(out.integral.x, out.rate_error.x * 0.002, epsilon = 1e-9);
    }

    #[test]
    fn golden_torque_at_level() {
        // hand computation: e_η = (0.1,0,0), C⁻¹ = I, q_d = (1.2,0,0), α = 32·1.2 = 38.4, τ = 0.045·38.4
        let mut c = ctrl();
        let out = c.update(&input(0.002)).unwrap();
        assert_relative_eq!(
            out.rate_reference,
            Vector3::new(1.2, 0.0, 0.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            out.torque,
            Vector3::new(0.045 * 38.4, 0.0, 0.0),
            epsilon = 1e-12
        );
    }

    #[test]
    fn yaw_error_is_wrapped() {
        let mut c = ctrl();
        let mut i = input(0.002);
        i.attitude = UnitQuaternion::from_euler_angles(0.0, 0.0, 3.1);
        i.euler_reference = Vector3::new(0.0, 0.0, -3.1);
        let out = c.update(&i).unwrap();
        assert_relative_eq!(
            out.attitude_error.z,
            2.0 * core::f64::consts::PI - 6.2,
            epsilon = 1e-9
        );
    }

    #[test]
    fn errors_leave_state_unchanged() {
        let mut c = ctrl();
        for _ in 0..400 {
            c.update(&input(0.002)).unwrap();
        }
        let before = c;
        let mut bad = input(0.002);
        bad.body_rate.x = f64::NAN;
        assert!(c.update(&bad).is_err());
        assert!(c.update(&input(-0.002)).is_err());
        assert!(c.update(&input(0.0)).is_err());
        assert_eq!(c, before);
    }
}
