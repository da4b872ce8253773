//! # vd-py — the Python module `vdrone._vdrone`
//!
//! Thin PyO3 + numpy bindings of `vd-core` and `vd-sim`: type conversion and error mapping only.
//! Every argument is validated before the Rust code is called (shapes, dtypes, finiteness, `dt`),
//! so bad input raises an exception naming the argument, never a panic: the Rust error *variant*
//! picks the class (`errors.rs`: `ConfigError`, `InputError`, … all `ValueError`s), a wrong Python
//! type is a `TypeError`. One file per area: `config.rs` (JSON ↔ `SimConfig`), `components.rs`
//! (cascade controller, allocator), `observers.rs` (VDO, NDO, SMO, hover-thrust estimator),
//! `plant.rs` (battery, plant), `flight.rs` (flights, MCAP, metrics), `metrics.rs` (flight
//! metrics as dicts), `convert.rs` (arrays).
//!
//! The bindings point one way: nothing here imports the Python package `vdrone` (in
//! `python/vdrone`), which builds the public API on top and converts its arguments (e.g. a
//! `Config` to JSON text) before calling in.

mod components;
mod config;
mod convert;
mod errors;
mod flight;
mod metrics;
mod observers;
mod plant;
mod report;

use pyo3::prelude::*;

/// The Rust core of vdrone (see the `vdrone` package for the documented API).
#[pymodule]
fn _vdrone(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_TIME_STEP", vd_core::MAX_TIME_STEP)?;
    errors::register(m)?;
    m.add("FLIGHT_ARRAYS", flight::flight_arrays(m.py())?)?;
    m.add_function(wrap_pyfunction!(config::preset_json, m)?)?;
    m.add_function(wrap_pyfunction!(config::toml_to_json, m)?)?;
    m.add_function(wrap_pyfunction!(config::read_config_file, m)?)?;
    m.add_function(wrap_pyfunction!(config::json_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(config::normalize_json, m)?)?;
    m.add_function(wrap_pyfunction!(flight::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(flight::write_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(flight::metrics, m)?)?;
    m.add_function(wrap_pyfunction!(flight::record_metrics, m)?)?;
    m.add("GIT_COMMIT", env!("VDRONE_GIT_COMMIT"))?;
    m.add_function(wrap_pyfunction!(flight::controllers, m)?)?;
    m.add_function(wrap_pyfunction!(flight::end_reasons, m)?)?;
    m.add_function(wrap_pyfunction!(flight::controller_descriptions, m)?)?;
    m.add("PAPER_TABLE_II", report::paper_table_ii(m.py())?)?;
    m.add_function(wrap_pyfunction!(report::comparison_report, m)?)?;
    m.add_function(wrap_pyfunction!(report::improvement, m)?)?;
    m.add_class::<observers::Vdo>()?;
    m.add_class::<observers::Ndo>()?;
    m.add_class::<observers::Smo>()?;
    m.add_class::<observers::HoverThrust>()?;
    m.add_class::<components::Controller>()?;
    m.add_class::<plant::Battery>()?;
    m.add_class::<plant::Plant>()?;
    m.add_class::<components::Allocator>()?;
    Ok(())
}
