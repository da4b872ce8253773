//! # vd-py — the Python module `vdrone._vdrone`
//!
//! Thin PyO3 + numpy bindings of `vd-core` and `vd-sim`: type conversion and error mapping only.
//! Every argument is validated before the Rust code is called (shapes, dtypes, finiteness, `dt`),
//! so bad input raises `ValueError` / `TypeError` naming the argument, never a panic.
//! The pure-Python package `vdrone` (in `python/vdrone`) builds the public API on top.

mod components;
mod config;
mod convert;
mod flight;
mod observers;
mod report;

use pyo3::prelude::*;

/// The Rust core of vdrone (see the `vdrone` package for the documented API).
#[pymodule]
fn _vdrone(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_TIME_STEP", vd_core::MAX_TIME_STEP)?;
    m.add("FLIGHT_ARRAYS", flight::flight_arrays(m.py())?)?;
    m.add_function(wrap_pyfunction!(config::preset_json, m)?)?;
    m.add_function(wrap_pyfunction!(config::toml_to_json, m)?)?;
    m.add_function(wrap_pyfunction!(config::json_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(config::normalize_json, m)?)?;
    m.add_function(wrap_pyfunction!(flight::simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(flight::write_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(flight::metrics, m)?)?;
    m.add_function(wrap_pyfunction!(flight::controllers, m)?)?;
    m.add_function(wrap_pyfunction!(report::comparison_report, m)?)?;
    m.add_class::<observers::Vdo>()?;
    m.add_class::<observers::Ndo>()?;
    m.add_class::<observers::Smo>()?;
    m.add_class::<components::Controller>()?;
    m.add_class::<components::Battery>()?;
    m.add_class::<components::Plant>()?;
    m.add_class::<components::Allocator>()?;
    Ok(())
}
