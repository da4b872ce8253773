//! The closed loop as an object: [`Simulation`] flies the vd-core cascade on the plant
//! ([`Plant`], through its public API only) at the configured rates, one plant step per
//! [`Simulation::step`], or a whole flight with hooks ([`Simulation::run`]).
//!
//! Per plant step `k` (period `1/plant_hz`): injected faults are applied once `t ≥ faults.time`;
//! the sensors sample the true state; every `plant_hz/translational_hz` steps the translational
//! tick runs, every `plant_hz/rotational_hz` steps the rotational tick runs and its ESC commands
//! are held until the next one; every `plant_hz/log_hz` steps a [`FlightRecord`] sample is taken;
//! then the plant advances one step. Ticks are scheduled by integer step counts, so no time error
//! accumulates.
//!
//! "True" disturbances, for judging the observers: `Δf = f_alloc − f_produced` (the allocated
//! collective thrust minus what the rotors produce, N) and `τ_dis = τ_produced − τ_alloc` (N m).
//!
//! A flight ends [`EndReason::Completed`], or early — battery cut-off, power limit, divergence,
//! controller fault (input rejected for longer than `run.fault_hold_time`), or interruption —
//! always
//! with finite records. The battery cut-off is the pack protector's decision on the filtered
//! loaded cell voltage ([`crate::plant::protector`]); the plant's instantaneous
//! [`PowerStatus::CutOff`] is reported but does not end a flight by itself, a
//! [`PowerStatus::CannotDeliver`] (the pack's maximum-power point) ends it at once.
//!
//! **Start** (`scenario.start`, [`StartMode`]): `"rest"` builds the flight at rest at `p_d(0)`;
//! `"on-reference"` (the default) first flies a pre-flight — the same closed loop, the scenario's
//! own reference over `t ∈ [−settle_duration, 0)`, from rest at `p_d(−settle_duration)`, not
//! recorded, without the configured faults and sensor faults, its own sensors — and then starts
//! `t = 0` on the reference: the rigid body at `p_d(0)`, `v_d(0)`, the Hopf attitude and body
//! rate of `F_d = m (a_d(0) − g e3)`, `Ḟ_d = m j_d(0)`, yaw `ψ_d(0)`; the rotor speeds, the
//! controller (every estimator and integrator), the ESC commands and the power module kept; the
//! battery's state of charge and temperature restored to their configured initial values (the
//! RC polarisation kept). A pre-flight that ends early ends the flight at `t = 0` with its reason.
//!
//! **Cancellation** ([`RunHooks::cancel`]) is polled by simulated time: before every step whose
//! start is a multiple of [`CANCEL_POLL_PERIOD`] (10 ms; `⌊plant_hz · 0.01⌋` steps, at least one),
//! so a cancelled flight flies at most 10 ms of simulated time more, whatever the plant rate.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::Vector3;
use vd_core::{
    AuxiliaryMeasurements, CascadeController, RotationalTickOutput, TrajectoryPoint,
    TranslationalTickOutput, VehicleState,
};

use super::schedule::{Due, Every, Schedule};
use super::{EndReason, Flight};
use crate::config::{FaultConfig, RecordMode, SimConfig};
use crate::controller::ControllerKind;
use crate::error::Result;
#[cfg(doc)]
use crate::plant::PowerStatus;
use crate::plant::{Plant, PlantEnd, ProtectorOutput, ROTORS, RigidBodyState};
use crate::record::FlightRecord;
use crate::record::metrics::FlightMetricsAccumulator;
use crate::scenario::StartMode;

/// Simulated time between two polls of [`RunHooks::cancel`] (s).
pub const CANCEL_POLL_PERIOD: f64 = 0.01;

/// Factor on `battery.capacity_ah` in the pre-flight of `scenario.start = "on-reference"`: the
/// state of charge stays at `battery.soc0` (30 s of a 20 A hover move it by 5e-8) while the
/// polarisation and the temperature evolve as in flight.
pub const PREFLIGHT_CAPACITY_FACTOR: f64 = 1e6;

/// A callback receiving the record of a flight so far and the index of its first new sample.
pub type SamplesHook<'a> = &'a (dyn Fn(&FlightRecord, usize) + Sync);

/// Hooks of a run: progress reports, cancellation, and the record as it grows.
#[derive(Default, Clone, Copy)]
pub struct RunHooks<'a> {
    /// Called once per simulated second with the simulated time (s).
    pub progress: Option<&'a (dyn Fn(f64) + Sync)>,
    /// When set to `true` by another thread, the flight ends [`EndReason::Interrupted`] within
    /// [`CANCEL_POLL_PERIOD`] of simulated time.
    pub cancel: Option<&'a AtomicBool>,
    /// Called once per simulated second, and once when the flight ends, with the record so far
    /// and the index of its first sample not passed before: every sample is passed exactly once,
    /// in order (how `crate::mcap_log::simulate_logged` logs while flying).
    pub samples: Option<SamplesHook<'a>>,
}

/// What one [`Simulation::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// The plant advanced one step; the flight goes on.
    Running,
    /// The flight is over (this step ended it, or it had ended before).
    Ended(EndReason),
}

/// Controller-fault bookkeeping: a loop stays faulty until one of its ticks is accepted again (a
/// frozen estimate fails only the translational ticks).
#[derive(Debug, Clone, Copy, Default)]
struct FaultTracking {
    /// Ticks whose input the controller rejected.
    count: u64,
    /// The step since which a loop has been failing.
    since: Option<u64>,
    trans_failing: bool,
    rot_failing: bool,
    /// Whether the configured faults (`faults.*`) have been injected.
    injected: bool,
}

/// The latest outputs the record and the next step read.
#[derive(Debug, Clone, Copy)]
pub(super) struct LastOutputs {
    pub(super) trans: Option<TranslationalTickOutput<f64>>,
    pub(super) rot: Option<RotationalTickOutput<f64>>,
    /// ESC commands held until the next rotational tick.
    commands: [f64; ROTORS],
    pub(super) reference: TrajectoryPoint<f64>,
}

/// One flight in progress: plant, controller and record.
pub struct Simulation {
    pub(super) config: SimConfig,
    controller: ControllerKind,
    pub(super) schedule: Schedule,
    pub(super) plant: Plant,
    pub(super) ctrl: CascadeController<f64>,
    pub(super) last: LastOutputs,
    faults: FaultTracking,
    /// Time added to the flight's time to read the reference (s): 0, or `−settle_duration` in a
    /// pre-flight.
    reference_offset: f64,
    pub(super) record: FlightRecord,
    /// The metrics of every sample at `log_hz` so far.
    pub(super) metrics: FlightMetricsAccumulator,
    /// Samples taken at `log_hz` so far (stored or not).
    pub(super) log_samples: u64,
    /// The next step.
    k: u64,
    /// Which events are due at step `k`.
    due: Due,
    /// Steps flown (the plant advanced).
    flown: u64,
    end: Option<EndReason>,
    started: Instant,
}

/// The rigid-body state on reference point `r`: its position and velocity, the Hopf attitude and
/// body rate of `F_d = m (a_d − g e3)`, `Ḟ_d = m j_d` with yaw `ψ_d` (the controller's own
/// attitude reference, `controller.attitude_reference`, without feedback).
fn reference_state(config: &SimConfig, r: &TrajectoryPoint<f64>) -> Result<RigidBodyState> {
    let (m, g) = (config.vehicle.mass, config.vehicle.gravity);
    let force = (r.acceleration - Vector3::new(0.0, 0.0, g)) * m;
    let att = vd_core::attitude_reference(
        &config.controller.attitude_reference,
        &force,
        &(r.jerk * m),
        r.yaw,
        r.yaw_rate,
    )?;
    Ok(RigidBodyState {
        position: r.position,
        velocity: r.velocity,
        attitude: att.attitude,
        body_rate: att.body_rate,
    })
}

fn to_core_state(s: &RigidBodyState) -> VehicleState<f64> {
    VehicleState {
        position: s.position,
        velocity: s.velocity,
        attitude: s.attitude,
        body_rate: s.body_rate,
    }
}

impl Simulation {
    /// A flight of `controller` through `config`'s scenario, started as `scenario.start` says
    /// (module docs; validates `config` first). With `"on-reference"` the pre-flight is flown
    /// here; if it ends early, the flight has ended at `t = 0` with its reason
    /// ([`Simulation::end_reason`]).
    pub fn new(config: &SimConfig, controller: ControllerKind) -> Result<Self> {
        let started = Instant::now();
        config.validate()?;
        let mut sim = Self::at_rest(config, controller, 0.0, started)?;
        if config.scenario.start == StartMode::OnReference {
            sim.start_on_reference()?;
        }
        Ok(sim)
    }

    /// The flight at rest at the reference's position at time `reference_offset` (s), rotors at
    /// hover speed, every controller state initial.
    fn at_rest(
        config: &SimConfig,
        controller: ControllerKind,
        reference_offset: f64,
        started: Instant,
    ) -> Result<Self> {
        let schedule = Schedule::new(config);
        let mut plant = Plant::new(&config.plant(), schedule.plant_hz, config.seed)?;
        let start = config.scenario.reference(reference_offset);
        let commands = plant.set_hover(start.position)?;
        let ctrl = CascadeController::new(config.cascade_params(controller))?;
        let last = LastOutputs {
            trans: None,
            rot: None,
            commands,
            reference: start,
        };
        Ok(Self {
            config: config.clone(),
            controller,
            schedule,
            plant,
            ctrl,
            last,
            faults: FaultTracking::default(),
            reference_offset,
            // every sample the flight can keep, reserved up front (bounded by the config's
            // record-memory check): no reallocation and copy while it flies
            record: FlightRecord::with_capacity(schedule.record_capacity()),
            metrics: FlightMetricsAccumulator::new(config.scenario.transient),
            log_samples: 0,
            k: 0,
            due: Due::new(&schedule),
            flown: 0,
            end: None,
            started,
        })
    }

    /// The pre-flight of `scenario.start = "on-reference"` (module docs), then the start on the
    /// reference.
    fn start_on_reference(&mut self) -> Result<()> {
        let config = self.config.clone();
        let settle = config.scenario.settle_duration;
        if settle > 0.0 {
            let mut pre_config = config.clone();
            pre_config.faults = FaultConfig::default();
            pre_config.sensors.fault_rate = 0.0;
            pre_config.sensors.fault_windows.clear();
            pre_config.run.record = RecordMode::Metrics;
            pre_config.scenario.duration = settle;
            pre_config.scenario.start = StartMode::Rest;
            // the charge is held (without this a pack near its cut-off would be run down by the
            // pre-flight)
            pre_config.battery.capacity_ah *= PREFLIGHT_CAPACITY_FACTOR;
            let mut pre = Self::at_rest(&pre_config, self.controller, -settle, self.started)?;
            let reason = loop {
                if let StepOutcome::Ended(reason) = pre.step()? {
                    break reason;
                }
            };
            if reason != EndReason::Completed {
                self.end = Some(reason);
                return Ok(());
            }
            // the flight's own plant (its config, the configured SoC and temperature, its own
            // protector) takes the pre-flight's rotor speeds, the pack's polarisation and the power
            // module
            self.plant.continue_from(&pre.plant)?;
            let Simulation { ctrl, last, .. } = pre;
            self.ctrl = ctrl;
            self.last = last;
        }
        let r = config.scenario.reference(0.0);
        let state = reference_state(&config, &r)?;
        // the accelerometer's first difference sees the reference's acceleration
        self.plant.set_state_accelerating(state, r.acceleration)?;
        self.last.reference = r;
        Ok(())
    }

    /// Simulated time of the next step (s).
    pub fn time(&self) -> f64 {
        self.k as f64 / self.schedule.plant_hz
    }

    /// Simulated time flown (s).
    pub fn duration(&self) -> f64 {
        self.flown as f64 / self.schedule.plant_hz
    }

    /// The record so far (empty for `run.record = "metrics"`, every `log_hz / record_hz`-th
    /// sample with `run.record_hz`).
    pub fn record(&self) -> &FlightRecord {
        &self.record
    }

    /// The plant (true state, battery, rotors, power module, protector).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The latest accepted translational tick (thrust, desired attitude, disturbance estimates).
    pub fn translational_output(&self) -> Option<&TranslationalTickOutput<f64>> {
        self.last.trans.as_ref()
    }

    /// The latest accepted rotational tick (torque, allocation, ESC commands).
    pub fn rotational_output(&self) -> Option<&RotationalTickOutput<f64>> {
        self.last.rot.as_ref()
    }

    /// Ticks whose input the controller has rejected so far.
    pub fn controller_faults(&self) -> u64 {
        self.faults.count
    }

    /// The configuration flown.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The controller flying.
    pub fn controller(&self) -> ControllerKind {
        self.controller
    }

    /// The pack protector's last decision (`None` before the first step).
    pub fn protector_output(&self) -> Option<&ProtectorOutput> {
        self.plant.protector_output()
    }

    /// Why the flight ended, once it has.
    pub fn end_reason(&self) -> Option<EndReason> {
        self.end
    }

    fn end_with(&mut self, reason: EndReason) -> StepOutcome {
        self.end = Some(reason);
        StepOutcome::Ended(reason)
    }

    /// Flies one plant step (with the ticks and the record sample due at it).
    pub fn step(&mut self) -> Result<StepOutcome> {
        if let Some(reason) = self.end {
            return Ok(StepOutcome::Ended(reason));
        }
        let s = self.schedule;
        let k = self.k;
        if k >= s.steps {
            return Ok(self.end_with(EndReason::Completed));
        }
        self.k += 1;
        // `k` is a multiple of the event's period (counted, not divided; advanced with `k`)
        let trans_due = self.due.trans.next();
        let rot_due = self.due.rot.next();
        let log_due = self.due.log.next();
        let t = k as f64 / s.plant_hz;
        let faults = &self.config.faults;
        if faults.any() && !self.faults.injected && t >= faults.time {
            self.plant
                .set_bus_voltage_factor(1.0 - faults.voltage_step_fraction)?;
            self.plant.degrade_rotors(&faults.motor_efficiency)?;
            self.faults.injected = true;
        }
        let truth = *self.plant.true_state();
        if trans_due || log_due {
            self.last.reference = self.config.scenario.reference(t + self.reference_offset);
            // divergence is judged against the reference at the translational/log rate
            if (truth.position - self.last.reference.position).norm()
                > self.config.run.abort_distance
            {
                return Ok(self.end_with(EndReason::Diverged));
            }
        }
        if (trans_due || rot_due) && self.tick(k, trans_due, rot_due)? {
            return Ok(self.end_with(EndReason::ControllerFault));
        }
        if log_due {
            self.push_sample(t, &truth);
        }
        let end = self.plant.advance(&self.last.commands, s.plant_dt)?;
        self.flown = k + 1;
        // the plant's instantaneous cut-off (`PowerStatus::CutOff`) is only reported: the pack
        // protector decides on the filtered voltage
        match end {
            Some(PlantEnd::PowerLimit) => return Ok(self.end_with(EndReason::PowerLimit)),
            Some(PlantEnd::BatteryCutoff) => return Ok(self.end_with(EndReason::BatteryCutoff)),
            None => {}
        }
        // no finiteness check of the new state here: a plant step that would leave a non-finite
        // state fails instead (`RigidBodyState::from_array`), so a successful one never does
        Ok(StepOutcome::Running)
    }

    /// The controller ticks due at step `k`; `true` if the controller has rejected its input for
    /// longer than `run.fault_hold_time`.
    fn tick(&mut self, k: u64, trans_due: bool, rot_due: bool) -> Result<bool> {
        let s = self.schedule;
        let measurement = self.plant.measure()?;
        let measured = to_core_state(&measurement.state);
        // what a flight stack's power module and accelerometer report (the acceleration ideal,
        // like the state)
        let reading = self.plant.power_reading();
        let aux = AuxiliaryMeasurements {
            bus_voltage: Some(reading.voltage),
            current: Some(reading.current),
            acceleration: Some(measurement.acceleration),
        };
        let f = &mut self.faults;
        if trans_due {
            let out = self.ctrl.translational_tick_with(
                &self.last.reference,
                &measured,
                &aux,
                s.trans_dt,
            );
            f.trans_failing = match out {
                Ok(out) => {
                    self.last.trans = Some(out);
                    false
                }
                Err(_) => {
                    f.count += 1;
                    true
                }
            };
        }
        if rot_due {
            match self.ctrl.rotational_tick_with(
                &measured.attitude,
                &measured.body_rate,
                &aux,
                s.rot_dt,
            ) {
                Ok(out) => {
                    self.last.commands = out.allocation.commands.into();
                    self.last.rot = Some(out);
                    f.rot_failing = false;
                }
                Err(_) => {
                    f.count += 1;
                    f.rot_failing = true;
                }
            }
        }
        if f.trans_failing || f.rot_failing {
            let since = *f.since.get_or_insert(k);
            Ok(k - since > s.hold_steps)
        } else {
            f.since = None;
            Ok(false)
        }
    }

    /// Flies the rest of the flight with `hooks` (progress and new samples once per simulated
    /// second, cancellation polled every [`CANCEL_POLL_PERIOD`] of simulated time) and returns it.
    pub fn run(mut self, hooks: RunHooks<'_>) -> Result<Flight> {
        let s = self.schedule;
        let mut passed = self.record.len();
        let (mut cancel_due, mut progress_due) = (
            Every::from_step(s.cancel_every, self.k),
            Every::from_step(s.progress_every, self.k),
        );
        while self.end.is_none() && self.k < s.steps {
            if cancel_due.next() && hooks.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                self.end = Some(EndReason::Interrupted);
                break;
            }
            if progress_due.next() {
                if let Some(p) = hooks.progress {
                    p(self.time());
                }
                if let Some(f) = hooks.samples.filter(|_| self.record.len() > passed) {
                    f(&self.record, passed);
                    passed = self.record.len();
                }
            }
            self.step()?;
        }
        if let Some(f) = hooks.samples.filter(|_| self.record.len() > passed) {
            f(&self.record, passed);
        }
        Ok(self.finish())
    }

    /// The flight so far: ended as it ended, [`EndReason::Completed`] if every step was flown,
    /// else [`EndReason::Interrupted`].
    pub fn finish(self) -> Flight {
        let end_reason = self.end.unwrap_or(if self.k >= self.schedule.steps {
            EndReason::Completed
        } else {
            EndReason::Interrupted
        });
        let duration = self.duration();
        Flight {
            controller: self.controller,
            end_reason,
            duration,
            metrics: self.metrics.finish(duration),
            controller_faults: self.faults.count,
            wall_time: self.started.elapsed().as_secs_f64(),
            record: self.record,
            config: self.config,
        }
    }
}
