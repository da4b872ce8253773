//! The one error type of the simulator crate.
//!
//! Every fallible function of `vd-sim` returns [`SimError`]; none of them panics on bad input.
//! Every message is a single line that names the offending key or input and its value.

use std::fmt::Display;

/// Every way a call into the simulator can fail.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A configuration value is outside its valid range (or not finite).
    #[error("invalid config: `{path}` = {value} (expected {reason})")]
    InvalidConfig {
        /// Full key path, e.g. `battery.capacity_ah` or `battery.ocv_table[3]`.
        path: String,
        /// The rejected value, as written.
        value: String,
        /// What is expected, e.g. `> 0`.
        reason: String,
    },
    /// A configuration document could not be parsed (syntax, unknown key, wrong type).
    #[error("cannot parse config at `{path}`: {message}")]
    ParseConfig {
        /// Key path where parsing failed (`.` for the document root).
        path: String,
        /// One-line description of the problem.
        message: String,
    },
    /// A configuration could not be written as TOML.
    #[error("cannot serialise config: {message}")]
    SerializeConfig {
        /// One-line description of the problem.
        message: String,
    },
    /// A run-time input (time step, command, state) is invalid.
    #[error("invalid input: `{name}` = {value} (expected {reason})")]
    InvalidInput {
        /// Name of the input, e.g. `dt` or `commands[3]`.
        name: String,
        /// The rejected value.
        value: String,
        /// What is expected.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("i/o error: {0}")]
    Io(#[from] std::io::Error),
    /// The controller core rejected a call.
    #[error("core error: {0}")]
    Core(#[from] vd_core::Error),
}

impl SimError {
    /// Builds [`SimError::InvalidConfig`].
    pub fn invalid_config(
        path: impl Into<String>,
        value: impl Display,
        reason: impl Into<String>,
    ) -> Self {
        SimError::InvalidConfig {
            path: path.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// Builds [`SimError::InvalidInput`].
    pub fn invalid_input(
        name: impl Into<String>,
        value: impl Display,
        reason: impl Into<String>,
    ) -> Self {
        SimError::InvalidInput {
            name: name.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// Result alias of the simulator crate.
pub type Result<T, E = SimError> = std::result::Result<T, E>;

/// `dt` (s) must be finite and in `(0, vd_core::MAX_TIME_STEP]`.
pub(crate) fn check_time_step(dt: f64) -> Result<()> {
    if dt.is_finite() && dt > 0.0 && dt <= vd_core::MAX_TIME_STEP {
        Ok(())
    } else {
        Err(SimError::invalid_input(
            "dt",
            dt,
            format!("0 < dt <= {} s", vd_core::MAX_TIME_STEP),
        ))
    }
}

/// A run-time scalar input must be finite.
pub(crate) fn check_finite(name: impl Into<String>, x: f64) -> Result<()> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(SimError::invalid_input(name, x, "a finite number"))
    }
}

/// As [`check_finite`] for element `index` of the input `name` (the message, `name[index]`, is only
/// built on error, so the check does not allocate on the hot path).
pub(crate) fn check_finite_at(name: &str, index: usize, x: f64) -> Result<()> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(SimError::invalid_input(
            format!("{name}[{index}]"),
            x,
            "a finite number",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_one_line_and_name_the_path() {
        let e = SimError::invalid_config("battery.capacity_ah", -1.0, "> 0");
        assert_eq!(
            e.to_string(),
            "invalid config: `battery.capacity_ah` = -1 (expected > 0)"
        );
        let e: SimError = vd_core::Error::NonFinite { field: "velocity" }.into();
        assert!(!e.to_string().contains('\n'));
        assert!(check_time_step(0.0).is_err());
        assert!(check_time_step(f64::NAN).is_err());
        assert!(check_time_step(1e-3).is_ok());
    }
}
