//! Translational loop (paper §III-A, docs/DESIGN.md §4.2), run at 100 Hz.
//!
//! `e_p = p_d − p`, `e_v = v_d − v`,
//! `a_d = K_p e_p + K_v e_v − g e3 + p̈_d`, `F_d = m a_d − ΔF̂`.
//!
//! `K_p` (s⁻²) and `K_v` (s⁻¹) are **acceleration** gains: Table I's `diag(31.36, 31.36, 7.84)` and
//! `diag(11.2, 11.2, 5.6)` give critically damped error dynamics with natural frequencies 5.6 rad/s
//! (horizontal) and 2.8 rad/s (vertical). (The paper's proof writes `K_p/m`; the table only makes
//! sense in this form.)
//!
//! The collective thrust magnitude `f` is chosen by [`ThrustMagnitude`]; the default projects the
//! desired force on the current thrust axis, `f = −F_dᵀ Θ`, so with the VDO (`ΔF̂ = Δf̂ Θ`) the
//! lift
//! loss is compensated one-for-one: `f = −m a_dᵀ Θ + Δf̂`.

use nalgebra::Vector3;

use crate::check::{self, Named};
use crate::error::Result;
use crate::scalar::{Real, lit};

/// How the collective thrust magnitude `f` is obtained from the desired force `F_d`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ThrustMagnitude {
    /// `f = −F_dᵀ Θ`: the part of `F_d` the current thrust axis can produce (default; standard in
    /// geometric controllers, it does not over-thrust while the attitude is still turning).
    #[default]
    Projected,
    /// `f = ‖F_d‖`: the magnitude, as if the attitude were already `R_d`.
    Norm,
}

/// Gains of the translational loop.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct TranslationalParams<T: Real> {
    /// Position gain `K_p` (diagonal, s⁻²).
    pub kp: Vector3<T>,
    /// Velocity gain `K_v` (diagonal, s⁻¹).
    pub kv: Vector3<T>,
    /// How `f` is computed from `F_d`.
    pub thrust_magnitude: ThrustMagnitude,
    /// Integral gain `K_i` on the position error (diagonal, s⁻³); zero (the paper's baseline)
    /// disables
    /// the integrator.
    pub ki: Vector3<T>,
    /// Anti-windup: per-axis bound of the integral's acceleration `|K_i ∫e_p|` (m/s²); the default,
    /// `g`, lets the integrator cancel a lift loss up to the whole weight and no more.
    pub integral_limit: Vector3<T>,
}

impl<T: Real> Default for TranslationalParams<T> {
    fn default() -> Self {
        Self {
            kp: Vector3::new(lit(31.36), lit(31.36), lit(7.84)),
            kv: Vector3::new(lit(11.2), lit(11.2), lit(5.6)),
            thrust_magnitude: ThrustMagnitude::Projected,
            ki: Vector3::zeros(),
            integral_limit: Vector3::repeat(lit(9.81)),
        }
    }
}

impl<T: Real> TranslationalParams<T> {
    /// Checks every field (gains finite and > 0).
    pub fn validate(&self) -> Result<()> {
        check::each(&self.kp, check::positive).named("translational.kp")?;
        check::each(&self.kv, check::positive).named("translational.kv")?;
        check::each(&self.ki, check::non_negative).named("translational.ki")?;
        check::each(&self.integral_limit, check::non_negative).named("translational.integral_limit")
    }

    /// The PID comparator's gains: `K_i = K_p K_v / 10`, a tenth of the Routh–Hurwitz limit of
    /// `s³ + K_v s² + K_p s + K_i` (stable iff `K_i < K_p K_v`). For Table I,
    /// `K_i = diag(35.1, 35.1, 4.39)`
    /// s⁻³. The open loop `(K_v s² + K_p s + K_i)/s³` then crosses over at 5.64 rad/s (vertical;
    /// PD: 5.76)
    /// with 75.7° phase margin (PD: 76.3°): the same bandwidth and margins as the paper's baseline,
    /// plus
    /// integral action. Closed-loop poles (vertical): −3.87 and −0.87 ± 0.62i, so a constant lift
    /// loss is
    /// integrated out with a ~1.2 s time constant.
    pub fn with_integral(mut self) -> Self {
        self.ki = self.kp.component_mul(&self.kv) / lit::<T>(10.0);
        self
    }

    /// Advances the position-error integral `∫e_p` (m s) by `dt` with anti-windup: each axis is
    /// clamped so that `|K_i ∫e_p| ≤ integral_limit`.
    pub fn integrate(
        &self,
        integral: &Vector3<T>,
        position_error: &Vector3<T>,
        dt: T,
    ) -> Vector3<T> {
        let mut next = integral + position_error * dt;
        for ((x, ki), lim) in next
            .iter_mut()
            .zip(self.ki.iter())
            .zip(self.integral_limit.iter())
        {
            if *ki > T::zero() {
                let bound = *lim / *ki;
                *x = x.max(-bound).min(bound);
            } else {
                *x = T::zero();
            }
        }
        next
    }
}

/// Every term of one translational-loop evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TranslationalTerms<T: Real> {
    /// Position error `e_p = p_d − p` (m).
    pub position_error: Vector3<T>,
    /// Velocity error `e_v = v_d − v` (m/s).
    pub velocity_error: Vector3<T>,
    /// Integral contribution `K_i ∫e_p` to `a_d` (m/s²).
    pub integral_acceleration: Vector3<T>,
    /// Desired acceleration `a_d` (m/s²), including `−g e3`.
    pub acceleration: Vector3<T>,
    /// Disturbance compensation used, `ΔF̂` (N).
    pub disturbance: Vector3<T>,
    /// Desired force `F_d = m a_d − ΔF̂` (N, NED).
    pub force: Vector3<T>,
    /// Collective thrust command `f` (N, ≥ 0).
    pub thrust: T,
}

/// Evaluates the translational law for position `p` (m), velocity `v` (m/s), reference
/// `(p_d, v_d, p̈_d)`,
/// current thrust axis `Θ`, disturbance estimate `ΔF̂` (N), position-error integral `∫e_p` (m s),
/// mass `m` (kg) and gravity `g` (m/s²).
///
/// Pure function: the caller validates inputs.
#[allow(clippy::too_many_arguments)]
pub fn translational_law<T: Real>(
    params: &TranslationalParams<T>,
    mass: T,
    gravity: T,
    position: &Vector3<T>,
    velocity: &Vector3<T>,
    reference: &crate::vehicle::TrajectoryPoint<T>,
    thrust_axis: &Vector3<T>,
    disturbance: &Vector3<T>,
    integral: &Vector3<T>,
) -> TranslationalTerms<T> {
    let position_error = reference.position - position;
    let velocity_error = reference.velocity - velocity;
    let integral_acceleration = params.ki.component_mul(integral);
    let mut acceleration = params.kp.component_mul(&position_error)
        + params.kv.component_mul(&velocity_error)
        + integral_acceleration
        + reference.acceleration;
    acceleration.z -= gravity;
    let force = acceleration * mass - disturbance;
    let thrust = match params.thrust_magnitude {
        ThrustMagnitude::Projected => (-force.dot(thrust_axis)).max(T::zero()),
        ThrustMagnitude::Norm => force.norm(),
    };
    TranslationalTerms {
        position_error,
        velocity_error,
        integral_acceleration,
        acceleration,
        disturbance: *disturbance,
        force,
        thrust,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::TrajectoryPoint;
    use approx::assert_relative_eq;

    #[test]
    fn hover_at_reference_needs_exactly_the_weight() {
        let p = TranslationalParams::<f64>::default();
        let r = TrajectoryPoint::hold(Vector3::new(1.0, 2.0, -3.0), 0.0);
        let out = translational_law(
            &p,
            2.8,
            9.81,
            &r.position,
            &Vector3::zeros(),
            &r,
            &Vector3::z(),
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        assert_relative_eq!(
            out.force,
            Vector3::new(0.0, 0.0, -2.8 * 9.81),
            epsilon = 1e-12
        );
        assert_relative_eq!(out.thrust, 2.8 * 9.81, epsilon = 1e-12);
    }

    #[test]
    fn lift_loss_estimate_adds_one_for_one() {
        let p = TranslationalParams::<f64>::default();
        let r = TrajectoryPoint::hold(Vector3::zeros(), 0.0);
        let axis = Vector3::new(0.1, -0.2, 0.97).normalize();
        let law = |disturbance: &Vector3<f64>| {
            translational_law(
                &p,
                2.8,
                9.81,
                &Vector3::zeros(),
                &Vector3::zeros(),
                &r,
                &axis,
                disturbance,
                &Vector3::zeros(),
            )
        };
        let (base, comp) = (law(&Vector3::zeros()), law(&(axis * 3.0)));
        assert_relative_eq!(comp.thrust - base.thrust, 3.0, epsilon = 1e-12);
    }

    #[test]
    fn gains_act_on_errors() {
        let p = TranslationalParams::<f64>::default();
        let r = TrajectoryPoint::hold(Vector3::zeros(), 0.0);
        // position error (1, 0, −0.5) m, velocity error (0, −0.2, 0) m/s, no gravity, m = 1 kg
        let law = |params: &TranslationalParams<f64>| {
            translational_law(
                params,
                1.0,
                0.0,
                &Vector3::new(-1.0, 0.0, 0.5),
                &Vector3::new(0.0, 0.2, 0.0),
                &r,
                &Vector3::z(),
                &Vector3::zeros(),
                &Vector3::zeros(),
            )
        };
        let out = law(&p);
        assert_relative_eq!(
            out.acceleration,
            Vector3::new(31.36, -11.2 * 0.2, -7.84 * 0.5),
            epsilon = 1e-12
        );
        let out2 = law(&TranslationalParams {
            thrust_magnitude: ThrustMagnitude::Norm,
            ..p
        });
        assert_relative_eq!(out2.thrust, out2.force.norm(), epsilon = 1e-12);
    }

    #[test]
    fn validation_names_field() {
        let p = TranslationalParams::<f64> {
            kp: Vector3::new(1.0, -1.0, 1.0),
            ..Default::default()
        };
        assert!(matches!(
            p.validate(),
            Err(crate::Error::InvalidParameter {
                field: "translational.kp",
                ..
            })
        ));
    }
}
