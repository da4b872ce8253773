//! The one mechanism for enum ↔ name of the simulator: each enum derives serde's
//! `rename_all = "kebab-case"` (its name in TOML, JSON and the MCAP log) and strum's
//! `serialize_all = "kebab-case"` (`EnumString`, `IntoStaticStr`, `VariantNames`) with the same
//! names, so the names are written once, by the variant; the functions here turn them into a
//! `&'static str`, parse them back and list the valid names in the error.
//!
//! Used by [`ControllerKind`](crate::ControllerKind),
//! [`ScenarioKind`](crate::scenario::ScenarioKind),
//! [`LogEncoding`](crate::config::LogEncoding), [`SensorFaultKind`](crate::config::SensorFaultKind)
//! and [`EndReason`](crate::EndReason).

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ControllerKind;
    use crate::config::{LogEncoding, SensorFaultKind};
    use crate::scenario::ScenarioKind;
    use serde::Serialize;
    use strum::IntoEnumIterator;

    /// The strum name of every variant is its serde name, and parses back.
    fn agree<E>()
    where
        E: IntoEnumIterator + Serialize + Into<&'static str> + FromStr + VariantNames + PartialEq,
        E: std::fmt::Debug + Copy,
    {
        let mut n = 0;
        for v in E::iter() {
            let serde_name = serde_json::to_value(v).unwrap();
            assert_eq!(serde_name.as_str(), Some(name(v)), "{v:?}");
            assert_eq!(parse::<E>("x", name(v)).unwrap(), v);
            n += 1;
        }
        assert_eq!(n, E::VARIANTS.len());
        let e = parse::<E>("thing", "no-such-name").unwrap_err().to_string();
        assert!(e.contains("`thing` = no-such-name"), "{e}");
        assert!(E::VARIANTS.iter().all(|v| e.contains(v)), "{e}");
    }

    #[test]
    fn serde_and_strum_names_agree() {
        agree::<ControllerKind>();
        agree::<ScenarioKind>();
        agree::<LogEncoding>();
        agree::<SensorFaultKind>();
        agree::<crate::EndReason>();
    }
}
