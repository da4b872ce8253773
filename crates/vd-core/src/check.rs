//! Parameter checks shared by vd-core and vd-sim.
//!
//! Each check takes a value and returns `Ok(())` or a [`Violation`]: the rejected value (as `f64`)
//! and what was [`Expected`]. The caller names the field: vd-core with a static name through
//! [`Named::named`], which turns the violation into [`Error::InvalidParameter`]; vd-sim with its
//! full TOML key path (`battery.rc_branches[0].r`), into its own config error. So one set of checks
//! and one wording of "what was expected" serve both crates.
//!
//! A non-finite value always fails with [`Expected::Finite`] first, whatever the check.
//!
//! ```
//! use vd_core::check::{self, Expected, Interval, Named};
//! assert!(check::positive(2.0).is_ok());
//! let v = check::in_range(1.5, Interval::left_open(0.0, 1.0)).unwrap_err();
//! assert_eq!((v.value, v.expected), (1.5, Expected::InRange(Interval::left_open(0.0, 1.0))));
//! assert_eq!(v.expected.to_string(), "in (0, 1]");
//! let e = check::positive(-1.0).named("smo.l1").unwrap_err();
//! assert_eq!(e.to_string(), "parameter `smo.l1` = -1 is invalid (expected > 0)");
//! ```

use core::fmt;

use nalgebra::SVector;

use crate::error::{Error, Result};
use crate::scalar::{Real, lit, to_f64};

/// An interval of accepted values; each end open (excluded) or closed (included).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// `true` if `lo` itself is excluded.
    pub lo_open: bool,
    /// `true` if `hi` itself is excluded.
    pub hi_open: bool,
}

impl Interval {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            hi,
            lo_open: false,
            hi_open: false,
        }
    }

    /// `(lo, hi]`.
    pub const fn left_open(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            hi,
            lo_open: true,
            hi_open: false,
        }
    }

    /// `[lo, hi)`.
    pub const fn right_open(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            hi,
            lo_open: false,
            hi_open: true,
        }
    }

    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            hi,
            lo_open: true,
            hi_open: true,
        }
    }

    /// Whether the (finite) `x` lies in the interval.
    pub fn contains<T: Real>(&self, x: T) -> bool {
        let (lo, hi) = (lit::<T>(self.lo), lit::<T>(self.hi));
        let above = if self.lo_open { x > lo } else { x >= lo };
        let below = if self.hi_open { x < hi } else { x <= hi };
        above && below
    }
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let open = if self.lo_open { '(' } else { '[' };
        let close = if self.hi_open { ')' } else { ']' };
        write!(f, "{open}{}, {}{close}", self.lo, self.hi)
    }
}

/// What a checked value was expected to be. Its `Display` is the "expected …" text of the errors
/// of both crates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Expected {
    /// A finite number (not NaN, not ±∞): `a finite number`.
    Finite,
    /// `> 0`.
    Positive,
    /// `>= 0`.
    NonNegative,
    /// `>= bound`.
    AtLeast(f64),
    /// `<= bound`.
    AtMost(f64),
    /// In the interval: `in (lo, hi]` etc.
    InRange(Interval),
    /// A condition that is not a bound, in words (e.g. `"a symmetric matrix"`).
    Described(&'static str),
}

impl fmt::Display for Expected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Expected::Finite => f.write_str("a finite number"),
            Expected::Positive => f.write_str("> 0"),
            Expected::NonNegative => f.write_str(">= 0"),
            Expected::AtLeast(b) => write!(f, ">= {b}"),
            Expected::AtMost(b) => write!(f, "<= {b}"),
            Expected::InRange(i) => write!(f, "in {i}"),
            Expected::Described(s) => f.write_str(s),
        }
    }
}

/// A rejected value and what was expected instead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// The rejected value (as `f64`).
    pub value: f64,
    /// What was expected.
    pub expected: Expected,
}

/// The outcome of one check.
pub type Checked = core::result::Result<(), Violation>;

/// Names the field of a failed check as a vd-core [`Error::InvalidParameter`].
pub trait Named {
    /// `Ok(())`, or [`Error::InvalidParameter`] for the parameter `field` (e.g. `"smo.l1"`).
    fn named(self, field: &'static str) -> Result<()>;
}

impl Named for Checked {
    #[inline]
    fn named(self, field: &'static str) -> Result<()> {
        self.map_err(|v| Error::InvalidParameter {
            field,
            value: v.value,
            expected: v.expected,
        })
    }
}

#[inline]
fn require<T: Real>(x: T, ok: bool, expected: Expected) -> Checked {
    if !x.is_finite() {
        Err(Violation {
            value: to_f64(x),
            expected: Expected::Finite,
        })
    } else if ok {
        Ok(())
    } else {
        Err(Violation {
            value: to_f64(x),
            expected,
        })
    }
}

/// `x` is finite.
#[inline]
pub fn finite<T: Real>(x: T) -> Checked {
    require(x, true, Expected::Finite)
}

/// `x` is finite and `> 0`.
#[inline]
pub fn positive<T: Real>(x: T) -> Checked {
    require(x, x > T::zero(), Expected::Positive)
}

/// `x` is finite and `>= 0`.
#[inline]
pub fn non_negative<T: Real>(x: T) -> Checked {
    require(x, x >= T::zero(), Expected::NonNegative)
}

/// `x` is finite and `>= bound`.
#[inline]
pub fn at_least<T: Real>(x: T, bound: f64) -> Checked {
    require(x, x >= lit(bound), Expected::AtLeast(bound))
}

/// `x` is finite and `<= bound`.
#[inline]
pub fn at_most<T: Real>(x: T, bound: f64) -> Checked {
    require(x, x <= lit(bound), Expected::AtMost(bound))
}

/// `x` is finite and in `interval`.
#[inline]
pub fn in_range<T: Real>(x: T, interval: Interval) -> Checked {
    require(x, interval.contains(x), Expected::InRange(interval))
}

/// `x` is finite and `condition` (described by `expected`) holds.
#[inline]
pub fn that<T: Real>(x: T, condition: bool, expected: &'static str) -> Checked {
    require(x, condition, Expected::Described(expected))
}

/// Every component of `v` passes `check` (the first one that does not is reported).
#[inline]
pub fn each<T: Real, const N: usize>(v: &SVector<T, N>, check: fn(T) -> Checked) -> Checked {
    v.iter().try_for_each(|x| check(*x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_values_fail_as_non_finite_first() {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for r in [
                finite(x),
                positive(x),
                non_negative(x),
                at_least(x, 1.0),
                at_most(x, 1.0),
                in_range(x, Interval::closed(0.0, 1.0)),
                that(x, true, "anything"),
            ] {
                assert_eq!(r.unwrap_err().expected, Expected::Finite);
            }
        }
    }

    #[test]
    fn bounds_are_exact() {
        assert!(positive(f64::MIN_POSITIVE).is_ok());
        assert_eq!(positive(0.0).unwrap_err().expected, Expected::Positive);
        assert!(non_negative(0.0).is_ok());
        assert!(non_negative(-f64::MIN_POSITIVE).is_err());
        assert!(at_least(1.0, 1.0).is_ok() && at_least(0.999, 1.0).is_err());
        assert!(at_most(1.0, 1.0).is_ok() && at_most(1.001, 1.0).is_err());
        let i = Interval::left_open(0.0, 1.0);
        assert!(in_range(0.0, i).is_err() && in_range(1.0, i).is_ok());
        let i = Interval::right_open(0.0, 1.0);
        assert!(in_range(0.0, i).is_ok() && in_range(1.0, i).is_err());
        assert!(in_range(0.5f32, Interval::open(0.0, 1.0)).is_ok());
        assert!(in_range(-0.0, Interval::closed(0.0, 1.0)).is_ok());
        assert!(that(3.0, false, "x").is_err() && that(3.0, true, "x").is_ok());
    }

    #[test]
    fn texts() {
        extern crate std;
        use std::string::ToString;
        assert_eq!(Expected::Finite.to_string(), "a finite number");
        assert_eq!(Expected::AtLeast(1.0).to_string(), ">= 1");
        assert_eq!(Expected::AtMost(0.5).to_string(), "<= 0.5");
        assert_eq!(
            Expected::InRange(Interval::right_open(-273.15, 1000.0)).to_string(),
            "in [-273.15, 1000)"
        );
        assert_eq!(
            Expected::InRange(Interval::open(0.0, 1.0)).to_string(),
            "in (0, 1)"
        );
        assert_eq!(
            Expected::Described("a symmetric matrix").to_string(),
            "a symmetric matrix"
        );
    }

    #[test]
    fn each_reports_the_first_offender() {
        let v = nalgebra::Vector3::new(1.0, -2.0, -3.0);
        assert_eq!(each(&v, positive).unwrap_err().value, -2.0);
        assert!(each(&nalgebra::Vector3::repeat(1.0), positive).is_ok());
    }
}
