//! The built-in presets: `realistic` is `paper` plus the documented sensor, power-module and
//! rotor-drag keys (docs/DESIGN.md §5.8), and both round-trip through TOML.

use std::collections::BTreeMap;

use vd_sim::SimConfig;

/// Every leaf of a config as `dotted.key → JSON value`.
fn leaves(c: &SimConfig) -> BTreeMap<String, serde_json::Value> {
    fn walk(prefix: &str, v: &serde_json::Value, out: &mut BTreeMap<String, serde_json::Value>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, x, out);
                }
            }
            other => {
                out.insert(prefix.to_string(), other.clone());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk("", &serde_json::to_value(c).unwrap(), &mut out);
    out
}

#[test]
fn realistic_round_trips_and_differs_from_paper_exactly_in_the_documented_keys() {
    let paper = SimConfig::preset("paper").unwrap();
    let realistic = SimConfig::preset("realistic").unwrap();
    assert_eq!(realistic, SimConfig::realistic());
    let text = realistic.to_toml_string().unwrap();
    assert_eq!(SimConfig::from_toml_str(&text).unwrap(), realistic);
    realistic.check_hover().unwrap();

    let (a, b) = (leaves(&paper), leaves(&realistic));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "same keys"
    );
    let differing: Vec<&str> = a
        .iter()
        .filter(|(k, v)| b.get(*k) != Some(v))
        .map(|(k, _)| k.as_str())
        .collect();
    let mut documented = SimConfig::REALISTIC_KEYS.to_vec();
    documented.sort_unstable();
    assert_eq!(differing, documented);
    // the documented values (docs/DESIGN.md §5.8)
    assert_eq!(realistic.rotors.drag_coefficient, 1.0e-4);
    assert!(realistic.sensors.enabled);
    assert_eq!(realistic.sensors.position_noise_std, 0.002);
    assert_eq!(realistic.sensors.latency_s, 0.004);
    // the ESC droop is physics both presets share
    assert!(paper.rotors.winding_resistance > 0.0);
    assert_eq!(
        paper.rotors.winding_resistance,
        realistic.rotors.winding_resistance
    );
}

#[test]
fn an_unknown_preset_names_every_valid_one() {
    let e = SimConfig::preset("paperr").unwrap_err().to_string();
    for name in SimConfig::PRESETS {
        assert!(e.contains(name), "{e}");
    }
    assert!(e.contains("paper") && e.contains("realistic"), "{e}");
}

#[test]
fn the_new_rotor_keys_are_validated_under_their_names() {
    for (text, key) in [
        (
            "[rotors]\nlower_torque_factor = 0.0\n",
            "rotors.lower_torque_factor",
        ),
        (
            "[rotors]\nwinding_resistance = -0.1\n",
            "rotors.winding_resistance",
        ),
        (
            "[rotors]\ndrag_coefficient = -1e-4\n",
            "rotors.drag_coefficient",
        ),
    ] {
        let e = SimConfig::from_toml_str(text).unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
    }
    // a TOML document with the new keys round-trips through the shape check
    let c = SimConfig::from_toml_str(
        "[rotors]\nlower_torque_factor = 0.9\nwinding_resistance = 0.0\ndrag_coefficient = 2e-4\n",
    )
    .unwrap();
    assert_eq!(c.rotors.lower_torque_factor, 0.9);
    assert_eq!(c.rotors.drag_coefficient, 2e-4);
    assert_eq!(
        SimConfig::from_toml_str(&c.to_toml_string().unwrap()).unwrap(),
        c
    );
}
