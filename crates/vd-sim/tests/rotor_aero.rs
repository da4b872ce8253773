//! The coaxial lower rotor's torque and the rotor drag (docs/DESIGN.md §5.2, issue 13 §3).

use approx::assert_relative_eq;
use nalgebra::{UnitQuaternion, Vector3};
use vd_sim::config::{ElectricalConfig, PlantConfig, RotorConfig, VehicleConfig};
use vd_sim::plant::propulsion::{Propulsion, ROTORS};
use vd_sim::plant::rigid_body::RigidBodyState;
use vd_sim::plant::{Plant, RigidBodyInput};

/// Momentum theory of the lower rotor in the upper rotor's fully contracted slipstream, solved
/// here by bisection on the momentum and energy balances themselves (units `ρA = 1`, `v_u = 1`):
/// upper thrust 2, upper wake `2 v_u` over `A/2`; the lower rotor of thrust `2t` adds `λ`,
/// mass flow `1 + λ`, far-wake speed `w`:
///   momentum `2t = (1 + λ) w − 2`, energy `2t (1 + λ) = ½ (1 + λ) w² − 2`.
/// Returns the lower rotor's induced power per unit thrust over the upper's, `1 + λ`.
fn induced_power_ratio(t: f64) -> f64 {
    let residual = |l: f64| {
        let w = (2.0 * t + 2.0) / (1.0 + l);
        0.5 * (1.0 + l) * w * w - 2.0 - 2.0 * t * (1.0 + l)
    };
    let (mut lo, mut hi) = (0.0, 10.0);
    assert!(residual(lo) > 0.0 && residual(hi) < 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if residual(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    1.0 + 0.5 * (lo + hi)
}

#[test]
fn momentum_theory_gives_the_documented_interference_and_the_default_factor() {
    // equal thrust: κ_int = (1 + x)/2 = 1.2808 (the lower rotor needs ~1.56 × the upper's power)
    let x1 = induced_power_ratio(1.0);
    assert_relative_eq!(x1, (17f64.sqrt() - 1.0) / 2.0, max_relative = 1e-12);
    assert_relative_eq!((1.0 + x1) / 2.0, 1.2808, epsilon = 1e-4);
    // the default c_Q: equal speeds, t = κ = 0.75, induced share f_i = 0.6 of the upper's power,
    // the same profile power: c_Q = f_i κ x(κ) + (1 − f_i), rounded to 3 decimals
    let r = RotorConfig::default();
    let kappa = r.coaxial_factor;
    let fi = 0.6;
    let cq = fi * kappa * induced_power_ratio(kappa) + (1.0 - fi);
    assert_relative_eq!(cq, 1.0575, epsilon = 1e-4);
    assert!((r.lower_torque_factor - cq).abs() < 5e-4, "{cq}");
}

#[test]
fn the_lower_rotor_needs_more_torque_per_thrust_than_the_upper() {
    let r = RotorConfig {
        mismatch: 0.0,
        ..RotorConfig::default()
    };
    let p = Propulsion::new(&r, &ElectricalConfig::default(), 0).unwrap();
    let speeds: [f64; ROTORS] = core::array::from_fn(|i| 420.0 + 17.0 * i as f64);
    let t = p.thrusts(&speeds);
    let q = p.drag_torques(&speeds);
    for arm in 0..4 {
        let upper = q[arm] / t[arm];
        let lower = q[arm + 4] / t[arm + 4];
        assert_relative_eq!(upper, 2.4e-7 / 1.2e-5, max_relative = 1e-12);
        // by the documented factor c_Q / κ = 1.058 / 0.75 = 1.4107
        assert_relative_eq!(lower / upper, 1.058 / 0.75, max_relative = 1e-12);
        assert!(lower / upper > 1.41);
    }
}

#[test]
fn yaw_torque_at_equal_arm_speeds_matches_a_hand_sum() {
    // every arm's upper and lower rotor turn at the same speed ω_a; upper spins (+, −, +, −),
    // lower the opposite: τz = Σ_a s_a k_Q ω_a² (1 − c_Q) — the lower rotor wins (it used to lose
    // with c_Q = κ^1.5 = 0.65)
    let r = RotorConfig {
        mismatch: 0.0,
        ..RotorConfig::default()
    };
    let p = Propulsion::new(&r, &ElectricalConfig::default(), 0).unwrap();
    let arm = [500.0, 520.0, 540.0, 580.0];
    let speeds: [f64; ROTORS] = core::array::from_fn(|i| arm[i % 4]);
    let w = p.wrench(&speeds);
    let kq = 2.4e-7;
    let hand = kq
        * (1.0 - 1.058)
        * (500.0f64.powi(2) - 520.0f64.powi(2) + 540.0f64.powi(2) - 580.0f64.powi(2));
    assert_relative_eq!(w.torque.z, hand, max_relative = 1e-12);
    // one arm alone: the pair's yaw is the lower rotor's, against the upper's spin
    let mut one = [0.0; ROTORS];
    one[0] = 550.0;
    one[4] = 550.0;
    let w = p.wrench(&one);
    assert_relative_eq!(
        w.torque.z,
        kq * 550.0 * 550.0 * (1.0 - 1.058),
        max_relative = 1e-12
    );
    assert!(w.torque.z < 0.0);
    // and an all-equal hover has no yaw at all (the arms cancel)
    let w = p.wrench(&[560.0; ROTORS]);
    assert!(w.torque.z.abs() < 1e-15);
}

#[test]
fn balanced_hover_speeds_cancel_the_yaw_with_the_new_factor() {
    let p = Propulsion::new(&RotorConfig::default(), &ElectricalConfig::default(), 3).unwrap();
    let s = p.balanced_speeds(27.468).unwrap();
    // ω_u² = c_Q ω_l²: the upper rotors now turn faster than the lower ones
    assert_relative_eq!(s[0] * s[0], 1.058 * s[4] * s[4], max_relative = 1e-12);
    assert!(s[0] > s[4]);
    let w = p.wrench(&s);
    assert_relative_eq!(w.collective, 27.468, max_relative = 1e-12);
    assert!(w.torque.norm() < 1e-14);
}

/// A plant without gravity, moving at `velocity` (earth NED, m/s) with attitude `attitude`.
fn drifting_plant(drag: f64, velocity: Vector3<f64>, attitude: UnitQuaternion<f64>) -> Plant {
    let cfg = PlantConfig {
        vehicle: VehicleConfig {
            gravity: 0.0,
            ..VehicleConfig::default()
        },
        rotors: RotorConfig {
            drag_coefficient: drag,
            mismatch: 0.0,
            ..RotorConfig::default()
        },
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(&cfg, 1000.0, 0).unwrap();
    plant
        .set_state(RigidBodyState {
            velocity,
            attitude,
            ..RigidBodyState::default()
        })
        .unwrap();
    plant
}

#[test]
fn rotor_drag_has_the_force_of_the_formula() {
    // direct: F = −k_d Σ|ω_i| [v_x, v_y, 0] in the body frame
    let r = RotorConfig {
        drag_coefficient: 1.0e-4,
        mismatch: 0.0,
        ..RotorConfig::default()
    };
    let p = Propulsion::new(&r, &ElectricalConfig::default(), 0).unwrap();
    let v_b = Vector3::new(1.5, -0.5, 0.7);
    let d = p.rotor_drag(&[500.0; ROTORS], &v_b);
    // by hand: 1e-4 × 4000 rad/s = 0.4 N s/m → [−0.6, +0.2, 0] N; equal speeds: no yaw
    assert_relative_eq!(d.force, Vector3::new(-0.6, 0.2, 0.0), epsilon = 1e-12);
    assert!(d.yaw_torque.abs() < 1e-15);
    // one rotor alone (front-right upper, hub at (l/√2, l/√2)): τz = x F_y − y F_x
    let mut one = [0.0; ROTORS];
    one[0] = 500.0;
    let d = p.rotor_drag(&one, &v_b);
    let h = 0.30 / 2f64.sqrt();
    let (fx, fy) = (-1e-4 * 500.0 * 1.5, -1e-4 * 500.0 * -0.5);
    assert_relative_eq!(d.force, Vector3::new(fx, fy, 0.0), epsilon = 1e-12);
    assert_relative_eq!(d.yaw_torque, h * fy - h * fx, epsilon = 1e-12);

    // in flight: a body gliding at constant velocity with the rotors at known speeds feels
    // exactly that force (finite difference of the velocity over a short step, no gravity)
    let v = Vector3::new(2.0, -1.0, 0.0);
    let yaw = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.6);
    let dt = 1e-4;
    let speeds = [500.0; ROTORS];
    let mut with = drifting_plant(1.0e-4, v, yaw);
    let mut without = drifting_plant(0.0, v, yaw);
    let s = with.step_rotor_speeds(&speeds, dt).unwrap();
    without.step_rotor_speeds(&speeds, dt).unwrap();
    let dv = (with.true_state().velocity - without.true_state().velocity) / dt;
    // hand value in earth axes: the drag is −k_d Σω times the horizontal velocity (level body,
    // v_⊥ is all of v), 0.4 N s/m × [2, −1] / 2.8 kg
    let hand = Vector3::new(-0.4 * 2.0, 0.4, 0.0) / 2.8;
    assert_relative_eq!(dv, hand, epsilon = 1e-9, max_relative = 1e-3);
    let f_body = yaw.inverse_transform_vector(&Vector3::new(-0.8, 0.4, 0.0));
    assert_relative_eq!(
        s.rotor_drag_force,
        f_body,
        epsilon = 1e-12,
        max_relative = 1e-3
    );

    // and through the ESC path (commands, motor lag, battery): the same force at the same speeds
    let mut flown = drifting_plant(1.0e-4, v, yaw);
    let mut still = drifting_plant(0.0, v, yaw);
    flown.set_rotor_speeds(speeds).unwrap();
    still.set_rotor_speeds(speeds).unwrap();
    let model = Propulsion::new(&flown.config().rotors, &flown.config().electrical, 0).unwrap();
    let u = model
        .commands_for_speeds(&speeds, flown.hover_load().unwrap().bus_voltage)
        .unwrap();
    let a = flown.step(&u, &RigidBodyInput::default(), dt).unwrap();
    still.step(&u, &RigidBodyInput::default(), dt).unwrap();
    let dv = (flown.true_state().velocity - still.true_state().velocity) / dt;
    assert_relative_eq!(dv, hand, epsilon = 1e-9, max_relative = 2e-3);
    assert!(a.rotor_drag_force.norm() > 0.0);
}

#[test]
fn zero_drag_coefficient_leaves_the_flight_unchanged() {
    // the paper preset (k_d = 0) flies bit for bit as without the drag code path
    let mut plant = Plant::new(&PlantConfig::default(), 1000.0, 4).unwrap();
    let u = plant.set_hover(Vector3::new(0.0, 0.0, -2.0)).unwrap();
    plant
        .set_state(RigidBodyState {
            velocity: Vector3::new(1.0, 0.5, 0.0),
            ..*plant.true_state()
        })
        .unwrap();
    let s = plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
    assert_eq!(s.rotor_drag_force, Vector3::zeros());
    // constant velocity: no force but thrust and gravity in balance
    assert_relative_eq!(plant.true_state().velocity.x, 1.0, epsilon = 1e-12);
}
