//! # The plant: the simulated vehicle as one component
//!
//! [`Plant`] is the coaxial X8 of docs/DESIGN.md §5 — the 6-DoF rigid body ([`rigid_body`]), the
//! eight ESC-driven rotors with their lag, coaxial loss and mismatch ([`propulsion`]), the
//! electro-thermal pack with its sag ([`battery`]), the state sensors and the power module
//! ([`sensors`]) and the pack protector ([`protector`]) — and it is the **only way in**: the
//! vd-core closed loop (`crate::flight::Simulation`), the wheel's `vdrone.Plant`, the ArduPilot
//! SITL bridge and a user's own loop all fly it through the same methods, and none of them
//! reaches the parts.
//!
//! One [`Plant::step`] of `dt` (s) takes the eight ESC commands `u_i` (dimensionless, clamped to
//! the ESC range) and an external wrench (N, N m; see [`RigidBodyInput`] for its frames), and
//! returns a [`PlantStep`]: what the battery delivered (`V_bus`, `I`), the produced thrust and
//! torque, the power module's reading after the step ([`PowerReading`]), the protector's decision
//! and the end condition ([`PlantEnd`]) if the vehicle cannot fly on. Between steps:
//!
//! * [`Plant::true_state`] is the true rigid-body state (NED position and velocity, the attitude
//!   `R` mapping body FRD to NED, the FRD body rate);
//! * [`Plant::measure`] samples the state sensors now ([`Measurement`]: the measured state, with
//!   the configured noise, bias, latency and faults, and the kinematic acceleration `a = Δv/Δt` of
//!   the last step, NED, m/s²);
//! * [`Plant::power_reading`] is what the power module reported after the last step (V, A);
//! * [`Plant::time`] is the plant's clock (s): `t₀ + n/f` over `n` steps of one length `1/f`, so a
//!   fixed-rate caller's time has no accumulated rounding.
//!
//! Units are SI (V, A, W, N, m, s; temperatures °C, capacity A h). The step length is the
//! caller's (each step may differ; `0 < dt ≤` `vd_core::MAX_TIME_STEP`); the power module's
//! latency is counted in steps of the nominal length `1/rate_hz` given to [`Plant::new`].
//!
//! ## Example: a hover with a hand-written P controller
//!
//! ```
//! use vd_sim::plant::{Plant, PlantConfig, RigidBodyInput};
//! use nalgebra::Vector3;
//!
//! let mut plant = Plant::new(&PlantConfig::default(), 1000.0, 7).unwrap();
//! let hover = plant.set_hover(Vector3::new(0.0, 0.0, -5.0)).unwrap(); // 5 m up, NED
//! for _ in 0..5_000 {
//!     // a P law on height and vertical speed, the same change on every rotor (their hover
//!     // commands from `set_hover` balance the torques; no attitude control here)
//!     let m = plant.measure().unwrap().state;
//!     let dz = m.position.z + 5.0; // > 0: below the set point
//!     let du = 0.05 * dz + 0.02 * m.velocity.z;
//!     let u: [f64; 8] = core::array::from_fn(|i| (hover[i] + du).clamp(0.0, 1.0));
//!     let step = plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
//!     assert!(step.end.is_none(), "{:?}", step.end);
//! }
//! let z = plant.true_state().position.z;
//! assert!((z + 5.0).abs() < 0.2, "held 5 m: z = {z}");
//! // the pack sags under the hover load: the power module reads less than its EMF
//! assert!(plant.power_reading().voltage < plant.battery().emf());
//! ```

pub mod battery;
mod clock;
pub mod config;
mod dynamics;
pub mod propulsion;
pub mod protector;
pub mod rigid_body;
pub mod sensors;

use nalgebra::Vector3;

use crate::error::Result;
use clock::Clock;
use dynamics::Dynamics;

pub use battery::{Battery, Load, PowerLimit};
pub use config::{
    BatteryConfig, ElectricalConfig, PlantConfig, PowerSensorConfig, RotorConfig, SensorConfig,
    VehicleConfig,
};
pub use dynamics::{PlantStep, PowerStatus};
pub use propulsion::{PerRotor, ROTORS, Wrench};
pub use protector::ProtectorOutput;
pub use rigid_body::{RigidBodyInput, RigidBodyState};

use protector::PackProtector;
use sensors::{PowerSensor, Sensors};

/// Seed offsets of the sensors' noise (XORed with the plant's seed; the motor mismatch uses the
/// seed itself).
const SENSOR_SEED: u64 = 0x5EED_5EED_5EED_5EED;
/// Seed offset of the power module's noise.
const POWER_SENSOR_SEED: u64 = 0x0B0A_77E2_0B0A_77E2;

/// What the power module reports (or, in [`Plant::load`], what the pack delivered).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerReading {
    /// Bus voltage (V).
    pub voltage: f64,
    /// Pack discharge current (A).
    pub current: f64,
}

/// Why the plant cannot fly on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantEnd {
    /// The pack cannot deliver the demanded power; the step ran at its maximum-power point
    /// ([`PowerStatus::CannotDeliver`]).
    PowerLimit,
    /// The pack protector cut the pack off (its filtered cell voltage fell below
    /// `battery.cutoff_cell_voltage`, [`protector`]).
    BatteryCutoff,
}

impl PlantEnd {
    /// The name, as the flight's end reason calls it: `power-limit`, `battery-cutoff`.
    pub fn name(self) -> &'static str {
        match self {
            PlantEnd::PowerLimit => "power-limit",
            PlantEnd::BatteryCutoff => "battery-cutoff",
        }
    }
}

/// What the state sensors report at one instant ([`Plant::measure`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Time of the measurement (s).
    pub time: f64,
    /// The measured rigid-body state (NED/FRD; non-finite under an injected `nan` fault).
    pub state: RigidBodyState,
    /// The kinematic acceleration of the last step, `(v(t) − v(t − Δt))/Δt` of the true velocity
    /// (NED, m/s², gravity not included): what a flight stack's accelerometer gives after removing
    /// gravity, ideal.
    pub acceleration: Vector3<f64>,
}

/// The simulated vehicle: rigid body, rotors, battery, sensors and pack protector (module docs).
#[derive(Debug, Clone)]
pub struct Plant {
    dynamics: Dynamics,
    sensors: Sensors,
    power_sensor: PowerSensor,
    protector: PackProtector,
    clock: Clock,
    /// The protector's decision of the last step (`None` before the first one).
    protector_output: Option<ProtectorOutput>,
    /// What the pack delivered over the last step (V, A).
    load: PowerReading,
    /// What the power module reported after the last step.
    reading: PowerReading,
    /// The true velocity at the start of the last step (m/s, NED), for [`Measurement::acceleration`].
    previous_velocity: Vector3<f64>,
    /// Length of the last step (s).
    last_dt: f64,
}

impl Plant {
    /// The plant of `config` (validated) at the nominal step rate `rate_hz` (Hz, the rate the
    /// power module samples at); the motor mismatch and the sensor noise are drawn from `seed`.
    /// Starts level and at rest at the origin with the rotors stopped, at time 0.
    pub fn new(config: &PlantConfig, rate_hz: f64, seed: u64) -> Result<Self> {
        let clock = Clock::new(rate_hz)?;
        let dynamics = Dynamics::new(config, seed)?;
        let sensors = Sensors::new(&config.sensors, seed ^ SENSOR_SEED)?;
        let power_sensor =
            PowerSensor::new(&config.power_sensor, clock.step(), seed ^ POWER_SENSOR_SEED)?;
        let protector = PackProtector::of(&config.battery)?;
        let reading = dynamics.resting_reading();
        Ok(Self {
            previous_velocity: dynamics.state().velocity,
            last_dt: clock.step(),
            dynamics,
            sensors,
            power_sensor,
            protector,
            clock,
            protector_output: None,
            load: reading,
            reading,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        self.dynamics.config()
    }

    /// The true rigid-body state (NED/FRD).
    pub fn true_state(&self) -> &RigidBodyState {
        self.dynamics.state()
    }

    /// Rotor speeds (rad/s).
    pub fn rotor_speeds(&self) -> &PerRotor {
        self.dynamics.rotor_speeds()
    }

    /// The plant's clock (s, module docs).
    pub fn time(&self) -> f64 {
        self.clock.now()
    }

    /// The battery (read only: its state moves with the steps).
    pub fn battery(&self) -> &Battery {
        self.dynamics.battery()
    }

    /// Per-motor speed constants `K_v,i` (rad/s/V).
    pub fn speed_constants(&self) -> &PerRotor {
        self.dynamics.speed_constants()
    }

    /// The wrench the rotors produce now (N along `−z_B`, N m FRD).
    pub fn wrench(&self) -> Wrench {
        self.dynamics.wrench()
    }

    /// What the power module reported after the last step (before the first: the ideal reading
    /// of the pack under the rotors' load).
    pub fn power_reading(&self) -> PowerReading {
        self.reading
    }

    /// What the pack delivered over the last step (true, V and A).
    pub fn load(&self) -> PowerReading {
        self.load
    }

    /// The protector's decision of the last step (`None` before the first step).
    pub fn protector_output(&self) -> Option<&ProtectorOutput> {
        self.protector_output.as_ref()
    }

    /// Whether the pack protector has cut the pack off (for good).
    pub fn cut_off(&self) -> bool {
        self.protector.tripped()
    }

    /// The state sensors' injected faults so far.
    pub fn injected_sensor_faults(&self) -> u64 {
        self.sensors.injected_faults()
    }

    /// Samples the state sensors now ([`Measurement`]).
    pub fn measure(&mut self) -> Result<Measurement> {
        let time = self.clock.now();
        let truth = *self.dynamics.state();
        Ok(Measurement {
            time,
            state: self.sensors.measure(&truth, time)?,
            acceleration: self.acceleration(),
        })
    }

    /// The kinematic acceleration of the last step (NED, m/s², [`Measurement::acceleration`]).
    pub fn acceleration(&self) -> Vector3<f64> {
        (self.dynamics.state().velocity - self.previous_velocity) / self.last_dt
    }

    /// Sets the true rigid-body state (must be finite); the next acceleration reads zero.
    pub fn set_state(&mut self, state: RigidBodyState) -> Result<()> {
        self.set_state_accelerating(state, Vector3::zeros())
    }

    /// Sets the true rigid-body state as one accelerating at `acceleration` (NED, m/s²): the
    /// next [`Measurement::acceleration`] reads it.
    pub fn set_state_accelerating(
        &mut self,
        state: RigidBodyState,
        acceleration: Vector3<f64>,
    ) -> Result<()> {
        self.dynamics.set_state(state)?;
        self.last_dt = self.clock.step();
        self.previous_velocity = state.velocity - acceleration * self.last_dt;
        Ok(())
    }

    /// Sets the rotor speeds (rad/s, finite, ≥ 0).
    pub fn set_rotor_speeds(&mut self, rotor_speeds: PerRotor) -> Result<()> {
        self.dynamics.set_rotor_speeds(rotor_speeds)
    }

    /// Sets the clock (s, finite); the steps that follow count from it.
    pub fn set_time(&mut self, time: f64) -> Result<()> {
        self.clock.set(time)
    }

    /// Sets the battery's state of charge (in [0, 1]) and temperature (°C), e.g. for a study.
    pub fn set_battery(&mut self, soc: f64, temperature: f64) -> Result<()> {
        self.dynamics.set_battery(soc, temperature)
    }

    /// Fault: only the fraction `factor` (in (0, 1]) of the pack voltage reaches the ESCs from now
    /// on (a failing connector or cell link).
    pub fn set_bus_voltage_factor(&mut self, factor: f64) -> Result<()> {
        self.dynamics.set_bus_voltage_factor(factor)
    }

    /// Fault: rotor `i` produces the fraction `efficiency[i]` (in (0, 1]) of its thrust from now on.
    pub fn degrade_rotors(&mut self, efficiency: &PerRotor) -> Result<()> {
        self.dynamics.degrade_rotors(efficiency)
    }

    /// Rotor speeds (rad/s) that produce thrust `m g` with zero torque.
    pub fn hover_speeds(&self) -> Result<PerRotor> {
        self.dynamics.hover_speeds()
    }

    /// The battery's operating point (now) at [`Plant::hover_speeds`].
    pub fn hover_load(&self) -> Result<Load> {
        self.dynamics.hover_load()
    }

    /// The exact per-rotor hover commands at the bus voltage the pack gives now under that load.
    pub fn hover_commands(&self) -> Result<PerRotor> {
        self.dynamics.hover_commands()
    }

    /// The exact single hover command `u` (the same for every rotor).
    pub fn hover_command_uniform(&self) -> Result<f64> {
        self.dynamics.hover_command_uniform()
    }

    /// Puts the vehicle level and at rest at `position` (m, NED) with the rotors at
    /// [`Plant::hover_speeds`], the power module reading that load; returns
    /// [`Plant::hover_commands`], which keep it there.
    pub fn set_hover(&mut self, position: Vector3<f64>) -> Result<PerRotor> {
        let commands = self.dynamics.set_hover(position)?;
        self.previous_velocity = self.dynamics.state().velocity;
        self.last_dt = self.clock.step();
        self.reading = self.dynamics.resting_reading();
        self.load = self.reading;
        Ok(commands)
    }

    /// Takes over from `earlier` (a plant of the same vehicle flown before this one, e.g. a
    /// pre-flight): its rotor speeds, the pack's polarisation, the power module (its filter,
    /// delay line and noise stream) and its last readings. The state of charge, temperature,
    /// rigid-body state, sensors, protector and clock stay this plant's.
    pub fn continue_from(&mut self, earlier: &Plant) -> Result<()> {
        self.dynamics.set_rotor_speeds(*earlier.rotor_speeds())?;
        self.dynamics
            .set_rc_voltages(earlier.battery().rc_voltages())?;
        self.power_sensor = earlier.power_sensor.clone();
        self.reading = earlier.reading;
        self.load = earlier.load;
        Ok(())
    }

    /// One step of `dt` (s) with ESC commands `commands` (dimensionless, clamped to the ESC range)
    /// and the external wrench `external` held over it (module docs). Bad input is a typed error
    /// and leaves the plant unchanged.
    pub fn step(
        &mut self,
        commands: &PerRotor,
        external: &RigidBodyInput,
        dt: f64,
    ) -> Result<PlantStep> {
        let previous_velocity = self.dynamics.state().velocity;
        let physics = self.dynamics.step(commands, external, dt)?;
        let end = self.after_step(
            previous_velocity,
            dt,
            physics.bus_voltage,
            physics.current,
            physics.cell_voltage,
            &physics.status,
        );
        Ok(PlantStep {
            time: self.clock.now(),
            power_reading: self.reading,
            protector: self
                .protector_output
                .filter(|_| end != Some(PlantEnd::PowerLimit)),
            end,
            ..physics
        })
    }

    /// [`Plant::step`] without the external wrench and without building the [`PlantStep`]
    /// report: what the closed loop needs (the same plant afterwards, bit for bit).
    pub(crate) fn advance(&mut self, commands: &PerRotor, dt: f64) -> Result<Option<PlantEnd>> {
        let previous_velocity = self.dynamics.state().velocity;
        let a = self.dynamics.advance_step(commands, dt)?;
        Ok(self.after_step(
            previous_velocity,
            dt,
            a.bus_voltage,
            a.current,
            a.cell_voltage,
            &a.status,
        ))
    }

    /// The sensors and the protector after a physics step: the clock, the power module, the end
    /// condition (a power limit ends the step before the protector sees it).
    fn after_step(
        &mut self,
        previous_velocity: Vector3<f64>,
        dt: f64,
        bus_voltage: f64,
        current: f64,
        cell_voltage: f64,
        status: &PowerStatus,
    ) -> Option<PlantEnd> {
        self.clock.advance(dt);
        self.previous_velocity = previous_velocity;
        self.last_dt = dt;
        self.load = PowerReading {
            voltage: bus_voltage,
            current,
        };
        let (voltage, current) = self.power_sensor.measure(bus_voltage, current);
        self.reading = PowerReading { voltage, current };
        if let PowerStatus::CannotDeliver(_) = status {
            return Some(PlantEnd::PowerLimit);
        }
        let out = self.protector.update(cell_voltage, dt);
        self.protector_output = Some(out);
        out.tripped.then_some(PlantEnd::BatteryCutoff)
    }

    /// One step of `dt` (s) with the rotor speeds set directly (rad/s, held over the step): the
    /// ESCs, the motor lag and the battery are bypassed (for comparison with other simulators;
    /// the power module and the protector are not sampled).
    pub fn step_rotor_speeds(&mut self, rotor_speeds: &PerRotor, dt: f64) -> Result<PlantStep> {
        let previous_velocity = self.dynamics.state().velocity;
        let physics = self.dynamics.step_rotor_speeds(rotor_speeds, dt)?;
        self.clock.advance(dt);
        self.previous_velocity = previous_velocity;
        self.last_dt = dt;
        Ok(PlantStep {
            time: self.clock.now(),
            ..physics
        })
    }
}
