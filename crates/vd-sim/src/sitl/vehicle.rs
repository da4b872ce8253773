//! vdrone's plant as the physics of a SITL session ([`SitlVehicle`], a [`SitlPlant`]): the rigid
//! body, propulsion and battery of [`crate::plant::Plant`], a ground, the sensor model, the power
//! module and the configured faults.
//!
//! # Frame step
//! A SITL frame of `dt = 1/frame_rate` is split into `n = ⌈dt · run.plant_hz⌉` equal plant steps
//! (so the plant never takes a step longer than its configured one); after each, the ground
//! ([`Ground`]) acts. Faults (`faults.*`) are injected once the session time reaches
//! `faults.time`.
//!
//! # What SITL is told
//! * `accel_body`: the specific force over the frame, `f_B = Rᵀ((v₁ − v₀)/dt − g e₃)` (m/s², FRD,
//!   `e₃` down), from the true velocities at the frame's start and end: exact for the frame's
//!   mean acceleration, and `[0, 0, −g]` for a vehicle at rest on level ground;
//! * `gyro`, `position`, `velocity`, `quaternion`: the sensor model's measurement of the true state
//!   (`[sensors]`: noise, bias, latency; with `sensors.enabled = false` the true state). The
//!   sensor fault injection (`sensors.fault_*`) is not used: SITL has its own sensor failures
//!   (`SIM_*` parameters), and a NaN must never reach it;
//! * `battery`: the power module's reading (`[power_sensor]`) of the bus voltage and pack current
//!   held over the frame's last plant step.
//!
//! # The ground
//! Flat, at `z = 0` (NED, home). After a plant step that ends with the vehicle at or below it
//! (`z ≥ 0`) and not moving up (`v_z ≥ 0`), the contact holds it: `z = 0`, velocity and body rate
//! zero (the legs neither penetrate nor slide), roll and pitch levelled, heading kept. Thrust that
//! exceeds the weight lifts it off in the next step (it ends above the ground, `z < 0`); a landing
//! comes to rest the step it touches. The contact is perfectly inelastic and the legs are rigid:
//! no bounce, no tipping, no ground effect.

use nalgebra::{UnitQuaternion, Vector3};

use super::protocol::StateLine;
use super::session::SitlPlant;
use crate::config::{FaultConfig, PowerSensorConfig, SimConfig};
use crate::error::{Result, SimError};
use crate::plant::propulsion::PerRotor;
use crate::plant::rigid_body::RigidBodyState;
use crate::plant::{Plant, PlantStep, RigidBodyInput};

/// The flat ground at `z = 0` (module doc).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Ground;

impl Ground {
    /// `state` after the contact: unchanged if the vehicle is above the ground or moving up,
    /// otherwise at rest on it, level, heading kept. Returns whether it is in contact.
    pub fn contact(&self, state: &mut RigidBodyState) -> bool {
        if state.position.z < 0.0 {
            return false;
        }
        if state.velocity.z < 0.0 {
            // below the surface but already rising (lifting off): put it on the surface, free
            state.position.z = 0.0;
            return false;
        }
        let (_, _, yaw) = state.attitude.euler_angles();
        state.position.z = 0.0;
        state.velocity = Vector3::zeros();
        state.body_rate = Vector3::zeros();
        state.attitude = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        true
    }
}

/// Bounds a SITL frame's plant sub-steps.
pub const MAX_SUBSTEPS: usize = 1000;

/// The vehicle behind a SITL session (module doc).
#[derive(Debug, Clone)]
pub struct SitlVehicle {
    config: SimConfig,
    plant: Plant,
    ground: Option<Ground>,
    plant_dt: f64,
    faults_injected: bool,
    /// Specific force of the last frame, FRD (m/s²).
    accel_body: Vector3<f64>,
    /// The measured state sent with the last frame.
    measured: RigidBodyState,
    /// Power-module reading of the last frame (V, A).
    power_reading: (f64, f64),
    /// The last plant step.
    last_step: Option<PlantStep>,
    on_ground: bool,
    frame_rate: u16,
}

impl SitlVehicle {
    /// The vehicle of `config` (validated), at rest on the ground at home (`ground = true`) or at
    /// rest at home with no ground, rotors stopped, time 0. `frame_rate` (Hz) is the rate SITL is
    /// expected to run at (its `SIM_RATE_HZ`): the power module's latency is counted in frames of
    /// it.
    pub fn new(config: &SimConfig, frame_rate: u16, ground: bool) -> Result<Self> {
        config.validate()?;
        if frame_rate == 0 {
            return Err(SimError::invalid_config("sitl.frame_rate", 0, ">= 1 Hz"));
        }
        let mut config = config.clone();
        config.sensors.fault_rate = 0.0;
        config.sensors.fault_windows.clear();
        // the plant component owns the sensors and the power module (its latency is counted in
        // plant steps of `run.plant_hz`)
        let plant = Plant::new(&config.plant(), f64::from(config.run.plant_hz), config.seed)?;
        let g = config.vehicle.gravity;
        Ok(Self {
            plant_dt: 1.0 / f64::from(config.run.plant_hz),
            plant,
            ground: ground.then_some(Ground),
            faults_injected: false,
            accel_body: Vector3::new(0.0, 0.0, -g),
            measured: RigidBodyState::default(),
            power_reading: (f64::NAN, f64::NAN),
            last_step: None,
            on_ground: ground,
            frame_rate,
            config,
        })
    }

    /// The plant (true state, battery, rotors).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The last plant step (`None` before the first frame).
    pub fn last_step(&self) -> Option<&PlantStep> {
        self.last_step.as_ref()
    }

    /// Whether the vehicle rested on the ground at the end of the last frame.
    pub fn on_ground(&self) -> bool {
        self.on_ground
    }

    /// The power module's last reading (V, A; NaN before the first frame).
    pub fn power_reading(&self) -> (f64, f64) {
        self.power_reading
    }

    /// The configuration flown.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The power module's config.
    pub fn power_sensor_config(&self) -> &PowerSensorConfig {
        &self.config.power_sensor
    }

    fn inject_faults(&mut self) -> Result<()> {
        let f: FaultConfig = self.config.faults;
        if f.any() && !self.faults_injected && self.plant.time() >= f.time {
            self.plant
                .set_bus_voltage_factor(1.0 - f.voltage_step_fraction)?;
            self.plant.degrade_rotors(&f.motor_efficiency)?;
            self.faults_injected = true;
        }
        Ok(())
    }
}

impl SitlPlant for SitlVehicle {
    fn reset(&mut self) -> Result<()> {
        *self = Self::new(&self.config, self.frame_rate, self.ground.is_some())?;
        Ok(())
    }

    fn step(&mut self, commands: &PerRotor, dt: f64) -> Result<()> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::invalid_input("sitl frame dt", dt, "> 0 s"));
        }
        let n = ((dt / self.plant_dt) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
        if n > MAX_SUBSTEPS {
            return Err(SimError::invalid_input(
                "sitl frame dt",
                dt,
                format!("<= {MAX_SUBSTEPS} plant steps"),
            ));
        }
        let h = dt / n as f64;
        let v0 = self.plant.true_state().velocity;
        for _ in 0..n {
            self.inject_faults()?;
            let resting_at = self.plant.true_state().position;
            let was_on_ground = self.on_ground;
            let step = self.plant.step(commands, &RigidBodyInput::default(), h)?;
            self.last_step = Some(step);
            if let Some(ground) = self.ground {
                let mut s = *self.plant.true_state();
                self.on_ground = ground.contact(&mut s);
                if self.on_ground {
                    if was_on_ground {
                        // no sliding: a vehicle resting on the ground stays where it rests
                        s.position.x = resting_at.x;
                        s.position.y = resting_at.y;
                    }
                    self.plant.set_state(s)?;
                }
            }
        }
        let truth = *self.plant.true_state();
        let g = self.config.vehicle.gravity;
        let a = (truth.velocity - v0) / dt - Vector3::new(0.0, 0.0, g);
        self.accel_body = truth.attitude.inverse_transform_vector(&a);
        self.measured = self.plant.measure()?.state;
        if self.last_step.is_some() {
            let r = self.plant.power_reading();
            self.power_reading = (r.voltage, r.current);
        }
        Ok(())
    }

    fn state_line(&self) -> StateLine {
        let m = &self.measured;
        let q = m.attitude.quaternion();
        StateLine {
            timestamp: self.plant.time(),
            gyro: m.body_rate.into(),
            accel_body: self.accel_body.into(),
            position: m.position.into(),
            velocity: m.velocity.into(),
            quaternion: [q.w, q.i, q.j, q.k],
            battery: self
                .power_reading
                .0
                .is_finite()
                .then_some(self.power_reading),
        }
    }
}
