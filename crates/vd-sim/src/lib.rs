//! # vd-sim — the simulated plant of vdrone
//!
//! A coaxial X8 multirotor (docs/DESIGN.md): 6-DoF rigid body ([`rigid_body`]), open-loop ESC
//! propulsion with motor lag, coaxial loss and per-motor mismatch ([`propulsion`]), a Thevenin
//! battery with voltage sag, SoC- and temperature-dependent resistance and a lumped thermal model
//! ([`battery`]), optional sensor noise, bias and latency ([`sensors`]), all assembled in
//! [`plant::Plant`] and configured by [`config::PlantConfig`] (TOML).
//!
//! Flying: [`Simulation`] is one flight of the vd-core cascade on the plant (step by step, or
//! [`Simulation::run`] with progress, cancellation and sample hooks; [`simulate`] for short);
//! [`batch`] flies many on a bounded pool ([`compare`], the CLI and the wheel use it). A flight's
//! samples are a [`FlightRecord`], whose fields are declared once in [`record`] (the schema the
//! MCAP logs of [`mcap_log`] and the Python bindings are derived from). [`report`] prints the
//! comparison table (the paper's Table II) and its JSON document; the `vd-sim` binary is the
//! command line (`vd-sim compare`, `run`, `preset`).
//!
//! Frames: earth NED (x north, y east, z down), body FRD; `R` maps body to earth. SI units
//! throughout (temperatures in °C, battery capacity in A h).
#![warn(missing_docs)]

pub mod batch;
pub mod battery;
pub mod config;
pub mod controller;
pub mod error;
pub mod mcap_log;
pub mod metrics;
pub mod names;
pub mod plant;
pub mod propulsion;
pub mod protector;
pub mod record;
pub mod report;
pub mod rigid_body;
pub mod runner;
pub mod scenario;
pub mod sensors;
pub mod simulation;
pub mod sitl;

pub use batch::{
    BatchOptions, Job, JobProgress, LoggedFlight, MAX_WORKERS, run_batch, run_batch_logged,
};
pub use config::{LogEncoding, RecordMode, RunConfig, SimConfig};
pub use controller::ControllerKind;
pub use error::{Result, SimError};
pub use mcap_log::{read_flight, simulate_logged, write_flight};
pub use record::{FIELDS, FieldSpec, FlightRecord};
pub use runner::{EndReason, Flight, compare, simulate};
pub use simulation::{RunHooks, Simulation, StepOutcome};

/// The README's example is compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
