//! The fault section `[faults]`: a bus-voltage step and motor failures at a given time.

use serde::{Deserialize, Serialize};
use vd_core::ROTOR_COUNT;
use vd_core::check::{self, Interval};

use crate::error::Result;
use crate::toml_io::Key;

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
    pub motor_efficiency: [f64; ROTOR_COUNT],
}

impl Default for FaultConfig {
    fn default() -> Self {
        Self {
            time: 60.0,
            voltage_step_fraction: 0.0,
            motor_efficiency: [1.0; ROTOR_COUNT],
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
        check::non_negative(self.time).key("faults.time")?;
        check::in_range(self.voltage_step_fraction, Interval::right_open(0.0, 0.9))
            .key("faults.voltage_step_fraction")?;
        for (i, e) in self.motor_efficiency.iter().enumerate() {
            check::in_range(*e, Interval::left_open(0.0, 1.0))
                .key(&format!("faults.motor_efficiency[{i}]"))?;
        }
        Ok(())
    }
}
