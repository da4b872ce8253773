//! Rigid-body integration against independent truths: free fall, torque-free rotation invariants,
//! RK4 order of convergence, quaternion norm.

use approx::assert_relative_eq;
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;
use vd_sim::config::{PlantConfig, VehicleConfig};
use vd_sim::plant::Plant;
use vd_sim::plant::rigid_body::{RigidBody, RigidBodyInput, RigidBodyState};

fn asymmetric_vehicle() -> VehicleConfig {
    VehicleConfig {
        mass: 2.8,
        inertia: [
            [0.045, 0.002, -0.001],
            [0.002, 0.06, 0.003],
            [-0.001, 0.003, 0.08],
        ],
        gravity: 9.81,
    }
}

#[test]
fn free_fall_is_exact_through_the_whole_plant() {
    // rotors stopped, commands zero: p(t) = p0 + v0 t + ½ g t² e3 (a polynomial RK4 integrates exactly)
    let cfg = PlantConfig::default();
    let p0 = Vector3::new(1.0, -2.0, -50.0);
    let v0 = Vector3::new(0.5, 0.25, -3.0);
    let state = RigidBodyState {
        position: p0,
        velocity: v0,
        attitude: UnitQuaternion::from_euler_angles(0.2, -0.1, 0.7),
        body_rate: Vector3::zeros(),
    };
    let mut plant = Plant::new(&cfg, 1000.0, 1).unwrap();
    plant.set_state(state).unwrap();
    let dt = 1e-3;
    for k in 1..=2000 {
        let s = plant
            .step(&[0.0; 8], &RigidBodyInput::default(), dt)
            .unwrap();
        let t = k as f64 * dt;
        let expected = p0 + v0 * t + Vector3::new(0.0, 0.0, 0.5 * 9.81 * t * t);
        assert_relative_eq!(plant.true_state().position, expected, epsilon = 1e-9);
        assert_relative_eq!(
            plant.true_state().velocity,
            v0 + Vector3::new(0.0, 0.0, 9.81 * t),
            epsilon = 1e-10
        );
        assert_eq!(s.collective_thrust, 0.0);
    }
    // the avionics still drew current
    assert!(plant.battery().soc() < cfg.battery.soc0);
}

#[test]
fn torque_free_rotation_conserves_momentum_and_energy() {
    let body = RigidBody::new(&VehicleConfig {
        gravity: 0.0,
        ..asymmetric_vehicle()
    })
    .unwrap();
    let mut s = RigidBodyState {
        body_rate: Vector3::new(0.8, -0.5, 1.2),
        attitude: UnitQuaternion::from_euler_angles(0.3, 0.2, -0.4),
        ..RigidBodyState::default()
    };
    let l0 = body.angular_momentum_earth(&s);
    let e0 = body.rotational_energy(&s);
    let input = RigidBodyInput::default();
    let mut max_l = 0.0f64;
    let mut max_e = 0.0f64;
    for _ in 0..10_000 {
        s = body.step(&s, &input, 1e-3).unwrap();
        max_l = max_l.max((body.angular_momentum_earth(&s) - l0).norm() / l0.norm());
        max_e = max_e.max((body.rotational_energy(&s) - e0).abs() / e0);
    }
    assert!(max_l < 1e-9, "angular momentum drift {max_l:e}");
    assert!(max_e < 1e-9, "energy drift {max_e:e}");
    // and the motion is not trivial: the body rate changed direction (the axes are not principal)
    assert!((s.body_rate - Vector3::new(0.8, -0.5, 1.2)).norm() > 0.1);
}

fn simulate(body: &RigidBody, dt: f64, duration: f64) -> RigidBodyState {
    let mut s = RigidBodyState {
        velocity: Vector3::new(1.0, 0.0, -0.5),
        body_rate: Vector3::new(1.5, -1.0, 2.0),
        ..RigidBodyState::default()
    };
    let input = RigidBodyInput {
        force_body: Vector3::new(0.0, 0.0, -30.0),
        torque_body: Vector3::new(0.02, -0.03, 0.01),
        ..Default::default()
    };
    let n = (duration / dt).round() as usize;
    for _ in 0..n {
        s = body.step(&s, &input, dt).unwrap();
    }
    s
}

fn error(a: &RigidBodyState, b: &RigidBodyState) -> f64 {
    (a.position - b.position).norm()
        + a.attitude.angle_to(&b.attitude)
        + (a.body_rate - b.body_rate).norm()
}

#[test]
fn rk4_error_shrinks_sixteen_fold_when_dt_halves() {
    let body = RigidBody::new(&asymmetric_vehicle()).unwrap();
    let reference = simulate(&body, 1e-4, 2.0);
    let e1 = error(&simulate(&body, 0.04, 2.0), &reference);
    let e2 = error(&simulate(&body, 0.02, 2.0), &reference);
    let e3 = error(&simulate(&body, 0.01, 2.0), &reference);
    let (r1, r2) = (e1 / e2, e2 / e3);
    assert!((12.0..=20.0).contains(&r1), "ratio {r1} ({e1:e} / {e2:e})");
    assert!((12.0..=20.0).contains(&r2), "ratio {r2} ({e2:e} / {e3:e})");
}

#[test]
fn rotation_matches_the_closed_form_spin_about_a_principal_axis() {
    // constant spin about body z with J diagonal: q(t) = exp(ω t e3 / 2), exact for any dt up to RK4 error
    let body = RigidBody::new(&VehicleConfig {
        gravity: 0.0,
        ..VehicleConfig::default()
    })
    .unwrap();
    let w = 2.0;
    let mut s = RigidBodyState {
        body_rate: Vector3::new(0.0, 0.0, w),
        ..RigidBodyState::default()
    };
    for _ in 0..1000 {
        s = body.step(&s, &RigidBodyInput::default(), 1e-3).unwrap();
    }
    let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), w * 1.0);
    assert!(s.attitude.angle_to(&expected) < 1e-10);
}

proptest! {
    #[test]
    fn quaternion_stays_unit_under_random_torques(
        torques in proptest::collection::vec(proptest::array::uniform3(-2.0f64..2.0), 1..200),
        dt in 1e-4f64..2e-2,
    ) {
        let body = RigidBody::new(&asymmetric_vehicle()).unwrap();
        let mut s = RigidBodyState::default();
        for t in torques {
            let input = RigidBodyInput { torque_body: Vector3::from(t), ..Default::default() };
            s = body.step(&s, &input, dt).unwrap();
            prop_assert!((s.attitude.quaternion().norm() - 1.0).abs() < 1e-12);
            prop_assert!(s.is_finite());
        }
    }
}
