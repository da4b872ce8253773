//! Unit tests of the battery model.

use super::*;
use approx::assert_relative_eq;

#[test]
fn ocv_interpolates_and_clamps() {
    let b = Battery::new(&BatteryConfig::default()).unwrap();
    let t = b.ocv_table();
    assert_relative_eq!(t.voltage(1.0), 4.173);
    assert_relative_eq!(t.voltage(2.0), 4.173);
    assert_relative_eq!(t.voltage(0.0), 3.091);
    assert_relative_eq!(t.voltage(-1.0), 3.091);
    // midpoint of [0.5, 3.742] – [0.577, 3.801]
    assert_relative_eq!(t.voltage(0.5385), 0.5 * (3.742 + 3.801), epsilon = 1e-12);
    assert_relative_eq!(t.voltage(0.654), 3.854, epsilon = 1e-12);
}

#[test]
fn r0_rises_linearly_below_the_knee_and_with_cold() {
    let mut b = Battery::new(&BatteryConfig::default()).unwrap();
    assert_relative_eq!(b.r0(), 0.008, epsilon = 1e-15);
    b.set_soc(0.0).unwrap();
    assert_relative_eq!(b.r0(), 0.008 * 1.6, epsilon = 1e-15);
    b.set_soc(0.15).unwrap();
    assert_relative_eq!(b.r0(), 0.008 * 1.3, epsilon = 1e-15);
    b.set_soc(0.5).unwrap();
    b.set_temperature(15.0).unwrap();
    assert_relative_eq!(b.r0(), 0.008 * (0.2f64).exp(), epsilon = 1e-15);
}

#[test]
fn load_solution_satisfies_the_power_balance() {
    let b = Battery::new(&BatteryConfig::default()).unwrap();
    let load = b.solve_load(600.0).unwrap();
    assert_relative_eq!(load.current * load.bus_voltage, 600.0, epsilon = 1e-9);
    assert_relative_eq!(
        load.bus_voltage,
        b.bus_voltage_at(load.current),
        epsilon = 1e-12
    );
    // the physical root: the voltage is above E/2
    assert!(load.bus_voltage > b.emf() / 2.0);
    let lim = b.solve_load(2.0 * b.max_power()).unwrap_err();
    assert_relative_eq!(lim.max_power, b.max_power());
    assert!(b.solve_load(f64::NAN).is_err());
}

#[test]
fn the_step_length_is_checked_whatever_the_cache_holds() {
    // an empty cache (NaN inside) must not let a NaN step through, nor a filled one a bad dt
    let mut b = Battery::new(&BatteryConfig::default()).unwrap();
    assert!(b.step(1.0, f64::NAN).is_err());
    b.step(1.0, 1e-3).unwrap();
    for bad in [f64::NAN, 0.0, -0.0, -1e-3, f64::INFINITY, 1e9] {
        assert!(b.step(1.0, bad).is_err(), "dt {bad}");
    }
    // the cached dt still steps, and a bad current is still an error with it
    let soc = b.soc();
    assert!(b.step(f64::NAN, 1e-3).is_err());
    assert_eq!(b.soc(), soc);
    b.step(1.0, 1e-3).unwrap();
    assert_relative_eq!(soc - b.soc(), 1e-3 / (3600.0 * b.config().capacity_ah));
}

#[test]
fn bad_inputs_are_errors() {
    let mut b = Battery::new(&BatteryConfig::default()).unwrap();
    assert!(b.step(f64::NAN, 1e-3).is_err());
    assert!(b.step(1.0, 0.0).is_err());
    assert!(b.step(1.0, -1.0).is_err());
    assert_eq!(b.soc(), 0.95);
}
