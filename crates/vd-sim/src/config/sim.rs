//! The whole configuration of a flight, [`SimConfig`]: one TOML document.
//!
//! Sections: `seed`; the plant (`[vehicle]`, `[rotors]`, `[electrical]`, `[battery]`, `[sensors]`);
//! `[controller]` (the vd-core gains); `[scenario]`; `[run]` (rates and abort limits);
//! `[power_sensor]`; `[faults]`. Unknown keys are errors naming their path; every value is
//! validated.
//!
//! The controller's *model* (mass, inertia, rotor coefficients, arm length, ESC range) is the
//! plant's
//! nominal one: the controller knows the airframe but not the coaxial loss, the motor mismatch or
//! the
//! battery state — those are the disturbances. `controller.reference_voltage` is the bus voltage
//! the
//! ESC map was calibrated at.

use serde::{Deserialize, Serialize};
use vd_core::{AllocationParams, CascadeParams, TorqueAuthorityParams, VehicleParams};

use super::{FaultConfig, RunConfig};
use crate::controller::{ControllerConfig, ControllerKind};
use crate::error::{Result, SimError};
use crate::plant::config::{
    BatteryConfig, ElectricalConfig, PlantConfig, PowerSensorConfig, RotorConfig, SensorConfig,
    VehicleConfig,
};
use crate::scenario::ScenarioConfig;
use crate::toml_io::{parse_toml, to_toml_string};

/// Longest accepted flight `scenario.duration` (s): 10⁶ s, 11.6 days of simulated time.
pub const MAX_DURATION: f64 = 1e6;

/// Largest estimated memory of a flight's record (bytes, [`SimConfig::record_bytes_estimate`]):
/// 2 GiB. A flight keeps every logged sample in memory (its [`FlightRecord`](crate::record::FlightRecord));
/// a config whose record would exceed this is refused before flying, naming `scenario.duration`
/// and `run.log_hz`. The bound applies to the stored record (`run.record = "full"`, thinned by
/// `run.record_hz`); a metrics-only flight keeps no sample and is not bounded by it.
pub const MAX_RECORD_BYTES: u64 = 2 << 30;

/// The complete configuration of a flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Seed of the motor mismatch and the sensor noise.
    pub seed: u64,
    /// Rigid body.
    pub vehicle: VehicleConfig,
    /// Rotors, ESCs, coaxial loss, mismatch.
    pub rotors: RotorConfig,
    /// Electrical load.
    pub electrical: ElectricalConfig,
    /// Battery.
    pub battery: BatteryConfig,
    /// Sensor model.
    pub sensors: SensorConfig,
    /// Controller gains.
    pub controller: ControllerConfig,
    /// Reference trajectory and duration.
    pub scenario: ScenarioConfig,
    /// Rates and limits.
    pub run: RunConfig,
    /// The power module (bus voltage and current) the comparators read.
    pub power_sensor: PowerSensorConfig,
    /// Faults injected during the flight (off by default).
    pub faults: FaultConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self::paper()
    }
}

impl SimConfig {
    /// The built-in preset `paper` (docs/DESIGN.md §5).
    pub fn paper() -> Self {
        Self {
            seed: 1,
            vehicle: VehicleConfig::default(),
            rotors: RotorConfig::default(),
            electrical: ElectricalConfig::default(),
            battery: BatteryConfig::default(),
            sensors: SensorConfig::default(),
            controller: ControllerConfig::default(),
            scenario: ScenarioConfig::default(),
            run: RunConfig::default(),
            power_sensor: PowerSensorConfig::default(),
            faults: FaultConfig::default(),
        }
    }

    /// The built-in preset `realistic` (docs/DESIGN.md §5.8): the `paper` preset flown with
    /// motion-capture-like state noise and latency, a noisy and delayed power module and rotor
    /// drag. Every other key (the ESC droop `rotors.winding_resistance` included, which `paper`
    /// already has) is the `paper` value; [`SimConfig::REALISTIC_KEYS`] lists the keys that differ.
    pub fn realistic() -> Self {
        let paper = Self::paper();
        Self {
            rotors: RotorConfig {
                drag_coefficient: 1.0e-4,
                ..paper.rotors.clone()
            },
            sensors: SensorConfig {
                enabled: true,
                position_noise_std: 0.002,
                velocity_noise_std: 0.02,
                attitude_noise_std: 0.002,
                rate_noise_std: 0.01,
                latency_s: 0.004,
                ..paper.sensors.clone()
            },
            power_sensor: PowerSensorConfig {
                voltage_noise_std: 0.05,
                current_noise_std: 0.2,
                latency_s: 0.01,
            },
            ..paper
        }
    }

    /// The dotted keys in which [`SimConfig::realistic`] differs from [`SimConfig::paper`].
    pub const REALISTIC_KEYS: [&'static str; 10] = [
        "rotors.drag_coefficient",
        "sensors.enabled",
        "sensors.position_noise_std",
        "sensors.velocity_noise_std",
        "sensors.attitude_noise_std",
        "sensors.rate_noise_std",
        "sensors.latency_s",
        "power_sensor.voltage_noise_std",
        "power_sensor.current_noise_std",
        "power_sensor.latency_s",
    ];

    /// The names of the built-in presets ([`SimConfig::preset`]).
    pub const PRESETS: [&'static str; 2] = ["paper", "realistic"];

    /// The preset called `name`: `paper` ([`SimConfig::paper`]) or `realistic`
    /// ([`SimConfig::realistic`]).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(Self::paper()),
            "realistic" => Ok(Self::realistic()),
            _ => Err(SimError::invalid_input(
                "preset",
                name,
                format!("one of {}", Self::PRESETS.join(", ")),
            )),
        }
    }

    /// Parses and validates a TOML document (missing keys take the `paper` values).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let c: Self = parse_toml(text)?;
        c.validate()?;
        Ok(c)
    }

    /// Reads, parses and validates a TOML file.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            SimError::invalid_input("config", path.display(), format!("a readable file ({e})"))
        })?;
        Self::from_toml_str(&text)
    }

    /// The config as TOML.
    pub fn to_toml_string(&self) -> Result<String> {
        to_toml_string(self)
    }

    /// The plant part.
    pub fn plant(&self) -> PlantConfig {
        PlantConfig {
            vehicle: self.vehicle.clone(),
            rotors: self.rotors.clone(),
            electrical: self.electrical.clone(),
            battery: self.battery.clone(),
            sensors: self.sensors.clone(),
            power_sensor: self.power_sensor,
        }
    }

    /// The controller's nominal rigid-body model: the plant's mass, gravity and inertia.
    pub fn vehicle_params(&self) -> VehicleParams<f64> {
        VehicleParams {
            mass: self.vehicle.mass,
            gravity: self.vehicle.gravity,
            inertia: self.vehicle.inertia_matrix(),
        }
    }

    /// The controller's nominal allocation model: the plant's rotor geometry and coefficients,
    /// its ESC command range, calibrated at `controller.reference_voltage`.
    pub fn allocation_params(&self) -> AllocationParams<f64> {
        AllocationParams {
            arm_length: self.rotors.arm_length,
            thrust_coefficient: self.rotors.thrust_coefficient,
            torque_coefficient: self.rotors.torque_coefficient,
            speed_constant: self.rotors.speed_constant,
            reference_voltage: self.controller.reference_voltage,
            command_min: self.rotors.command_min,
            command_max: self.rotors.command_max,
        }
    }

    /// The vd-core parameters of `controller`: gains from `[controller]`, model from the plant's
    /// nominal airframe, and the choices of the controller kind ([`ControllerKind`]).
    pub fn cascade_params(&self, controller: ControllerKind) -> CascadeParams<f64> {
        let c = &self.controller;
        CascadeParams {
            vehicle: self.vehicle_params(),
            translational: controller.translational(c),
            force_observer: controller.force_observer(c),
            attitude_reference: c.attitude_reference,
            rotational: c.rotational,
            torque_observer: controller.torque_observer(c),
            torque_authority: TorqueAuthorityParams {
                compensation: controller.torque_authority(c.torque_authority.compensation),
                ..c.torque_authority
            },
            allocation: self.allocation_params(),
            battery_compensation: controller.battery_compensation(c, self.battery.cells),
            hover_thrust: controller.hover_thrust(c),
            vertical: controller.vertical(c),
            esc_voltage: controller.esc_voltage(c),
            stale_state: c.stale_state,
        }
    }

    /// Estimated peak memory of the flight's record (bytes): `(duration × log_hz / record_every
    /// + 1)` samples of every [`FlightRecord`](crate::record::FlightRecord) field (8 bytes per float, 1
    /// per flag), twice (a growing `Vec` may hold up to twice its length while it reallocates);
    /// 0 for `run.record = "metrics"` (no sample is kept).
    pub fn record_bytes_estimate(&self) -> f64 {
        if self.run.record == super::RecordMode::Metrics {
            return 0.0;
        }
        let per_sample: usize = crate::record::FIELDS
            .iter()
            .map(|f| match f.kind {
                crate::record::FieldKind::Bool => f.width,
                crate::record::FieldKind::Float => 8 * f.width,
            })
            .sum();
        let rate = f64::from(self.run.log_hz) / self.run.record_every() as f64;
        let samples = (self.scenario.duration * rate).floor() + 1.0;
        2.0 * samples * per_sample as f64
    }

    /// Checks every section once; errors name the key path. Besides the sections, the controller's
    /// nominal model derived from the plant ([`SimConfig::vehicle_params`],
    /// [`SimConfig::allocation_params`]) must be valid for vd-core; the flight must be at most
    /// [`MAX_DURATION`] long and its record at most [`MAX_RECORD_BYTES`]. Whether the pack can
    /// power a hover is a separate check, [`SimConfig::check_hover`] (a component such as a lone
    /// battery may be studied beyond it).
    pub fn validate(&self) -> Result<()> {
        self.plant().validate()?;
        self.scenario.validate()?;
        if self.scenario.duration > MAX_DURATION {
            return Err(SimError::invalid_config(
                "scenario.duration",
                self.scenario.duration,
                format!("<= {MAX_DURATION} s"),
            ));
        }
        self.run.validate()?;
        let bytes = self.record_bytes_estimate();
        if bytes > MAX_RECORD_BYTES as f64 {
            return Err(SimError::invalid_config(
                "scenario.duration",
                self.scenario.duration,
                format!(
                    "a record of at most {} MiB: {} s at run.log_hz = {} Hz needs about {:.0} MiB; \
                     shorten the flight, lower run.log_hz or run.record_hz, or set run.record = \"metrics\"",
                    MAX_RECORD_BYTES >> 20,
                    self.scenario.duration,
                    self.run.log_hz,
                    bytes / f64::from(1u32 << 20)
                ),
            ));
        }
        self.power_sensor.validate()?;
        self.faults.validate()?;
        self.controller.validate()?;
        self.vehicle_params()
            .validate()
            .and_then(|_| self.allocation_params().validate())
            // the derived model too (`B⁺`, `1/k_T`, `k_Q/k_T` finite, `B` of full rank): a flight
            // must not start with a config that validates and then fails in the allocator
            .and_then(|_| vd_core::allocation::Allocator::new(self.allocation_params()).map(|_| ()))
            .map_err(|e| match e {
                vd_core::Error::InvalidParameter {
                    field,
                    value,
                    expected,
                } => {
                    let expected = expected.to_string();
                    // the effectiveness matrix is the arm geometry with the torque ratio
                    // `k_Q/k_T` in its yaw row: a rank-deficient one is set by all three keys
                    let key = if expected.contains("full-rank") {
                        "rotors.arm_length, rotors.thrust_coefficient, rotors.torque_coefficient"
                            .into()
                    } else {
                        model_key(field)
                    };
                    SimError::invalid_config(key, value, expected)
                }
                other => SimError::Core(other),
            })
    }

    /// Checks that the pack can deliver the electrical power of a hover at take-off (the
    /// plant's [`Plant::hover_load`](crate::plant::Plant::hover_load), closed form `E² / 4R`);
    /// else a [`SimError::InvalidConfig`] naming the keys that set the hover power and the pack's
    /// limit, and both powers. Every flight of the batch runner and of `vd-sim` checks it before
    /// flying. Assumes a valid config ([`SimConfig::validate`]).
    pub fn check_hover(&self) -> Result<()> {
        let plant =
            crate::plant::Plant::new(&self.plant(), f64::from(self.run.plant_hz), self.seed)?;
        match plant.hover_load() {
            Ok(_) => Ok(()),
            Err(SimError::InvalidInput { value, reason, .. }) => Err(SimError::invalid_config(
                HOVER_KEYS,
                format!("a hover power of {value} W"),
                format!(
                    "a hover the pack can power, {} at take-off: hover is impossible",
                    reason.trim_end_matches(" (pack maximum)")
                ),
            )),
            Err(e) => Err(e),
        }
    }
}

/// The keys that set the hover power (weight, rotor efficiency, electrical load) and the pack's
/// power limit at take-off, named when hover is impossible.
const HOVER_KEYS: &str = "vehicle.mass, vehicle.gravity, rotors.*, electrical.efficiency, \
                          electrical.aux_power, battery.cells, battery.soc0, battery.r0_per_cell, \
                          battery.wire_resistance";

/// The TOML key of a field of the nominal model: `vehicle.*` as is, `allocation.reference_voltage`
/// from `[controller]`, every other `allocation.*` from `[rotors]`.
fn model_key(field: &str) -> String {
    match field.split_once('.') {
        Some(("allocation", "reference_voltage")) => "controller.reference_voltage".into(),
        // the derived model as a whole (`B⁺`, `1/k_T`, `T_max`, `√(T_max/k_T)` not finite)
        None if field == "allocation" => "rotors.thrust_coefficient, rotors.torque_coefficient, \
                                          rotors.arm_length, rotors.speed_constant, \
                                          controller.reference_voltage"
            .into(),
        Some(("allocation", key)) => format!("rotors.{key}"),
        _ => field.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preset_round_trips_through_toml() {
        let c = SimConfig::paper();
        let text = c.to_toml_string().unwrap();
        assert_eq!(SimConfig::from_toml_str(&text).unwrap(), c);
        assert_eq!(SimConfig::from_toml_str("").unwrap(), c);
    }

    #[test]
    fn errors_name_the_key() {
        let e = SimConfig::from_toml_str("[controller.smo]\nl1 = -5.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("controller.smo.l1") && e.contains("-5"), "{e}");
        let e = SimConfig::from_toml_str("[run]\nrotational_hz = 300\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("run.rotational_hz"), "{e}");
        let e = SimConfig::from_toml_str("[scenario]\nperiodd = 3.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("scenario") && e.contains("periodd"), "{e}");
        let e = SimConfig::from_toml_str("[scenario]\nkind = \"loop\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("scenario.kind"), "{e}");
        let e = SimConfig::from_toml_str("[controller.translational]\nkp = [1.0, 2.0]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("controller.translational.kp"), "{e}");
    }

    #[test]
    fn a_valid_config_builds_every_controller() {
        // validation no longer goes through the cascade: it must still imply that every
        // controller can be built
        for text in [
            "",
            "[battery]\ncells = 4\n",
            "[rotors]\ncommand_min = 0.1\ncommand_max = 0.9\n",
            "[controller.hover_thrust_estimator]\nmin = 0.2\nmax = 0.3\n",
            "[controller.voltage_feed_forward]\nmin_fraction = 1.0\n",
        ] {
            let c = SimConfig::from_toml_str(text).unwrap();
            for k in ControllerKind::ALL {
                vd_core::CascadeController::new(c.cascade_params(k))
                    .unwrap_or_else(|e| panic!("{text:?} {k}: {e}"));
            }
        }
    }

    #[test]
    fn the_nominal_model_is_validated_under_the_plant_keys() {
        let e = SimConfig::from_toml_str("[vehicle]\ngravity = 0.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`vehicle.gravity` = 0 (expected > 0)"), "{e}");
    }
}
