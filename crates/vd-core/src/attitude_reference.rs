//! Desired attitude and body rate from the desired force, via the Hopf fibration (paper §III-C,
//! Watterson & Kumar 2017; docs/DESIGN.md §4.5).
//!
//! # Construction
//! The desired force `F_d` (NED) is mapped to a z-up frame by the rotation of π about x,
//! `ξ = P F_d`, `P = diag(1, −1, −1)` (yaw changes sign). With thrust direction
//! `n = (a, b, c) = ξ/‖ξ‖`:
//!
//! `q_abc = [1 + c, −b, a, 0] / √(2(1 + c))` (w, x, y, z) is the minimal rotation taking `e3` to
//! `n`,
//! and `q = q_abc ⊗ q_γ`, `q_γ = [cos γ/2, 0, 0, sin γ/2]`, rotates about the new thrust axis by
//! the
//! Hopf angle `γ`. The paper's desired Euler angles need the ZYX yaw of `R_d` to be `ψ_d` exactly,
//! so
//! `γ` is solved in closed form from `ψ` (the z-up yaw, `−ψ_d`): the body x axis
//! `R_abc [cγ, sγ, 0]ᵀ`
//! must lie in the vertical plane of heading `ψ`, which gives `γ = atan2(A, B)` with
//! `A = (1 − a²/(1+c)) sψ + ab cψ/(1+c)`, `B = (1 − b²/(1+c)) cψ + ab sψ/(1+c)` (and `γ + π` if
//! that
//! points the nose backwards).
//!
//! # Rates
//! `(ȧ, ḃ, ċ) = (I − n nᵀ) ξ̇ / ‖ξ‖`,
//! `ω1 = sγ ȧ − cγ ḃ − (a sγ − b cγ) ċ/(1+c)`, `ω2 = cγ ȧ + sγ ḃ − (a cγ + b sγ) ċ/(1+c)`,
//! `ω3 = (b ȧ − a ḃ)/(1+c) + γ̇`, `γ̇ = (Ȧ B − A Ḃ)/(A² + B²)`,
//! then back to FRD: `ω_d = (ω1, −ω2, −ω3)`, `q_d = (w, x, −y, −z)`.
//!
//! # Force rate
//! `ξ̇` needs `Ḟ_d`. The cascade uses the reference-jerk feed-forward `Ḟ_d ≈ m p⃛_d` (the
//! derivative of
//! the feedback and of `ΔF̂` is left to the rotational loop's feedback); callers may pass their
//! own.
//!
//! # Singularities (typed errors, never NaN)
//! * `‖F_d‖ < min_force`: free fall, the thrust direction is undefined ([`Singularity::FreeFall`]);
//! * `1 + c < inverted_margin`: thrust pointing down, the chart of `q_abc` is singular
//!   ([`Singularity::Inverted`]);
//! * `A² + B² < yaw_margin`: the thrust axis is horizontal and perpendicular to the heading, so the
//!   ZYX yaw does not fix the attitude ([`Singularity::YawUndefined`]).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::check::{self, Named};
use crate::error::{Error, Result, Singularity};
use crate::frames::euler_from_quaternion;
use crate::input;
use crate::scalar::{Real, lit};

/// Limits of the attitude reference.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct AttitudeReferenceParams<T: Real> {
    /// Smallest `‖F_d‖` that defines a thrust direction (N).
    pub min_force: T,
    /// Smallest `1 + c` accepted (dimensionless; `1e-3` ≈ 177.4° of tilt).
    pub inverted_margin: T,
    /// Smallest `A² + B²` accepted (dimensionless).
    pub yaw_margin: T,
}

impl<T: Real> Default for AttitudeReferenceParams<T> {
    fn default() -> Self {
        Self {
            min_force: lit(0.1),
            inverted_margin: lit(1e-3),
            yaw_margin: lit(1e-6),
        }
    }
}

impl<T: Real> AttitudeReferenceParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.min_force).named("attitude_reference.min_force")?;
        check::positive(self.inverted_margin).named("attitude_reference.inverted_margin")?;
        check::positive(self.yaw_margin).named("attitude_reference.yaw_margin")
    }
}

/// The desired attitude and body rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeReference<T: Real> {
    /// Desired attitude `R_d` (body FRD → earth NED).
    pub attitude: UnitQuaternion<T>,
    /// Desired Euler angles `η_d = [φ_d, θ_d, ψ_d]` (rad, ZYX).
    pub euler: Vector3<T>,
    /// Desired body rate `ω_d` (rad/s, FRD).
    pub body_rate: Vector3<T>,
    /// Desired thrust axis `R_d e3 = −F_d/‖F_d‖` (earth frame, unit).
    pub thrust_axis: Vector3<T>,
    /// The Hopf angle `γ` about the thrust axis in the z-up chart (rad).
    pub hopf_angle: T,
}

/// The attitude reference for desired force `force` (N, NED) and its rate `force_rate` (N/s),
/// desired yaw `yaw` (rad) and yaw rate `yaw_rate` (rad/s).
#[inline]
pub fn attitude_reference<T: Real>(
    params: &AttitudeReferenceParams<T>,
    force: &Vector3<T>,
    force_rate: &Vector3<T>,
    yaw: T,
    yaw_rate: T,
) -> Result<AttitudeReference<T>> {
    input::finite_vec("force", force)?;
    input::finite_vec("force_rate", force_rate)?;
    input::finite("yaw", yaw)?;
    input::finite("yaw_rate", yaw_rate)?;
    let one = T::one();
    // z-up chart
    let xi = Vector3::new(force.x, -force.y, -force.z);
    let xi_rate = Vector3::new(force_rate.x, -force_rate.y, -force_rate.z);
    let mut norm = xi.norm();
    let mut n = xi / norm;
    if !(norm.is_finite() && norm > lit(1e-100)) {
        // ‖ξ‖ over- or underflowed: the direction from ξ scaled by its largest component
        let scale = xi.amax();
        let scaled = xi / scale;
        let m = scaled.norm();
        n = scaled / m;
        norm = scale * m;
    }
    // NaN (a zero force) or below the minimum; a huge force whose norm overflows is not free fall
    if !matches!(
        norm.partial_cmp(&params.min_force),
        Some(core::cmp::Ordering::Greater | core::cmp::Ordering::Equal)
    ) {
        return Err(Error::SingularAttitudeReference {
            cause: Singularity::FreeFall,
        });
    }
    let (a, b, c) = (n.x, n.y, n.z);
    let d = one + c;
    if d < params.inverted_margin {
        return Err(Error::SingularAttitudeReference {
            cause: Singularity::Inverted,
        });
    }
    let n_rate = (xi_rate - n * n.dot(&xi_rate)) / norm;
    let (ad, bd, cd) = (n_rate.x, n_rate.y, n_rate.z);
    let psi = -yaw;
    let psi_rate = -yaw_rate;
    let (sp, cp) = psi.sin_cos();
    let u = one / d;
    let ud = -cd * u * u;
    let ab = a * b;
    let abd = ad * b + a * bd;
    let big_a = sp - a * a * sp * u + ab * cp * u;
    let big_b = cp - b * b * cp * u + ab * sp * u;
    let r2 = big_a * big_a + big_b * big_b;
    if r2 < params.yaw_margin {
        return Err(Error::SingularAttitudeReference {
            cause: Singularity::YawUndefined,
        });
    }
    let two = lit::<T>(2.0);
    let big_a_rate =
        cp * psi_rate - (two * a * ad * sp + a * a * cp * psi_rate) * u - a * a * sp * ud
            + (abd * cp - ab * sp * psi_rate) * u
            + ab * cp * ud;
    let big_b_rate =
        -sp * psi_rate - (two * b * bd * cp - b * b * sp * psi_rate) * u - b * b * cp * ud
            + (abd * sp + ab * cp * psi_rate) * u
            + ab * sp * ud;
    let mut gamma = big_a.atan2(big_b);
    let (mut sg, mut cg) = gamma.sin_cos();
    // nose forwards: body x · heading > 0
    let heading_dot =
        cg * ((one - a * a * u) * cp - ab * u * sp) + sg * ((one - b * b * u) * sp - ab * u * cp);
    if heading_dot < T::zero() {
        gamma = crate::frames::wrap_angle(gamma + T::pi());
        sg = -sg;
        cg = -cg;
    }
    let gamma_rate = (big_a_rate * big_b - big_a * big_b_rate) / r2;
    let omega_up = Vector3::new(
        sg * ad - cg * bd - (a * sg - b * cg) * cd * u,
        cg * ad + sg * bd - (a * cg + b * sg) * cd * u,
        (b * ad - a * bd) * u + gamma_rate,
    );
    let s = one / (two * d).sqrt();
    let q_abc = Quaternion::new(d * s, -b * s, a * s, T::zero());
    let (sh, ch) = (gamma / two).sin_cos();
    let q_up = q_abc * Quaternion::new(ch, T::zero(), T::zero(), sh);
    // back to NED/FRD: conjugation by the rotation of π about x
    let attitude = UnitQuaternion::new_normalize(Quaternion::new(q_up.w, q_up.i, -q_up.j, -q_up.k));
    let body_rate = Vector3::new(omega_up.x, -omega_up.y, -omega_up.z);
    let euler = euler_from_quaternion(&attitude);
    input::finite_vec("attitude_reference.body_rate", &body_rate)?;
    Ok(AttitudeReference {
        attitude,
        euler,
        body_rate,
        thrust_axis: Vector3::new(-n.x, n.y, n.z),
        hopf_angle: gamma,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{thrust_axis, wrap_angle};
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn p() -> AttitudeReferenceParams<f64> {
        AttitudeReferenceParams::default()
    }

    fn force_strategy() -> impl Strategy<Value = Vector3<f64>> {
        // up to ~80° tilt, any heading of the lateral component
        (0.0f64..1.4, -3.1f64..3.1, 5.0f64..60.0).prop_map(|(tilt, az, mag)| {
            Vector3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), -tilt.cos()) * mag
        })
    }

    #[test]
    fn hover_is_level() {
        let r = attitude_reference(
            &p(),
            &Vector3::new(0.0, 0.0, -27.0),
            &Vector3::zeros(),
            0.3,
            0.0,
        )
        .unwrap();
        assert_relative_eq!(r.euler, Vector3::new(0.0, 0.0, 0.3), epsilon = 1e-12);
        assert_relative_eq!(r.body_rate, Vector3::zeros(), epsilon = 1e-12);
    }

    #[test]
    fn forward_force_pitches_nose_down() {
        // accelerate north: force has +x component; FRD pitch is negative (nose down)
        let r = attitude_reference(
            &p(),
            &Vector3::new(5.0, 0.0, -27.0),
            &Vector3::zeros(),
            0.0,
            0.0,
        )
        .unwrap();
        assert!(r.euler.y < 0.0);
        assert_relative_eq!(r.euler.x, 0.0, epsilon = 1e-12);
        // accelerate east: roll right (positive)
        let r = attitude_reference(
            &p(),
            &Vector3::new(0.0, 5.0, -27.0),
            &Vector3::zeros(),
            0.0,
            0.0,
        )
        .unwrap();
        assert!(r.euler.x > 0.0);
    }

    proptest! {
        #[test]
        fn thrust_axis_and_yaw_are_exact(f in force_strategy(), yaw in -3.1f64..3.1) {
            let r = attitude_reference(&p(), &f, &Vector3::zeros(), yaw, 0.0).unwrap();
            let axis = thrust_axis(&r.attitude);
            prop_assert!((axis + f / f.norm()).norm() < 1e-9);
            prop_assert!((r.thrust_axis - axis).norm() < 1e-9);
            prop_assert!(wrap_angle(r.euler.z - yaw).abs() < 1e-9);
            prop_assert!(r.euler.y.cos() > 0.0);
        }

        #[test]
        fn body_rate_matches_finite_difference(f in force_strategy(), fd in proptest::array::uniform3(-30.0f64..30.0),
                                               yaw in -3.0f64..3.0, yaw_rate in -2.0f64..2.0) {
            let fd = Vector3::from(fd);
            let h = 1e-6;
            let at = |s: f64| attitude_reference(&p(), &(f + fd * s), &fd, yaw + yaw_rate * s, yaw_rate).unwrap();
            let r0 = at(0.0);
            // ω^× = Rᵀ Ṙ  ⇒  ω ≈ log(R(t−h)ᵀ R(t+h)) / 2h
            let dq = at(-h).attitude.inverse() * at(h).attitude;
            let fd_rate = dq.scaled_axis() / (2.0 * h);
            let scale = 1.0 + r0.body_rate.norm();
            prop_assert!((fd_rate - r0.body_rate).norm() < 1e-5 * scale,
                "analytic {:?} vs fd {:?}", r0.body_rate, fd_rate);
        }
    }

    #[test]
    fn singularities_are_typed_errors() {
        // force `f` (N, NED), no force rate, heading ψ = 0
        let at_rest_heading =
            |f: Vector3<f64>| attitude_reference(&p(), &f, &Vector3::zeros(), 0.0, 0.0);
        let e = at_rest_heading(Vector3::new(0.0, 0.0, 0.01));
        assert_eq!(
            e.unwrap_err(),
            Error::SingularAttitudeReference {
                cause: Singularity::FreeFall
            }
        );
        let e = at_rest_heading(Vector3::new(0.0, 0.0, 10.0));
        assert_eq!(
            e.unwrap_err(),
            Error::SingularAttitudeReference {
                cause: Singularity::Inverted
            }
        );
        // nearly inverted but inside the margin: finite
        let r = attitude_reference(
            &p(),
            &Vector3::new(0.5, 0.0, 10.0),
            &Vector3::new(1.0, 2.0, 3.0),
            0.0,
            0.0,
        )
        .unwrap();
        assert!(r.body_rate.iter().all(|x| x.is_finite()));
        // horizontal thrust perpendicular to heading (ψ = 0 ⇒ thrust along ±y)
        let e = at_rest_heading(Vector3::new(0.0, 10.0, 0.0));
        assert_eq!(
            e.unwrap_err(),
            Error::SingularAttitudeReference {
                cause: Singularity::YawUndefined
            }
        );
        // horizontal thrust along the heading is fine: pitch −90°
        let r = at_rest_heading(Vector3::new(10.0, 0.0, 0.0)).unwrap();
        assert_relative_eq!(
            thrust_axis(&r.attitude),
            Vector3::new(-1.0, 0.0, 0.0),
            epsilon = 1e-9
        );
        let e = at_rest_heading(Vector3::new(f64::NAN, 0.0, -1.0));
        assert_eq!(e.unwrap_err(), Error::NonFinite { field: "force" });
    }

    #[test]
    fn f32_agrees_with_f64() {
        let f = Vector3::new(3.0, -4.0, -25.0);
        let fd = Vector3::new(1.0, 2.0, -0.5);
        let a = attitude_reference(&p(), &f, &fd, 0.7, 0.1).unwrap();
        let b = attitude_reference(
            &AttitudeReferenceParams::<f32>::default(),
            &f.cast(),
            &fd.cast(),
            0.7f32,
            0.1f32,
        )
        .unwrap();
        assert!((a.euler - b.euler.cast::<f64>()).norm() < 1e-5);
        assert!((a.body_rate - b.body_rate.cast::<f64>()).norm() < 1e-5);
    }
}
