//! The plant's physics: rigid body + eight rotors + battery (docs/DESIGN.md §5.5), driven by
//! [`super::Plant`], which adds the sensors, the power module, the protector and the clock.
//!
//! One [`Dynamics::step`] of `dt` (s) with ESC commands `u` (dimensionless):
//!
//! 1. the electrical load of the **current** rotor speeds,
//!    `P = Σ (Q_i ω_i + I_m,i² R_m) / η + P_aux` (W), is drawn from the battery: `I V_bus = P` is
//!    solved in closed form ([`Battery::solve_load`]);
//! 2. with `u` and `V_bus` held, the steady speeds `ω_ss,i` (the ESC with winding resistance,
//!    [`Propulsion::steady_speeds`], evaluated once per step) are held too, so the rotor lag
//!    `ω̇_i = (ω_ss,i − ω_i)/τ_m` is linear and is solved exactly,
//!    `ω_i(t₀ + s) = ω_ss,i + (ω_i(t₀) − ω_ss,i) e^{−s/τ_m}`; the rigid body takes one classical RK4
//!    step driven by the rotor wrench at each stage's time (`t₀`, `t₀ + dt/2` twice, `t₀ + dt`) from
//!    those exact speeds, plus the rotor drag `−k_d Σ|ω_i| v_⊥` of each stage's speeds and body
//!    velocity (when `rotors.drag_coefficient > 0`), plus an optional external wrench;
//! 3. the battery is advanced over `dt` at the current `I` of step 1.
//!
//! If the pack cannot deliver `P` (`E² < 4 R P`), the step runs at the pack's maximum-power point
//! (`V_bus = E/2`, `I = E/(2R)`) and reports [`PowerStatus::CannotDeliver`]; if a cell's terminal
//! voltage is below the cut-off it reports [`PowerStatus::CutOff`]. Neither produces a NaN. A power
//! limit ends a flight; the instantaneous cut-off does not by itself — the flight's pack protector
//! decides on the filtered voltage ([`crate::plant::protector`]). Bad input (non-finite commands, bad `dt`) is a typed error and leaves the plant
//! unchanged.
//!
//! Frames: earth NED, body FRD; thrust along `−z_B`.

use nalgebra::Vector3;

mod hover;
mod integrate;

use super::battery::{Battery, PowerLimit};
use super::config::PlantConfig;
use super::propulsion::{PerRotor, Propulsion, ROTORS, RotorLoads, Wrench};
use super::rigid_body::{RigidBody, RigidBodyInput, RigidBodyState, all_finite};
use super::{PlantEnd, PowerReading, ProtectorOutput};
use crate::error::{Result, SimError, check_finite_at, check_time_step};

/// What the battery could do during a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PowerStatus {
    /// The pack delivered the demanded power with every cell above the cut-off voltage.
    Nominal,
    /// The pack delivered the power, but a cell's terminal voltage is below the cut-off now (the
    /// pack protector, [`crate::plant::protector`], decides on the filtered voltage whether the flight
    /// ends).
    CutOff {
        /// Cell terminal voltage under the step's load (V).
        cell_voltage: f64,
    },
    /// The pack cannot deliver the demanded power; the step ran at its maximum-power point. The
    /// flight ends.
    CannotDeliver(PowerLimit),
}

impl PowerStatus {
    /// `true` for [`PowerStatus::Nominal`].
    pub fn is_nominal(&self) -> bool {
        matches!(self, PowerStatus::Nominal)
    }

    /// `true` if this status ends a flight by itself: the power limit only (an instantaneous
    /// [`PowerStatus::CutOff`] is judged by the pack protector, [`crate::plant::protector`]).
    pub fn ends_flight(&self) -> bool {
        matches!(self, PowerStatus::CannotDeliver(_))
    }
}

/// Everything the plant did in one step.
///
/// Battery quantities (`bus_voltage`, `current`, `power`, `cell_voltage`) are the values held over
/// the
/// step (solved at its start); rotor and wrench quantities are at the **end** of the step,
/// consistent
/// with [`Plant::true_state`](crate::plant::Plant::true_state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantStep {
    /// Simulation time at the end of the step (s).
    pub time: f64,
    /// Step length (s).
    pub dt: f64,
    /// ESC commands as applied, after clamping (dimensionless).
    pub commands: PerRotor,
    /// Bus voltage `V_bus` held over the step (V).
    pub bus_voltage: f64,
    /// Battery discharge current `I` over the step (A).
    pub current: f64,
    /// Electrical power drawn from the bus `I V_bus` (W).
    pub power: f64,
    /// Electrical power the rotors and avionics demanded at the start of the step (W).
    pub demanded_power: f64,
    /// Cell terminal voltage under the step's load (V).
    pub cell_voltage: f64,
    /// Mechanical shaft power at the end of the step `Σ Q_i ω_i` (W).
    pub shaft_power: f64,
    /// Motor currents at the end of the step, `I_m,i = K_v,i Q_i` (A).
    pub motor_currents: PerRotor,
    /// Copper loss of the motors at the end of the step, `Σ I_m,i² R_m` (W).
    pub copper_power: f64,
    /// Rotor drag force on the body at the end of the step, FRD (N); zero with
    /// `rotors.drag_coefficient = 0`.
    pub rotor_drag_force: Vector3<f64>,
    /// Produced collective thrust along `−z_B` at the end of the step (N).
    pub collective_thrust: f64,
    /// Produced body torque at the end of the step, FRD (N m).
    pub torque: Vector3<f64>,
    /// Rotor speeds at the end of the step (rad/s).
    pub rotor_speeds: PerRotor,
    /// Rotor thrusts at the end of the step (N).
    pub rotor_thrusts: PerRotor,
    /// What the battery could do.
    pub status: PowerStatus,
    /// What the power module reports after the step (V, A; with its noise and latency).
    pub power_reading: PowerReading,
    /// The pack protector's decision on the step's cell voltage (`None` when the step ran at the
    /// power limit, which ends the flight first, or bypassed the battery).
    pub protector: Option<ProtectorOutput>,
    /// Why the plant cannot fly on after this step, if it cannot.
    pub end: Option<PlantEnd>,
}

/// The plant's physics (module docs).
#[derive(Debug, Clone)]
pub(crate) struct Dynamics {
    config: PlantConfig,
    body: RigidBody,
    propulsion: Propulsion,
    battery: Battery,
    state: RigidBodyState,
    rotor_speeds: PerRotor,
    /// What the rotors produce at the speeds `loads.speeds`: those of the end of the last step,
    /// reused at the start of the next one when the rotor speeds are still those (the usual
    /// case). Always consistent with the propulsion model (recomputed when it changes).
    loads: RotorLoads,
    /// Fraction of the pack voltage that reaches the ESCs (1 = healthy; a fault lowers it).
    bus_voltage_factor: f64,
    /// The rotor-lag factors of the last step length ([`LagFactors`]; a fixed-step run computes
    /// them once).
    lag: LagFactors,
}

/// What one plant step reports besides the plant's new state ([`Dynamics::advance_step`]); the fields
/// are those of [`PlantStep`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Advanced {
    /// The ESC commands as applied (clamped; dimensionless).
    pub commands: PerRotor,
    /// Bus voltage at the ESCs over the step (V).
    pub bus_voltage: f64,
    /// Pack current over the step (A).
    pub current: f64,
    /// Power the rotors demanded at the start of the step (W).
    pub demanded_power: f64,
    /// Loaded cell terminal voltage over the step (V).
    pub cell_voltage: f64,
    /// What the battery could do.
    pub status: PowerStatus,
}

/// `e^{−dt/(2 τ_m)}` and `e^{−dt/τ_m}` for a step of `dt` (s): the decay of a rotor's distance to
/// its steady speed over half a step and a whole one. Depends only on `dt` (and `τ_m`, fixed).
#[derive(Debug, Clone, Copy)]
struct LagFactors {
    dt: f64,
    half: f64,
    full: f64,
}

impl LagFactors {
    const EMPTY: Self = Self {
        dt: f64::NAN,
        half: 0.0,
        full: 0.0,
    };

    fn new(dt: f64, time_constant: f64) -> Self {
        Self {
            dt,
            half: (-0.5 * dt / time_constant).exp(),
            full: (-dt / time_constant).exp(),
        }
    }
}

/// Rotor speeds after the exact lag from `start` towards `steady` with decay factor `decay`
/// (`ω_ss + (ω₀ − ω_ss) e^{−s/τ_m}`; between `start` and `steady`, so never negative when both
/// are not).
#[inline]
fn lag(start: &PerRotor, steady: &PerRotor, decay: f64) -> PerRotor {
    core::array::from_fn(|i| steady[i] + (start[i] - steady[i]) * decay)
}

impl Dynamics {
    /// Builds the plant from `config` (validated); the motor mismatch is drawn from `seed`.
    /// Starts level and at rest at the origin with the rotors stopped, at time 0.
    pub fn new(config: &PlantConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        let propulsion = Propulsion::new(&config.rotors, &config.electrical, seed)?;
        let stopped = [0.0; ROTORS];
        Ok(Self {
            body: RigidBody::new(&config.vehicle)?,
            loads: propulsion.loads(&stopped),
            propulsion,
            battery: Battery::new(&config.battery)?,
            config: config.clone(),
            state: RigidBodyState::default(),
            rotor_speeds: stopped,
            bus_voltage_factor: 1.0,
            lag: LagFactors::EMPTY,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// Rigid-body state (NED/FRD).
    pub fn state(&self) -> &RigidBodyState {
        &self.state
    }

    /// Rotor speeds (rad/s).
    pub fn rotor_speeds(&self) -> &PerRotor {
        &self.rotor_speeds
    }

    /// The battery.
    pub fn battery(&self) -> &Battery {
        &self.battery
    }

    /// Per-motor speed constants `K_v,i` (rad/s/V).
    pub fn speed_constants(&self) -> &PerRotor {
        self.propulsion.speed_constants()
    }

    /// The wrench the rotors produce now.
    pub fn wrench(&self) -> Wrench {
        // the kept loads' wrench has the same operations as `Propulsion::wrench`
        if self.loads.speeds == self.rotor_speeds {
            self.loads.wrench
        } else {
            self.propulsion.wrench(&self.rotor_speeds)
        }
    }

    /// Sets the rigid-body state (must be finite).
    pub fn set_state(&mut self, state: RigidBodyState) -> Result<()> {
        let state = RigidBodyState::from_vector(&state.to_vector())?;
        self.state = state;
        Ok(())
    }

    /// Sets the rotor speeds (rad/s, finite, ≥ 0).
    pub fn set_rotor_speeds(&mut self, rotor_speeds: PerRotor) -> Result<()> {
        check_speeds(&rotor_speeds)?;
        self.rotor_speeds = rotor_speeds;
        Ok(())
    }

    /// Sets the pack's RC polarisation voltages (V per cell, one per branch).
    pub fn set_rc_voltages(&mut self, voltages: &[f64]) -> Result<()> {
        self.battery.set_rc_voltages(voltages)
    }

    /// Sets the pack's state of charge (in [0, 1]) and temperature (°C).
    pub fn set_battery(&mut self, soc: f64, temperature: f64) -> Result<()> {
        let mut battery = self.battery.clone();
        battery.set_soc(soc)?;
        battery.set_temperature(temperature)?;
        self.battery = battery;
        Ok(())
    }

    /// What an ideal power module reads at the current rotor speeds: the pack's operating point
    /// under their electrical load (at a load beyond the pack's maximum power: its EMF, no current).
    pub fn resting_reading(&self) -> PowerReading {
        let power = self.propulsion.electrical_power(&self.rotor_speeds);
        match self.battery.solve_load(power) {
            Ok(l) => PowerReading {
                voltage: l.bus_voltage,
                current: l.current,
            },
            Err(_) => PowerReading {
                voltage: self.battery.emf(),
                current: 0.0,
            },
        }
    }

    /// Fault: only the fraction `factor` (in (0, 1]) of the pack voltage reaches the ESCs from now
    /// on (a failing connector or cell link: a sudden drop the paper's Assumption 1 excludes).
    pub fn set_bus_voltage_factor(&mut self, factor: f64) -> Result<()> {
        if !(factor.is_finite() && factor > 0.0 && factor <= 1.0) {
            return Err(SimError::invalid_input(
                "bus_voltage_factor",
                factor,
                "in (0, 1]",
            ));
        }
        self.bus_voltage_factor = factor;
        Ok(())
    }

    /// Fault: rotor `i` produces the fraction `efficiency[i]` (in (0, 1]) of its thrust from now
    /// on,
    /// at the same speed and drag torque (a damaged propeller or a weak motor).
    pub fn degrade_rotors(&mut self, efficiency: &PerRotor) -> Result<()> {
        self.propulsion.degrade_thrust(efficiency)?;
        self.loads = self.propulsion.loads(&self.loads.speeds);
        Ok(())
    }

    /// One step of `dt` (s) with ESC commands `commands` (dimensionless, clamped to the ESC range)
    /// and an external wrench held over the step (added to the rotors').
    pub fn step(
        &mut self,
        commands: &PerRotor,
        external: &RigidBodyInput,
        dt: f64,
    ) -> Result<PlantStep> {
        check_external(external)?;
        let a = self.advance(commands, external, dt)?;
        Ok(self.report(
            &self.loads,
            dt,
            a.commands,
            a.bus_voltage,
            a.current,
            a.demanded_power,
            a.cell_voltage,
            a.status,
        ))
    }

    /// [`Dynamics::step`] without building the whole [`PlantStep`] report: what a simulation loop
    /// needs of the step (the same state afterwards, bit for bit).
    pub(crate) fn advance_step(&mut self, commands: &PerRotor, dt: f64) -> Result<Advanced> {
        self.advance(commands, &RigidBodyInput::default(), dt)
    }

    /// The step of [`Dynamics::step`] with a checked (finite) `external`; the report's
    /// inputs that are not plant state.
    #[inline(always)]
    fn advance(
        &mut self,
        commands: &PerRotor,
        external: &RigidBodyInput,
        dt: f64,
    ) -> Result<Advanced> {
        check_time_step(dt)?;
        // one cheap pass; the message (which allocates) is only built on failure
        if !all_finite(commands) {
            for (i, u) in commands.iter().enumerate() {
                check_finite_at("commands", i, *u)?;
            }
        }
        let applied = self.propulsion.clamp_commands(commands);

        // what the rotors produce at the current speeds: kept from the end of the last step when
        // the speeds are still those (the usual case), else evaluated now
        if self.loads.speeds != self.rotor_speeds {
            self.propulsion
                .loads_into(&self.rotor_speeds, &mut self.loads);
        }
        let start_wrench = self.loads.wrench;

        // 1. battery loop at the current rotor speeds (R0, OCV, Σ v_k evaluated once for the step)
        let mut op = self.battery.operating_point();
        if self.bus_voltage_factor != 1.0 {
            // a series fault: the ESCs see k (E − I R); the cells' own voltage is unchanged
            op.emf *= self.bus_voltage_factor;
            op.resistance *= self.bus_voltage_factor;
        }
        let demanded = self
            .propulsion
            .bus_power(self.loads.shaft_power, self.loads.copper_power);
        let (current, bus_voltage, status) = match Battery::solve_load_at(&op, demanded) {
            Ok(load) => {
                let status = if load.cell_voltage < self.battery.config().cutoff_cell_voltage {
                    PowerStatus::CutOff {
                        cell_voltage: load.cell_voltage,
                    }
                } else {
                    PowerStatus::Nominal
                };
                (load.current, load.bus_voltage, status)
            }
            Err(limit) => (
                limit.current_at_max_power,
                limit.voltage_at_max_power,
                PowerStatus::CannotDeliver(limit),
            ),
        };
        let cell_voltage = op.cell_voltage_at(current);

        // 2. rotors: the exact lag, commands and V_bus held; body: one RK4 step driven by the wrench
        // of those speeds at the stage times
        let steady = self.propulsion.steady_speeds_clamped(&applied, bus_voltage);
        let factors = if self.lag.dt.to_bits() == dt.to_bits() {
            self.lag
        } else {
            LagFactors::new(dt, self.propulsion.rotor_config().time_constant)
        };
        let speeds = lag(&self.rotor_speeds, &steady, factors.full);
        // finite end speeds (from finite start speeds) imply finite steady and mid-step speeds
        if !all_finite(&speeds) {
            for (i, s) in speeds.iter().enumerate() {
                check_finite_at("rotor_speeds", i, *s)?;
            }
        }
        let mid_speeds = lag(&self.rotor_speeds, &steady, factors.half);
        let mid = self.propulsion.wrench(&mid_speeds);
        // the end loads go where the next step looks for its start (written in place: a
        // `RotorLoads` is 30 floats). Should this step fail below, `loads.speeds` no longer
        // matches the unchanged rotor speeds and the next step evaluates them afresh.
        self.propulsion.loads_into(&speeds, &mut self.loads);
        let drag_speeds = [&self.rotor_speeds, &mid_speeds, &speeds];
        let body = self.rk4(
            [&start_wrench, &mid, &self.loads.wrench],
            self.drag_on().then_some(drag_speeds),
            external,
            dt,
        );
        let new_state = RigidBodyState::from_array(&body)?;

        // 3. battery
        self.battery.step_at(&op, current, dt)?;
        self.lag = factors;
        self.state = new_state;
        self.rotor_speeds = speeds;
        Ok(Advanced {
            commands: applied,
            bus_voltage,
            current,
            demanded_power: demanded,
            cell_voltage,
            status,
        })
    }

    /// One step of `dt` (s) with the rotor speeds set directly to `rotor_speeds` (rad/s, held over
    /// the
    /// step): bypasses ESCs, motor lag and battery (for comparison with other simulators). The
    /// battery
    /// is not advanced; the report's battery fields describe it at zero current (`bus_voltage` =
    /// EMF),
    /// `demanded_power` is what the rotors would draw.
    pub fn step_rotor_speeds(&mut self, rotor_speeds: &PerRotor, dt: f64) -> Result<PlantStep> {
        check_time_step(dt)?;
        check_speeds(rotor_speeds)?;
        let w = self.propulsion.wrench(rotor_speeds);
        let new_state = if self.drag_on() {
            // the rotor drag depends on each stage's velocity: the plant's own RK4
            let held = [rotor_speeds; 3];
            let x = self.rk4([&w; 3], Some(held), &RigidBodyInput::default(), dt);
            RigidBodyState::from_array(&x)?
        } else {
            let input = RigidBodyInput {
                force_body: w.force_body(),
                torque_body: w.torque,
                ..Default::default()
            };
            self.body.step(&self.state, &input, dt)?
        };
        self.state = new_state;
        self.rotor_speeds = *rotor_speeds;
        let demanded = self.propulsion.electrical_power(rotor_speeds);
        let v = self.battery.emf();
        self.loads = self.propulsion.loads(&self.rotor_speeds);
        Ok(self.report(
            &self.loads,
            dt,
            [0.0; ROTORS],
            v,
            0.0,
            demanded,
            self.battery.cell_voltage_at(0.0),
            PowerStatus::Nominal,
        ))
    }

    /// The report, with `loads` evaluated at the (new) rotor speeds.
    #[allow(clippy::too_many_arguments)]
    fn report(
        &self,
        loads: &RotorLoads,
        dt: f64,
        commands: PerRotor,
        bus_voltage: f64,
        current: f64,
        demanded_power: f64,
        cell_voltage: f64,
        status: PowerStatus,
    ) -> PlantStep {
        PlantStep {
            // the clock is the plant's (`super::Plant` sets it)
            time: 0.0,
            dt,
            commands,
            bus_voltage,
            current,
            power: bus_voltage * current,
            demanded_power,
            cell_voltage,
            shaft_power: loads.shaft_power,
            motor_currents: loads.currents,
            copper_power: loads.copper_power,
            rotor_drag_force: self.drag_on_state(&self.rotor_speeds),
            collective_thrust: loads.wrench.collective,
            torque: loads.wrench.torque,
            rotor_speeds: self.rotor_speeds,
            rotor_thrusts: loads.thrusts,
            status,
            power_reading: PowerReading {
                voltage: bus_voltage,
                current,
            },
            protector: None,
            end: matches!(status, PowerStatus::CannotDeliver(_)).then_some(PlantEnd::PowerLimit),
        }
    }

    /// `true` if the rotor drag is modelled (`rotors.drag_coefficient > 0`).
    fn drag_on(&self) -> bool {
        self.propulsion.rotor_config().drag_coefficient > 0.0
    }

    /// The rotor drag force (FRD, N) at rotor speeds `speeds` (rad/s) and the current state.
    fn drag_on_state(&self, speeds: &PerRotor) -> Vector3<f64> {
        if !self.drag_on() {
            return Vector3::zeros();
        }
        let v_body = self
            .state
            .attitude
            .inverse_transform_vector(&self.state.velocity);
        self.propulsion.rotor_drag(speeds, &v_body).force
    }
}

fn check_speeds(speeds: &PerRotor) -> Result<()> {
    for (i, s) in speeds.iter().enumerate() {
        if !(s.is_finite() && *s >= 0.0) {
            return Err(SimError::invalid_input(
                format!("rotor_speeds[{i}]"),
                s,
                ">= 0 rad/s",
            ));
        }
    }
    Ok(())
}

fn check_external(e: &RigidBodyInput) -> Result<()> {
    let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
    if finite(&e.force_body) && finite(&e.force_earth) && finite(&e.torque_body) {
        return Ok(());
    }
    for (name, v) in [
        ("external.force_body", e.force_body),
        ("external.force_earth", e.force_earth),
        ("external.torque_body", e.torque_body),
    ] {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(SimError::invalid_input(name, format!("{v:?}"), "finite"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
