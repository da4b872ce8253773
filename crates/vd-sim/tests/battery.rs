//! Battery ECM against closed forms: RC step response, coulomb counting, thermal response, load
//! loop.

use approx::assert_relative_eq;
use proptest::prelude::*;
use vd_sim::config::{BatteryConfig, RcBranch};
use vd_sim::plant::battery::Battery;

#[test]
fn rc_branch_follows_the_closed_form_step_response() {
    // v(t) = I R (1 − e^{−t/RC}) under constant current from rest; exact update ⇒ any dt
    let cfg = BatteryConfig::default();
    let (r, c) = (cfg.rc_branches[0].r, cfg.rc_branches[0].c);
    let mut b = Battery::new(&cfg).unwrap();
    let current = 40.0;
    let dt = 0.5;
    for k in 1..=200 {
        b.step(current, dt).unwrap();
        let t = k as f64 * dt;
        let expected = current * r * (1.0 - (-t / (r * c)).exp());
        assert_relative_eq!(
            b.rc_voltages()[0],
            expected,
            epsilon = 1e-13,
            max_relative = 1e-12
        );
    }
}

#[test]
fn two_rc_branches_superpose() {
    let cfg = BatteryConfig {
        rc_branches: vec![
            RcBranch {
                r: 0.004,
                c: 1500.0,
            },
            RcBranch {
                r: 0.002,
                c: 40000.0,
            },
        ],
        ..BatteryConfig::default()
    };
    let mut b = Battery::new(&cfg).unwrap();
    b.discharge(&[25.0; 300], 0.1).unwrap();
    let t = 30.0;
    for (k, br) in cfg.rc_branches.iter().enumerate() {
        let expected = 25.0 * br.r * (1.0 - (-t / (br.r * br.c)).exp());
        assert_relative_eq!(b.rc_voltages()[k], expected, max_relative = 1e-10);
    }
    // terminal voltage formula: V = N (OCV − I R0 − Σ v) − I R_wire
    let n = 6.0;
    let v = n * (b.ocv() - 25.0 * b.r0() - b.rc_voltages().iter().sum::<f64>())
        - 25.0 * cfg.wire_resistance;
    assert_relative_eq!(b.terminal_voltage(), v, epsilon = 1e-12);
}

#[test]
fn soc_follows_coulomb_counting() {
    let cfg = BatteryConfig::default();
    let mut b = Battery::new(&cfg).unwrap();
    let profile: Vec<f64> = (0..5000)
        .map(|k| 10.0 + 30.0 * ((k as f64) * 0.01).sin().abs())
        .collect();
    let dt = 0.01;
    let samples = b.discharge(&profile, dt).unwrap().samples;
    let charge: f64 = profile.iter().map(|i| i * dt).sum(); // A s
    assert_relative_eq!(b.soc(), 0.95 - charge / (3600.0 * 3.3), epsilon = 1e-12);
    assert_eq!(samples.len(), profile.len());
    assert_relative_eq!(samples.last().unwrap().time, 50.0, epsilon = 1e-9);
}

#[test]
fn temperature_follows_the_closed_form_first_order_response() {
    // constant current with the RC branch already at steady state (v = I R_1) and no temperature
    // dependence of R0: heat = I² N (R0 + R_1) is constant, so T(t) = T∞ + (T0 − T∞) e^{−hA t / C}
    let cfg = BatteryConfig {
        r0_temperature_coefficient: 0.0,
        capacity_ah: 1e6, // keep SoC above the R0 knee
        ..BatteryConfig::default()
    };
    let mut b = Battery::new(&cfg).unwrap();
    let i = 30.0;
    // bring the RC branch to steady state (160 time constants of R_1 C_1 = 12.5 s)
    for _ in 0..2000 {
        b.step(i, 1.0).unwrap();
    }
    b.set_temperature(25.0).unwrap();
    let n = 6.0;
    let r1 = cfg.rc_branches[0].r;
    let heat = i * i * n * (cfg.r0_per_cell + r1);
    let t_inf = cfg.ambient_temperature_c + heat / cfg.heat_transfer;
    let dt = 0.5;
    for k in 1..=2000 {
        b.step(i, dt).unwrap();
        let t = k as f64 * dt;
        let expected =
            t_inf + (25.0 - t_inf) * (-cfg.heat_transfer * t / cfg.thermal_capacity).exp();
        assert_relative_eq!(b.temperature(), expected, epsilon = 1e-8);
    }
    assert!(b.temperature() > 25.0);
}

#[test]
fn cut_off_and_power_limit_are_reported_not_nan() {
    let mut b = Battery::new(&BatteryConfig {
        soc0: 0.04,
        ..BatteryConfig::default()
    })
    .unwrap();
    assert!(!b.is_cut_off());
    // OCV(0.04) ≈ 3.09 V: 60 A × 8 mΩ × 1.6 ≈ 0.77 V of sag puts a cell below 3 V
    assert!(b.is_cut_off_at(60.0));
    b.step(60.0, 0.01).unwrap();
    assert!(b.is_cut_off());
    let limit = b.solve_load(1e6).unwrap_err();
    assert!(limit.max_power.is_finite() && limit.max_power < 1e6);
    assert_relative_eq!(limit.voltage_at_max_power, b.emf() / 2.0, epsilon = 1e-12);
    // discharge_power stops at the cut-off
    let mut b = Battery::new(&BatteryConfig {
        soc0: 0.1,
        ..BatteryConfig::default()
    })
    .unwrap();
    let out = b.discharge_power(&vec![1500.0; 100_000], 0.01).unwrap();
    // it says why it stopped early: the pack sagging to its power limit or a cell to its cut-off
    use vd_sim::plant::battery::DischargeEnd;
    assert!(
        matches!(out.end, DischargeEnd::CutOff | DischargeEnd::PowerLimit),
        "{:?}",
        out.end
    );
    let out = out.samples;
    assert!(out.len() < 100_000);
    assert!(
        out.iter()
            .all(|s| s.bus_voltage.is_finite() && s.cell_voltage >= 3.0)
    );
}

#[test]
fn load_loop_closed_form_matches_a_fixed_point_iteration() {
    let mut b = Battery::new(&BatteryConfig::default()).unwrap();
    b.discharge(&[20.0; 100], 0.1).unwrap();
    let p = 800.0;
    let load = b.solve_load(p).unwrap();
    // independent: iterate I = P / V(I), contraction for this low load
    let mut i = 0.0;
    for _ in 0..200 {
        i = p / b.bus_voltage_at(i);
    }
    assert_relative_eq!(load.current, i, epsilon = 1e-10);
}

fn currents() -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(0.0f64..120.0, 1..300)
}

proptest! {
    #[test]
    fn soc_is_monotone_under_non_negative_current(profile in currents(), dt in 1e-3f64..1.0) {
        let mut b = Battery::new(&BatteryConfig::default()).unwrap();
        let mut last = b.soc();
        for i in profile {
            if b.step(i, dt).is_err() {
                // the step would leave the model's domain (SoC below 0): refused, state kept
                prop_assert!(b.soc() == last && last - i * dt / (3600.0 * 3.3) < 0.0);
                break;
            }
            prop_assert!(b.soc() <= last);
            last = b.soc();
        }
    }

    #[test]
    fn bus_voltage_stays_within_zero_and_full_ocv(profile in currents(), dt in 1e-3f64..1.0, power in 0.0f64..5000.0) {
        let cfg = BatteryConfig::default();
        let mut b = Battery::new(&cfg).unwrap();
        let v_max = 6.0 * 4.173;
        for i in profile {
            if b.step(i, dt).is_err() {
                break; // the SoC would leave [0, 1]: the model's domain ends there
            }
            let v = b.terminal_voltage();
            prop_assert!(v <= v_max + 1e-12);
            prop_assert!(b.emf() <= v_max + 1e-12 && b.emf() > 0.0);
            match b.solve_load(power) {
                Ok(load) => {
                    prop_assert!(load.bus_voltage >= 0.0 && load.bus_voltage <= v_max + 1e-12);
                    prop_assert!((load.current * load.bus_voltage - power).abs() <= 1e-9 * power.max(1.0));
                }
                Err(limit) => prop_assert!(limit.max_power < power),
            }
            prop_assert!(b.temperature().is_finite());
        }
    }
}
