//! Configuration of the simulated plant (DESIGN §5), read from and written to TOML.
//!
//! [`PlantConfig`] has one section per part of the plant: [`VehicleConfig`] (`vehicle`),
//! [`RotorConfig`] (`rotors`), [`ElectricalConfig`] (`electrical`), [`BatteryConfig`] (`battery`) and
//! [`SensorConfig`] (`sensors`). Every section rejects unknown keys, fills missing keys from its
//! `Default` (the `paper` preset of DESIGN §5), and has a `validate()` whose errors name the full key
//! path and the rejected value, e.g. ``invalid config: `battery.capacity_ah` = -1 (expected > 0)``.
//!
//! Units are SI everywhere except where a field's doc says otherwise (temperatures in °C, capacity in
//! A h). Frames: earth NED, body FRD (DESIGN §3).

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

// ---------------------------------------------------------------------------------------------
// validation helpers
// ---------------------------------------------------------------------------------------------

fn finite(path: &str, x: f64) -> Result<()> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(SimError::invalid_config(path, x, "a finite number"))
    }
}

fn positive(path: &str, x: f64) -> Result<()> {
    finite(path, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(SimError::invalid_config(path, x, "> 0"))
    }
}

fn non_negative(path: &str, x: f64) -> Result<()> {
    finite(path, x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        Err(SimError::invalid_config(path, x, ">= 0"))
    }
}

/// `lo < x <= hi` (`lo_open`) or `lo <= x <= hi`.
fn in_range(path: &str, x: f64, lo: f64, hi: f64, lo_open: bool) -> Result<()> {
    finite(path, x)?;
    let ok = if lo_open {
        x > lo && x <= hi
    } else {
        x >= lo && x <= hi
    };
    if ok {
        Ok(())
    } else {
        let open = if lo_open { "(" } else { "[" };
        Err(SimError::invalid_config(
            path,
            x,
            format!("in {open}{lo}, {hi}]"),
        ))
    }
}

fn finite_vec3(path: &str, v: &[f64; 3]) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{path}[{i}]"), *x)?;
    }
    Ok(())
}

fn fmt_matrix(m: &[[f64; 3]; 3]) -> String {
    format!("{m:?}")
}

// ---------------------------------------------------------------------------------------------
// vehicle
// ---------------------------------------------------------------------------------------------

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
        positive("vehicle.mass", self.mass)?;
        non_negative("vehicle.gravity", self.gravity)?;
        for (r, row) in self.inertia.iter().enumerate() {
            for (c, x) in row.iter().enumerate() {
                finite(&format!("vehicle.inertia[{r}][{c}]"), *x)?;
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

// ---------------------------------------------------------------------------------------------
// rotors
// ---------------------------------------------------------------------------------------------

/// Motor, ESC and rotor parameters (section `rotors`).
///
/// The rotor layout (positions, spin directions, upper/lower) is `vd_core::allocation::coaxial_x8_geometry`
/// with [`RotorConfig::arm_length`], so plant and controller agree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotorConfig {
    /// Motor time constant `τ_m` of `ω̇ = (ω_ss − ω)/τ_m` (s).
    pub time_constant: f64,
    /// Nominal speed constant `K_v` of the open-loop ESC, `ω_ss = K_v u V_bus` (rad/s/V).
    pub speed_constant: f64,
    /// Thrust coefficient `k_T` of an upper rotor, `T = k_T ω²` (N s²).
    pub thrust_coefficient: f64,
    /// Drag-torque coefficient `k_Q` of an upper rotor, `Q = k_Q ω²` (N m s²).
    pub torque_coefficient: f64,
    /// Arm length `l`, centre of mass to rotor axis (m).
    pub arm_length: f64,
    /// Coaxial factor `κ` in `(0, 1]`: a lower rotor makes `κ k_T ω²` of thrust and `κ^1.5 k_Q ω²` of
    /// torque (dimensionless).
    pub coaxial_factor: f64,
    /// Half-width of the uniform per-motor speed-constant mismatch: `K_v,i = K_v (1 + δ_i)`,
    /// `δ_i ~ U[−mismatch, +mismatch]` (dimensionless, in `[0, 1)`).
    pub mismatch: f64,
    /// Lowest normalised ESC command accepted; lower commands are clamped (dimensionless, in `[0, 1)`).
    pub command_min: f64,
    /// Highest normalised ESC command accepted; higher commands are clamped (dimensionless, in `(command_min, 1]`).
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
            mismatch: 0.02,
            command_min: 0.0,
            command_max: 1.0,
        }
    }
}

impl RotorConfig {
    /// Checks every field (`rotors.*`).
    pub fn validate(&self) -> Result<()> {
        positive("rotors.time_constant", self.time_constant)?;
        positive("rotors.speed_constant", self.speed_constant)?;
        positive("rotors.thrust_coefficient", self.thrust_coefficient)?;
        positive("rotors.torque_coefficient", self.torque_coefficient)?;
        positive("rotors.arm_length", self.arm_length)?;
        in_range("rotors.coaxial_factor", self.coaxial_factor, 0.0, 1.0, true)?;
        finite("rotors.mismatch", self.mismatch)?;
        if !(0.0..1.0).contains(&self.mismatch) {
            return Err(SimError::invalid_config(
                "rotors.mismatch",
                self.mismatch,
                "in [0, 1)",
            ));
        }
        finite("rotors.command_min", self.command_min)?;
        if !(0.0..1.0).contains(&self.command_min) {
            return Err(SimError::invalid_config(
                "rotors.command_min",
                self.command_min,
                "in [0, 1)",
            ));
        }
        in_range("rotors.command_max", self.command_max, 0.0, 1.0, true)?;
        if self.command_max <= self.command_min {
            return Err(SimError::invalid_config(
                "rotors.command_max",
                self.command_max,
                "> rotors.command_min",
            ));
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// electrical
// ---------------------------------------------------------------------------------------------

/// Power-train parameters (section `electrical`): `I = (Σ Q_i ω_i / η + P_aux) / V_bus`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ElectricalConfig {
    /// Combined motor + ESC efficiency `η` from electrical to shaft power (dimensionless, in `(0, 1]`).
    pub efficiency: f64,
    /// Constant auxiliary electrical load `P_aux` (avionics) (W).
    pub aux_power: f64,
}

impl Default for ElectricalConfig {
    fn default() -> Self {
        Self {
            efficiency: 0.78,
            aux_power: 20.0,
        }
    }
}

impl ElectricalConfig {
    /// Checks every field (`electrical.*`).
    pub fn validate(&self) -> Result<()> {
        in_range("electrical.efficiency", self.efficiency, 0.0, 1.0, true)?;
        non_negative("electrical.aux_power", self.aux_power)?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// battery
// ---------------------------------------------------------------------------------------------

/// One RC branch of the Thevenin model, per cell: `v̇ = −v/(r c) + I/c`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RcBranch {
    /// Branch resistance per cell `R_k` (Ω).
    pub r: f64,
    /// Branch capacitance per cell `C_k` (F).
    pub c: f64,
}

impl Default for RcBranch {
    fn default() -> Self {
        Self {
            r: 0.005,
            c: 2500.0,
        }
    }
}

/// Nominal full-charge cell voltage of a LiPo cell, used for the controller's `V_ref` (V).
pub const FULL_CELL_VOLTAGE: f64 = 4.2;

/// The LiPo open-circuit voltage per cell of DESIGN §5 (ArduPilot SITL), `[SoC, V]` pairs ascending.
pub const LIPO_OCV_TABLE: [[f64; 2]; 13] = [
    [0.0385, 3.091],
    [0.077, 3.165],
    [0.115, 3.218],
    [0.192, 3.379],
    [0.269, 3.503],
    [0.346, 3.588],
    [0.423, 3.679],
    [0.500, 3.742],
    [0.577, 3.801],
    [0.654, 3.854],
    [0.769, 3.943],
    [0.846, 4.039],
    [1.000, 4.173],
];

/// Battery pack parameters (section `battery`), Thevenin equivalent circuit of DESIGN §5:
/// `V_bus = N (OCV(SoC) − I R0(SoC, T) − Σ v_k) − I R_wire`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BatteryConfig {
    /// Number of cells in series `N` (dimensionless, ≥ 1).
    pub cells: u32,
    /// Capacity `Q` (A h).
    pub capacity_ah: f64,
    /// Initial state of charge (dimensionless, in `(0, 1]`).
    pub soc0: f64,
    /// Ohmic resistance per cell `R0` at the reference temperature and SoC above the knee (Ω).
    pub r0_per_cell: f64,
    /// RC branches per cell (one or two).
    pub rc_branches: Vec<RcBranch>,
    /// Resistance of wiring and connectors between pack and bus `R_wire` (Ω).
    pub wire_resistance: f64,
    /// SoC below which `R0` starts to rise linearly (dimensionless, in `(0, 1]`).
    pub r0_knee_soc: f64,
    /// Relative rise of `R0` at SoC 0: `R0(0) = R0 (1 + r0_rise_at_empty)` (dimensionless, ≥ 0).
    pub r0_rise_at_empty: f64,
    /// Temperature coefficient `k` of `R0 ∝ exp(k (T_ref − T))` (1/K; positive: resistance rises in the cold).
    pub r0_temperature_coefficient: f64,
    /// Reference temperature `T_ref` of `R0` (°C).
    pub reference_temperature_c: f64,
    /// Lumped heat capacity of the pack `C_th` (J/K).
    pub thermal_capacity: f64,
    /// Heat-transfer conductance to ambient `hA` (W/K).
    pub heat_transfer: f64,
    /// Ambient temperature `T_amb` (°C).
    pub ambient_temperature_c: f64,
    /// Initial pack temperature `T0` (°C); absent = `ambient_temperature_c`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_temperature_c: Option<f64>,
    /// Open-circuit voltage per cell as `[SoC, V]` pairs, strictly increasing in both; piecewise linear,
    /// clamped outside the table (dimensionless, V).
    pub ocv_table: Vec<[f64; 2]>,
    /// Cell terminal voltage under load below which the pack is cut off and the flight ends (V).
    pub cutoff_cell_voltage: f64,
}

impl Default for BatteryConfig {
    fn default() -> Self {
        Self {
            cells: 6,
            capacity_ah: 3.3,
            soc0: 0.95,
            r0_per_cell: 0.008,
            rc_branches: vec![RcBranch::default()],
            wire_resistance: 0.008,
            r0_knee_soc: 0.30,
            r0_rise_at_empty: 0.60,
            r0_temperature_coefficient: 0.02,
            reference_temperature_c: 25.0,
            thermal_capacity: 450.0,
            heat_transfer: 0.6,
            ambient_temperature_c: 25.0,
            initial_temperature_c: None,
            ocv_table: LIPO_OCV_TABLE.to_vec(),
            cutoff_cell_voltage: 3.0,
        }
    }
}

impl BatteryConfig {
    /// Initial pack temperature `T0` (°C).
    pub fn initial_temperature(&self) -> f64 {
        self.initial_temperature_c
            .unwrap_or(self.ambient_temperature_c)
    }

    /// Checks every field (`battery.*`).
    pub fn validate(&self) -> Result<()> {
        if self.cells == 0 {
            return Err(SimError::invalid_config(
                "battery.cells",
                self.cells,
                ">= 1",
            ));
        }
        positive("battery.capacity_ah", self.capacity_ah)?;
        in_range("battery.soc0", self.soc0, 0.0, 1.0, true)?;
        non_negative("battery.r0_per_cell", self.r0_per_cell)?;
        if !(1..=2).contains(&self.rc_branches.len()) {
            return Err(SimError::invalid_config(
                "battery.rc_branches",
                format!("{} branches", self.rc_branches.len()),
                "1 or 2 branches",
            ));
        }
        for (i, b) in self.rc_branches.iter().enumerate() {
            positive(&format!("battery.rc_branches[{i}].r"), b.r)?;
            positive(&format!("battery.rc_branches[{i}].c"), b.c)?;
        }
        non_negative("battery.wire_resistance", self.wire_resistance)?;
        in_range("battery.r0_knee_soc", self.r0_knee_soc, 0.0, 1.0, true)?;
        non_negative("battery.r0_rise_at_empty", self.r0_rise_at_empty)?;
        finite(
            "battery.r0_temperature_coefficient",
            self.r0_temperature_coefficient,
        )?;
        if self.r0_temperature_coefficient.abs() > 1.0 {
            return Err(SimError::invalid_config(
                "battery.r0_temperature_coefficient",
                self.r0_temperature_coefficient,
                "|k| <= 1 /K",
            ));
        }
        in_range(
            "battery.reference_temperature_c",
            self.reference_temperature_c,
            -273.15,
            1000.0,
            true,
        )?;
        positive("battery.thermal_capacity", self.thermal_capacity)?;
        non_negative("battery.heat_transfer", self.heat_transfer)?;
        in_range(
            "battery.ambient_temperature_c",
            self.ambient_temperature_c,
            -273.15,
            1000.0,
            true,
        )?;
        if let Some(t0) = self.initial_temperature_c {
            in_range("battery.initial_temperature_c", t0, -273.15, 1000.0, true)?;
        }
        validate_ocv_table("battery.ocv_table", &self.ocv_table)?;
        positive("battery.cutoff_cell_voltage", self.cutoff_cell_voltage)?;
        let v_full = self.ocv_table.last().map(|p| p[1]).unwrap_or(0.0);
        if self.cutoff_cell_voltage >= v_full {
            return Err(SimError::invalid_config(
                "battery.cutoff_cell_voltage",
                self.cutoff_cell_voltage,
                format!("< {v_full} (the full-charge OCV)"),
            ));
        }
        Ok(())
    }
}

/// Checks an OCV table given at key `path`: at least two `[SoC, V]` points, SoC in `[0, 1]`, voltages
/// positive, both strictly increasing.
pub(crate) fn validate_ocv_table(path: &str, table: &[[f64; 2]]) -> Result<()> {
    if table.len() < 2 {
        return Err(SimError::invalid_config(
            path,
            format!("{} points", table.len()),
            "at least 2 [soc, volts] points",
        ));
    }
    for (i, [soc, v]) in table.iter().enumerate() {
        in_range(&format!("{path}[{i}][0]"), *soc, 0.0, 1.0, false)?;
        positive(&format!("{path}[{i}][1]"), *v)?;
        if i > 0 {
            let [soc_prev, v_prev] = table[i - 1];
            if *soc <= soc_prev {
                return Err(SimError::invalid_config(
                    format!("{path}[{i}][0]"),
                    soc,
                    format!("> {soc_prev} (SoC strictly increasing)"),
                ));
            }
            if *v <= v_prev {
                return Err(SimError::invalid_config(
                    format!("{path}[{i}][1]"),
                    v,
                    format!("> {v_prev} (voltage strictly increasing)"),
                ));
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// sensors
// ---------------------------------------------------------------------------------------------

/// What a faulty state-estimate sample is (`sensors.fault_kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SensorFaultKind {
    /// Every component NaN (a glitching estimator): the ticks reject it as non-finite.
    #[default]
    Nan,
    /// The previous measurement again, bit for bit (a stuck estimator): the translational tick
    /// rejects it as stale once it repeats at a translational tick.
    Frozen,
}

/// Sensor model (section `sensors`): ideal unless `enabled`. Each measured quantity is
/// `truth(t − latency) + bias + noise`, noise white Gaussian per axis with the given standard deviation.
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
        non_negative("sensors.position_noise_std", self.position_noise_std)?;
        non_negative("sensors.velocity_noise_std", self.velocity_noise_std)?;
        non_negative("sensors.attitude_noise_std", self.attitude_noise_std)?;
        non_negative("sensors.rate_noise_std", self.rate_noise_std)?;
        finite_vec3("sensors.position_bias", &self.position_bias)?;
        finite_vec3("sensors.velocity_bias", &self.velocity_bias)?;
        finite_vec3("sensors.attitude_bias", &self.attitude_bias)?;
        finite_vec3("sensors.rate_bias", &self.rate_bias)?;
        in_range("sensors.latency_s", self.latency_s, 0.0, 10.0, false)?;
        in_range("sensors.fault_rate", self.fault_rate, 0.0, 1.0, false)?;
        for (i, [start, end]) in self.fault_windows.iter().enumerate() {
            non_negative(&format!("sensors.fault_windows[{i}][0]"), *start)?;
            finite(&format!("sensors.fault_windows[{i}][1]"), *end)?;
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

// ---------------------------------------------------------------------------------------------
// plant
// ---------------------------------------------------------------------------------------------

/// The whole plant: one field per TOML section. `Default` is the `paper` preset of DESIGN §5.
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
}

impl PlantConfig {
    /// Checks every section.
    pub fn validate(&self) -> Result<()> {
        self.vehicle.validate()?;
        self.rotors.validate()?;
        self.electrical.validate()?;
        self.battery.validate()?;
        self.sensors.validate()?;
        Ok(())
    }

    /// The controller's *nominal* allocation model matching this plant: the same arm length, `k_T`,
    /// `k_Q` and nominal `K_v`, calibrated at full charge `V_ref = N × 4.2 V` (DESIGN §4.8), with
    /// `vd_core`'s default command range. It knows neither the coaxial loss, the mismatch nor the sag.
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
