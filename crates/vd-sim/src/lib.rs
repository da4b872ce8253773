//! # vd-sim — the simulated plant of vdrone, and the flights flown on it
//!
//! A coaxial X8 multirotor (docs/DESIGN.md §5) and everything that flies it. The modules are
//! layers, each naming only those below it (docs/DESIGN.md §8.1, checked by
//! `tests/architecture.rs`):
//!
//! | layer | modules | holds |
//! |---|---|---|
//! | run | [`batch`], [`sitl`] | many flights on a bounded pool ([`compare`], [`run_batch`]; the CLI and the wheel use it); the ArduPilot SITL physics backend (another controller flying the plant) |
//! | output | [`mcap_log`], [`report`] | MCAP logs of a flight (written while it flies, read back); the Table II comparison |
//! | flight | [`flight`] | [`Simulation`]: the vd-core cascade flying the plant, [`Flight`], [`EndReason`] |
//! | document | [`config`] | [`SimConfig`], the whole TOML document, presets, validation |
//! | parts | [`record`], [`scenario`], [`controller`] | the record schema and metrics; reference trajectories; the controller choice |
//! | plant | [`plant`] | [`plant::Plant`]: rigid body, rotors, battery, sensors, protector — the only way in |
//! | base | [`error`], [`names`], [`toml_io`] | [`SimError`]; enum names; TOML and key-path errors |
//!
//! The plant is a component any controller can fly: [`plant::Plant`] steps with ESC commands and
//! an external wrench and reports the true and the measured state, the power module reading and
//! the end condition (its docs fly a hover with a hand-written P controller). The vd-core closed
//! loop ([`Simulation`]) is one of its users, the wheel's `vdrone.Plant` and the ArduPilot SITL
//! bridge are others.
//!
//! Frames: earth NED (x north, y east, z down), body FRD; `R` maps body to earth. SI units
//! throughout (temperatures in °C, battery capacity in A h).
#![warn(missing_docs)]

pub mod batch;
pub mod config;
pub mod controller;
pub mod error;
pub mod flight;
pub mod mcap_log;
pub mod names;
pub mod plant;
pub mod record;
pub mod report;
pub mod scenario;
pub mod sitl;
pub mod toml_io;

pub use batch::{
    BatchOptions, Job, JobProgress, LoggedFlight, MAX_WORKERS, compare, run_batch, run_batch_logged,
};
pub use config::{LogEncoding, RecordMode, RunConfig, SimConfig};
pub use controller::ControllerKind;
pub use error::{Result, SimError};
pub use flight::{EndReason, Flight, RunHooks, Simulation, StepOutcome, simulate};
pub use mcap_log::{read_flight, simulate_logged, write_flight};
pub use record::{FIELDS, FieldSpec, FlightRecord};

/// The README's example is compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
