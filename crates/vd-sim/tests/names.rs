//! Every named enum of vd-sim: its serde name is its strum name, and parses back ([`vd_sim::names`]).

use std::str::FromStr;

use serde::Serialize;
use strum::IntoEnumIterator;
use strum::VariantNames;
use vd_sim::ControllerKind;
use vd_sim::config::{LogEncoding, SensorFaultKind};
use vd_sim::names::{name, parse};
use vd_sim::scenario::ScenarioKind;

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
    agree::<vd_sim::EndReason>();
}
