//! Unit tests of the plant's physics.

use super::*;
use approx::assert_relative_eq;

#[test]
fn bad_input_leaves_the_plant_unchanged() {
    let mut p = Dynamics::new(&PlantConfig::default(), 1).unwrap();
    let u = p.set_hover(Vector3::new(0.0, 0.0, -2.0)).unwrap();
    let before = (*p.state(), *p.rotor_speeds(), p.battery().soc());
    let mut bad = u;
    bad[3] = f64::NAN;
    assert!(p.step(&bad, &RigidBodyInput::default(), 1e-3).is_err());
    assert!(p.step(&u, &RigidBodyInput::default(), 0.0).is_err());
    assert!(
        p.step(&u, &RigidBodyInput::default(), f64::INFINITY)
            .is_err()
    );
    assert_eq!(before, (*p.state(), *p.rotor_speeds(), p.battery().soc()));
}

#[test]
fn hover_commands_are_an_equilibrium_of_the_rotors() {
    let mut p = Dynamics::new(&PlantConfig::default(), 5).unwrap();
    let u = p.set_hover(Vector3::zeros()).unwrap();
    let s = p.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
    assert_relative_eq!(s.collective_thrust, 2.8 * 9.81, epsilon = 1e-9);
    assert!(s.torque.norm() < 1e-12);
    assert!(s.status.is_nominal());
    assert_relative_eq!(s.power, s.demanded_power, epsilon = 1e-9);
}

/// Commands that move every rotor and the body: a different sinusoid per rotor, held for
/// 2 ms (a 500 Hz controller).
fn wobbling_commands(u0: &PerRotor, step: usize) -> PerRotor {
    let t = (step / 2) as f64 * 2e-3;
    core::array::from_fn(|i| u0[i] * (1.0 + 0.15 * (7.0 * t + i as f64).sin()))
}

#[test]
fn rotor_speeds_follow_the_lag_equation() {
    // independent reference: ω̇ = (ω_ss − ω)/τ integrated by RK4 in 200 sub-steps
    let mut p = Dynamics::new(&PlantConfig::default(), 3).unwrap();
    let u0 = p.set_hover(Vector3::zeros()).unwrap();
    let tau = p.config().rotors.time_constant;
    let kv = *p.speed_constants();
    let (r_m, kq) = (
        p.config().rotors.winding_resistance,
        *p.propulsion.torque_coefficients(),
    );
    assert!(r_m > 0.0);
    for n in 0..40 {
        let w0 = *p.rotor_speeds();
        // alternate step lengths: the cached factors must follow dt
        let dt = if n % 3 == 0 { 2.5e-4 } else { 1e-3 };
        let s = p
            .step(&wobbling_commands(&u0, n), &RigidBodyInput::default(), dt)
            .unwrap();
        for i in 0..ROTORS {
            // the ESC's steady speed: the root of a ω² + ω − K_v u V = 0, a = K_v² R_m c k_Q
            let a = kv[i] * kv[i] * r_m * kq[i];
            let x = kv[i] * s.commands[i] * s.bus_voltage;
            let ss = (-1.0 + (1.0 + 4.0 * a * x).sqrt()) / (2.0 * a);
            let f = |w: f64| (ss - w) / tau;
            let (mut w, h) = (w0[i], dt / 200.0);
            for _ in 0..200 {
                let k1 = f(w);
                let k2 = f(w + 0.5 * h * k1);
                let k3 = f(w + 0.5 * h * k2);
                let k4 = f(w + h * k3);
                w += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            }
            assert_relative_eq!(s.rotor_speeds[i], w, max_relative = 1e-12);
        }
    }
}

#[test]
fn exact_lag_is_at_least_as_accurate_as_the_coupled_rk4_it_replaced() {
    // Both against a 50 times finer RK4 of the coupled body + rotor equations (the previous
    // scheme, replayed here on the public model), with each step's V_bus and commands taken
    // from the plant.
    use crate::plant::rigid_body::rk4_step;
    use nalgebra::SVector;
    type X = SVector<f64, 21>;
    let mut p = Dynamics::new(&PlantConfig::default(), 7).unwrap();
    let u0 = p.set_hover(Vector3::new(0.0, 0.0, -2.0)).unwrap();
    let (body, prop) = (p.body, p.propulsion.clone());
    let pack = |p: &Dynamics| {
        let mut x = X::zeros();
        x.fixed_rows_mut::<13>(0).copy_from(&p.state().to_vector());
        x.fixed_rows_mut::<8>(13).copy_from_slice(p.rotor_speeds());
        x
    };
    let f = |x: &X, steady: &PerRotor| {
        let speeds: PerRotor = core::array::from_fn(|i| x[13 + i]);
        let w = prop.wrench(&speeds);
        let input = RigidBodyInput {
            force_body: w.force_body(),
            torque_body: w.torque,
            ..Default::default()
        };
        let db = body.derivative(&x.fixed_rows::<13>(0).into_owned(), &input);
        let ds = prop.speed_derivatives(&speeds, steady);
        let mut d = X::zeros();
        d.fixed_rows_mut::<13>(0).copy_from(&db);
        d.fixed_rows_mut::<8>(13).copy_from_slice(&ds);
        d
    };
    let normalise = |x: &mut X| {
        let q = x.fixed_rows::<4>(6).normalize();
        x.fixed_rows_mut::<4>(6).copy_from(&q);
    };
    let dt = 1e-3;
    let (mut fine, mut coupled) = (pack(&p), pack(&p));
    for n in 0..1000 {
        let s = p
            .step(&wobbling_commands(&u0, n), &RigidBodyInput::default(), dt)
            .unwrap();
        let steady = prop.steady_speeds(&s.commands, s.bus_voltage);
        for _ in 0..50 {
            fine = rk4_step(&fine, dt / 50.0, |x| f(x, &steady));
            normalise(&mut fine);
        }
        coupled = rk4_step(&coupled, dt, |x| f(x, &steady));
        normalise(&mut coupled);
    }
    let exact = pack(&p);
    // the flight moved: the comparison is not between resting states
    assert!(exact.fixed_rows::<3>(10).norm() > 0.05, "{exact}");
    for (name, rows) in [
        ("position", 0..3),
        ("velocity", 3..6),
        ("attitude", 6..10),
        ("body rate", 10..13),
        ("rotor speeds", 13..21),
    ] {
        let err = |x: &X| {
            rows.clone()
                .map(|i| (x[i] - fine[i]).abs())
                .fold(0.0, f64::max)
        };
        let scale = rows.clone().map(|i| fine[i].abs()).fold(0.0, f64::max);
        let (e_new, e_old) = (err(&exact), err(&coupled));
        assert!(
            e_new <= e_old.max(1e-12 * scale),
            "{name}: exact lag {e_new:e}, coupled RK4 {e_old:e}"
        );
        assert!(e_new <= 1e-6 * scale.max(1.0), "{name}: {e_new:e}");
    }
}

#[test]
fn uniform_hover_command_gives_the_weight() {
    let mut p = Dynamics::new(&PlantConfig::default(), 5).unwrap();
    let u = p.hover_command_uniform().unwrap();
    // independent check: iterate speeds = K_v,i u V(speeds) to its fixed point
    let mut v = 25.0;
    let mut speeds = [0.0; ROTORS];
    for _ in 0..100 {
        speeds = p.propulsion.steady_speeds(&[u; ROTORS], v);
        v = p
            .battery()
            .solve_load(p.propulsion.electrical_power(&speeds))
            .unwrap()
            .bus_voltage;
    }
    p.set_rotor_speeds(speeds).unwrap();
    let s = p
        .step(&[u; ROTORS], &RigidBodyInput::default(), 1e-3)
        .unwrap();
    assert_relative_eq!(s.collective_thrust, 2.8 * 9.81, epsilon = 1e-9);
}
