//! The sensor sections: `[sensors]` (noise, bias, latency and fault injection of the state
//! estimate) and `[power_sensor]` (the power module the comparators read).

use serde::{Deserialize, Serialize};
use strum::{EnumIter, EnumString, IntoStaticStr, VariantNames};
use vd_core::check::{self, Interval};

use crate::error::{Result, SimError};
use crate::names;
use crate::toml_io::{Key, finite_vec3};

/// What a faulty state-estimate sample is (`sensors.fault_kind`).
///
/// Names: serde and strum kebab-case ([`crate::names`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[derive(EnumString, IntoStaticStr, VariantNames, EnumIter)]
#[strum(serialize_all = "kebab-case")]
pub enum SensorFaultKind {
    /// Every component NaN (a glitching estimator): the ticks reject it as non-finite.
    #[default]
    Nan,
    /// The previous measurement again, bit for bit (a stuck estimator): the translational tick
    /// rejects it as stale once it repeats at a translational tick.
    Frozen,
}

impl SensorFaultKind {
    /// The name (`nan`, `frozen`).
    pub fn name(self) -> &'static str {
        names::name(self)
    }

    /// Parses a name; the error lists the valid ones.
    pub fn from_name(name: &str) -> Result<Self> {
        names::parse("sensors.fault_kind", name)
    }
}

/// Sensor model (section `sensors`): ideal unless `enabled`. Each measured quantity is
/// `truth(t − latency) + bias + noise`, noise white Gaussian per axis with the given standard
/// deviation.
///
/// Fault injection (off by default, independent of `enabled`): a measurement is faulty with
/// probability `fault_rate` (seeded, its own random stream) or whenever its time lies in one of
/// `fault_windows`; a faulty sample is of kind `fault_kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Turns noise, bias and latency on; `false` = measurements equal the true state.
    pub enabled: bool,
    /// Position noise standard deviation per earth axis (m).
    pub position_noise_std: f64,
    /// Velocity noise standard deviation per earth axis (m/s).
    pub velocity_noise_std: f64,
    /// Attitude noise standard deviation per body axis, as a small rotation (rad).
    pub attitude_noise_std: f64,
    /// Body-rate noise standard deviation per body axis (rad/s).
    pub rate_noise_std: f64,
    /// Constant position bias, earth NED (m).
    pub position_bias: [f64; 3],
    /// Constant velocity bias, earth NED (m/s).
    pub velocity_bias: [f64; 3],
    /// Constant attitude bias as a body-frame rotation vector (rad).
    pub attitude_bias: [f64; 3],
    /// Constant body-rate bias, body FRD (rad/s).
    pub rate_bias: [f64; 3],
    /// Measurement latency: a measurement at time `t` shows the state at `t − latency_s` (s).
    pub latency_s: f64,
    /// Probability that a measurement is faulty (dimensionless, in [0, 1]; 0 = off).
    pub fault_rate: f64,
    /// What a faulty measurement is: `"nan"` or `"frozen"`.
    pub fault_kind: SensorFaultKind,
    /// Time windows `[start, end)` (s) in which every measurement is faulty.
    pub fault_windows: Vec<[f64; 2]>,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            position_noise_std: 0.0,
            velocity_noise_std: 0.0,
            attitude_noise_std: 0.0,
            rate_noise_std: 0.0,
            position_bias: [0.0; 3],
            velocity_bias: [0.0; 3],
            attitude_bias: [0.0; 3],
            rate_bias: [0.0; 3],
            latency_s: 0.0,
            fault_rate: 0.0,
            fault_kind: SensorFaultKind::Nan,
            fault_windows: Vec::new(),
        }
    }
}

impl SensorConfig {
    /// Checks every field (`sensors.*`).
    pub fn validate(&self) -> Result<()> {
        check::non_negative(self.position_noise_std).key("sensors.position_noise_std")?;
        check::non_negative(self.velocity_noise_std).key("sensors.velocity_noise_std")?;
        check::non_negative(self.attitude_noise_std).key("sensors.attitude_noise_std")?;
        check::non_negative(self.rate_noise_std).key("sensors.rate_noise_std")?;
        finite_vec3("sensors.position_bias", &self.position_bias)?;
        finite_vec3("sensors.velocity_bias", &self.velocity_bias)?;
        finite_vec3("sensors.attitude_bias", &self.attitude_bias)?;
        finite_vec3("sensors.rate_bias", &self.rate_bias)?;
        check::in_range(self.latency_s, Interval::closed(0.0, 10.0)).key("sensors.latency_s")?;
        check::in_range(self.fault_rate, Interval::closed(0.0, 1.0)).key("sensors.fault_rate")?;
        for (i, [start, end]) in self.fault_windows.iter().enumerate() {
            check::non_negative(*start).key(&format!("sensors.fault_windows[{i}][0]"))?;
            check::finite(*end).key(&format!("sensors.fault_windows[{i}][1]"))?;
            if end <= start {
                return Err(SimError::invalid_config(
                    format!("sensors.fault_windows[{i}][1]"),
                    end,
                    format!("> the window's start {start}"),
                ));
            }
        }
        Ok(())
    }
}

/// The power module a flight stack reads bus voltage and current from (used by the battery
/// compensations and the voltage feed-forward). Ideal by default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PowerSensorConfig {
    /// Standard deviation of the voltage noise (V).
    pub voltage_noise_std: f64,
    /// Standard deviation of the current noise (A).
    pub current_noise_std: f64,
    /// Latency of the measurement (s), rounded to whole plant steps.
    pub latency_s: f64,
}

impl Default for PowerSensorConfig {
    fn default() -> Self {
        Self {
            voltage_noise_std: 0.0,
            current_noise_std: 0.0,
            latency_s: 0.0,
        }
    }
}

impl PowerSensorConfig {
    /// Checks every field (finite, non-negative, latency ≤ 1 s).
    pub fn validate(&self) -> Result<()> {
        check::non_negative(self.voltage_noise_std).key("power_sensor.voltage_noise_std")?;
        check::non_negative(self.current_noise_std).key("power_sensor.current_noise_std")?;
        check::in_range(self.latency_s, Interval::closed(0.0, 1.0)).key("power_sensor.latency_s")
    }
}
