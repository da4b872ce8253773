//! The battery pack section `[battery]`: a Thevenin equivalent circuit with SoC- and
//! temperature-dependent resistance and a lumped thermal model (docs/DESIGN.md §5).

use serde::{Deserialize, Serialize};
use vd_core::check::{self, Interval};

use crate::error::{Result, SimError};
use crate::toml_io::Key;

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

/// Accepted temperatures (°C): above absolute zero, at most 1000 °C.
const TEMPERATURES: Interval = Interval::left_open(-273.15, 1000.0);

/// Nominal full-charge cell voltage of a LiPo cell, used for the controller's `V_ref` (V).
pub const FULL_CELL_VOLTAGE: f64 = 4.2;

/// The LiPo open-circuit voltage per cell of docs/DESIGN.md §5 (ArduPilot SITL), `[SoC, V]` pairs
/// ascending.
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

/// Battery pack parameters (section `battery`), Thevenin equivalent circuit of docs/DESIGN.md §5:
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
    /// Temperature coefficient `k` of `R0 ∝ exp(k (T_ref − T))` (1/K; positive: resistance rises in
    /// the cold).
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
    /// Open-circuit voltage per cell as `[SoC, V]` pairs, strictly increasing in both; piecewise
    /// linear,
    /// clamped outside the table (dimensionless, V).
    pub ocv_table: Vec<[f64; 2]>,
    /// Loaded cell terminal voltage below which the pack protector cuts the pack off and the
    /// flight ends `battery-cutoff` (V), compared with the voltage filtered over
    /// `cutoff_filter_s` ([`crate::plant::protector`]).
    pub cutoff_cell_voltage: f64,
    /// Time constant of the pack protector's first-order filter of the loaded cell voltage (s,
    /// ≥ 0; 0 = the instantaneous voltage). Default 1 s, PX4's battery voltage filter
    /// (PX4-Autopilot `src/lib/battery/battery.cpp`, `_voltage_filter_v`).
    pub cutoff_filter_s: f64,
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
            cutoff_filter_s: 1.0,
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
        check::positive(self.capacity_ah).key("battery.capacity_ah")?;
        check::in_range(self.soc0, Interval::left_open(0.0, 1.0)).key("battery.soc0")?;
        check::non_negative(self.r0_per_cell).key("battery.r0_per_cell")?;
        if !(1..=2).contains(&self.rc_branches.len()) {
            return Err(SimError::invalid_config(
                "battery.rc_branches",
                format!("{} branches", self.rc_branches.len()),
                "1 or 2 branches",
            ));
        }
        for (i, b) in self.rc_branches.iter().enumerate() {
            check::positive(b.r).key(&format!("battery.rc_branches[{i}].r"))?;
            check::positive(b.c).key(&format!("battery.rc_branches[{i}].c"))?;
        }
        check::non_negative(self.wire_resistance).key("battery.wire_resistance")?;
        check::in_range(self.r0_knee_soc, Interval::left_open(0.0, 1.0))
            .key("battery.r0_knee_soc")?;
        check::non_negative(self.r0_rise_at_empty).key("battery.r0_rise_at_empty")?;
        check::finite(self.r0_temperature_coefficient).key("battery.r0_temperature_coefficient")?;
        if self.r0_temperature_coefficient.abs() > 1.0 {
            return Err(SimError::invalid_config(
                "battery.r0_temperature_coefficient",
                self.r0_temperature_coefficient,
                "|k| <= 1 /K",
            ));
        }
        check::in_range(self.reference_temperature_c, TEMPERATURES)
            .key("battery.reference_temperature_c")?;
        check::positive(self.thermal_capacity).key("battery.thermal_capacity")?;
        check::non_negative(self.heat_transfer).key("battery.heat_transfer")?;
        check::in_range(self.ambient_temperature_c, TEMPERATURES)
            .key("battery.ambient_temperature_c")?;
        if let Some(t0) = self.initial_temperature_c {
            check::in_range(t0, TEMPERATURES).key("battery.initial_temperature_c")?;
        }
        validate_ocv_table("battery.ocv_table", &self.ocv_table)?;
        check::positive(self.cutoff_cell_voltage).key("battery.cutoff_cell_voltage")?;
        check::in_range(self.cutoff_filter_s, Interval::closed(0.0, 3600.0))
            .key("battery.cutoff_filter_s")?;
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

/// Checks an OCV table given at key `path`: at least two `[SoC, V]` points, SoC in `[0, 1]`,
/// voltages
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
        check::in_range(*soc, Interval::closed(0.0, 1.0)).key(&format!("{path}[{i}][0]"))?;
        check::positive(*v).key(&format!("{path}[{i}][1]"))?;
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
