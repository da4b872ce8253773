//! Unit tests of the propulsion model.

use super::*;
use approx::assert_relative_eq;

fn nominal() -> Propulsion {
    let r = RotorConfig {
        mismatch: 0.0,
        ..RotorConfig::default()
    };
    Propulsion::new(&r, &ElectricalConfig::default(), 0).unwrap()
}

#[test]
fn balanced_speeds_give_the_thrust_and_no_torque() {
    let p = Propulsion::new(&RotorConfig::default(), &ElectricalConfig::default(), 3).unwrap();
    let w = p.wrench(&p.balanced_speeds(27.468).unwrap());
    assert_relative_eq!(w.collective, 27.468, epsilon = 1e-12);
    assert!(w.torque.norm() < 1e-14);
}

#[test]
fn wrench_signs_match_vd_core_allocation() {
    // A rotor on the right (y > 0) pushing up (along −z) rolls left: τx < 0; front (x > 0): τy > 0
    let p = nominal();
    let mut w = [0.0; ROTORS];
    w[0] = 500.0; // front-right upper, spin +1
    let out = p.wrench(&w);
    let g = p.geometry()[0];
    assert!(g.x > 0.0 && g.y > 0.0);
    let t = 1.2e-5 * 500.0 * 500.0;
    assert_relative_eq!(out.collective, t, epsilon = 1e-12);
    assert_relative_eq!(out.torque.x, -g.y * t, epsilon = 1e-12);
    assert_relative_eq!(out.torque.y, g.x * t, epsilon = 1e-12);
    assert_relative_eq!(out.torque.z, 2.4e-7 * 500.0 * 500.0, epsilon = 1e-15);
    // and against the allocator's effectiveness matrix for an upper rotor (k_Q/k_T T = Q)
    let a = vd_core::allocation::Allocator::new(
        vd_core::allocation::AllocationParams::<f64>::default(),
    )
    .unwrap();
    let b = a.effectiveness();
    let thrusts = nalgebra::SVector::<f64, 8>::from_fn(|i, _| if i == 0 { t } else { 0.0 });
    let wr = b * thrusts;
    assert_relative_eq!(wr.x, out.collective, epsilon = 1e-12);
    assert_relative_eq!(wr.y, out.torque.x, epsilon = 1e-12);
    assert_relative_eq!(wr.z, out.torque.y, epsilon = 1e-12);
    assert_relative_eq!(wr.w, out.torque.z, epsilon = 1e-12);
}

#[test]
fn uniform_command_reaches_the_thrust() {
    let p = Propulsion::new(&RotorConfig::default(), &ElectricalConfig::default(), 9).unwrap();
    let u = p.uniform_command(27.468, 23.0).unwrap();
    let w = p.wrench(&p.steady_speeds(&[u; ROTORS], 23.0));
    assert_relative_eq!(w.collective, 27.468, epsilon = 1e-10);
    assert!(p.uniform_command(1e6, 23.0).is_err());
}

#[test]
fn commands_are_clamped_and_nan_safe() {
    let r = RotorConfig {
        mismatch: 0.0,
        winding_resistance: 0.0,
        ..RotorConfig::default()
    };
    let p = Propulsion::new(&r, &ElectricalConfig::default(), 0).unwrap();
    let s = p.steady_speeds(&[2.0, -1.0, f64::NAN, 0.5, 0.5, 0.5, 0.5, 0.5], 20.0);
    assert_relative_eq!(s[0], 43.6 * 20.0);
    assert_eq!(s[1], 0.0);
    assert_eq!(s[2], 0.0);
}
