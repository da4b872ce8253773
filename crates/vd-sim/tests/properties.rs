//! Property tests of the laws the simulator must keep under random input (issue 6):
//!
//! * the attitude quaternion stays unit-norm over long random flights (closed loop, random
//!   scenario, seed, sensor noise and controller) and under random open-loop rotor commands;
//! * the battery's state of charge is monotone under discharge, and until cut-off its cell voltage
//!   stays within `[cut-off, OCV(1)]`.

use proptest::prelude::*;
use vd_sim::config::{BatteryConfig, PlantConfig};
use vd_sim::flight::RunHooks;
use vd_sim::plant::battery::Battery;
use vd_sim::plant::{Plant, RigidBodyInput};
use vd_sim::scenario::{ScenarioKind, StartMode};
use vd_sim::{ControllerKind, SimConfig, simulate};

fn norm_error(q: &[f64; 4]) -> f64 {
    ((q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt() - 1.0).abs()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn quaternion_stays_unit_over_long_random_flights(
        kind in 0usize..4, controller in 0usize..10, seed in any::<u64>(),
        period in 4.0f64..20.0, radius in 0.5f64..3.0, noise in 0.0f64..0.02,
    ) {
        let mut c = SimConfig::paper();
        c.seed = seed;
        c.scenario.kind = [ScenarioKind::Paper, ScenarioKind::Hover, ScenarioKind::Step,
                           ScenarioKind::Figure8][kind];
        c.scenario.duration = 120.0;
        c.scenario.period = period;
        c.scenario.radius = radius;
        c.sensors.enabled = noise > 0.0;
        c.sensors.attitude_noise_std = noise;
        c.sensors.rate_noise_std = noise;
        c.battery.capacity_ah *= 10.0;
        // from rest, so that every flight has samples: with the on-reference start a controller
        // that diverges in the 30 s pre-flight (`vdo-literal` on a tight figure-8) ends the
        // flight at t = 0 with an empty record, about which the law says nothing
        c.scenario.start = StartMode::Rest;
        let f = simulate(&c, ControllerKind::ALL[controller], RunHooks::default()).unwrap();
        prop_assert!(!f.record.is_empty());
        let worst = f.record.attitude.iter().map(norm_error).fold(0.0, f64::max);
        prop_assert!(worst < 1e-12, "|‖q‖ − 1| = {} ({:?})", worst, f.end_reason);
    }

    #[test]
    fn quaternion_stays_unit_under_random_rotor_commands(
        commands in proptest::collection::vec(proptest::array::uniform8(0.0f64..1.0), 1..40),
        hold in 50usize..500, seed in any::<u64>(),
    ) {
        let mut plant = Plant::new(&PlantConfig::default(), 1000.0, seed).unwrap();
        plant.set_hover(nalgebra::Vector3::new(0.0, 0.0, -100.0)).unwrap();
        let mut worst = 0.0f64;
        'flight: for u in &commands {
            for _ in 0..hold {
                let step = plant.step(u, &RigidBodyInput::default(), 1e-3).unwrap();
                let n = plant.true_state().attitude.as_ref().coords.norm();
                worst = worst.max((n - 1.0).abs());
                if step.status.ends_flight() || !plant.true_state().is_finite() {
                    break 'flight;
                }
            }
        }
        prop_assert!(worst < 1e-12, "|‖q‖ − 1| = {}", worst);
    }

    #[test]
    fn battery_soc_monotone_and_cell_voltage_within_cutoff_and_full_ocv(
        profile in proptest::collection::vec(0.0f64..150.0, 1..400),
        dt in 1e-3f64..1.0, soc0 in 0.05f64..1.0, temperature in -10.0f64..50.0,
    ) {
        let cfg = BatteryConfig { soc0, ..BatteryConfig::default() };
        let mut b = Battery::new(&cfg).unwrap();
        b.set_temperature(temperature).unwrap();
        let full = b.ocv_table().max_voltage();
        let cutoff = cfg.cutoff_cell_voltage;
        let mut soc = b.soc();
        for i in profile {
            if b.step(i, dt).is_err() {
                // the step would take the SoC below 0: refused with the state kept
                prop_assert!(b.soc() == soc);
                break;
            }
            prop_assert!(b.soc() <= soc, "SoC rose from {} to {}", soc, b.soc());
            soc = b.soc();
            if b.is_cut_off() {
                // the flight ends here (battery-cutoff); nothing is promised past it
                break;
            }
            let v = b.cell_voltage();
            prop_assert!(v >= cutoff && v <= full + 1e-12, "cell voltage {} outside [{}, {}]", v, cutoff, full);
            prop_assert!(b.ocv() <= full + 1e-12);
        }
    }
}
