//! vd-sim's integration tests.
//!
//! One test binary: each file of `tests/` is a module of it (one link instead of one per file;
//! run one file with `cargo test -p vd-sim --test integration <file>::`).

mod architecture;
mod battery;
mod cli;
mod common;
mod config;
mod esc_droop;
mod faults;
mod mcap;
mod metrics_stream;
mod names;
mod plant;
mod presets;
mod properties;
mod protector;
mod reliability;
mod reliability3;
mod rigid_body;
mod rotor_aero;
mod runner;
mod sitl_protocol;
mod soak;
mod start;
