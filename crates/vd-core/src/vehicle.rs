//! Rigid-body parameters, state and trajectory reference shared by the loops.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::check::{self, Named};
use crate::error::{Error, Expected, Result};
use crate::input;
use crate::scalar::{Real, lit, to_f64};

/// Mass properties of the vehicle as the controller knows them.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct VehicleParams<T: Real> {
    /// Mass `m` (kg).
    pub mass: T,
    /// Gravitational acceleration `g` (m/s²), acting along `+z` of the NED earth frame.
    pub gravity: T,
    /// Inertia matrix `J` in the body frame (kg m²); symmetric positive definite.
    pub inertia: Matrix3<T>,
}

impl<T: Real> Default for VehicleParams<T> {
    fn default() -> Self {
        Self {
            mass: lit(2.8),
            gravity: lit(9.81),
            inertia: Matrix3::from_diagonal(&Vector3::new(lit(0.045), lit(0.045), lit(0.08))),
        }
    }
}

impl<T: Real> VehicleParams<T> {
    /// Checks every field (`J` must be finite, symmetric and positive definite).
    pub fn validate(&self) -> Result<()> {
        check::positive(self.mass).named("vehicle.mass")?;
        check::positive(self.gravity).named("vehicle.gravity")?;
        self.inverse_inertia().map(|_| ())
    }

    /// `J⁻¹` (1/(kg m²)); fails unless `J` is finite, symmetric and positive definite.
    pub fn inverse_inertia(&self) -> Result<Matrix3<T>> {
        let j = &self.inertia;
        let bad = |value: T| Error::InvalidParameter {
            field: "vehicle.inertia",
            value: to_f64(value),
            expected: Expected::Described("finite, symmetric, positive definite"),
        };
        if let Some(x) = j.iter().find(|x| !x.is_finite()) {
            return Err(bad(*x));
        }
        let asym = (j - j.transpose()).abs().max();
        if asym > lit::<T>(1e-9) * j.abs().max() {
            return Err(bad(asym));
        }
        let chol = j.cholesky().ok_or_else(|| bad(j.determinant()))?;
        Ok(chol.inverse())
    }

    /// The weight `m g` (N).
    pub fn weight(&self) -> T {
        self.mass * self.gravity
    }
}

/// A 3×3 matrix (the inertia `J` or `J⁻¹`) for products with vectors. When every off-diagonal
/// entry is zero (principal axes, as the default `J`; checked at construction, not assumed), `M v`
/// is evaluated as the component-wise product with the diagonal: the same value as the full
/// product, whose products with the zero entries are exact zeros that change at most the sign of a
/// zero component (and a non-finite `v` gives a non-finite result either way).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Matrix3Product<T: Real> {
    matrix: Matrix3<T>,
    diagonal: Option<Vector3<T>>,
}

impl<T: Real> Matrix3Product<T> {
    /// Wraps `matrix`, detecting a diagonal one.
    pub(crate) fn new(matrix: Matrix3<T>) -> Self {
        let off_diagonal_zero = matrix
            .iter()
            .enumerate()
            // column-major: entry k is (k % 3, k / 3), on the diagonal for k = 0, 4, 8
            .all(|(k, x)| k % 4 == 0 || *x == T::zero());
        Self {
            matrix,
            diagonal: off_diagonal_zero.then(|| matrix.diagonal()),
        }
    }

    /// `true` if the products use the diagonal only.
    #[cfg(test)]
    pub(crate) fn is_diagonal(&self) -> bool {
        self.diagonal.is_some()
    }

    /// `M v`.
    #[inline(always)]
    pub(crate) fn mul(&self, v: &Vector3<T>) -> Vector3<T> {
        match &self.diagonal {
            Some(d) => d.component_mul(v),
            None => self.matrix * v,
        }
    }
}

/// The state estimate a flight stack hands to the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState<T: Real> {
    /// Position `p` in the NED earth frame (m).
    pub position: Vector3<T>,
    /// Velocity `v` in the NED earth frame (m/s).
    pub velocity: Vector3<T>,
    /// Attitude `R` (body FRD → earth NED) as a unit quaternion.
    pub attitude: UnitQuaternion<T>,
    /// Body rate `ω` in the body frame (rad/s).
    pub body_rate: Vector3<T>,
}

impl<T: Real> VehicleState<T> {
    /// At rest, level, heading north, at `position` (m, NED).
    pub fn at_rest(position: Vector3<T>) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            body_rate: Vector3::zeros(),
        }
    }

    /// Checks that every value is finite and the quaternion is unit-norm.
    pub fn validate(&self) -> Result<()> {
        // the common case at once: every vector finite leaves only the quaternion to check;
        // otherwise the field-by-field checks below find the same first error
        if input::all_finite([&self.position, &self.velocity, &self.body_rate]) {
            return input::unit_quaternion("state.attitude", &self.attitude);
        }
        input::finite_vec("state.position", &self.position)?;
        input::finite_vec("state.velocity", &self.velocity)?;
        input::unit_quaternion("state.attitude", &self.attitude)?;
        input::finite_vec("state.body_rate", &self.body_rate)
    }
}

/// One sample of the desired trajectory (NED), with the derivatives the feed-forward needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryPoint<T: Real> {
    /// Desired position `p_d` (m).
    pub position: Vector3<T>,
    /// Desired velocity `v_d = ṗ_d` (m/s).
    pub velocity: Vector3<T>,
    /// Desired acceleration `p̈_d` (m/s²).
    pub acceleration: Vector3<T>,
    /// Desired jerk `p⃛_d` (m/s³), used for the attitude-rate feed-forward.
    pub jerk: Vector3<T>,
    /// Desired yaw `ψ_d` (rad).
    pub yaw: T,
    /// Desired yaw rate `ψ̇_d` (rad/s).
    pub yaw_rate: T,
}

impl TrajectoryPoint<f64> {
    /// The same sample in scalar `T` (exact for `f64`, rounded for `f32`).
    pub fn cast<T: Real>(&self) -> TrajectoryPoint<T> {
        TrajectoryPoint {
            position: self.position.cast(),
            velocity: self.velocity.cast(),
            acceleration: self.acceleration.cast(),
            jerk: self.jerk.cast(),
            yaw: nalgebra::convert(self.yaw),
            yaw_rate: nalgebra::convert(self.yaw_rate),
        }
    }
}

impl<T: Real> TrajectoryPoint<T> {
    /// Hold `position` (m) at yaw `yaw` (rad).
    pub fn hold(position: Vector3<T>, yaw: T) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            jerk: Vector3::zeros(),
            yaw,
            yaw_rate: T::zero(),
        }
    }

    /// Checks that every value is finite.
    pub fn validate(&self) -> Result<()> {
        // the common case at once (one probe over every component); the field-by-field checks
        // below name the first non-finite field
        let yaw = Vector3::new(self.yaw, self.yaw_rate, T::zero());
        if input::all_finite([
            &self.position,
            &self.velocity,
            &self.acceleration,
            &self.jerk,
            &yaw,
        ]) {
            return Ok(());
        }
        input::finite_vec("reference.position", &self.position)?;
        input::finite_vec("reference.velocity", &self.velocity)?;
        input::finite_vec("reference.acceleration", &self.acceleration)?;
        input::finite_vec("reference.jerk", &self.jerk)?;
        input::finite("reference.yaw", self.yaw)?;
        input::finite("reference.yaw_rate", self.yaw_rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_products_match_the_full_product() {
        let p = VehicleParams::<f64>::default();
        let (j, ji) = (p.inertia, p.inverse_inertia().unwrap());
        let (pj, pji) = (Matrix3Product::new(j), Matrix3Product::new(ji));
        assert!(pj.is_diagonal() && pji.is_diagonal());
        let general = Matrix3::new(0.05, 0.001, -0.002, 0.001, 0.04, 0.0, -0.002, 0.0, 0.08);
        let pg = Matrix3Product::new(general);
        assert!(!pg.is_diagonal());
        for v in [
            Vector3::new(0.3, -0.2, 0.1),
            Vector3::new(-7.5e3, 1e-300, 0.0),
            Vector3::new(0.0, -0.0, 2.5),
        ] {
            assert_eq!(pj.mul(&v), j * v);
            assert_eq!(pji.mul(&v), ji * v);
            assert_eq!(pg.mul(&v), general * v);
        }
    }

    #[test]
    fn inertia_validation() {
        let mut p = VehicleParams::<f64>::default();
        assert!(p.validate().is_ok());
        let ji = p.inverse_inertia().unwrap();
        assert!((ji * p.inertia - Matrix3::identity()).norm() < 1e-12);
        p.inertia[(0, 1)] = 0.01; // asymmetric
        assert!(matches!(
            p.validate(),
            Err(Error::InvalidParameter {
                field: "vehicle.inertia",
                ..
            })
        ));
        p.inertia = Matrix3::from_diagonal(&Vector3::new(0.1, -0.1, 0.1));
        assert!(p.validate().is_err());
        p.inertia = Matrix3::identity() * f64::NAN;
        assert!(p.validate().is_err());
        let p = VehicleParams::<f64> {
            mass: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            p.validate(),
            Err(Error::InvalidParameter {
                field: "vehicle.mass",
                ..
            })
        ));
    }
}
