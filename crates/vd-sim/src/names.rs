//! The one mechanism for enum ↔ name of the simulator: each enum derives serde's
//! `rename_all = "kebab-case"` (its name in TOML, JSON and the MCAP log) and strum's
//! `serialize_all = "kebab-case"` (`EnumString`, `IntoStaticStr`, `VariantNames`) with the same
//! names, so the names are written once, by the variant; the functions here turn them into a
//! `&'static str`, parse them back and list the valid names in the error.
//!
//! Used by the controller choice (`ControllerKind`), the scenario kinds, the log encodings, the
//! sensor fault kinds and the end reasons of a flight (checked in `tests/names.rs`). A leaf: it
//! names no module of the crate but the error.

use std::str::FromStr;

use strum::VariantNames;

use crate::error::{Result, SimError};

/// The name of `value` (its serde and strum kebab-case name).
pub fn name<E: Into<&'static str>>(value: E) -> &'static str {
    value.into()
}

/// Parses `name` as an `E`; the error names the input `what` and lists every valid name.
pub fn parse<E: FromStr + VariantNames>(what: &str, name: &str) -> Result<E> {
    E::from_str(name).map_err(|_| {
        SimError::invalid_input(what, name, format!("one of {}", E::VARIANTS.join(", ")))
    })
}
