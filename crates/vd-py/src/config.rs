//! Config conversion: the Python `Config` is a nested dict that crosses into Rust as JSON and is
//! parsed by serde into a [`SimConfig`] (unknown keys and wrong types are errors naming the key path),
//! then validated by `SimConfig::validate` (errors name the key path and value).

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use vd_sim::SimConfig;

use crate::convert::sim_err;

/// Parses and validates a config given as JSON text.
pub fn from_json(json: &str) -> PyResult<SimConfig> {
    let de = &mut serde_json::Deserializer::from_str(json);
    let config: SimConfig = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.inner().to_string();
        // serde_json appends " at line L column C": drop it, the document is not the user's text
        let message = inner
            .rsplit_once(" at line ")
            .map_or(inner.as_str(), |(m, _)| m)
            .to_string();
        let text = format!("invalid config at `{path}`: {message}");
        if message.starts_with("invalid type") || message.starts_with("invalid length") {
            PyTypeError::new_err(text)
        } else {
            PyValueError::new_err(text)
        }
    })?;
    config.validate().map_err(sim_err)?;
    Ok(config)
}

/// The config as JSON text.
pub fn to_json(config: &SimConfig) -> PyResult<String> {
    serde_json::to_string(config)
        .map_err(|e| PyValueError::new_err(format!("cannot serialise config: {e}")))
}

/// Resolves a `config` argument of a component constructor: `None` is the `paper` preset; anything
/// else goes through `vdrone.config.to_json` (preset name, TOML path, dict or `Config`).
pub fn resolve(py: Python<'_>, config: Option<&Bound<'_, PyAny>>) -> PyResult<SimConfig> {
    match config {
        None => Ok(SimConfig::paper()),
        Some(obj) if obj.is_none() => Ok(SimConfig::paper()),
        Some(obj) => {
            let json: String = py
                .import("vdrone.config")?
                .call_method1("to_json", (obj,))?
                .extract()?;
            from_json(&json)
        }
    }
}

/// JSON text of the preset `name` (only `paper` today).
#[pyfunction]
pub fn preset_json(name: &str) -> PyResult<String> {
    to_json(&SimConfig::preset(name).map_err(sim_err)?)
}

/// Parses and validates a TOML document (missing keys take the `paper` values); returns JSON text.
#[pyfunction]
pub fn toml_to_json(text: &str) -> PyResult<String> {
    to_json(&SimConfig::from_toml_str(text).map_err(sim_err)?)
}

/// Validates a JSON config and returns it as TOML text.
#[pyfunction]
pub fn json_to_toml(json: &str) -> PyResult<String> {
    from_json(json)?.to_toml_string().map_err(sim_err)
}

/// Validates a JSON config and returns it normalised (every key present) as JSON text.
#[pyfunction]
pub fn normalize_json(json: &str) -> PyResult<String> {
    to_json(&from_json(json)?)
}
