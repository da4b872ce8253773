//! Checks of run-time inputs (time steps, measurements, quaternions), each returning a typed
//! [`Error`]; parameter checks are in [`crate::check`].

use nalgebra::{SVector, UnitQuaternion};

use crate::error::{Error, Result};
use crate::scalar::{Real, lit, to_f64};

/// Largest accepted time step of any tick or observer update (s).
pub const MAX_TIME_STEP: f64 = 1.0;

/// Largest accepted deviation of an input quaternion's norm from 1.
pub const UNIT_NORM_TOLERANCE: f64 = 1e-3;

/// `dt` must be finite and in `(0, MAX_TIME_STEP]`.
#[inline]
pub fn time_step<T: Real>(dt: T) -> Result<()> {
    // NaN fails both comparisons and ±∞ one of them: no separate finiteness test needed
    if dt > T::zero() && dt <= lit(MAX_TIME_STEP) {
        Ok(())
    } else {
        Err(Error::InvalidTimeStep { dt: to_f64(dt) })
    }
}

/// A scalar input must be finite.
#[inline]
pub fn finite<T: Real>(field: &'static str, x: T) -> Result<()> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(Error::NonFinite { field })
    }
}

/// Every component of a vector input must be finite.
#[inline]
pub fn finite_vec<T: Real, const N: usize>(field: &'static str, v: &SVector<T, N>) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite { field })
    }
}

/// Every component of every vector must be finite, tested at once: `x − x` is 0 for a finite `x`
/// and NaN for ±∞ and NaN, and a sum of zeros is 0 (it cannot overflow), so the sum of all
/// `x − x` is 0 exactly when every `x` is finite.
#[inline(always)]
pub fn finite_vecs<T: Real, const N: usize, const K: usize>(
    field: &'static str,
    vs: [&SVector<T, N>; K],
) -> Result<()> {
    // deliberate: `x − x` is the finiteness probe, not zero
    #[allow(clippy::eq_op)]
    let probe = vs
        .iter()
        .map(|v| *v - *v)
        .reduce(|a, b| a + b)
        .and_then(|p| p.iter().copied().reduce(|a, b| a + b));
    match probe {
        // NaN compares unequal to 0
        Some(p) if p != T::zero() => Err(Error::NonFinite { field }),
        _ => Ok(()),
    }
}

/// `true` if every component of every vector is finite: the probe of [`finite_vecs`], for a
/// caller that names the failing field itself.
#[inline(always)]
pub fn all_finite<T: Real, const N: usize, const K: usize>(vs: [&SVector<T, N>; K]) -> bool {
    finite_vecs("", vs).is_ok()
}

/// A quaternion input must be finite and of unit norm within [`UNIT_NORM_TOLERANCE`].
#[inline]
pub fn unit_quaternion<T: Real>(field: &'static str, q: &UnitQuaternion<T>) -> Result<()> {
    let c = q.as_ref().coords;
    let norm = c.norm();
    // a non-finite component makes the norm NaN or ∞, which fails the test: the finiteness test
    // (a different error) is only needed on the way out
    if (norm - T::one()).abs() <= lit(UNIT_NORM_TOLERANCE) {
        Ok(())
    } else {
        finite_vec(field, &c)?;
        Err(Error::NotUnitQuaternion { norm: to_f64(norm) })
    }
}

/// `true` if the two *finite* vectors have the same bit pattern in every component: equal values
/// with equal signs (for finite floats the only equal values with different bits are `0.0` and
/// `-0.0`).
#[inline(always)]
pub fn bit_identical<T: Real, const N: usize>(a: &SVector<T, N>, b: &SVector<T, N>) -> bool {
    a.iter()
        .zip(b.iter())
        .all(|(x, y)| x == y && x.is_sign_negative() == y.is_sign_negative())
}
