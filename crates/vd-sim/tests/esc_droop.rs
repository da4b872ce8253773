//! The ESC and motor electrical model (docs/DESIGN.md §5.2, issue 13 §3): the steady rotor speed
//! droops with the motor current through the winding resistance, `ω = K_v (u V − I_m R_m)`, the
//! bus pays shaft plus copper power, and `R_m = 0` is exactly the ideal ESC of before.

use crate::common;

use approx::assert_relative_eq;
use vd_sim::config::{ElectricalConfig, PlantConfig, RotorConfig};
use vd_sim::plant::propulsion::{Propulsion, ROTORS};
use vd_sim::plant::{Plant, RigidBodyInput};

use common::stiff_battery;

fn rotors(winding_resistance: f64) -> RotorConfig {
    RotorConfig {
        mismatch: 0.0,
        winding_resistance,
        ..RotorConfig::default()
    }
}

/// The steady speed as the textbook root of `a ω² + ω − x = 0` (not the form the plant uses).
fn quadratic_root(a: f64, x: f64) -> f64 {
    if a == 0.0 {
        x
    } else {
        (-1.0 + (1.0 + 4.0 * a * x).sqrt()) / (2.0 * a)
    }
}

#[test]
fn without_winding_resistance_the_steady_speed_is_bit_identical_to_the_ideal_esc() {
    let p = Propulsion::new(&rotors(0.0), &ElectricalConfig::default(), 0).unwrap();
    let p_mismatch = Propulsion::new(
        &RotorConfig {
            winding_resistance: 0.0,
            ..RotorConfig::default()
        },
        &ElectricalConfig::default(),
        17,
    )
    .unwrap();
    for prop in [&p, &p_mismatch] {
        let kv = *prop.speed_constants();
        for (n, v) in [25.2, 23.7, 19.99, 0.0, 3.1e-3].into_iter().enumerate() {
            let u: [f64; ROTORS] = core::array::from_fn(|i| 0.05 + 0.11 * ((i + n) % 9) as f64);
            let s = prop.steady_speeds(&u, v);
            for i in 0..ROTORS {
                // the formula before issue 13, operation for operation
                assert_eq!(
                    s[i].to_bits(),
                    (kv[i] * u[i] * v).to_bits(),
                    "rotor {i}, V = {v}"
                );
            }
        }
        assert_eq!(prop.copper_power(&[600.0; ROTORS]), 0.0);
    }
}

#[test]
fn the_steady_speed_matches_the_hand_computed_quadratic_root() {
    // Upper rotor, K_v = 43.6 rad/s/V, u = 0.5, V = 24 V, R_m = 0.1 Ω, k_Q = 2.4e-7 N m s²:
    // a = K_v² R_m k_Q = 4.562304e-5 s/rad, x = K_v u V = 523.2 rad/s,
    // ω = (−1 + √(1 + 4 a x)) / (2a) = 511.27408313970 rad/s (by hand / calculator), and the
    // lower rotor (c_Q = 1.058): a = 4.826917632e-5, ω = 510.61489490862 rad/s.
    let p = Propulsion::new(&rotors(0.1), &ElectricalConfig::default(), 0).unwrap();
    assert_eq!(p.rotor_config().lower_torque_factor, 1.058);
    let s = p.steady_speeds(&[0.5; ROTORS], 24.0);
    for i in 0..4 {
        assert_relative_eq!(s[i], 511.274_083_139_70, max_relative = 1e-12);
        assert_relative_eq!(s[i + 4], 510.614_894_908_62, max_relative = 1e-12);
    }
    // the droop ratio ω(R)/ω(0) = 2 / (1 + √(1 + 4 a x)) (closed form), below 1
    let ideal = Propulsion::new(&rotors(0.0), &ElectricalConfig::default(), 0)
        .unwrap()
        .steady_speeds(&[0.5; ROTORS], 24.0);
    for i in 0..ROTORS {
        let a = 43.6 * 43.6 * 0.1 * p.torque_coefficients()[i];
        let ratio = 2.0 / (1.0 + (1.0 + 4.0 * a * 523.2).sqrt());
        assert!(s[i] < ideal[i] && ratio < 1.0);
        assert_relative_eq!(s[i] / ideal[i], ratio, max_relative = 1e-13);
    }
    // and the speed satisfies the back-EMF balance it was derived from: ω = K_v (u V − I_m R_m)
    let i_m = p.motor_currents(&s);
    for i in 0..ROTORS {
        assert_relative_eq!(
            s[i],
            43.6 * (0.5 * 24.0 - i_m[i] * 0.1),
            max_relative = 1e-12
        );
    }
}

#[test]
fn the_settled_speed_falls_with_load_as_the_quadratic_says() {
    // the flying plant, at fixed commands on a stiff pack: after 50 motor time constants every
    // rotor sits at the root of a ω² + ω − K_v u V = 0 for the step's bus voltage, and a heavier
    // propeller (more drag torque, more current) turns slower at the same command
    let mut settled = Vec::new();
    for k_q in [2.4e-7, 3.6e-7] {
        let cfg = PlantConfig {
            rotors: RotorConfig {
                torque_coefficient: k_q,
                ..rotors(0.1)
            },
            battery: stiff_battery(),
            ..PlantConfig::default()
        };
        let mut plant = Plant::new(&cfg, 1000.0, 0).unwrap();
        plant.set_rotor_speeds([400.0; ROTORS]).unwrap();
        let u = [0.45; ROTORS];
        let mut s = plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
        for _ in 0..1500 {
            s = plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
        }
        // the plant's propulsion model, built independently from the same config and seed
        let model = Propulsion::new(&cfg.rotors, &cfg.electrical, 0).unwrap();
        let c = model.torque_coefficients();
        for (w, ci) in s.rotor_speeds.iter().zip(c.iter()) {
            let a = 43.6 * 43.6 * 0.1 * ci;
            let x = 43.6 * 0.45 * s.bus_voltage;
            assert_relative_eq!(*w, quadratic_root(a, x), max_relative = 1e-9);
            assert!(*w < x);
        }
        // the lower rotors carry more torque (c_Q > 1): more current, more droop
        assert!(s.rotor_speeds[4] < s.rotor_speeds[0]);
        assert!(s.motor_currents[4] > s.motor_currents[0]);
        settled.push((s.bus_voltage, s.rotor_speeds[0]));
    }
    let ((v1, w1), (v2, w2)) = (settled[0], settled[1]);
    assert_relative_eq!(v1, v2, max_relative = 1e-6);
    assert!(w2 < w1, "{w2} !< {w1}");
}

#[test]
fn the_bus_pays_shaft_plus_copper_power_over_the_efficiency() {
    // P_bus = Σ (Q_i ω_i + I_m,i² R_m) / η + P_aux, replayed from the reported speeds and
    // currents of the previous step (the battery loop of a step uses the speeds it starts from)
    let cfg = PlantConfig::default();
    let (r_m, eta, aux) = (
        cfg.rotors.winding_resistance,
        cfg.electrical.efficiency,
        cfg.electrical.aux_power,
    );
    assert!(r_m > 0.0);
    let mut plant = Plant::new(&cfg, 1000.0, 5).unwrap();
    let u0 = plant.set_hover(nalgebra::Vector3::zeros()).unwrap();
    let kv = *plant.speed_constants();
    let kq = *Propulsion::new(&cfg.rotors, &cfg.electrical, 5)
        .unwrap()
        .torque_coefficients();
    let mut prev = plant.step(&u0, &RigidBodyInput::default(), 1e-3).unwrap();
    for n in 0..200 {
        let u: [f64; ROTORS] =
            core::array::from_fn(|i| u0[i] * (1.0 + 0.1 * (0.05 * n as f64 + i as f64).sin()));
        let s = plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
        let (mut shaft, mut copper) = (0.0, 0.0);
        for i in 0..ROTORS {
            let w = prev.rotor_speeds[i];
            let q = kq[i] * w * w;
            let current = kv[i] * q;
            assert_relative_eq!(prev.motor_currents[i], current, max_relative = 1e-12);
            shaft += q * w;
            copper += current * current * r_m;
        }
        assert_relative_eq!(prev.shaft_power, shaft, max_relative = 1e-12);
        assert_relative_eq!(prev.copper_power, copper, max_relative = 1e-12);
        assert!(copper > 0.0);
        assert_relative_eq!(
            s.demanded_power,
            (shaft + copper) / eta + aux,
            max_relative = 1e-12
        );
        assert!(s.status.is_nominal());
        assert_relative_eq!(s.power, s.demanded_power, max_relative = 1e-9);
        prev = s;
    }
}

#[test]
fn hover_commands_hold_the_weight_with_droop() {
    // the exact hover commands invert the drooping ESC: u = ω (1 + a ω) / (K_v V)
    let cfg = PlantConfig {
        battery: stiff_battery(),
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(&cfg, 1000.0, 11).unwrap();
    let p0 = nalgebra::Vector3::new(0.0, 0.0, -2.0);
    let u = plant.set_hover(p0).unwrap();
    let ideal = {
        let mut c = cfg.clone();
        c.rotors.winding_resistance = 0.0;
        let mut p = Plant::new(&c, 1000.0, 11).unwrap();
        p.set_hover(p0).unwrap()
    };
    for i in 0..ROTORS {
        // droop needs more command for the same speed
        assert!(u[i] > ideal[i], "rotor {i}: {} !> {}", u[i], ideal[i]);
    }
    for _ in 0..5000 {
        plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
    }
    assert!((plant.true_state().position - p0).norm() < 1e-6);
    // the uniform hover command reaches the weight too
    let plant = Plant::new(&cfg, 1000.0, 11).unwrap();
    let uu = plant.hover_command_uniform().unwrap();
    let model = Propulsion::new(&cfg.rotors, &cfg.electrical, 11).unwrap();
    let speeds = model.steady_speeds(&[uu; ROTORS], plant.hover_load().unwrap().bus_voltage);
    let w = model.wrench(&speeds);
    assert_relative_eq!(w.collective, cfg.vehicle.weight(), max_relative = 1e-9);
}
