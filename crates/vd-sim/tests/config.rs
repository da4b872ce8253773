//! Configuration: TOML round trip, partial documents, and errors that name the key path and value.

use vd_sim::SimError;
use vd_sim::config::{BatteryConfig, PlantConfig, RcBranch, VehicleConfig};

fn err(doc: &str) -> String {
    PlantConfig::from_toml_str(doc).unwrap_err().to_string()
}

#[test]
fn default_round_trips_and_is_the_paper_preset() {
    let c = PlantConfig::default();
    let text = c.to_toml_string().unwrap();
    assert_eq!(PlantConfig::from_toml_str(&text).unwrap(), c);
    // docs/DESIGN.md §5 values, spot-checked from the document text
    for needle in [
        "mass = 2.8",
        "time_constant = 0.03",
        "speed_constant = 43.6",
        "coaxial_factor = 0.75",
        "lower_torque_factor = 1.058",
        "winding_resistance = 0.1",
        "drag_coefficient = 0.0",
        "efficiency = 0.9",
        "cells = 6",
        "capacity_ah = 3.3",
        "soc0 = 0.95",
        "cutoff_cell_voltage = 3.0",
    ] {
        assert!(text.contains(needle), "missing `{needle}` in\n{text}");
    }
    assert_eq!(c.battery.ocv_table.len(), 13);
    assert_eq!(c.battery.ocv_table[12], [1.0, 4.173]);
    assert_eq!(c.battery.ocv_table[0], [0.0385, 3.091]);
}

#[test]
fn a_modified_config_round_trips_too() {
    let c = PlantConfig {
        battery: BatteryConfig {
            rc_branches: vec![
                RcBranch {
                    r: 0.003,
                    c: 1000.0,
                },
                RcBranch {
                    r: 0.002,
                    c: 30000.0,
                },
            ],
            initial_temperature_c: Some(5.0),
            ..BatteryConfig::default()
        },
        vehicle: VehicleConfig {
            inertia: [[0.05, 0.001, 0.0], [0.001, 0.05, 0.0], [0.0, 0.0, 0.09]],
            ..Default::default()
        },
        ..PlantConfig::default()
    };
    let back = PlantConfig::from_toml_str(&c.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, c);
    assert_eq!(back.battery.initial_temperature(), 5.0);
}

#[test]
fn partial_documents_keep_the_other_defaults() {
    let c =
        PlantConfig::from_toml_str("[battery]\ncells = 4\n\n[rotors]\nmismatch = 0.0\n").unwrap();
    assert_eq!(c.battery.cells, 4);
    assert_eq!(c.rotors.mismatch, 0.0);
    assert_eq!(c.battery.capacity_ah, 3.3);
    assert_eq!(c.vehicle, VehicleConfig::default());
}

#[test]
fn unknown_keys_name_their_path() {
    let e = err("[battery]\ncapacitty = 3.0\n");
    assert!(e.contains("`battery.capacitty`"), "{e}");
    assert!(e.contains("unknown field"), "{e}");
    let e = err("[battery]\nrc_branches = [{ r = 0.1, c = 2.0, l = 1.0 }]\n");
    assert!(e.contains("`battery.rc_branches[0].l`"), "{e}");
    let e = err("[sensor]\nenabled = true\n");
    assert!(e.contains("`sensor`"), "{e}");
    assert!(!e.contains('\n'));
}

#[test]
fn type_errors_name_their_path() {
    let e = err("[vehicle]\nmass = \"heavy\"\n");
    assert!(e.contains("`vehicle.mass`"), "{e}");
    let e = err("[battery]\nocv_table = [[0.0, 3.0], [1.0]]\n");
    assert!(e.contains("battery.ocv_table[1]"), "{e}");
}

#[test]
fn invalid_values_name_path_and_value() {
    assert_eq!(
        err("[vehicle]\nmass = -2.8\n"),
        "invalid config: `vehicle.mass` = -2.8 (expected > 0)"
    );
    assert_eq!(
        err("[battery]\ncapacity_ah = 0.0\n"),
        "invalid config: `battery.capacity_ah` = 0 (expected > 0)"
    );
    assert!(err("[battery]\ncapacity_ah = -1\n").contains("`battery.capacity_ah` = -1"));
    assert_eq!(
        err("[vehicle]\ngravity = nan\n"),
        "invalid config: `vehicle.gravity` = NaN (expected a finite number)"
    );
    let e = err("[vehicle]\ninertia = [[0.045, 0.0, 0.0], [0.0, -0.045, 0.0], [0.0, 0.0, 0.08]]\n");
    assert!(
        e.contains("`vehicle.inertia`") && e.contains("positive-definite"),
        "{e}"
    );
    let e = err("[vehicle]\ninertia = [[0.045, 0.01, 0.0], [0.0, 0.045, 0.0], [0.0, 0.0, 0.08]]\n");
    assert!(
        e.contains("`vehicle.inertia`") && e.contains("symmetric"),
        "{e}"
    );
    let e = err("[vehicle]\ninertia = [[0.045, 0.0, 0.0], [0.0, 0.045, 0.0], [0.0, 0.0, inf]]\n");
    assert!(e.contains("`vehicle.inertia[2][2]`"), "{e}");
    let e = err("[battery]\nsoc0 = 0.0\n");
    assert!(e.contains("`battery.soc0` = 0"), "{e}");
    let e = err("[battery]\nsoc0 = 1.2\n");
    assert!(e.contains("`battery.soc0` = 1.2"), "{e}");
    let e = err("[rotors]\ncoaxial_factor = 1.5\n");
    assert!(e.contains("`rotors.coaxial_factor` = 1.5"), "{e}");
    let e = err("[rotors]\ncoaxial_factor = 0.0\n");
    assert!(e.contains("`rotors.coaxial_factor` = 0"), "{e}");
    let e = err("[battery]\nrc_branches = []\n");
    assert!(
        e.contains("`battery.rc_branches`") && e.contains("1 or 2"),
        "{e}"
    );
    let e = err("[battery]\nrc_branches = [{r=1.0,c=1.0},{r=1.0,c=1.0},{r=1.0,c=1.0}]\n");
    assert!(
        e.contains("`battery.rc_branches`") && e.contains("3 branches"),
        "{e}"
    );
    let e = err("[battery]\nrc_branches = [{r=0.005,c=-5.0}]\n");
    assert!(e.contains("`battery.rc_branches[0].c` = -5"), "{e}");
    let e = err("[battery]\nocv_table = [[0.0, 3.0], [0.5, 3.9], [0.4, 4.0], [1.0, 4.2]]\n");
    assert!(e.contains("`battery.ocv_table[2][0]` = 0.4"), "{e}");
    let e = err("[battery]\nocv_table = [[0.0, 3.0], [0.5, 3.9], [0.7, 3.8], [1.0, 4.2]]\n");
    assert!(e.contains("`battery.ocv_table[2][1]` = 3.8"), "{e}");
    let e = err("[battery]\ncells = 0\n");
    assert!(e.contains("`battery.cells` = 0"), "{e}");
    let e = err("[electrical]\nefficiency = 0.0\n");
    assert!(e.contains("`electrical.efficiency` = 0"), "{e}");
    let e = err("[rotors]\ncommand_min = 0.5\ncommand_max = 0.4\n");
    assert!(e.contains("`rotors.command_max` = 0.4"), "{e}");
    let e = err("[sensors]\nlatency_s = -0.1\n");
    assert!(e.contains("`sensors.latency_s` = -0.1"), "{e}");
}

#[test]
fn errors_are_typed() {
    let e = PlantConfig::from_toml_str("[vehicle]\nmass = -1.0\n").unwrap_err();
    match e {
        SimError::InvalidConfig {
            path,
            value,
            reason,
        } => {
            assert_eq!(path, "vehicle.mass");
            assert_eq!(value, "-1");
            assert_eq!(reason, "> 0");
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(matches!(
        PlantConfig::from_toml_str("[vehicle"),
        Err(SimError::ParseConfig { .. })
    ));
    // building a plant validates too
    let bad = PlantConfig {
        vehicle: VehicleConfig {
            mass: f64::NAN,
            ..Default::default()
        },
        ..Default::default()
    };
    assert!(matches!(
        vd_sim::plant::Plant::new(&bad, 1000.0, 0),
        Err(SimError::InvalidConfig { .. })
    ));
}

#[test]
fn a_nan_in_an_overridden_key_is_still_rejected() {
    // found by the fuzz harness: `cells` is taken from `battery.cells`, so a NaN here passed
    // validation (and broke the TOML round trip of the parsed config)
    let e = vd_sim::SimConfig::from_toml_str("[controller.resistance]\ncells = nan\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("controller.resistance.cells"), "{e}");
    assert!(vd_sim::SimConfig::from_toml_str("[controller.resistance]\ncells = 4.0\n").is_ok());
}

#[test]
fn both_crates_word_a_violation_alike() {
    let sim_err = |doc: &str| {
        vd_sim::SimConfig::from_toml_str(doc)
            .unwrap_err()
            .to_string()
    };
    // one check (vd_core::check), named by vd-core with its field and by vd-sim with the key path
    let core = vd_core::SmoParams {
        l1: -5.0,
        ..Default::default()
    }
    .validate()
    .unwrap_err()
    .to_string();
    assert_eq!(core, "parameter `smo.l1` = -5 is invalid (expected > 0)");
    assert_eq!(
        sim_err("[controller.smo]\nl1 = -5.0\n"),
        "invalid config: `controller.smo.l1` = -5 (expected > 0)"
    );
    assert_eq!(
        sim_err("[rotors]\nmismatch = 1.0\n"),
        "invalid config: `rotors.mismatch` = 1 (expected in [0, 1))"
    );
    assert_eq!(
        sim_err("[controller.hover_thrust_estimator]\nnoise_variance_max = 0.5\n"),
        "invalid config: `controller.hover_thrust_estimator.noise_variance_max` = 0.5 (expected >= hover_thrust.noise_variance_min)"
    );
    assert_eq!(
        sim_err("[faults]\nmotor_efficiency = [1.0, 1.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n"),
        "invalid config: `faults.motor_efficiency[2]` = 0 (expected in (0, 1])"
    );
}
