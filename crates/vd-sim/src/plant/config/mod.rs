//! The plant sections `[vehicle]`, `[rotors]`, `[electrical]` and their assembly [`PlantConfig`]
//! with the battery and sensor sections.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use vd_core::check::{self, Interval};

mod battery;
mod sensors;

pub(crate) use battery::validate_ocv_table;
pub use battery::{BatteryConfig, FULL_CELL_VOLTAGE, LIPO_OCV_TABLE, RcBranch};
pub use sensors::{PowerSensorConfig, SensorConfig, SensorFaultKind};

use crate::error::{Result, SimError};
use crate::toml_io::{Key, parse_toml, to_toml_string};

fn fmt_matrix(m: &[[f64; 3]; 3]) -> String {
    format!("{m:?}")
}

/// Rigid-body parameters (section `vehicle`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleConfig {
    /// Total take-off mass `m` (kg).
    pub mass: f64,
    /// Inertia tensor `J` about the centre of mass in body FRD axes, row-major (kg m²). Must be
    /// symmetric and positive definite.
    pub inertia: [[f64; 3]; 3],
    /// Gravitational acceleration `g` along earth `+z` (down) (m/s²).
    pub gravity: f64,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        Self {
            mass: 2.8,
            inertia: [[0.045, 0.0, 0.0], [0.0, 0.045, 0.0], [0.0, 0.0, 0.08]],
            gravity: 9.81,
        }
    }
}

impl VehicleConfig {
    /// The inertia tensor as a matrix (kg m²).
    pub fn inertia_matrix(&self) -> Matrix3<f64> {
        let j = &self.inertia;
        Matrix3::new(
            j[0][0], j[0][1], j[0][2], //
            j[1][0], j[1][1], j[1][2], //
            j[2][0], j[2][1], j[2][2],
        )
    }

    /// Weight `m g` (N).
    pub fn weight(&self) -> f64 {
        self.mass * self.gravity
    }

    /// Checks every field (`vehicle.*`).
    pub fn validate(&self) -> Result<()> {
        check::positive(self.mass).key("vehicle.mass")?;
        check::non_negative(self.gravity).key("vehicle.gravity")?;
        for (r, row) in self.inertia.iter().enumerate() {
            for (c, x) in row.iter().enumerate() {
                check::finite(*x).key(&format!("vehicle.inertia[{r}][{c}]"))?;
            }
        }
        let j = self.inertia_matrix();
        let scale = j.amax();
        if (j - j.transpose()).amax() > 1e-12 * scale.max(f64::MIN_POSITIVE) {
            return Err(SimError::invalid_config(
                "vehicle.inertia",
                fmt_matrix(&self.inertia),
                "a symmetric matrix",
            ));
        }
        let pd = scale > 0.0
            && j.cholesky()
                .map(|c| c.l().diagonal().iter().all(|d| *d > 1e-12 * scale.sqrt()))
                .unwrap_or(false);
        if !pd {
            return Err(SimError::invalid_config(
                "vehicle.inertia",
                fmt_matrix(&self.inertia),
                "a positive-definite matrix",
            ));
        }
        Ok(())
    }
}

/// Motor, ESC and rotor parameters (section `rotors`).
///
/// The rotor layout (positions, spin directions, upper/lower) is
/// `vd_core::allocation::coaxial_x8_geometry`
/// with [`RotorConfig::arm_length`], so plant and controller agree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotorConfig {
    /// Motor time constant `τ_m` of `ω̇ = (ω_ss − ω)/τ_m` (s).
    pub time_constant: f64,
    /// Nominal motor speed constant `K_v` (rad/s/V): the open-loop ESC's steady speed is
    /// `ω_ss = K_v (u V_bus − I_m R_m)` (docs/DESIGN.md §5.2); its torque constant is `1/K_v`
    /// (N m/A, SI).
    pub speed_constant: f64,
    /// Thrust coefficient `k_T` of an upper rotor, `T = k_T ω²` (N s²).
    pub thrust_coefficient: f64,
    /// Drag-torque coefficient `k_Q` of an upper rotor, `Q = k_Q ω²` (N m s²).
    pub torque_coefficient: f64,
    /// Arm length `l`, centre of mass to rotor axis (m).
    pub arm_length: f64,
    /// Coaxial factor `κ` in `(0, 1]`: a lower rotor makes `κ k_T ω²` of thrust (dimensionless).
    pub coaxial_factor: f64,
    /// Lower-rotor torque factor `c_Q` (> 0): a lower rotor, in the upper rotor's slipstream,
    /// needs `c_Q k_Q ω²` of drag torque (dimensionless). Default 1.058 from momentum theory with
    /// `κ = 0.75` and an induced share of 0.6 of the upper rotor's power (docs/DESIGN.md §5.2);
    /// `κ^1.5` is the model before issue 13.
    pub lower_torque_factor: f64,
    /// Winding resistance `R_m` of each motor (Ω, ≥ 0): the steady speed droops with the motor
    /// current, `ω_ss = K_v (u V_bus − I_m R_m)`, and the copper loss `I_m² R_m` is drawn from the
    /// bus. 0 = the ideal ESC `ω_ss = K_v u V_bus`. Default 0.10 Ω: the range of datasheets of
    /// ~400 rpm/V outrunners for 6S, not measured on the paper's motors (docs/DESIGN.md §5.8).
    pub winding_resistance: f64,
    /// Rotor drag coefficient `k_d` (N s/m per rad/s, ≥ 0): each rotor feels
    /// `F_i = −k_d |ω_i| v_⊥` in the body frame, `v_⊥` the body velocity perpendicular to the rotor
    /// axis (blade flapping and induced drag, Martin & Salaün 2010). 0 = off (the `paper` preset).
    pub drag_coefficient: f64,
    /// Half-width of the uniform per-motor speed-constant mismatch: `K_v,i = K_v (1 + δ_i)`,
    /// `δ_i ~ U[−mismatch, +mismatch]` (dimensionless, in `[0, 1)`).
    pub mismatch: f64,
    /// Lowest normalised ESC command accepted; lower commands are clamped (dimensionless, in
    /// `[0, 1)`).
    pub command_min: f64,
    /// Highest normalised ESC command accepted; higher commands are clamped (dimensionless, in
    /// `(command_min, 1]`).
    pub command_max: f64,
}

impl Default for RotorConfig {
    fn default() -> Self {
        Self {
            time_constant: 0.03,
            speed_constant: 43.6,
            thrust_coefficient: 1.2e-5,
            torque_coefficient: 2.4e-7,
            arm_length: 0.30,
            coaxial_factor: 0.75,
            lower_torque_factor: 1.058,
            winding_resistance: 0.10,
            drag_coefficient: 0.0,
            mismatch: 0.02,
            command_min: 0.0,
            command_max: 1.0,
        }
    }
}

impl RotorConfig {
    /// Checks every field (`rotors.*`).
    pub fn validate(&self) -> Result<()> {
        check::positive(self.time_constant).key("rotors.time_constant")?;
        check::positive(self.speed_constant).key("rotors.speed_constant")?;
        check::positive(self.thrust_coefficient).key("rotors.thrust_coefficient")?;
        check::positive(self.torque_coefficient).key("rotors.torque_coefficient")?;
        check::positive(self.arm_length).key("rotors.arm_length")?;
        check::in_range(self.coaxial_factor, Interval::left_open(0.0, 1.0))
            .key("rotors.coaxial_factor")?;
        check::positive(self.lower_torque_factor).key("rotors.lower_torque_factor")?;
        check::non_negative(self.winding_resistance).key("rotors.winding_resistance")?;
        check::non_negative(self.drag_coefficient).key("rotors.drag_coefficient")?;
        check::in_range(self.mismatch, Interval::right_open(0.0, 1.0)).key("rotors.mismatch")?;
        check::in_range(self.command_min, Interval::right_open(0.0, 1.0))
            .key("rotors.command_min")?;
        check::in_range(self.command_max, Interval::left_open(0.0, 1.0))
            .key("rotors.command_max")?;
        check::that(
            self.command_max,
            self.command_max > self.command_min,
            "> rotors.command_min",
        )
        .key("rotors.command_max")
    }
}

/// Power-train parameters (section `electrical`):
/// `I = (Σ (Q_i ω_i + I_m,i² R_m) / η + P_aux) / V_bus`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ElectricalConfig {
    /// Efficiency `η` of the ESCs and of the motor losses other than copper (iron, friction), from
    /// bus power to the motors' shaft + copper power `Σ (Q_i ω_i + I_m,i² R_m)` (dimensionless, in
    /// `(0, 1]`). Before issue 13 (no winding resistance) it was the whole motor + ESC efficiency.
    pub efficiency: f64,
    /// Constant auxiliary electrical load `P_aux` (avionics) (W).
    pub aux_power: f64,
}

impl Default for ElectricalConfig {
    fn default() -> Self {
        Self {
            efficiency: 0.90,
            aux_power: 20.0,
        }
    }
}

impl ElectricalConfig {
    /// Checks every field (`electrical.*`).
    pub fn validate(&self) -> Result<()> {
        check::in_range(self.efficiency, Interval::left_open(0.0, 1.0))
            .key("electrical.efficiency")?;
        check::non_negative(self.aux_power).key("electrical.aux_power")
    }
}

/// The whole plant: one field per TOML section. `Default` is the `paper` preset of docs/DESIGN.md
/// §5.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Rigid body (`[vehicle]`).
    pub vehicle: VehicleConfig,
    /// Motors, ESCs and rotors (`[rotors]`).
    pub rotors: RotorConfig,
    /// Power train (`[electrical]`).
    pub electrical: ElectricalConfig,
    /// Battery pack (`[battery]`).
    pub battery: BatteryConfig,
    /// Sensors (`[sensors]`).
    pub sensors: SensorConfig,
    /// The power module: bus voltage and current as a flight stack reads them (`[power_sensor]`).
    pub power_sensor: PowerSensorConfig,
}

impl PlantConfig {
    /// Checks every section.
    pub fn validate(&self) -> Result<()> {
        self.vehicle.validate()?;
        self.rotors.validate()?;
        self.electrical.validate()?;
        self.battery.validate()?;
        self.sensors.validate()?;
        self.power_sensor.validate()?;
        Ok(())
    }

    /// The controller's *nominal* allocation model matching this plant: the same arm length, `k_T`,
    /// `k_Q` and nominal `K_v`, calibrated at full charge `V_ref = N × 4.2 V` (docs/DESIGN.md
    /// §4.8), with
    /// `vd_core`'s default command range. It knows neither the coaxial loss, the mismatch nor the
    /// sag.
    pub fn nominal_allocation_params(&self) -> vd_core::allocation::AllocationParams<f64> {
        vd_core::allocation::AllocationParams {
            arm_length: self.rotors.arm_length,
            thrust_coefficient: self.rotors.thrust_coefficient,
            torque_coefficient: self.rotors.torque_coefficient,
            speed_constant: self.rotors.speed_constant,
            reference_voltage: f64::from(self.battery.cells) * FULL_CELL_VOLTAGE,
            ..Default::default()
        }
    }

    /// Parses a TOML document (missing keys take their default) and validates it.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let config: Self = parse_toml(text)?;
        config.validate()?;
        Ok(config)
    }

    /// The configuration as a pretty TOML document (parses back to an equal config).
    pub fn to_toml_string(&self) -> Result<String> {
        to_toml_string(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid() {
        PlantConfig::default().validate().unwrap();
    }

    #[test]
    fn default_round_trips_through_toml() {
        let c = PlantConfig::default();
        let s = c.to_toml_string().unwrap();
        let back = PlantConfig::from_toml_str(&s).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn nominal_allocation_matches_vd_core_defaults_for_the_paper_preset() {
        let a = PlantConfig::default().nominal_allocation_params();
        let d = vd_core::allocation::AllocationParams::<f64>::default();
        approx::assert_relative_eq!(
            a.reference_voltage,
            d.reference_voltage,
            max_relative = 1e-15
        );
        assert_eq!(
            a,
            vd_core::allocation::AllocationParams {
                reference_voltage: a.reference_voltage,
                ..d
            }
        );
    }

    #[test]
    fn empty_document_is_the_default() {
        assert_eq!(
            PlantConfig::from_toml_str("").unwrap(),
            PlantConfig::default()
        );
    }
}
