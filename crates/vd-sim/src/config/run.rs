//! The run section `[run]`: loop rates, logging and abort limits.

use serde::{Deserialize, Serialize};
use strum::{EnumIter, EnumString, IntoStaticStr, VariantNames};
use vd_core::check;

use crate::error::{Result, SimError};
use crate::names;
use crate::toml_io::Key;

/// Message encoding of a flight's MCAP log (the `mcap_log` module).
///
/// Names: serde and strum kebab-case ([`crate::names`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[derive(EnumString, IntoStaticStr, VariantNames, EnumIter)]
#[strum(serialize_all = "kebab-case")]
pub enum LogEncoding {
    /// ROS 2 CDR messages with `ros2msg` schemas: binary, compact, fast (the default).
    #[default]
    Cdr,
    /// JSON messages with `jsonschema` schemas: human-readable, several times slower to write.
    Json,
}

impl LogEncoding {
    /// The name (`cdr`, `json`).
    pub fn name(self) -> &'static str {
        names::name(self)
    }

    /// Parses a name; the error lists the valid ones.
    pub fn from_name(name: &str) -> Result<Self> {
        names::parse("run.log_encoding", name)
    }
}

/// Highest accepted plant integration rate `run.plant_hz` (Hz): a 10 µs step, 10× the paper's
/// 1 kHz. The cost of a flight is proportional to `plant_hz × duration`; a rate far above this
/// buys no accuracy (the motor time constant is 30 ms) and makes a short flight take hours.
pub const MAX_PLANT_HZ: u32 = 100_000;

/// What a flight keeps of its samples ([`crate::record::FlightRecord`]).
///
/// Names: serde and strum kebab-case ([`crate::names`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[derive(EnumString, IntoStaticStr, VariantNames, EnumIter)]
#[strum(serialize_all = "kebab-case")]
pub enum RecordMode {
    /// Every sample at `run.log_hz` (or at `run.record_hz` if set): the full record.
    #[default]
    Full,
    /// No sample: only the flight's metrics ([`crate::record::metrics::FlightMetrics`]), accumulated
    /// while flying, in memory independent of the flight's length.
    Metrics,
}

impl RecordMode {
    /// The name (`full`, `metrics`).
    pub fn name(self) -> &'static str {
        names::name(self)
    }

    /// Parses a name; the error lists the valid ones.
    pub fn from_name(name: &str) -> Result<Self> {
        names::parse("run.record", name)
    }
}

/// Loop rates, logging and abort limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Plant integration rate (Hz), at most [`MAX_PLANT_HZ`].
    pub plant_hz: u32,
    /// Rotational tick rate (Hz); must divide `plant_hz`.
    pub rotational_hz: u32,
    /// Translational tick rate (Hz); must divide `rotational_hz`.
    pub translational_hz: u32,
    /// Log / record rate (Hz); must divide `plant_hz`.
    pub log_hz: u32,
    /// Message encoding of the MCAP log (`"cdr"` or `"json"`).
    pub log_encoding: LogEncoding,
    /// What the flight keeps of its samples: `"full"` (the record) or `"metrics"` (none; the
    /// metrics are computed while flying, from every sample at `log_hz`, either way).
    pub record: RecordMode,
    /// Rate of the stored record (Hz), a divisor of `log_hz`: every `log_hz / record_hz`-th
    /// sample is kept (the metrics still use every sample at `log_hz`). Absent: `log_hz`. Only
    /// with `record = "full"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record_hz: Option<u32>,
    /// Position error beyond which the flight is declared diverged (m).
    pub abort_distance: f64,
    /// How long the runner keeps flying on the last good command while the controller rejects its
    /// input before ending the flight (s).
    pub fault_hold_time: f64,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            plant_hz: 1000,
            rotational_hz: 500,
            translational_hz: 100,
            log_hz: 100,
            log_encoding: LogEncoding::Cdr,
            record: RecordMode::Full,
            record_hz: None,
            abort_distance: 20.0,
            fault_hold_time: 0.5,
        }
    }
}

impl RunConfig {
    /// Log samples per stored record sample (`log_hz / record_hz`; 1 without `record_hz`).
    pub fn record_every(&self) -> u64 {
        self.record_hz
            .filter(|&hz| hz > 0)
            .map_or(1, |hz| u64::from(self.log_hz / hz).max(1))
    }

    /// Checks rates (positive, at most [`MAX_PLANT_HZ`], exact integer ratios) and limits.
    pub fn validate(&self) -> Result<()> {
        if self.plant_hz > MAX_PLANT_HZ {
            return Err(SimError::invalid_config(
                "run.plant_hz",
                self.plant_hz,
                format!("<= {MAX_PLANT_HZ} Hz"),
            ));
        }
        for (k, v) in [
            ("plant_hz", self.plant_hz),
            ("rotational_hz", self.rotational_hz),
            ("translational_hz", self.translational_hz),
            ("log_hz", self.log_hz),
        ] {
            if v == 0 {
                return Err(SimError::invalid_config(format!("run.{k}"), v, "> 0"));
            }
        }
        let ratio = |k: &str, a: u32, b: u32, what: &str| {
            if a.is_multiple_of(b) {
                Ok(())
            } else {
                Err(SimError::invalid_config(
                    format!("run.{k}"),
                    b,
                    format!("a divisor of {what} = {a}"),
                ))
            }
        };
        ratio(
            "rotational_hz",
            self.plant_hz,
            self.rotational_hz,
            "run.plant_hz",
        )?;
        ratio(
            "translational_hz",
            self.rotational_hz,
            self.translational_hz,
            "run.rotational_hz",
        )?;
        ratio("log_hz", self.plant_hz, self.log_hz, "run.plant_hz")?;
        if let Some(hz) = self.record_hz {
            if self.record == RecordMode::Metrics {
                return Err(SimError::invalid_config(
                    "run.record_hz",
                    hz,
                    "absent with run.record = \"metrics\" (no sample is kept)",
                ));
            }
            if hz == 0 {
                return Err(SimError::invalid_config("run.record_hz", hz, "> 0"));
            }
            ratio("record_hz", self.log_hz, hz, "run.log_hz")?;
        }
        check::positive(self.abort_distance).key("run.abort_distance")?;
        check::non_negative(self.fault_hold_time).key("run.fault_hold_time")?;
        Ok(())
    }
}
