//! The configuration of a flight, read from and written to TOML: one document, preset `paper` by
//! default (docs/DESIGN.md §5).
//!
//! * [`SimConfig`] (`sim.rs`): the whole document — `seed`, the plant sections, `[controller]`,
//!   `[scenario]`, `[run]`, `[power_sensor]`, `[faults]`;
//! * the plant's sections, defined with the plant (`crate::plant::config`) and re-exported here:
//!   [`PlantConfig`] with [`VehicleConfig`] (`[vehicle]`), [`RotorConfig`] (`[rotors]`),
//!   [`ElectricalConfig`] (`[electrical]`), [`BatteryConfig`] (`[battery]`), [`SensorConfig`]
//!   (`[sensors]`) and the power module [`PowerSensorConfig`] (`[power_sensor]`);
//! * [`ControllerConfig`] (`[controller]`, the vd-core gains of every controller, defined with the
//!   controller choice in `crate::controller`), [`RunConfig`] (`[run]`), [`FaultConfig`]
//!   (`[faults]`); the scenario is `crate::scenario::ScenarioConfig`.
//!
//! Every section rejects unknown keys, fills missing keys from its `Default` (the `paper` preset),
//! and has a `validate()` whose errors name the full key path and the rejected value, e.g.
//! ``invalid config: `battery.capacity_ah` = -1 (expected > 0)``. The checks are vd-core's
//! ([`vd_core::check`]), named with the key path by `crate::toml_io::Key`.
//!
//! Units are SI everywhere except where a field's doc says otherwise (temperatures in °C, capacity
//! in A h). Frames: earth NED, body FRD (docs/DESIGN.md §3).

mod faults;
mod run;
mod sim;

pub use crate::controller::{ControllerConfig, VoltageFeedForwardConfig};
pub use crate::plant::config::{
    BatteryConfig, ElectricalConfig, FULL_CELL_VOLTAGE, LIPO_OCV_TABLE, PlantConfig,
    PowerSensorConfig, RcBranch, RotorConfig, SensorConfig, SensorFaultKind, VehicleConfig,
};
pub use crate::toml_io::{
    Key, MAX_CONFIG_BYTES, check_shape, parse_toml, read_config_file, to_toml_string,
};
pub use faults::FaultConfig;
pub use run::{LogEncoding, MAX_PLANT_HZ, RecordMode, RunConfig};
pub use sim::{MAX_DURATION, MAX_RECORD_BYTES, SimConfig};
