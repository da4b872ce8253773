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
        // serde_json stops a too-long fixed-size array with "trailing characters": say the lengths
        let message = if message == "trailing characters" {
            array_lengths(json, &path).unwrap_or(message)
        } else {
            message
        };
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

/// "expected an array of exactly K value(s), found N" for the array at `path` (a config key path,
/// `vehicle.inertia[0]`) of the document `json`, K from the `paper` preset's array there.
fn array_lengths(json: &str, path: &str) -> Option<String> {
    let document: serde_json::Value = serde_json::from_str(json).ok()?;
    let preset = serde_json::to_value(SimConfig::paper()).ok()?;
    let found = value_at(&document, path)?.as_array()?.len();
    let expected = value_at(&preset, path)?.as_array()?.len();
    Some(format!(
        "expected an array of exactly {expected} value(s), found {found}"
    ))
}

/// The value at a key path `a.b[0].c` of a JSON tree.
fn value_at<'a>(mut v: &'a serde_json::Value, path: &str) -> Option<&'a serde_json::Value> {
    for part in path.split('.') {
        let mut pieces = part.split('[');
        let key = pieces.next()?;
        if !key.is_empty() {
            v = v.get(key)?;
        }
        for index in pieces {
            v = v.get(index.strip_suffix(']')?.parse::<usize>().ok()?)?;
        }
    }
    Some(v)
}

/// The text of a config file by the one rule of `vd-sim --config`
/// ([`vd_sim::config::read_config_file`]: a regular file, at most 1 MiB, at least one key).
#[pyfunction]
pub fn read_config_file(path: &str) -> PyResult<String> {
    vd_sim::config::read_config_file(std::path::Path::new(path)).map_err(sim_err)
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
