//! Frames, attitude parameterisations and the kinematic helpers of the paper.
//!
//! * Earth frame `E`: NED (x north, y east, z down). Body frame `B`: FRD (x forward, y right, z
//!   down).
//! * `R` maps body to earth. Euler angles `η = [φ, θ, ψ]` (roll, pitch, yaw; rad) are ZYX:
//!   `R = Rz(ψ) Ry(θ) Rx(φ)` — the same convention as nalgebra's `from_euler_angles`.
//! * `Θ = R e3` is the body z axis in the earth frame (paper eq. for `ΔF`):
//!   `Θ = [cψ sθ cφ + sψ sφ, sψ sθ cφ − cψ sφ, cθ cφ]ᵀ`. The thrust force is `F = −f Θ`.
//! * `η̇ = C ω` with `C` the Euler-rate matrix; the controller only ever needs `C⁻¹`, which is
//!   regular everywhere and is evaluated in closed form ([`euler_rate_matrix_inverse`]).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::scalar::Real;

/// `Θ = R e3`: the body z axis (thrust axis, pointing down through the rotors) in the earth frame.
#[inline]
pub fn thrust_axis<T: Real>(attitude: &UnitQuaternion<T>) -> Vector3<T> {
    attitude.transform_vector(&Vector3::z())
}

/// `Θ(η)` evaluated from Euler angles with the paper's closed form.
#[inline]
pub fn thrust_axis_from_euler<T: Real>(euler: &Vector3<T>) -> Vector3<T> {
    let (sphi, cphi) = euler.x.sin_cos();
    let (stheta, ctheta) = euler.y.sin_cos();
    let (spsi, cpsi) = euler.z.sin_cos();
    Vector3::new(
        cpsi * stheta * cphi + spsi * sphi,
        spsi * stheta * cphi - cpsi * sphi,
        ctheta * cphi,
    )
}

/// `Θ̇ = R (ω × e3) = R [ω_y, −ω_x, 0]ᵀ` for body rate `ω` (rad/s): the rate of the thrust axis
/// (1/s).
#[inline]
pub fn thrust_axis_rate<T: Real>(
    attitude: &UnitQuaternion<T>,
    body_rate: &Vector3<T>,
) -> Vector3<T> {
    attitude.transform_vector(&Vector3::new(body_rate.y, -body_rate.x, T::zero()))
}

/// Euler angles `[φ, θ, ψ]` (rad, ZYX) of an attitude; `θ ∈ [−π/2, π/2]`, `φ, ψ ∈ (−π, π]`.
#[inline]
pub fn euler_from_quaternion<T: Real>(attitude: &UnitQuaternion<T>) -> Vector3<T> {
    euler_with_rate_matrix_inverse(attitude).0
}

/// Euler angles `[φ, θ, ψ]` and `C⁻¹(η)` together, from the quaternion's rotation-matrix entries:
/// `θ = asin(−R₃₁)`, `φ = atan2(R₃₂, R₃₃)`, `ψ = atan2(R₂₁, R₁₁)`, and `sθ = −R₃₁`,
/// `cθ = √(R₃₂² + R₃₃²)`, `sφ = R₃₂/cθ`, `cφ = R₃₃/cθ` — no trigonometric calls beyond the three
/// inverse ones. At gimbal lock (`cθ < √ε`) the roll is undefined and `φ = 0` is used (as nalgebra
/// does).
#[inline]
pub fn euler_with_rate_matrix_inverse<T: Real>(
    attitude: &UnitQuaternion<T>,
) -> (Vector3<T>, Matrix3<T>) {
    let (euler, c) = euler_with_rate_terms(attitude);
    (euler, c.matrix())
}

/// `C⁻¹(η)` by its non-trivial entries, `[[1, 0, −sθ], [0, cφ, sφ cθ], [0, −sφ, cφ cθ]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EulerRateInverse<T> {
    /// `sθ`
    stheta: T,
    /// `cθ`
    ctheta: T,
    /// `sφ`
    sphi: T,
    /// `cφ`
    cphi: T,
}

impl<T: Real> EulerRateInverse<T> {
    /// The full matrix.
    #[inline(always)]
    pub(crate) fn matrix(&self) -> Matrix3<T> {
        let (o, zr) = (T::one(), T::zero());
        Matrix3::new(
            o,
            zr,
            -self.stheta, //
            zr,
            self.cphi,
            self.sphi * self.ctheta, //
            zr,
            -self.sphi,
            self.cphi * self.ctheta,
        )
    }

    /// `C⁻¹ v`, skipping the structural zeros and ones (the products `0·v`, `1·v` are exact, so
    /// this differs from the full product at most in the sign of an exactly zero component).
    #[inline(always)]
    pub(crate) fn apply(&self, v: &Vector3<T>) -> Vector3<T> {
        Vector3::new(
            v.x + -self.stheta * v.z,
            self.cphi * v.y + self.sphi * self.ctheta * v.z,
            -self.sphi * v.y + self.cphi * self.ctheta * v.z,
        )
    }
}

/// [`euler_with_rate_matrix_inverse`] with `C⁻¹` by its non-trivial entries.
#[inline(always)]
pub(crate) fn euler_with_rate_terms<T: Real>(
    attitude: &UnitQuaternion<T>,
) -> (Vector3<T>, EulerRateInverse<T>) {
    let q = attitude.quaternion();
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let (one, two) = (T::one(), crate::scalar::lit::<T>(2.0));
    let r20 = two * (x * z - w * y);
    let r21 = two * (y * z + w * x);
    let r22 = one - two * (x * x + y * y);
    let r10 = two * (x * y + w * z);
    let r00 = one - two * (y * y + z * z);
    let stheta = (-r20).max(-one).min(one);
    let ctheta = (r21 * r21 + r22 * r22).sqrt();
    let pitch = stheta.asin();
    let (roll, yaw, sphi, cphi) = if ctheta > T::default_epsilon().sqrt() {
        (r21.atan2(r22), r10.atan2(r00), r21 / ctheta, r22 / ctheta)
    } else {
        // gimbal lock: roll folded into yaw (as nalgebra does)
        // with φ = 0, R = Rz(ψ) Ry(±π/2) gives R₁₂ = −sψ, R₂₂ = cψ
        let r01 = two * (x * y - w * z);
        let r11 = one - two * (x * x + z * z);
        let yaw = (-r01).atan2(r11);
        (T::zero(), yaw, T::zero(), one)
    };
    (
        Vector3::new(roll, pitch, yaw),
        EulerRateInverse {
            stheta,
            ctheta,
            sphi,
            cphi,
        },
    )
}

/// The attitude with Euler angles `[φ, θ, ψ]` (rad, ZYX).
#[inline]
pub fn quaternion_from_euler<T: Real>(euler: &Vector3<T>) -> UnitQuaternion<T> {
    UnitQuaternion::from_euler_angles(euler.x, euler.y, euler.z)
}

/// The rotation matrix `R = Rz(ψ) Ry(θ) Rx(φ)`.
#[inline]
pub fn rotation_from_euler<T: Real>(euler: &Vector3<T>) -> Rotation3<T> {
    Rotation3::from_euler_angles(euler.x, euler.y, euler.z)
}

/// `C⁻¹(η)`, the map from Euler-angle rates to body rates, `ω = C⁻¹ η̇`, in closed form:
/// `[[1, 0, −sθ], [0, cφ, sφ cθ], [0, −sφ, cφ cθ]]`. Regular for every attitude (unlike `C`).
#[inline]
pub fn euler_rate_matrix_inverse<T: Real>(euler: &Vector3<T>) -> Matrix3<T> {
    let (sphi, cphi) = euler.x.sin_cos();
    let (stheta, ctheta) = euler.y.sin_cos();
    let (o, z) = (T::one(), T::zero());
    Matrix3::new(
        o,
        z,
        -stheta, //
        z,
        cphi,
        sphi * ctheta, //
        z,
        -sphi,
        cphi * ctheta,
    )
}

/// `C(η)`, the map from body rates to Euler-angle rates, `η̇ = C ω`.
///
/// Singular at `θ = ±π/2` (gimbal lock): returns `None` when `|cos θ|` is below `1e-9`.
/// Provided for analysis and tests; the controller never needs it.
#[inline]
pub fn euler_rate_matrix<T: Real>(euler: &Vector3<T>) -> Option<Matrix3<T>> {
    let (sphi, cphi) = euler.x.sin_cos();
    let (stheta, ctheta) = euler.y.sin_cos();
    if ctheta.abs() < crate::scalar::lit(1e-9) {
        return None;
    }
    let t = stheta / ctheta;
    let (o, z) = (T::one(), T::zero());
    Some(Matrix3::new(
        o,
        sphi * t,
        cphi * t, //
        z,
        cphi,
        -sphi, //
        z,
        sphi / ctheta,
        cphi / ctheta,
    ))
}

/// Wraps an angle (rad) into `(−π, π]`.
#[inline]
pub fn wrap_angle<T: Real>(angle: T) -> T {
    let pi = T::pi();
    let two_pi = T::two_pi();
    if angle > -pi && angle <= pi {
        return angle;
    }
    let mut a = angle % two_pi; // in (−2π, 2π), same sign as angle
    if a > pi {
        a -= two_pi;
    } else if a <= -pi {
        a += two_pi;
    }
    a
}

/// Skew-symmetric matrix `x^×` with `x^× y = x × y`.
#[inline]
pub fn skew<T: Real>(x: &Vector3<T>) -> Matrix3<T> {
    x.cross_matrix()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn angles() -> impl Strategy<Value = Vector3<f64>> {
        (-3.1f64..3.1, -1.5f64..1.5, -3.1f64..3.1).prop_map(|(a, b, c)| Vector3::new(a, b, c))
    }

    proptest! {
        #[test]
        fn thrust_axis_closed_form_matches_rotation(eta in angles()) {
            let q = quaternion_from_euler(&eta);
            assert_relative_eq!(thrust_axis(&q), thrust_axis_from_euler(&eta), epsilon = 1e-12);
            assert_relative_eq!(thrust_axis(&q).norm(), 1.0, epsilon = 1e-12);
        }

        #[test]
        fn euler_round_trip(eta in angles()) {
            let back = euler_from_quaternion(&quaternion_from_euler(&eta));
            assert_relative_eq!(back, eta, epsilon = 1e-9);
            let r = rotation_from_euler(&eta);
            assert_relative_eq!(r.matrix(), quaternion_from_euler(&eta).to_rotation_matrix().matrix(), epsilon = 1e-12);
        }

        #[test]
        fn closed_form_c_inverse_is_the_inverse_of_c(eta in angles()) {
            prop_assume!(eta.y.cos().abs() > 0.05);
            let c = euler_rate_matrix(&eta).unwrap();
            let numeric = c.try_inverse().unwrap();
            assert_relative_eq!(euler_rate_matrix_inverse(&eta), numeric, epsilon = 1e-9, max_relative = 1e-9);
        }

        #[test]
        fn thrust_axis_rate_matches_finite_difference(eta in angles(), w in proptest::array::uniform3(-3.0f64..3.0)) {
            let w = Vector3::from(w);
            let q = quaternion_from_euler(&eta);
            let h = 1e-6;
            // Ṙ = R ω^× ⇒ R(t+h) ≈ R exp(h ω^×)
            let qp = q * UnitQuaternion::from_scaled_axis(w * h);
            let qm = q * UnitQuaternion::from_scaled_axis(-w * h);
            let fd = (thrust_axis(&qp) - thrust_axis(&qm)) / (2.0 * h);
            assert_relative_eq!(thrust_axis_rate(&q, &w), fd, epsilon = 1e-7);
        }

        #[test]
        fn euler_rates_match_finite_difference(eta in angles(), w in proptest::array::uniform3(-2.0f64..2.0)) {
            prop_assume!(eta.y.cos().abs() > 0.2);
            let w = Vector3::from(w);
            let q = quaternion_from_euler(&eta);
            let h = 1e-6;
            let ep = euler_from_quaternion(&(q * UnitQuaternion::from_scaled_axis(w * h)));
            let em = euler_from_quaternion(&(q * UnitQuaternion::from_scaled_axis(-w * h)));
            let mut d = ep - em;
            for i in 0..3 { d[i] = wrap_angle(d[i]); }
            let fd = d / (2.0 * h);
            assert_relative_eq!(euler_rate_matrix(&eta).unwrap() * w, fd, epsilon = 1e-5);
            // and back: ω = C⁻¹ η̇
            assert_relative_eq!(euler_rate_matrix_inverse(&eta) * fd, w, epsilon = 1e-5);
        }

        #[test]
        fn wrap_angle_is_in_range_and_congruent(a in -100.0f64..100.0) {
            let w = wrap_angle(a);
            prop_assert!(w > -core::f64::consts::PI && w <= core::f64::consts::PI);
            let k = (a - w) / core::f64::consts::TAU;
            prop_assert!((k - k.round()).abs() < 1e-9);
        }
    }

    proptest! {
        #[test]
        fn fused_euler_and_c_inverse_match_nalgebra_and_closed_form(eta in angles()) {
            let q = quaternion_from_euler(&eta);
            let (e, ci) = euler_with_rate_matrix_inverse(&q);
            let (r, p, y) = q.euler_angles();
            assert_relative_eq!(e, Vector3::new(r, p, y), epsilon = 1e-9);
            assert_relative_eq!(ci, euler_rate_matrix_inverse(&eta), epsilon = 1e-9);
        }
    }

    #[test]
    fn gimbal_lock_euler_is_finite_and_consistent() {
        for pitch in [core::f64::consts::FRAC_PI_2, -core::f64::consts::FRAC_PI_2] {
            let q = quaternion_from_euler(&Vector3::new(0.0, pitch, 0.7));
            let (e, ci) = euler_with_rate_matrix_inverse(&q);
            assert!(e.iter().chain(ci.iter()).all(|x| x.is_finite()));
            let back = quaternion_from_euler(&e);
            assert!(back.angle_to(&q) < 1e-6);
        }
    }

    #[test]
    fn c_is_singular_at_gimbal_lock_but_c_inverse_is_not() {
        let eta = Vector3::new(0.3, core::f64::consts::FRAC_PI_2, 0.1);
        assert!(euler_rate_matrix(&eta).is_none());
        let ci = euler_rate_matrix_inverse(&eta);
        assert!(ci.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn wrap_angle_edges() {
        use core::f64::consts::PI;
        assert_eq!(wrap_angle(PI), PI);
        assert_relative_eq!(wrap_angle(-PI), PI, epsilon = 1e-15);
        assert_relative_eq!(wrap_angle(3.0 * PI), PI, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(0.5f32), 0.5f32);
    }

    #[test]
    fn f32_and_f64_agree() {
        let eta = Vector3::new(0.2f64, -0.4, 1.3);
        let eta32 = eta.cast::<f32>();
        let a = thrust_axis_from_euler(&eta);
        let b = thrust_axis_from_euler(&eta32).cast::<f64>();
        assert_relative_eq!(a, b, epsilon = 1e-6);
    }
}
