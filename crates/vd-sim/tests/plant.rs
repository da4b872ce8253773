//! The assembled plant: hover equilibrium, thrust ∝ V², coaxial loss, agreement with the vd-core
//! allocator, determinism by seed, end-of-flight reporting without NaN.

use crate::common;

use approx::assert_relative_eq;
use nalgebra::Vector3;
use proptest::prelude::*;
use vd_core::allocation::{AllocationParams, Allocator};
use vd_sim::config::{BatteryConfig, PlantConfig, RotorConfig};
use vd_sim::plant::propulsion::Propulsion;
use vd_sim::plant::{Plant, PowerStatus, RigidBodyInput};

use common::stiff_battery;

#[test]
fn exact_hover_commands_hold_position_with_a_stiff_battery() {
    let cfg = PlantConfig {
        battery: stiff_battery(),
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(&cfg, 1000.0, 11).unwrap();
    let p0 = Vector3::new(0.5, -1.0, -2.0);
    let u = plant.set_hover(p0).unwrap();
    // the motor mismatch is on, so the commands differ per rotor
    assert!(u.iter().any(|x| (x - u[0]).abs() > 1e-6));
    for _ in 0..10_000 {
        let s = plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
        assert!(s.status.is_nominal());
    }
    let err = (plant.true_state().position - p0).norm();
    assert!(err < 1e-6, "hover drift {err:e} m");
    assert!(plant.true_state().attitude.angle() < 1e-9);
    assert_relative_eq!(plant.time(), 10.0, epsilon = 1e-9);
}

#[test]
fn with_a_sagging_battery_fixed_hover_commands_sink() {
    // the paper's premise: the same commands give less thrust as the voltage drops
    let mut plant = Plant::new(&PlantConfig::default(), 1000.0, 11).unwrap();
    let p0 = Vector3::new(0.0, 0.0, -2.0);
    let u = plant.set_hover(p0).unwrap();
    let v0 = plant.hover_load().unwrap().bus_voltage;
    let mut last = None;
    for _ in 0..5000 {
        last = Some(plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap());
    }
    let s = last.unwrap();
    assert!(s.bus_voltage < v0);
    assert!(s.collective_thrust < 2.8 * 9.81);
    assert!(
        plant.true_state().position.z > p0.z + 1e-3,
        "z = {}",
        plant.true_state().position.z
    ); // NED: down
    assert!(plant.battery().temperature() > 25.0);
}

#[test]
fn steady_thrust_scales_with_the_square_of_the_bus_voltage() {
    // the ideal ESC (no winding resistance): ω_ss = K_v u V exactly (tests/esc_droop.rs has the
    // droop)
    let mut volts_thrust = Vec::new();
    for soc0 in [0.95, 0.4] {
        let cfg = PlantConfig {
            battery: BatteryConfig {
                soc0,
                ..stiff_battery()
            },
            rotors: RotorConfig {
                winding_resistance: 0.0,
                ..RotorConfig::default()
            },
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(&cfg, 1000.0, 3).unwrap();
        let u = [0.55; 8];
        let mut s = plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
        for _ in 0..1500 {
            s = plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap(); // 50 motor time constants
        }
        volts_thrust.push((s.bus_voltage, s.collective_thrust));
    }
    let (v1, t1) = volts_thrust[0];
    let (v2, t2) = volts_thrust[1];
    assert!(v1 - v2 > 1.0);
    assert_relative_eq!(t2 / t1, (v2 / v1).powi(2), max_relative = 1e-9);
}

#[test]
fn lower_rotor_makes_kappa_of_the_upper_thrust_at_equal_speed() {
    // without winding resistance equal commands give equal speeds (with it the lower rotor's
    // larger torque makes it droop more)
    let rotors = RotorConfig {
        mismatch: 0.0,
        winding_resistance: 0.0,
        ..RotorConfig::default()
    };
    let cfg = PlantConfig {
        rotors: rotors.clone(),
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(&cfg, 1000.0, 0).unwrap();
    let mut s = plant
        .step(&[0.5; 8], &RigidBodyInput::default(), 1e-3)
        .unwrap();
    for _ in 0..200 {
        s = plant
            .step(&[0.5; 8], &RigidBodyInput::default(), 1e-3)
            .unwrap();
    }
    let p = Propulsion::new(&cfg.rotors, &cfg.electrical, 0).unwrap();
    for arm in 0..4 {
        assert!(!p.geometry()[arm].lower && p.geometry()[arm + 4].lower);
        assert_relative_eq!(
            s.rotor_speeds[arm],
            s.rotor_speeds[arm + 4],
            max_relative = 1e-12
        );
        assert_relative_eq!(
            s.rotor_thrusts[arm + 4] / s.rotor_thrusts[arm],
            0.75,
            max_relative = 1e-12
        );
        let q = p.drag_torques(&s.rotor_speeds);
        assert_relative_eq!(
            q[arm + 4] / q[arm],
            rotors.lower_torque_factor,
            max_relative = 1e-12
        );
    }
}

#[test]
fn without_coaxial_loss_or_mismatch_the_plant_produces_what_vd_core_allocates() {
    let rotors = RotorConfig {
        mismatch: 0.0,
        coaxial_factor: 1.0,
        lower_torque_factor: 1.0,
        winding_resistance: 0.0,
        ..RotorConfig::default()
    };
    let p = Propulsion::new(&rotors, &Default::default(), 0).unwrap();
    let a = Allocator::new(AllocationParams::<f64>::default()).unwrap();
    let out = a.allocate(30.0, &Vector3::new(0.4, -0.3, 0.05)).unwrap();
    let speeds: [f64; 8] = core::array::from_fn(|i| out.rotor_speeds[i]);
    let w = p.wrench(&speeds);
    assert_relative_eq!(w.collective, out.collective, max_relative = 1e-12);
    assert_relative_eq!(w.torque, out.torque, epsilon = 1e-12);
    // and the commands reproduce those speeds at the reference voltage
    let u: [f64; 8] = core::array::from_fn(|i| out.commands[i]);
    let ss = p.steady_speeds(&u, 25.2);
    for i in 0..8 {
        assert_relative_eq!(ss[i], speeds[i], max_relative = 1e-12);
    }
}

fn run(seed: u64) -> (Vec<f64>, Vec<[f64; 3]>) {
    let mut plant = Plant::new(&PlantConfig::default(), 1000.0, seed).unwrap();
    let u = [0.6; 8];
    let mut traj = Vec::new();
    for _ in 0..500 {
        plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
        let s = plant.true_state();
        traj.push([s.position.x, s.attitude.i, s.body_rate.z]);
    }
    (plant.speed_constants().to_vec(), traj)
}

#[test]
fn same_seed_same_mismatch_and_trajectory_different_seed_differs() {
    let (k1, t1) = run(42);
    let (k2, t2) = run(42);
    let (k3, t3) = run(43);
    assert_eq!(k1, k2);
    assert_eq!(t1, t2);
    assert_ne!(k1, k3);
    assert_ne!(t1, t3);
    for k in &k1 {
        assert!((k / 43.6 - 1.0).abs() <= 0.02);
    }
}

#[test]
fn low_battery_cuts_off_with_a_reason_and_no_nan() {
    let cfg = PlantConfig {
        battery: BatteryConfig {
            soc0: 0.06,
            ..BatteryConfig::default()
        },
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(&cfg, 1000.0, 2).unwrap();
    plant.set_hover(Vector3::zeros()).unwrap();
    let mut cut = None;
    for _ in 0..100_000 {
        let s = plant
            .step(&[1.0; 8], &RigidBodyInput::default(), 1e-3)
            .unwrap();
        assert!(
            s.bus_voltage.is_finite() && s.current.is_finite() && plant.true_state().is_finite()
        );
        if !s.status.is_nominal() {
            cut = Some(s);
            break;
        }
    }
    let s = cut.expect("the pack must reach its cut-off");
    match s.status {
        PowerStatus::CutOff { cell_voltage } => assert!(cell_voltage < 3.0),
        other => panic!("unexpected status {other:?}"),
    }
}

#[test]
fn a_pack_that_cannot_deliver_reports_it_and_runs_at_maximum_power() {
    let cfg = PlantConfig {
        battery: BatteryConfig {
            wire_resistance: 2.0,
            ..BatteryConfig::default()
        },
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(&cfg, 1000.0, 2).unwrap();
    plant.set_rotor_speeds([1000.0; 8]).unwrap();
    let s = plant
        .step(&[1.0; 8], &RigidBodyInput::default(), 1e-3)
        .unwrap();
    match s.status {
        PowerStatus::CannotDeliver(limit) => {
            assert!(limit.demanded_power > limit.max_power);
            assert_relative_eq!(s.power, limit.max_power, max_relative = 1e-9);
        }
        other => panic!("unexpected status {other:?}"),
    }
    assert!(plant.true_state().is_finite() && plant.rotor_speeds().iter().all(|w| w.is_finite()));
}

#[test]
fn direct_rotor_speeds_bypass_battery_and_motor_lag() {
    let mut plant = Plant::new(&PlantConfig::default(), 1000.0, 4).unwrap();
    let speeds = plant.hover_speeds().unwrap();
    let soc = plant.battery().soc();
    for _ in 0..1000 {
        let s = plant.step_rotor_speeds(&speeds, 1e-3).unwrap();
        assert_eq!(s.rotor_speeds, speeds);
        assert_relative_eq!(s.collective_thrust, 2.8 * 9.81, max_relative = 1e-12);
    }
    assert_eq!(plant.battery().soc(), soc);
    assert!(plant.true_state().position.norm() < 1e-9);
    assert!(plant.step_rotor_speeds(&[-1.0; 8], 1e-3).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]
    #[test]
    fn random_commands_never_produce_nan(
        commands in proptest::collection::vec(proptest::array::uniform8(-0.5f64..1.5), 1..100),
        seed in 0u64..1000,
    ) {
        let mut plant = Plant::new(&PlantConfig::default(), 1000.0, seed).unwrap();
        plant.set_hover(Vector3::new(0.0, 0.0, -2.0)).unwrap();
        for u in commands {
            let s = plant.step(&u, &RigidBodyInput::default(), 2e-3).unwrap();
            prop_assert!(s.bus_voltage.is_finite() && s.current.is_finite() && s.power.is_finite());
            prop_assert!(s.torque.iter().all(|x| x.is_finite()));
            prop_assert!(plant.true_state().is_finite());
            prop_assert!((plant.true_state().attitude.quaternion().norm() - 1.0).abs() < 1e-12);
            prop_assert!(s.commands.iter().all(|c| (0.0..=1.0).contains(c)));
        }
    }
}
