//! The whole simulation configuration (`SimConfig`), one TOML document, preset `paper` by default.
//!
//! Sections: `seed`; the plant (`[vehicle]`, `[rotors]`, `[electrical]`, `[battery]`, `[sensors]`,
//! see [`crate::config`]); `[controller]` (the vd-core gains); `[scenario]`; `[run]` (rates and
//! abort limits). Unknown keys are errors naming their path; every value is validated.
//!
//! The controller's *model* (mass, inertia, rotor coefficients, arm length, ESC range) is the plant's
//! nominal one: the controller knows the airframe but not the coaxial loss, the motor mismatch or the
//! battery state — those are the disturbances. `controller.reference_voltage` is the bus voltage the
//! ESC map was calibrated at.

use serde::{Deserialize, Serialize};
use vd_core::{
    AllocationParams, AttitudeReferenceParams, BatteryCompensationKind, BatteryScalingParams,
    CascadeParams, ForceObserverKind, HoverThrustKind, HoverThrustParams, LiftCompensationParams,
    NdoParams, ResistanceParams, RotationalParams, SmoParams, StaleStateParams, TorqueObserverKind,
    TranslationalParams, VdoParams, VehicleParams, VoltageFeedForwardParams,
};

use crate::config::{
    BatteryConfig, ElectricalConfig, PlantConfig, RotorConfig, SensorConfig, VehicleConfig,
    parse_toml, to_toml_string,
};
use crate::error::{Result, SimError};
use crate::scenario::ScenarioConfig;
use crate::sensors::PowerSensorConfig;

/// The gains of the vd-core cascade.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Translational loop gains.
    pub translational: TranslationalParams<f64>,
    /// VDO bandwidth and initial estimate.
    pub vdo: VdoParams<f64>,
    /// Axis along which the VDO's `Δf̂` enters `F_d` (`vdo-literal` always uses the paper's
    /// current thrust axis).
    pub lift_loss_axis: vd_core::LiftLossAxis,
    /// NDO gains and initial estimate.
    pub ndo: NdoParams<f64>,
    /// Attitude-reference singularity limits.
    pub attitude_reference: AttitudeReferenceParams<f64>,
    /// Rotational loop gains.
    pub rotational: RotationalParams<f64>,
    /// SMO gains.
    pub smo: SmoParams<f64>,
    /// Torque-authority compensation of the rotational law (`compensation` is forced to
    /// `lift-loss-ratio` by the `vdo-torque` controller; the paper's is `nominal`).
    pub torque_authority: vd_core::TorqueAuthorityParams<f64>,
    /// Bus voltage the ESC map was calibrated at, `V_ref` (V).
    pub reference_voltage: f64,
    /// Integral gain `K_i` of the PID comparators (s⁻³); default `K_p K_v / 10` (see
    /// `TranslationalParams::with_integral`).
    pub integral_gain: nalgebra::Vector3<f64>,
    /// PX4-style battery scaling.
    pub px4_scaling: BatteryScalingParams<f64>,
    /// ArduPilot-style lift compensation.
    pub ardupilot_lift: LiftCompensationParams<f64>,
    /// Resistance estimation of the battery compensations (`cells` is taken from `battery.cells`).
    pub resistance: ResistanceParams<f64>,
    /// PX4-style hover-thrust estimator.
    pub hover_thrust_estimator: HoverThrustParams<f64>,
    /// Voltage feed-forward filter (`enabled` is set by the controller kind).
    pub voltage_feed_forward: VoltageFeedForwardParams<f64>,
    /// Frozen-sample detection of the translational tick (rejects a bit-identical state estimate).
    pub stale_state: StaleStateParams,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            translational: TranslationalParams::default(),
            vdo: VdoParams::default(),
            lift_loss_axis: vd_core::LiftLossAxis::Current,
            ndo: NdoParams::default(),
            attitude_reference: AttitudeReferenceParams::default(),
            rotational: RotationalParams::default(),
            smo: SmoParams::default(),
            torque_authority: vd_core::TorqueAuthorityParams::default(),
            reference_voltage: 25.2,
            integral_gain: TranslationalParams::<f64>::default().with_integral().ki,
            px4_scaling: BatteryScalingParams::default(),
            ardupilot_lift: LiftCompensationParams::default(),
            resistance: ResistanceParams::default(),
            hover_thrust_estimator: HoverThrustParams::default(),
            voltage_feed_forward: VoltageFeedForwardParams::default(),
            stale_state: StaleStateParams::default(),
        }
    }
}

/// Message encoding of a flight's MCAP log ([`crate::mcap_log`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LogEncoding {
    /// ROS 2 CDR messages with `ros2msg` schemas: binary, compact, fast (the default).
    #[default]
    Cdr,
    /// JSON messages with `jsonschema` schemas: human-readable, several times slower to write.
    Json,
}

/// Loop rates, logging and abort limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Plant integration rate (Hz).
    pub plant_hz: u32,
    /// Rotational tick rate (Hz); must divide `plant_hz`.
    pub rotational_hz: u32,
    /// Translational tick rate (Hz); must divide `rotational_hz`.
    pub translational_hz: u32,
    /// Log / record rate (Hz); must divide `plant_hz`.
    pub log_hz: u32,
    /// Message encoding of the MCAP log (`"cdr"` or `"json"`).
    pub log_encoding: LogEncoding,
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
            abort_distance: 20.0,
            fault_hold_time: 0.5,
        }
    }
}

impl RunConfig {
    /// Checks rates (positive, exact integer ratios) and limits.
    pub fn validate(&self) -> Result<()> {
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
        if !(self.abort_distance.is_finite() && self.abort_distance > 0.0) {
            return Err(SimError::invalid_config(
                "run.abort_distance",
                self.abort_distance,
                "finite and > 0",
            ));
        }
        if !(self.fault_hold_time.is_finite() && self.fault_hold_time >= 0.0) {
            return Err(SimError::invalid_config(
                "run.fault_hold_time",
                self.fault_hold_time,
                "finite and >= 0",
            ));
        }
        Ok(())
    }
}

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

/// Faults injected at `time` (all off by default).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultConfig {
    /// When the faults start (s).
    pub time: f64,
    /// Sudden drop of the bus voltage as a fraction of it, e.g. 0.1 for −10 % (a failing cell
    /// link): violates the paper's Assumption 1 (bounded Δḟ). 0 = off.
    pub voltage_step_fraction: f64,
    /// Per-rotor thrust efficiency after the fault (dimensionless, in (0, 1]; 1 = healthy), in the
    /// allocation's rotor order.
    pub motor_efficiency: [f64; 8],
}

impl Default for FaultConfig {
    fn default() -> Self {
        Self {
            time: 60.0,
            voltage_step_fraction: 0.0,
            motor_efficiency: [1.0; 8],
        }
    }
}

impl FaultConfig {
    /// Whether any fault is configured.
    pub fn any(&self) -> bool {
        self.voltage_step_fraction > 0.0 || self.motor_efficiency.iter().any(|e| *e < 1.0)
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if !(self.time.is_finite() && self.time >= 0.0) {
            return Err(SimError::invalid_config(
                "faults.time",
                self.time,
                "finite and >= 0",
            ));
        }
        if !(self.voltage_step_fraction.is_finite()
            && (0.0..0.9).contains(&self.voltage_step_fraction))
        {
            return Err(SimError::invalid_config(
                "faults.voltage_step_fraction",
                self.voltage_step_fraction,
                "in [0, 0.9)",
            ));
        }
        for (i, e) in self.motor_efficiency.iter().enumerate() {
            if !(e.is_finite() && *e > 0.0 && *e <= 1.0) {
                return Err(SimError::invalid_config(
                    format!("faults.motor_efficiency[{i}]"),
                    e,
                    "in (0, 1]",
                ));
            }
        }
        Ok(())
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self::paper()
    }
}

/// Which controller flies (the names of `vd-sim --controllers`).
///
/// The paper's schemes (`baseline`, `ndo`, `vdo`) and the paper-literal VDO, plus the comparators of
/// the study: what PX4 and ArduPilot ship against battery sag, the PID fix every engineer tries
/// first, and vdrone's VDO + bus-voltage feed-forward hybrid. The comparators without an observer
/// keep the paper's PD gains, so each row changes one thing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The paper's baseline: PD + feed-forward, no observers.
    Baseline,
    /// NDO in the translational loop, SMO in the rotational loop.
    Ndo,
    /// Corrected VDO + SMO (the proposed scheme).
    Vdo,
    /// The paper-literal VDO (no `ζ̇ m v` term) + SMO.
    VdoLiteral,
    /// Baseline + integral action on the position error (`controller.integral_gain`, anti-windup).
    Pid,
    /// Baseline + PX4-style battery scaling of thrust and torque set-points.
    Px4Battery,
    /// Baseline + PX4-style hover-thrust estimator.
    Px4Hover,
    /// PID + hover-thrust estimator + battery scaling: the PX4 stack as users fly it.
    Px4,
    /// Baseline + ArduPilot-style lift compensation.
    ArdupilotBattery,
    /// Corrected VDO + SMO + measured-bus-voltage feed-forward in the ESC map.
    VdoVff,
    /// Corrected VDO + SMO + torque-authority compensation `ĝ = f/(f − Δf̂)` of the rate loop
    /// (docs/VDO_AXIS_COUPLING.md).
    VdoTorque,
}

impl ControllerKind {
    /// Every controller, in table order.
    pub const ALL: [ControllerKind; 11] = [
        Self::Baseline,
        Self::Ndo,
        Self::Vdo,
        Self::VdoLiteral,
        Self::Pid,
        Self::Px4Battery,
        Self::Px4Hover,
        Self::Px4,
        Self::ArdupilotBattery,
        Self::VdoVff,
        Self::VdoTorque,
    ];

    /// The paper's three schemes (the default of `vd-sim compare`).
    pub const PAPER: [ControllerKind; 3] = [Self::Baseline, Self::Ndo, Self::Vdo];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Baseline => "baseline",
            Self::Ndo => "ndo",
            Self::Vdo => "vdo",
            Self::VdoLiteral => "vdo-literal",
            Self::Pid => "pid",
            Self::Px4Battery => "px4-battery",
            Self::Px4Hover => "px4-hover",
            Self::Px4 => "px4",
            Self::ArdupilotBattery => "ardupilot-battery",
            Self::VdoVff => "vdo-vff",
            Self::VdoTorque => "vdo-torque",
        }
    }

    /// Parses a command-line name.
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| {
                SimError::invalid_input(
                    "controller",
                    name,
                    "one of baseline, ndo, vdo, vdo-literal, pid, px4-battery, px4-hover, px4, \
                     ardupilot-battery, vdo-vff, vdo-torque",
                )
            })
    }

    /// The observers this controller runs.
    pub fn observers(self) -> (ForceObserverKind, TorqueObserverKind) {
        match self {
            Self::Ndo => (ForceObserverKind::Ndo, TorqueObserverKind::Smo),
            Self::Vdo | Self::VdoVff | Self::VdoTorque => {
                (ForceObserverKind::Vdo, TorqueObserverKind::Smo)
            }
            Self::VdoLiteral => (ForceObserverKind::VdoLiteral, TorqueObserverKind::Smo),
            _ => (ForceObserverKind::None, TorqueObserverKind::None),
        }
    }

    /// Whether the position loop integrates its error.
    pub fn integral(self) -> bool {
        matches!(self, Self::Pid | Self::Px4)
    }

    /// The battery compensation of the set-points.
    pub fn battery_compensation(self) -> BatteryCompensationKind {
        match self {
            Self::Px4Battery | Self::Px4 => BatteryCompensationKind::Px4Scaling,
            Self::ArdupilotBattery => BatteryCompensationKind::ArduPilotLift,
            _ => BatteryCompensationKind::None,
        }
    }

    /// The hover thrust of the position loop.
    pub fn hover_thrust(self) -> HoverThrustKind {
        match self {
            Self::Px4Hover | Self::Px4 => HoverThrustKind::Estimator,
            _ => HoverThrustKind::Nominal,
        }
    }

    /// Whether the ESC map uses the measured bus voltage.
    pub fn voltage_feed_forward(self) -> bool {
        matches!(self, Self::VdoVff)
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl SimConfig {
    /// The built-in preset `paper` (DESIGN §5).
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

    /// The preset called `name` (only `paper` today).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(Self::paper()),
            _ => Err(SimError::invalid_input("preset", name, "one of paper")),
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
        }
    }

    /// The vd-core parameters of `controller`: gains from `[controller]`, model from the plant's
    /// nominal airframe.
    pub fn cascade_params(&self, controller: ControllerKind) -> CascadeParams<f64> {
        let c = &self.controller;
        let (force_observer, torque_observer) = controller.observers();
        CascadeParams {
            vehicle: VehicleParams {
                mass: self.vehicle.mass,
                gravity: self.vehicle.gravity,
                inertia: self.vehicle.inertia_matrix(),
            },
            translational: vd_core::TranslationalParams {
                ki: if controller.integral() {
                    c.integral_gain
                } else {
                    c.translational.ki
                },
                ..c.translational
            },
            force_observer,
            vdo: c.vdo,
            lift_loss_axis: match controller {
                ControllerKind::VdoLiteral => vd_core::LiftLossAxis::Current,
                _ => c.lift_loss_axis,
            },
            ndo: c.ndo,
            attitude_reference: c.attitude_reference,
            rotational: c.rotational,
            torque_observer,
            smo: c.smo,
            torque_authority: vd_core::TorqueAuthorityParams {
                compensation: match controller {
                    ControllerKind::VdoTorque => vd_core::TorqueAuthority::LiftLossRatio,
                    _ => c.torque_authority.compensation,
                },
                ..c.torque_authority
            },
            allocation: AllocationParams {
                arm_length: self.rotors.arm_length,
                thrust_coefficient: self.rotors.thrust_coefficient,
                torque_coefficient: self.rotors.torque_coefficient,
                speed_constant: self.rotors.speed_constant,
                reference_voltage: c.reference_voltage,
                command_min: self.rotors.command_min,
                command_max: self.rotors.command_max,
            },
            battery_compensation: controller.battery_compensation(),
            px4_scaling: c.px4_scaling,
            ardupilot_lift: c.ardupilot_lift,
            resistance: ResistanceParams {
                cells: f64::from(self.battery.cells),
                ..c.resistance
            },
            hover_thrust: controller.hover_thrust(),
            hover_thrust_estimator: c.hover_thrust_estimator,
            voltage_feed_forward: VoltageFeedForwardParams {
                enabled: controller.voltage_feed_forward(),
                ..c.voltage_feed_forward
            },
            stale_state: c.stale_state,
        }
    }

    /// Checks every section; errors name the key path.
    pub fn validate(&self) -> Result<()> {
        self.plant().validate()?;
        self.scenario.validate()?;
        self.run.validate()?;
        self.power_sensor.validate()?;
        self.faults.validate()?;
        self.cascade_params(ControllerKind::Vdo)
            .validate()
            .and_then(|_| self.cascade_params(ControllerKind::Px4).validate())
            // `cells` is replaced by `battery.cells` above, but a NaN written there must not pass
            .and_then(|_| self.controller.resistance.validate())
            .map_err(|e| match e {
                vd_core::Error::InvalidParameter {
                    field,
                    value,
                    expected,
                } => SimError::invalid_config(format!("controller.{field}"), value, expected),
                other => SimError::Core(other),
            })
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
    fn controller_names_round_trip() {
        for k in ControllerKind::ALL {
            assert_eq!(ControllerKind::from_name(k.name()).unwrap(), k);
        }
        assert!(ControllerKind::from_name("pid-tuned").is_err());
    }
}
