//! # vd-sim — the simulated plant of vdrone
//!
//! A coaxial X8 multirotor (DESIGN §5): 6-DoF rigid body ([`rigid_body`]), open-loop ESC propulsion
//! with motor lag, coaxial loss and per-motor mismatch ([`propulsion`]), a Thevenin battery with
//! voltage sag, SoC- and temperature-dependent resistance and a lumped thermal model ([`battery`]),
//! optional sensor noise, bias and latency ([`sensors`]), all assembled in [`plant::Plant`] and
//! configured by [`config::PlantConfig`] (TOML; the whole flight by [`SimConfig`], the controller
//! choice by [`ControllerKind`]). [`runner`] flies the vd-core cascade on it
//! ([`simulate`], [`compare`]); [`mcap_log`] writes and reads flight logs for Foxglove; the `vd-sim`
//! binary is the command line (`vd-sim compare`, `run`, `preset`).
//!
//! Frames: earth NED (x north, y east, z down), body FRD; `R` maps body to earth. SI units
//! throughout (temperatures in °C, battery capacity in A h).
#![warn(missing_docs)]

pub mod battery;
pub mod config;
pub mod controller;
pub mod error;
pub mod mcap_log;
pub mod metrics;
pub mod names;
pub mod plant;
pub mod propulsion;
pub mod rigid_body;
pub mod runner;
pub mod scenario;
pub mod sensors;

pub use config::{LogEncoding, RunConfig, SimConfig};
pub use controller::ControllerKind;
pub use error::{Result, SimError};
pub use mcap_log::{read_flight, simulate_logged, write_flight};
pub use runner::{EndReason, Flight, FlightRecord, RunHooks, compare, simulate};
