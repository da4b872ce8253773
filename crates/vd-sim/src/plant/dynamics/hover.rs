//! The hover of the plant's physics: the rotor speeds that hold `m g` with zero torque, the
//! pack's operating point under them, and the ESC commands that keep them (docs/DESIGN.md §5.5).

use nalgebra::Vector3;

use super::Dynamics;
use crate::error::{Result, SimError};
use crate::plant::battery::Load;
use crate::plant::propulsion::PerRotor;
use crate::plant::rigid_body::RigidBodyState;

impl Dynamics {
    /// Rotor speeds (rad/s) that produce thrust `m g` with zero torque
    /// ([`Propulsion::balanced_speeds`]).
    pub fn hover_speeds(&self) -> Result<PerRotor> {
        self.propulsion
            .balanced_speeds(self.config.vehicle.weight())
    }

    /// The battery's operating point (now) while the rotors turn at [`Dynamics::hover_speeds`].
    pub fn hover_load(&self) -> Result<Load> {
        let p = self.propulsion.electrical_power(&self.hover_speeds()?);
        self.battery.solve_load(p).map_err(|l| {
            SimError::invalid_input(
                "hover power",
                l.demanded_power,
                format!("<= {} W (pack maximum)", l.max_power),
            )
        })
    }

    /// The exact per-rotor hover commands: their steady state, at the bus voltage the battery gives
    /// now under that load, is [`Dynamics::hover_speeds`] (thrust `m g`, zero torque, despite
    /// mismatch).
    pub fn hover_commands(&self) -> Result<PerRotor> {
        let load = self.hover_load()?;
        self.propulsion
            .commands_for_speeds(&self.hover_speeds()?, load.bus_voltage)
    }

    /// The exact single hover command `u` (the same for every rotor): steady thrust `m g` at the
    /// bus
    /// voltage the battery gives now under that load. With motor mismatch the torque is not zero.
    pub fn hover_command_uniform(&self) -> Result<f64> {
        // thrust depends on the drive s = u V only (Propulsion::uniform_drive); the steady speeds
        // at s fix the load
        let weight = self.config.vehicle.weight();
        let s = self.propulsion.uniform_drive(weight)?;
        let speeds = self.propulsion.steady_speeds_at_drive(s);
        let p = self.propulsion.electrical_power(&speeds);
        let load = self.battery.solve_load(p).map_err(|l| {
            SimError::invalid_input(
                "hover power",
                l.demanded_power,
                format!("<= {} W (pack maximum)", l.max_power),
            )
        })?;
        self.propulsion.uniform_command(weight, load.bus_voltage)
    }

    /// Puts the vehicle level and at rest at `position` (m, NED) with the rotors at
    /// [`Dynamics::hover_speeds`]; returns [`Dynamics::hover_commands`], which keep it there.
    pub fn set_hover(&mut self, position: Vector3<f64>) -> Result<PerRotor> {
        let speeds = self.hover_speeds()?;
        let state = RigidBodyState::at_rest(position);
        state.is_finite().then_some(()).ok_or_else(|| {
            SimError::invalid_input("position", format!("{position:?}"), "finite")
        })?;
        let commands = {
            let mut probe = self.clone();
            probe.rotor_speeds = speeds;
            probe.hover_commands()?
        };
        self.state = state;
        self.rotor_speeds = speeds;
        Ok(commands)
    }
}
