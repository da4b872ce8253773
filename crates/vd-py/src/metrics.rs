//! Flight metrics (`vd_sim::record::metrics::FlightMetrics`) to and from Python dicts: nested dicts of
//! floats, every figure of an empty window NaN (not `None`, so numpy and Parquet see NaN) with the
//! window's `samples` beside it. Plain dicts pickle (and cloudpickle) as they are.

use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use vd_sim::record::metrics::{BatterySummary, ErrorStats, FlightMetrics, TrackingMetrics};

use crate::convert::py_dict;

fn stats<'py>(py: Python<'py>, s: &ErrorStats) -> PyResult<Bound<'py, PyDict>> {
    Ok(py_dict!(py, {"rmse" => s.rmse, "mae" => s.mae, "max" => s.max}))
}

/// One window as `{"from", "to" (s), "samples", "x", "y", "z", "norm" (m), "lift_loss" (N)}`,
/// each error `{"rmse", "mae", "max"}`.
pub fn tracking_to_py<'py>(py: Python<'py>, m: &TrackingMetrics) -> PyResult<Bound<'py, PyDict>> {
    Ok(py_dict!(py, {
        "from" => m.from,
        "to" => m.to,
        "samples" => m.samples,
        "x" => stats(py, &m.x)?,
        "y" => stats(py, &m.y)?,
        "z" => stats(py, &m.z)?,
        "norm" => stats(py, &m.norm)?,
        "lift_loss" => stats(py, &m.lift_loss)?,
    }))
}

fn battery_to_py<'py>(py: Python<'py>, b: &BatterySummary) -> PyResult<Bound<'py, PyDict>> {
    Ok(py_dict!(py, {
        "samples" => b.samples,
        "v_start" => b.v_start,
        "v_end" => b.v_end,
        "soc_end" => b.soc_end,
        "temperature_end" => b.temperature_end,
        "mean_current" => b.mean_current,
    }))
}

/// `{"whole", "after_transient"}` (windows as [`tracking_to_py`]) and `"battery"`.
pub fn to_py<'py>(py: Python<'py>, m: &FlightMetrics) -> PyResult<Bound<'py, PyDict>> {
    Ok(py_dict!(py, {
        "whole" => tracking_to_py(py, &m.whole)?,
        "after_transient" => tracking_to_py(py, &m.after_transient)?,
        "battery" => battery_to_py(py, &m.battery)?,
    }))
}

fn get<'py>(d: &Bound<'py, PyAny>, key: &str, path: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)
        .map_err(|_| PyKeyError::new_err(format!("flight metrics have no `{path}.{key}`")))
}

fn stats_from(d: &Bound<'_, PyAny>, path: &str) -> PyResult<ErrorStats> {
    Ok(ErrorStats {
        rmse: get(d, "rmse", path)?.extract()?,
        mae: get(d, "mae", path)?.extract()?,
        max: get(d, "max", path)?.extract()?,
    })
}

fn tracking_from(d: &Bound<'_, PyAny>, path: &str) -> PyResult<TrackingMetrics> {
    let sub =
        |k: &str| -> PyResult<ErrorStats> { stats_from(&get(d, k, path)?, &format!("{path}.{k}")) };
    Ok(TrackingMetrics {
        from: get(d, "from", path)?.extract()?,
        to: get(d, "to", path)?.extract()?,
        samples: get(d, "samples", path)?.extract()?,
        x: sub("x")?,
        y: sub("y")?,
        z: sub("z")?,
        norm: sub("norm")?,
        lift_loss: sub("lift_loss")?,
    })
}

/// The inverse of [`to_py`].
pub fn from_py(d: &Bound<'_, PyAny>) -> PyResult<FlightMetrics> {
    let b = get(d, "battery", "metrics")?;
    let f = |k: &str| -> PyResult<f64> { get(&b, k, "metrics.battery")?.extract() };
    Ok(FlightMetrics {
        whole: tracking_from(&get(d, "whole", "metrics")?, "metrics.whole")?,
        after_transient: tracking_from(
            &get(d, "after_transient", "metrics")?,
            "metrics.after_transient",
        )?,
        battery: BatterySummary {
            samples: get(&b, "samples", "metrics.battery")?.extract()?,
            v_start: f("v_start")?,
            v_end: f("v_end")?,
            soc_end: f("soc_end")?,
            temperature_end: f("temperature_end")?,
            mean_current: f("mean_current")?,
        },
    })
}
