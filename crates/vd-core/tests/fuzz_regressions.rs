//! Regression tests of the crashes the fuzz harness (`fuzz/`, docs/RELIABILITY.md) found: each
//! input
//! once made a call return `Ok` with a NaN or ±∞ somewhere (or a wrong attitude), and must now give
//! a finite answer or a typed error that leaves the state unchanged.

use nalgebra::{UnitQuaternion, Vector3};
use vd_core::frames::thrust_axis;
use vd_core::{
    AllocationParams, Allocator, AttitudeReferenceParams, AuxiliaryMeasurements,
    BatteryCompensation, CascadeController, CascadeParams, Error, ForceObserver,
    ForceObserverInput, HoverThrust, NdoParams, NonlinearDisturbanceObserver, Singularity,
    TrajectoryPoint, VdoParams, VdoVariant, VehicleState, VoltageDropObserver, attitude_reference,
};

fn all_finite<T: core::fmt::Debug>(x: &T) -> bool {
    let text = format!("{x:?}");
    !text
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .any(|t| t == "NaN" || t == "inf")
}

#[test]
fn allocator_rejects_parameters_whose_model_overflows() {
    let d = AllocationParams::<f64>::default();
    for p in [
        // B⁺ = Bᵀ(BBᵀ)⁻¹ overflowed to NaN
        AllocationParams {
            arm_length: 1.5e154,
            ..d
        },
        AllocationParams {
            arm_length: 6.6e307,
            ..d
        },
        // k_Q/k_T = ∞
        AllocationParams {
            thrust_coefficient: 5e-324,
            torque_coefficient: 1.8,
            ..d
        },
        // T_max = k_T (K_v V_ref)² = ∞
        AllocationParams {
            reference_voltage: 3.7e286,
            ..d
        },
        // found by cargo-fuzz: k_T subnormal, k_Q/k_T = 1 and T_max/k_T finite, but 1/k_T = ∞
        AllocationParams {
            thrust_coefficient: 5e-324,
            torque_coefficient: 5e-324,
            ..d
        },
        // T_max finite, but ω_max = √(T_max/k_T) = ∞
        AllocationParams {
            thrust_coefficient: 1e-200,
            speed_constant: 1e200 / 25.2,
            ..d
        },
    ] {
        assert!(
            matches!(
                Allocator::new(p),
                Err(Error::InvalidParameter {
                    field: "allocation",
                    ..
                })
            ),
            "{p:?}"
        );
    }
    // and through the cascade
    let mut c = CascadeParams::<f64>::default();
    c.allocation.reference_voltage = 3.7e286;
    assert!(CascadeController::new(c).is_err());
}

#[test]
fn a_huge_finite_torque_saturates_instead_of_overflowing() {
    let a = Allocator::new(AllocationParams::<f64>::default()).unwrap();
    let (t_min, t_max) = a.thrust_limits();
    // B⁺ τ overflowed to ±∞ and the saturation scale 0 · ∞ gave NaN thrusts
    let huge = a
        .allocate(30.0, &Vector3::new(1e300, -1e300, 1e308))
        .unwrap();
    assert!(all_finite(&huge), "{huge:?}");
    assert!(huge.thrusts.iter().all(|t| *t >= t_min && *t <= t_max));
    // the same direction at a merely infeasible size allocates the same (the pre-scaling is exact)
    let big = a.allocate(30.0, &Vector3::new(1e3, -1e3, 1e3)).unwrap();
    assert!(
        (huge.thrusts - big.thrusts).amax() < 1e-9,
        "{huge:?} vs {big:?}"
    );
    assert_eq!(huge.saturation, big.saturation);
    // a feasible request is untouched
    let tau = Vector3::new(0.3, -0.2, 0.02);
    let out = a.allocate(30.0, &tau).unwrap();
    assert!((out.torque - tau).norm() < 1e-9 && (out.collective - 30.0).abs() < 1e-9);
}

#[test]
fn a_subnormal_bus_voltage_is_a_typed_error() {
    let a = Allocator::new(AllocationParams::<f64>::default()).unwrap();
    // 1/(K_v V) = ∞ and 0 · ∞ = NaN commands
    assert!(matches!(
        a.allocate_at_voltage(30.0, &Vector3::zeros(), 5e-324),
        Err(Error::InvalidParameter {
            field: "voltage",
            ..
        })
    ));
    assert!(a.allocate_at_voltage(30.0, &Vector3::zeros(), 1e-3).is_ok());
}

#[test]
fn attitude_reference_survives_norm_overflow_and_underflow() {
    let p = AttitudeReferenceParams::<f64>::default();
    // ‖F_d‖ overflowed to ∞, the direction became 0 and the reference came out level
    let f = Vector3::new(-6.810633144762986e154, 24.8, -2.2e-308);
    let f = f * 1e153; // −6.8e307 along x: horizontal, along the heading (pitch +90°)
    let r = attitude_reference(&p, &f, &Vector3::zeros(), 0.0, 0.0).unwrap();
    assert!((thrust_axis(&r.attitude) - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-9);
    // pointing down at 1.8e308 N: inverted, not level
    let f = Vector3::new(-2.2, 0.39, 1.7976931348623157e308);
    assert_eq!(
        attitude_reference(&p, &f, &Vector3::zeros(), 0.0, 0.0).unwrap_err(),
        Error::SingularAttitudeReference {
            cause: Singularity::Inverted
        }
    );
    // ‖F_d‖ underflows (with a tiny min_force): the direction is still exact
    let tiny = AttitudeReferenceParams {
        min_force: 1e-300,
        ..p
    };
    let f = Vector3::new(1e-170, 0.0, -1e-170);
    let r = attitude_reference(&tiny, &f, &Vector3::zeros(), 0.0, 0.0).unwrap();
    let expected = -Vector3::new(1.0, 0.0, -1.0) / 2f64.sqrt();
    assert!((thrust_axis(&r.attitude) - expected).norm() < 1e-9);
    // zero force: free fall
    assert!(matches!(
        attitude_reference(&tiny, &Vector3::zeros(), &Vector3::zeros(), 0.0, 0.0),
        Err(Error::SingularAttitudeReference {
            cause: Singularity::FreeFall
        })
    ));
}

#[test]
fn vdo_overflowing_terms_are_typed_errors_and_do_not_poison_it() {
    // λ = 1e307: ζ̇ m v = λ Θ̇ᵀ m v overflowed, was returned and stored
    let params = VdoParams {
        gain: 1e307,
        initial_estimate: 0.0,
    };
    let mut o = VoltageDropObserver::new(params, VdoVariant::Corrected, 2.8, 9.81).unwrap();
    let input = ForceObserverInput {
        velocity: Vector3::new(10.0, -5.0, 1.0),
        attitude: UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0),
        body_rate: Vector3::new(2.0, -1.0, 0.5),
        applied_thrust: 27.0,
        dt: 0.01,
    };
    let before = o;
    assert_eq!(
        o.update(&input).unwrap_err(),
        Error::NonFinite {
            field: "vdo.estimate"
        }
    );
    assert_eq!(o, before);
    // the NDO's stored rate term is checked the same way
    let mut n = NonlinearDisturbanceObserver::new(
        NdoParams {
            gain: Vector3::repeat(1e307),
            initial_estimate: Vector3::zeros(),
        },
        2.8,
        9.81,
    )
    .unwrap();
    let before = n;
    assert!(n.update(&input).is_err());
    assert_eq!(n, before);
}

fn level(z: f64) -> VehicleState<f64> {
    VehicleState::at_rest(Vector3::new(0.0, 0.0, z))
}

#[test]
fn hover_thrust_estimator_overflow_is_a_typed_error() {
    let p = CascadeParams::<f64> {
        force_observer: ForceObserver::None,
        hover_thrust: HoverThrust::Estimator(Default::default()),
        ..Default::default()
    };
    let mut c = CascadeController::new(p).unwrap();
    let r = TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let ok = AuxiliaryMeasurements {
        acceleration: Some(Vector3::zeros()),
        ..Default::default()
    };
    c.translational_tick_with(&r, &level(-2.0), &ok, 0.01)
        .unwrap();
    // the squared innovation overflowed: NaN std, −∞ innovation in an Ok output
    let bad = AuxiliaryMeasurements {
        acceleration: Some(Vector3::new(0.0, 0.0, -1e300)),
        ..Default::default()
    };
    let before = c.clone();
    assert_eq!(
        c.translational_tick_with(&r, &level(-2.01), &bad, 0.01)
            .unwrap_err(),
        Error::NonFinite {
            field: "hover_thrust"
        }
    );
    assert_eq!(c, before);
}

#[test]
fn a_huge_thrust_set_point_is_bounded_before_the_battery_scale() {
    // f · scale overflowed to ∞ in the rotational tick (f ≈ 1.4e308 N, PX4 scale > 1)
    let p = CascadeParams::<f64> {
        force_observer: ForceObserver::None,
        battery_compensation: BatteryCompensation::Px4Scaling {
            scaling: Default::default(),
            resistance: Default::default(),
        },
        ..Default::default()
    };
    let mut c = CascadeController::new(p).unwrap();
    let mut r = TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    r.acceleration.z = -5e307;
    r.position = Vector3::new(0.0, 0.0, -2.0);
    let aux = AuxiliaryMeasurements {
        bus_voltage: Some(19.0),
        current: Some(40.0),
        acceleration: None,
    };
    let t = c
        .translational_tick_with(&r, &level(-2.0), &aux, 0.01)
        .unwrap();
    assert!(t.terms.thrust > 1e307 && t.compensation.unwrap().scale > 1.0);
    let out = c
        .rotational_tick(&UnitQuaternion::identity(), &Vector3::zeros(), 0.002)
        .unwrap();
    assert!(all_finite(&out), "{out:?}");
    assert!(out.thrust_command <= 16.0 * c.allocator().thrust_limits().1);
}

#[test]
fn vdo_gain_overflow_through_a_tolerated_non_unit_quaternion() {
    // found by cargo-fuzz: ‖q‖ = 1 + 1e-13 is accepted, so ‖Θ‖ > 1 and λ Θ = ∞ for λ = f64::MAX
    let params = VdoParams {
        gain: f64::MAX,
        initial_estimate: 0.0,
    };
    let mut o = VoltageDropObserver::new(params, VdoVariant::Corrected, 2.8, 9.81).unwrap();
    let q = UnitQuaternion::from_euler_angles(0.0, -core::f64::consts::FRAC_PI_2, 0.0);
    let q = UnitQuaternion::new_unchecked(q.into_inner() * (1.0 + 1e-13));
    let input = ForceObserverInput {
        velocity: Vector3::zeros(),
        attitude: q,
        body_rate: Vector3::zeros(),
        applied_thrust: 0.0,
        dt: 0.01,
    };
    let before = o;
    match o.update(&input) {
        Ok(out) => assert!(all_finite(&out), "{out:?}"),
        Err(e) => {
            assert_eq!(
                e,
                Error::NonFinite {
                    field: "vdo.estimate"
                }
            );
            assert_eq!(o, before);
        }
    }
}

#[test]
fn a_huge_yaw_request_on_a_tiny_torque_ratio_saturates() {
    // found by the long stable fuzz run: k_Q/k_T = 3.7e-155 makes the yaw column of B⁺ ~3e153, so
    // a yaw request clamped to the *roll/pitch* torque bound still overflowed B⁺ τ (NaN thrusts)
    let p = AllocationParams {
        thrust_coefficient: 1.5e154,
        torque_coefficient: 0.5549304053548095,
        speed_constant: 72.78183652236635,
        ..AllocationParams::<f64>::default()
    };
    let a = Allocator::new(p).unwrap();
    let out = a
        .allocate_at_voltage(5.25e-266, &Vector3::new(1.89, 1.72, 1.27e269), 19.57)
        .unwrap();
    assert!(all_finite(&out), "{out:?}");
}

#[test]
fn a_huge_torque_under_the_battery_compensation_stays_finite() {
    // found by cargo-fuzz: τ_d ≈ −6e307 N m (the gyroscopic term of an absurd body rate) is
    // finite, but the ArduPilot lift-compensation scale 2.96 once multiplied it to −∞ inside the
    // allocation. The compensation now acts on the allocated ESC commands (bounded), so the
    // torque is allocated unscaled (scaled down to what the rotors can produce) and every output
    // stays finite
    let p = CascadeParams::<f64> {
        force_observer: ForceObserver::None,
        torque_observer: vd_core::TorqueObserver::None,
        battery_compensation: BatteryCompensation::ArduPilotLift {
            lift: Default::default(),
            resistance: Default::default(),
        },
        ..Default::default()
    };
    let mut c = CascadeController::new(p).unwrap();
    let r = TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let aux = AuxiliaryMeasurements {
        bus_voltage: Some(12.0),
        current: Some(10.0),
        acceleration: None,
    };
    let t = c
        .translational_tick_with(&r, &level(-2.0), &aux, 0.01)
        .unwrap();
    // the resting-voltage ratio is floored at 0.6: 1 / (0.6 · 0.35 + 0.65 · 0.36)
    assert!((t.compensation.unwrap().scale - 1.0 / 0.444).abs() < 1e-9);
    let w = Vector3::new(4.7e154, 0.0, 4.7e154); // ω×Jω ≈ (0, −7.8e307, 0): finite
    let out = c
        .rotational_tick(&UnitQuaternion::identity(), &w, 0.002)
        .unwrap();
    assert!(all_finite(&out), "{out:?}");
    assert!(out.allocation.saturation.roll_pitch);
}
