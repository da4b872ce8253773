//! Unit tests of the allocation.

use super::*;
use approx::assert_relative_eq;
use proptest::prelude::*;

fn alloc() -> Allocator<f64> {
    Allocator::new(AllocationParams::default()).unwrap()
}

#[test]
fn geometry_is_symmetric_and_pairs_counter_rotate() {
    let g = coaxial_x8_geometry(0.3f64);
    for arm in 0..4 {
        let (u, l) = (g[arm], g[arm + 4]);
        assert_eq!((u.x, u.y), (l.x, l.y));
        assert_eq!(u.spin, -l.spin);
        assert!(!u.lower && l.lower);
        assert_relative_eq!((u.x * u.x + u.y * u.y).sqrt(), 0.3, epsilon = 1e-12);
    }
    let sum: f64 = g.iter().map(|r| r.spin).sum();
    assert_eq!(sum, 0.0);
}

#[test]
fn hover_splits_evenly() {
    let a = alloc();
    let out = a.allocate(27.468, &Vector3::zeros()).unwrap();
    for t in out.thrusts.iter() {
        assert_relative_eq!(*t, 27.468 / 8.0, epsilon = 1e-12);
    }
    // ω = √(T/kT), u = ω/(Kv Vref): hand-computed golden value
    let w = (27.468f64 / 8.0 / 1.2e-5).sqrt();
    assert_relative_eq!(out.rotor_speeds[0], w, epsilon = 1e-9);
    assert_relative_eq!(out.commands[0], w / (43.6 * 25.2), epsilon = 1e-12);
    assert!(!out.saturation.any());
}

#[test]
fn roll_torque_uses_right_minus_left() {
    let a = alloc();
    let out = a.allocate(27.0, &Vector3::new(0.5, 0.0, 0.0)).unwrap();
    // positive roll (right side down in FRD) needs more thrust on the left (y < 0)
    let g = a.geometry();
    for (r, t) in g.iter().zip(out.thrusts.iter()) {
        if r.y < 0.0 {
            assert!(*t > 27.0 / 8.0);
        } else {
            assert!(*t < 27.0 / 8.0);
        }
    }
}

proptest! {
    #[test]
    fn reproduces_any_feasible_wrench(f in 5.0f64..80.0, tx in -1.5f64..1.5, ty in -1.5f64..1.5, tz in -0.05f64..0.05) {
        let a = alloc();
        let tau = Vector3::new(tx, ty, tz);
        let out = a.allocate(f, &tau).unwrap();
        prop_assume!(!out.saturation.any());
        let w = a.effectiveness() * out.thrusts;
        prop_assert!((w.x - f).abs() < 1e-9);
        prop_assert!((Vector3::new(w.y, w.z, w.w) - tau).norm() < 1e-9);
        prop_assert!((out.collective - f).abs() < 1e-9);
    }

    #[test]
    fn thrusts_always_within_limits(f in -50.0f64..200.0, tx in -20.0f64..20.0, ty in -20.0f64..20.0, tz in -5.0f64..5.0) {
        let a = alloc();
        let (lo, hi) = a.thrust_limits();
        let out = a.allocate(f, &Vector3::new(tx, ty, tz)).unwrap();
        for t in out.thrusts.iter() {
            prop_assert!(*t >= lo - 1e-12 && *t <= hi + 1e-12);
        }
        for u in out.commands.iter() {
            prop_assert!(*u >= 0.05 - 1e-12 && *u <= 1.0 + 1e-12);
        }
    }

    #[test]
    fn yaw_gives_way_before_roll_pitch(tx in -1.0f64..1.0, tz in 1.0f64..5.0) {
        // a large yaw request at moderate thrust: roll must survive intact, yaw is cut
        let a = alloc();
        let out = a.allocate(30.0, &Vector3::new(tx, 0.0, tz)).unwrap();
        prop_assert!(out.saturation.yaw);
        prop_assert!(!out.saturation.roll_pitch);
        prop_assert!((out.torque.x - tx).abs() < 1e-9);
        prop_assert!((out.collective - 30.0).abs() < 1e-9);
        prop_assert!(out.torque.z < tz);
    }
}

proptest! {
    #[test]
    fn uniform_yaw_path_matches_the_general_one(f in -50.0f64..200.0, tx in -20.0f64..20.0, ty in -20.0f64..20.0, tz in -5.0f64..5.0, small in proptest::bool::ANY) {
        let a = alloc();
        prop_assert!(a.gains.uniform_yaw.is_some());
        let mut general = a.clone();
        general.gains.uniform_yaw = None;
        let tau = if small { Vector3::new(tx, ty, tz) * 1e-3 } else { Vector3::new(tx, ty, tz) };
        let (x, y) = (a.allocate(f, &tau).unwrap(), general.allocate(f, &tau).unwrap());
        // bit for bit (`==` would also accept 0.0 for -0.0)
        let bits = |o: &AllocationOutput<f64>| -> ([u64; 28], SaturationFlags) {
            let mut b = [0; 28];
            let all = o.thrusts.iter().chain(&o.rotor_speeds).chain(&o.commands).chain(core::iter::once(&o.collective)).chain(&o.torque);
            for (d, v) in b.iter_mut().zip(all) {
                *d = v.to_bits();
            }
            (b, o.saturation)
        };
        prop_assert_eq!(bits(&x), bits(&y));
    }
}

#[test]
fn collective_gives_way_before_roll_pitch() {
    let a = alloc();
    let (_, hi) = a.thrust_limits();
    // request more than the rotors can give, plus a roll torque
    let out = a
        .allocate(ROTOR_COUNT as f64 * hi, &Vector3::new(1.0, 0.0, 0.0))
        .unwrap();
    assert!(out.saturation.collective);
    assert!(!out.saturation.roll_pitch);
    assert_relative_eq!(out.torque.x, 1.0, epsilon = 1e-9);
    assert!(out.collective < ROTOR_COUNT as f64 * hi);
}

#[test]
fn roll_pitch_scaled_when_infeasible() {
    let a = alloc();
    let out = a.allocate(30.0, &Vector3::new(100.0, 50.0, 0.0)).unwrap();
    assert!(out.saturation.roll_pitch);
    // direction of the roll/pitch torque is preserved
    assert_relative_eq!(out.torque.x / out.torque.y, 2.0, epsilon = 1e-9);
}

#[test]
fn voltage_feed_forward_scales_commands() {
    let a = alloc();
    let n = a.allocate(27.0, &Vector3::zeros()).unwrap();
    let v = a
        .allocate_at_voltage(27.0, &Vector3::zeros(), 22.0)
        .unwrap();
    assert_relative_eq!(v.commands[0], n.commands[0] * 25.2 / 22.0, epsilon = 1e-12);
}

#[test]
fn bad_input_and_params_are_typed_errors() {
    let a = alloc();
    assert_eq!(
        a.allocate(f64::NAN, &Vector3::zeros()),
        Err(Error::NonFinite {
            field: "collective"
        })
    );
    assert!(matches!(
        a.allocate(1.0, &Vector3::new(0.0, f64::INFINITY, 0.0)),
        Err(Error::NonFinite { field: "torque" })
    ));
    let p = AllocationParams::<f64> {
        arm_length: -1.0,
        ..Default::default()
    };
    assert!(matches!(
        Allocator::new(p),
        Err(Error::InvalidParameter {
            field: "allocation.arm_length",
            ..
        })
    ));
    let p = AllocationParams::<f64> {
        command_min: 0.9,
        command_max: 0.5,
        ..Default::default()
    };
    assert!(Allocator::new(p).is_err());
}

#[test]
fn f32_matches_f64() {
    let a64 = alloc();
    let a32 = Allocator::<f32>::new(AllocationParams::default()).unwrap();
    let o64 = a64.allocate(28.0, &Vector3::new(0.2, -0.1, 0.02)).unwrap();
    let o32 = a32.allocate(28.0, &Vector3::new(0.2, -0.1, 0.02)).unwrap();
    for (a, b) in o64.commands.iter().zip(o32.commands.iter()) {
        assert!((a - *b as f64).abs() < 1e-5);
    }
}
