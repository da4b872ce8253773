//! The one error type of the core.
//!
//! Every fallible function returns [`Error`]; none of them panics. An error returned from a tick or
//! an
//! observer update guarantees that the callee's internal state is exactly what it was before the
//! call.

use core::fmt;

pub use crate::check::Expected;

/// Why an attitude reference cannot be built from a desired force (Hopf fibration, docs/DESIGN.md
/// §4.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Singularity {
    /// `‖F_d‖` is below the configured minimum: the thrust direction is undefined (free fall).
    FreeFall,
    /// The desired thrust points (almost) straight down in the earth frame: the Hopf chart
    /// `1 + c → 0` is singular (inverted flight).
    Inverted,
    /// The desired thrust axis is horizontal and perpendicular to the desired heading, so the ZYX
    /// yaw
    /// does not determine the attitude.
    YawUndefined,
}

/// Every way a call into the core can fail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Error {
    /// An input value is NaN or ±∞.
    NonFinite {
        /// Name of the offending input, e.g. `"velocity"`.
        field: &'static str,
    },
    /// The time step is not in `(0, MAX_TIME_STEP]` (or is not finite).
    InvalidTimeStep {
        /// The rejected step (s).
        dt: f64,
    },
    /// A compensation strategy needs a measurement the caller did not provide.
    MissingMeasurement {
        /// The measurement, e.g. `"bus_voltage"`.
        field: &'static str,
    },
    /// The attitude quaternion given as input is not (close to) unit norm.
    NotUnitQuaternion {
        /// The norm that was found.
        norm: f64,
    },
    /// The desired force does not define an attitude.
    SingularAttitudeReference {
        /// Which singularity was hit.
        cause: Singularity,
    },
    /// The state estimate is bit-identical to the previous accepted tick's more times in a row than
    /// `stale_state.tolerated_repeats` allows (a frozen estimator or sensor).
    StaleState {
        /// Identical estimates in a row, counting this one.
        repeats: u32,
    },
    /// A parameter is outside its valid range.
    InvalidParameter {
        /// Name of the parameter, e.g. `"smo.l1"` or `"translational.kp"`.
        field: &'static str,
        /// The rejected value (as `f64`).
        value: f64,
        /// What is expected, e.g. [`Expected::Positive`] (`> 0`).
        expected: Expected,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFinite { field } => write!(f, "input `{field}` is not finite"),
            Error::InvalidTimeStep { dt } => write!(
                f,
                "time step dt = {dt} s is invalid (expected 0 < dt <= {} s)",
                crate::MAX_TIME_STEP
            ),
            Error::MissingMeasurement { field } => {
                write!(
                    f,
                    "measurement `{field}` is required by the configured compensation"
                )
            }
            Error::NotUnitQuaternion { norm } => {
                write!(f, "attitude quaternion has norm {norm} (expected 1)")
            }
            Error::SingularAttitudeReference { cause } => match cause {
                Singularity::FreeFall => {
                    write!(
                        f,
                        "desired force is too small to define an attitude (free fall)"
                    )
                }
                Singularity::Inverted => {
                    write!(
                        f,
                        "desired force points downwards (inverted attitude reference)"
                    )
                }
                Singularity::YawUndefined => write!(
                    f,
                    "desired thrust axis is horizontal and perpendicular to the heading (yaw undefined)"
                ),
            },
            Error::StaleState { repeats } => write!(
                f,
                "state estimate is bit-identical to the previous tick's ({repeats} in a row; frozen sensor?)"
            ),
            Error::InvalidParameter {
                field,
                value,
                expected,
            } => write!(
                f,
                "parameter `{field}` = {value} is invalid (expected {expected})"
            ),
        }
    }
}

impl core::error::Error for Error {}

/// Result alias of the core.
pub type Result<T> = core::result::Result<T, Error>;
