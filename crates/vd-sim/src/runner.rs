//! The closed loop: the vd-core cascade flying the plant at the configured rates.
//!
//! Per plant step `k` (period `1/plant_hz`): the sensors sample the true state; every
//! `plant_hz/translational_hz` steps the translational tick runs, every `plant_hz/rotational_hz`
//! steps the rotational tick runs and its ESC commands are held until the next one; every
//! `plant_hz/log_hz` steps a [`FlightRecord`] sample is taken; then the plant advances one step.
//! Ticks are scheduled by integer step counts, so no time error accumulates.
//!
//! "True" disturbances, for judging the observers: `Δf = f_alloc − f_produced` (the allocated
//! collective thrust minus what the rotors produce, N) and `τ_dis = τ_produced − τ_alloc` (N m).
//!
//! A flight ends [`EndReason::Completed`], or early — battery cut-off, power limit, divergence,
//! controller fault (input rejected for longer than `run.fault_hold_time`), or interruption — always
//! with finite records.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::Vector3;
use serde::Serialize;
use vd_core::{
    AuxiliaryMeasurements, CascadeController, RotationalTickOutput, TranslationalTickOutput,
    VehicleState,
};

use crate::error::{Result, SimError};
use crate::metrics::TrackingMetrics;
use crate::plant::{Plant, PowerStatus};
use crate::propulsion::ROTORS;
use crate::rigid_body::RigidBodyState;
use crate::sensors::{PowerSensor, Sensors};
use crate::{ControllerKind, SimConfig};

/// Why a flight ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndReason {
    /// The whole scenario was flown.
    Completed,
    /// A cell's terminal voltage fell below the cut-off.
    BatteryCutoff,
    /// The pack could not deliver the demanded power.
    PowerLimit,
    /// The position error exceeded `run.abort_distance`, or the state stopped being finite.
    Diverged,
    /// The controller rejected its input for longer than `run.fault_hold_time`.
    ControllerFault,
    /// Stopped by the caller (e.g. Ctrl-C).
    Interrupted,
}

impl EndReason {
    /// The machine-readable name (as in `--json`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::BatteryCutoff => "battery-cutoff",
            Self::PowerLimit => "power-limit",
            Self::Diverged => "diverged",
            Self::ControllerFault => "controller-fault",
            Self::Interrupted => "interrupted",
        }
    }
}

/// Samples of one flight at `run.log_hz`, one entry per sample in every field.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FlightRecord {
    /// Time (s).
    pub t: Vec<f64>,
    /// True position, NED (m).
    pub position: Vec<[f64; 3]>,
    /// Reference position (m).
    pub position_ref: Vec<[f64; 3]>,
    /// True velocity (m/s).
    pub velocity: Vec<[f64; 3]>,
    /// Reference velocity (m/s).
    pub velocity_ref: Vec<[f64; 3]>,
    /// True attitude quaternion `[w, x, y, z]` (body → NED).
    pub attitude: Vec<[f64; 4]>,
    /// True Euler angles `[φ, θ, ψ]` (rad).
    pub euler: Vec<[f64; 3]>,
    /// Desired Euler angles `η_d` (rad).
    pub euler_ref: Vec<[f64; 3]>,
    /// True body rate (rad/s).
    pub body_rate: Vec<[f64; 3]>,
    /// Collective thrust command `f` (N).
    pub thrust_command: Vec<f64>,
    /// Desired torque `τ_d` (N m).
    pub torque_command: Vec<[f64; 3]>,
    /// ESC commands `u` (dimensionless).
    pub throttle: Vec<[f64; ROTORS]>,
    /// Rotor speeds (rad/s).
    pub rotor_speed: Vec<[f64; ROTORS]>,
    /// Bus voltage (V).
    pub battery_voltage: Vec<f64>,
    /// Battery current (A).
    pub battery_current: Vec<f64>,
    /// State of charge (0–1).
    pub soc: Vec<f64>,
    /// Pack temperature (°C).
    pub battery_temperature: Vec<f64>,
    /// Pack open-circuit voltage `N·OCV(SoC)` (V).
    pub battery_ocv: Vec<f64>,
    /// True lift loss `Δf = f_alloc − f_produced` (N).
    pub lift_loss: Vec<f64>,
    /// Estimated lift loss along the thrust axis (N): `Δf̂`, `Θᵀ ΔF̂` or 0.
    pub lift_loss_estimate: Vec<f64>,
    /// Force-disturbance estimate `ΔF̂` (N, NED).
    pub force_estimate: Vec<[f64; 3]>,
    /// True torque disturbance `τ_produced − τ_alloc` (N m).
    pub torque_disturbance: Vec<[f64; 3]>,
    /// Estimated torque disturbance `τ̂_dis` (N m).
    pub torque_disturbance_estimate: Vec<[f64; 3]>,
    /// Whether the allocation saturated.
    pub saturated: Vec<bool>,
}

impl FlightRecord {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// `true` if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// A copy of the samples in `range` (clamped to the samples each field has).
    pub fn rows(&self, range: std::ops::Range<usize>) -> FlightRecord {
        fn take<T: Clone>(v: &[T], range: &std::ops::Range<usize>) -> Vec<T> {
            let end = range.end.min(v.len());
            v.get(range.start.min(end)..end)
                .unwrap_or_default()
                .to_vec()
        }
        FlightRecord {
            t: take(&self.t, &range),
            position: take(&self.position, &range),
            position_ref: take(&self.position_ref, &range),
            velocity: take(&self.velocity, &range),
            velocity_ref: take(&self.velocity_ref, &range),
            attitude: take(&self.attitude, &range),
            euler: take(&self.euler, &range),
            euler_ref: take(&self.euler_ref, &range),
            body_rate: take(&self.body_rate, &range),
            thrust_command: take(&self.thrust_command, &range),
            torque_command: take(&self.torque_command, &range),
            throttle: take(&self.throttle, &range),
            rotor_speed: take(&self.rotor_speed, &range),
            battery_voltage: take(&self.battery_voltage, &range),
            battery_current: take(&self.battery_current, &range),
            soc: take(&self.soc, &range),
            battery_temperature: take(&self.battery_temperature, &range),
            battery_ocv: take(&self.battery_ocv, &range),
            lift_loss: take(&self.lift_loss, &range),
            lift_loss_estimate: take(&self.lift_loss_estimate, &range),
            force_estimate: take(&self.force_estimate, &range),
            torque_disturbance: take(&self.torque_disturbance, &range),
            torque_disturbance_estimate: take(&self.torque_disturbance_estimate, &range),
            saturated: take(&self.saturated, &range),
        }
    }

    /// Tracking metrics over `[from, to]` (s).
    pub fn metrics(&self, from: f64, to: f64) -> TrackingMetrics {
        TrackingMetrics::compute(
            &self.t,
            &self.position,
            &self.position_ref,
            &self.lift_loss,
            &self.lift_loss_estimate,
            from,
            to,
        )
    }
}

/// Battery figures of a flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BatterySummary {
    /// Bus voltage at the first sample (V).
    pub v_start: f64,
    /// Bus voltage at the last sample (V).
    pub v_end: f64,
    /// State of charge at the end (0–1).
    pub soc_end: f64,
    /// Pack temperature at the end (°C).
    pub temperature_end: f64,
    /// Mean current (A).
    pub mean_current: f64,
}

/// One finished flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Flight {
    /// Which controller flew.
    pub controller: ControllerKind,
    /// The configuration flown.
    #[serde(skip)]
    pub config: SimConfig,
    /// Why it ended.
    pub end_reason: EndReason,
    /// Simulated time flown (s).
    pub duration: f64,
    /// Number of ticks (translational and rotational, counted separately) whose input the
    /// controller rejected.
    pub controller_faults: u64,
    /// Wall-clock time of the run (s).
    pub wall_time: f64,
    /// The samples.
    #[serde(skip)]
    pub record: FlightRecord,
}

impl Flight {
    /// Metrics over the whole flight.
    pub fn metrics_whole(&self) -> TrackingMetrics {
        self.record.metrics(0.0, self.duration)
    }

    /// Metrics after the initial transient (`scenario.transient`).
    pub fn metrics_after_transient(&self) -> TrackingMetrics {
        self.record
            .metrics(self.config.scenario.transient, self.duration)
    }

    /// Battery summary (zeros for an empty record).
    pub fn battery(&self) -> BatterySummary {
        let r = &self.record;
        let last = |v: &Vec<f64>| v.last().copied().unwrap_or(0.0);
        BatterySummary {
            v_start: r.battery_voltage.first().copied().unwrap_or(0.0),
            v_end: last(&r.battery_voltage),
            soc_end: last(&r.soc),
            temperature_end: last(&r.battery_temperature),
            mean_current: if r.is_empty() {
                0.0
            } else {
                r.battery_current.iter().sum::<f64>() / r.len() as f64
            },
        }
    }
}

/// A callback receiving the record of a flight so far and the index of its first new sample.
pub type SamplesHook<'a> = &'a (dyn Fn(&FlightRecord, usize) + Sync);

/// Hooks of a run: progress reports, cancellation, and the record as it grows.
#[derive(Default, Clone, Copy)]
pub struct RunHooks<'a> {
    /// Called about once per simulated second with the simulated time (s).
    pub progress: Option<&'a (dyn Fn(f64) + Sync)>,
    /// When set to `true` by another thread, the flight ends [`EndReason::Interrupted`].
    pub cancel: Option<&'a AtomicBool>,
    /// Called about once per simulated second, and once when the flight ends, with the record
    /// so far and the index of its first sample not passed before: every sample is passed
    /// exactly once, in order (how [`crate::mcap_log::simulate_logged`] logs while flying).
    pub samples: Option<SamplesHook<'a>>,
}

fn to_core_state(s: &RigidBodyState) -> VehicleState<f64> {
    VehicleState {
        position: s.position,
        velocity: s.velocity,
        attitude: s.attitude,
        body_rate: s.body_rate,
    }
}

/// Flies `controller` through `config`'s scenario.
pub fn simulate(
    config: &SimConfig,
    controller: ControllerKind,
    hooks: RunHooks<'_>,
) -> Result<Flight> {
    config.validate()?;
    let started = Instant::now();
    let run = &config.run;
    let plant_dt = 1.0 / f64::from(run.plant_hz);
    let rot_every = (run.plant_hz / run.rotational_hz) as u64;
    let trans_every = (run.plant_hz / run.translational_hz) as u64;
    let log_every = (run.plant_hz / run.log_hz) as u64;
    let rot_dt = 1.0 / f64::from(run.rotational_hz);
    let trans_dt = 1.0 / f64::from(run.translational_hz);
    let steps = (config.scenario.duration * f64::from(run.plant_hz)).round() as u64;
    let hold_steps = (run.fault_hold_time * f64::from(run.plant_hz)).round() as u64;

    let mut plant = Plant::new(&config.plant(), config.seed)?;
    let start = config.scenario.reference(0.0);
    let mut commands = plant.set_hover(start.position)?;
    let mut sensors = Sensors::new(&config.sensors, config.seed ^ 0x5EED_5EED_5EED_5EED)?;
    let mut power_sensor = PowerSensor::new(
        &config.power_sensor,
        plant_dt,
        config.seed ^ 0x0B0A_77E2_0B0A_77E2,
    )?;
    let mut power_reading = last_power_reading(&plant);
    let mut ctrl = CascadeController::new(config.cascade_params(controller))?;

    let mut record = FlightRecord::default();
    let mut last_trans: Option<TranslationalTickOutput<f64>> = None;
    let mut last_rot: Option<RotationalTickOutput<f64>> = None;
    let mut last_load = last_power_reading(&plant);
    let mut faults = 0u64;
    let mut fault_since: Option<u64> = None;
    // whether each loop's latest tick was rejected: a loop stays faulty until one of its ticks is
    // accepted again (a frozen estimate fails only the translational ticks)
    let (mut trans_failing, mut rot_failing) = (false, false);
    let mut end_reason = EndReason::Completed;
    let mut flown = 0u64;
    let progress_every = u64::from(run.plant_hz);
    let mut reference = start;
    let mut previous_velocity = plant.state().velocity;
    let mut faults_applied = false;
    let mut passed = 0usize;

    for k in 0..steps {
        let t = k as f64 / f64::from(run.plant_hz);
        if k % 1000 == 0 && hooks.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            end_reason = EndReason::Interrupted;
            break;
        }
        if k % progress_every == 0 {
            if let Some(p) = hooks.progress {
                p(t);
            }
            if let Some(f) = hooks.samples.filter(|_| record.len() > passed) {
                f(&record, passed);
                passed = record.len();
            }
        }
        if config.faults.any() && !faults_applied && t >= config.faults.time {
            plant.set_bus_voltage_factor(1.0 - config.faults.voltage_step_fraction)?;
            plant.degrade_rotors(&config.faults.motor_efficiency)?;
            faults_applied = true;
        }
        let truth = *plant.state();
        let trans_due = k % trans_every == 0;
        let rot_due = k % rot_every == 0;
        let log_due = k % log_every == 0;
        if trans_due || log_due {
            reference = config.scenario.reference(t);
            // divergence is judged against the reference at the translational/log rate
            if (truth.position - reference.position).norm() > run.abort_distance {
                end_reason = EndReason::Diverged;
                break;
            }
        }
        if trans_due || rot_due {
            let measured = to_core_state(&sensors.measure(&truth, t)?);
            // what a flight stack's power module and accelerometer report (ideal, like the state)
            let aux = AuxiliaryMeasurements {
                bus_voltage: Some(power_reading.0),
                current: Some(power_reading.1),
                acceleration: Some((truth.velocity - previous_velocity) / plant_dt),
            };
            if trans_due {
                trans_failing =
                    match ctrl.translational_tick_with(&reference, &measured, &aux, trans_dt) {
                        Ok(out) => {
                            last_trans = Some(out);
                            false
                        }
                        Err(_) => {
                            faults += 1;
                            true
                        }
                    };
            }
            if rot_due {
                match ctrl.rotational_tick_with(
                    &measured.attitude,
                    &measured.body_rate,
                    &aux,
                    rot_dt,
                ) {
                    Ok(out) => {
                        commands = out.allocation.commands.into();
                        last_rot = Some(out);
                        rot_failing = false;
                    }
                    Err(_) => {
                        faults += 1;
                        rot_failing = true;
                    }
                }
            }
            if trans_failing || rot_failing {
                let since = *fault_since.get_or_insert(k);
                if k - since > hold_steps {
                    end_reason = EndReason::ControllerFault;
                    break;
                }
            } else {
                fault_since = None;
            }
        }
        if log_due {
            push_sample(
                &mut record,
                t,
                &truth,
                &reference,
                &plant,
                &last_trans,
                &last_rot,
                last_load,
            );
        }
        previous_velocity = truth.velocity;
        let step = plant.step(&commands, plant_dt)?;
        flown = k + 1;
        last_load = (step.bus_voltage, step.current);
        power_reading = power_sensor.measure(step.bus_voltage, step.current);
        match step.status {
            PowerStatus::Nominal => {}
            PowerStatus::CutOff { .. } => {
                end_reason = EndReason::BatteryCutoff;
                break;
            }
            PowerStatus::CannotDeliver(_) => {
                end_reason = EndReason::PowerLimit;
                break;
            }
        }
        if !plant.state().is_finite() {
            end_reason = EndReason::Diverged;
            break;
        }
    }
    if let Some(f) = hooks.samples.filter(|_| record.len() > passed) {
        f(&record, passed);
    }
    Ok(Flight {
        controller,
        config: config.clone(),
        end_reason,
        duration: flown as f64 / f64::from(run.plant_hz),
        controller_faults: faults,
        wall_time: started.elapsed().as_secs_f64(),
        record,
    })
}

#[allow(clippy::too_many_arguments)]
fn push_sample(
    r: &mut FlightRecord,
    t: f64,
    truth: &RigidBodyState,
    reference: &vd_core::TrajectoryPoint<f64>,
    plant: &Plant,
    trans: &Option<TranslationalTickOutput<f64>>,
    rot: &Option<RotationalTickOutput<f64>>,
    (bus_voltage, current): (f64, f64),
) {
    let a = |v: &Vector3<f64>| [v.x, v.y, v.z];
    let q = truth.attitude.quaternion();
    let (roll, pitch, yaw) = truth.attitude.euler_angles();
    let wrench = plant.wrench();
    let (f_alloc, tau_alloc, tau_cmd, tau_hat, sat) = match rot {
        Some(o) => (
            o.allocation.collective,
            o.allocation.torque,
            o.control.torque,
            o.control.disturbance,
            o.allocation.saturation.any(),
        ),
        None => (
            wrench.collective,
            wrench.torque,
            Vector3::zeros(),
            Vector3::zeros(),
            false,
        ),
    };
    let battery = plant.battery();
    r.t.push(t);
    r.position.push(a(&truth.position));
    r.position_ref.push(a(&reference.position));
    r.velocity.push(a(&truth.velocity));
    r.velocity_ref.push(a(&reference.velocity));
    r.attitude.push([q.w, q.i, q.j, q.k]);
    r.euler.push([roll, pitch, yaw]);
    r.euler_ref
        .push(trans.map_or([0.0; 3], |o| a(&o.reference.euler)));
    r.body_rate.push(a(&truth.body_rate));
    r.thrust_command
        .push(trans.map_or(f_alloc, |o| o.terms.thrust));
    r.torque_command.push(a(&tau_cmd));
    r.throttle
        .push(rot.map_or([0.0; ROTORS], |o| o.allocation.commands.into()));
    r.rotor_speed.push(*plant.rotor_speeds());
    r.battery_voltage.push(bus_voltage);
    r.battery_current.push(current);
    r.soc.push(battery.soc());
    r.battery_temperature.push(battery.temperature());
    r.battery_ocv.push(battery.ocv() * battery.cells());
    r.lift_loss.push(f_alloc - wrench.collective);
    r.lift_loss_estimate
        .push(trans.map_or(0.0, |o| o.lift_loss));
    r.force_estimate
        .push(trans.map_or([0.0; 3], |o| a(&o.terms.disturbance)));
    r.torque_disturbance.push(a(&(wrench.torque - tau_alloc)));
    r.torque_disturbance_estimate.push(a(&tau_hat));
    r.saturated.push(sat);
}

/// What the power module reads before the first step: the pack under the initial rotor load.
fn last_power_reading(plant: &Plant) -> (f64, f64) {
    plant
        .battery()
        .solve_load(plant.propulsion().electrical_power(plant.rotor_speeds()))
        .map(|l| (l.bus_voltage, l.current))
        .unwrap_or((plant.battery().emf(), 0.0))
}

/// Flies several controllers on the same config in parallel (rayon); results in input order.
pub fn compare(
    config: &SimConfig,
    controllers: &[ControllerKind],
    hooks: RunHooks<'_>,
) -> Result<Vec<Flight>> {
    use rayon::prelude::*;
    if controllers.is_empty() {
        return Err(SimError::invalid_input(
            "controllers",
            "[]",
            "at least one controller",
        ));
    }
    controllers
        .par_iter()
        .map(|c| simulate(config, *c, hooks))
        .collect()
}
