//! Config conversion: the Python `Config` is a nested dict that the Python package turns into JSON
//! text before the call (`vdrone.config.to_json`); here it is only parsed by serde into a
//! [`SimConfig`] (unknown keys and wrong types are errors naming the key path), then validated by
//! `SimConfig::validate` (errors name the key path and value). Nothing here imports the Python
//! package.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use vd_sim::SimConfig;

use crate::errors::{ErrorClass, is_type_mismatch, sim_err};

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
        let class = if is_type_mismatch(&message) {
            ErrorClass::ConfigType
        } else {
            ErrorClass::Config
        };
        class.err(format!("invalid config at `{path}`: {message}"))
    })?;
    // exact shapes: no array truncated, no table filled by position from a list
    let document: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| ErrorClass::Config.err(format!("invalid config: {e}")))?;
    vd_sim::config::check_shape(&document, &config).map_err(sim_err)?;
    config.validate().map_err(sim_err)?;
    Ok(config)
}

/// The config as JSON text.
pub fn to_json(config: &SimConfig) -> PyResult<String> {
    serde_json::to_string(config)
        .map_err(|e| PyValueError::new_err(format!("cannot serialise config: {e}")))
}

/// The `config_json` argument of a component constructor: `None` is the `paper` preset, else the
/// JSON text the Python wrapper made of its `config` argument.
pub fn resolve(config_json: Option<&str>) -> PyResult<SimConfig> {
    config_json.map_or_else(|| Ok(SimConfig::paper()), from_json)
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
