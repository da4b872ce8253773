//! The scalar abstraction: every algorithm is generic over `f32` (MCU) and `f64` (simulation).

use nalgebra::RealField;

/// A real scalar the core can run on: `f32` or `f64` (any `Copy` nalgebra [`RealField`]).
pub trait Real: RealField + Copy {}

impl<T: RealField + Copy> Real for T {}

/// Converts an `f64` constant into the scalar type `T` (exact for `f64`, rounded for `f32`).
#[inline(always)]
pub fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// Converts a scalar into `f64` for error reporting (never fails for `f32`/`f64`).
#[inline]
pub fn to_f64<T: Real>(x: T) -> f64 {
    x.to_subset().unwrap_or(f64::NAN)
}

/// The smaller of `a` and `b` by a plain comparison (`b` if either is NaN: for validated, finite
/// operands; compiles to `minsd`/`minpd`).
#[inline(always)]
pub(crate) fn min<T: Real>(a: T, b: T) -> T {
    if a < b { a } else { b }
}

/// The larger of `a` and `b` by a plain comparison (`b` if either is NaN: for validated, finite
/// operands; compiles to `maxsd`/`maxpd`).
#[inline(always)]
pub(crate) fn max<T: Real>(a: T, b: T) -> T {
    if a > b { a } else { b }
}
