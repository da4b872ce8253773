//! The configuration of a flight, read from and written to TOML: one document, preset `paper` by
//! default (docs/DESIGN.md §5).
//!
//! * [`SimConfig`] (`sim.rs`): the whole document — `seed`, the plant sections, `[controller]`,
//!   `[scenario]`, `[run]`, `[power_sensor]`, `[faults]`;
//! * the plant: [`PlantConfig`] with [`VehicleConfig`] (`[vehicle]`), [`RotorConfig`] (`[rotors]`)
//!   and [`ElectricalConfig`] (`[electrical]`) in `plant.rs`, [`BatteryConfig`] (`[battery]`) in
//!   `battery.rs`, [`SensorConfig`] (`[sensors]`) in `sensors.rs`;
//! * [`ControllerConfig`] (`[controller]`, the vd-core gains of every controller), [`RunConfig`]
//!   (`[run]`), [`FaultConfig`] (`[faults]`); the scenario is [`crate::scenario::ScenarioConfig`];
//!   the power module [`PowerSensorConfig`] (`sensors.rs`).
//!
//! Every section rejects unknown keys, fills missing keys from its `Default` (the `paper` preset),
//! and has a `validate()` whose errors name the full key path and the rejected value, e.g.
//! ``invalid config: `battery.capacity_ah` = -1 (expected > 0)``. The checks are vd-core's
//! ([`vd_core::check`]), named here with the key path ([`Key::key`]).
//!
//! Units are SI everywhere except where a field's doc says otherwise (temperatures in °C, capacity
//! in A h). Frames: earth NED, body FRD (docs/DESIGN.md §3).

mod battery;
mod controller;
mod faults;
mod plant;
mod run;
mod sensors;
mod sim;

pub(crate) use battery::validate_ocv_table;
pub use battery::{BatteryConfig, FULL_CELL_VOLTAGE, LIPO_OCV_TABLE, RcBranch};
pub use controller::{ControllerConfig, VoltageFeedForwardConfig};
pub use faults::FaultConfig;
pub use plant::{ElectricalConfig, PlantConfig, RotorConfig, VehicleConfig};
pub use run::{LogEncoding, RecordMode, RunConfig};
pub use sensors::{PowerSensorConfig, SensorConfig, SensorFaultKind};
pub use sim::SimConfig;

use serde::Serialize;
use vd_core::check::Checked;

use crate::error::{Result, SimError};

/// Names a failed [`vd_core::check`] with its TOML key path, as [`SimError::InvalidConfig`].
pub trait Key {
    /// `Ok(())`, or the config error for the key `path` (e.g. `battery.rc_branches[0].r`).
    fn key(self, path: &str) -> Result<()>;
}

impl Key for Checked {
    fn key(self, path: &str) -> Result<()> {
        self.map_err(|v| SimError::invalid_config(path, v.value, v.expected.to_string()))
    }
}

/// Every component of the 3-vector at `path` is finite (errors name `path[i]`).
pub(crate) fn finite_vec3(path: &str, v: &[f64; 3]) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        vd_core::check::finite(*x).key(&format!("{path}[{i}]"))?;
    }
    Ok(())
}

/// Deserialises any config type from TOML with errors that name the key path
/// (unknown keys are reported as `section.key`). Does not validate.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T> {
    let de = toml::Deserializer::parse(text).map_err(|e| toml_error(".", &e))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = one_line(inner.message());
        let message = match inner.span() {
            Some(span) => format!("{message} (line {})", line_of(text, span.start)),
            None => message,
        };
        SimError::ParseConfig { path, message }
    })
}

/// Serialises any config type as pretty TOML.
pub fn to_toml_string<T: Serialize>(value: &T) -> Result<String> {
    toml::to_string(value).map_err(|e| SimError::SerializeConfig {
        message: one_line(&e.to_string()),
    })
}

fn toml_error(path: &str, e: &toml::de::Error) -> SimError {
    SimError::ParseConfig {
        path: path.to_string(),
        message: one_line(e.message()),
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn line_of(text: &str, offset: usize) -> usize {
    text.get(..offset)
        .map(|s| s.matches('\n').count() + 1)
        .unwrap_or(0)
}
