//! The C ABI through its `extern "C"` functions, as C calls them: the same results as vd-core
//! called directly, and typed statuses (never UB) for null pointers, uninitialised storage and
//! bad parameters.

use std::ffi::CStr;
use std::mem::MaybeUninit;
use std::ptr::{null, null_mut};

use vd_core::nalgebra::{Quaternion, UnitQuaternion, Vector3};
use vd_core::{CascadeController, CascadeParams, TrajectoryPoint, VehicleState};
use vd_ffi::*;

fn params() -> VdCascadeParams {
    let mut p = MaybeUninit::<VdCascadeParams>::uninit();
    assert_eq!(
        unsafe { vd_cascade_params_default(p.as_mut_ptr()) },
        VdStatus::Ok
    );
    unsafe { p.assume_init() }
}

fn zeroed<T>() -> Box<T> {
    // the opaque storages are plain words: all-zero is a valid (uninitialised) value
    unsafe { Box::new(MaybeUninit::<T>::zeroed().assume_init()) }
}

fn vec3(v: [f32; 3]) -> VdVec3 {
    VdVec3 {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

fn error() -> VdError {
    unsafe { MaybeUninit::<VdError>::zeroed().assume_init() }
}

fn field(e: &VdError) -> String {
    unsafe { CStr::from_ptr(e.field.as_ptr()) }
        .to_str()
        .unwrap()
        .to_owned()
}

#[test]
fn default_parameters_round_trip_to_the_core_defaults() {
    let core = params().to_core().unwrap();
    assert_eq!(core, CascadeParams::<f32>::default());
    assert_eq!(
        unsafe { vd_cascade_params_validate(&params(), null_mut()) },
        VdStatus::Ok
    );
}

#[test]
fn ticks_match_vd_core_called_directly_bit_for_bit() {
    let mut cascade = zeroed::<VdCascade>();
    let mut err = error();
    assert_eq!(
        unsafe { vd_cascade_init(&mut *cascade, &params(), &mut err) },
        VdStatus::Ok
    );
    let mut direct = CascadeController::<f32>::new(CascadeParams::default()).unwrap();
    for k in 0..200u32 {
        let s = k as f32 * 1e-3;
        let q = UnitQuaternion::from_euler_angles(0.1 * s, -0.05, 0.2 * s);
        let state = VehicleState {
            position: Vector3::new(0.3 + s, -0.2, -1.8 - s),
            velocity: Vector3::new(0.1, s, -0.05),
            attitude: q,
            body_rate: Vector3::new(0.2, -0.1 * s, 0.05),
        };
        let reference = TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.1);
        let c_state = VdVehicleState {
            position: vec3(state.position.into()),
            velocity: vec3(state.velocity.into()),
            attitude: VdQuat {
                w: q.w,
                x: q.i,
                y: q.j,
                z: q.k,
            },
            body_rate: vec3(state.body_rate.into()),
        };
        let c_ref = VdTrajectoryPoint {
            position: vec3([0.0, 0.0, -2.0]),
            velocity: VdVec3::default(),
            acceleration: VdVec3::default(),
            jerk: VdVec3::default(),
            yaw: 0.1,
            yaw_rate: 0.0,
        };
        if k % 5 == 0 {
            let want = direct.translational_tick(&reference, &state, 0.01).unwrap();
            let mut got = VdTranslationalOutput::default();
            let status = unsafe {
                vd_cascade_translational_tick(
                    &mut *cascade,
                    &c_ref,
                    &c_state,
                    0.01,
                    &mut got,
                    &mut err,
                )
            };
            assert_eq!(status, VdStatus::Ok);
            assert_eq!(got.thrust.to_bits(), want.terms.thrust.to_bits());
            assert_eq!(got.lift_loss.to_bits(), want.lift_loss.to_bits());
            assert_eq!(got.force.z.to_bits(), want.terms.force.z.to_bits());
            assert_eq!(
                got.euler_setpoint.y.to_bits(),
                want.reference.euler.y.to_bits()
            );
        }
        let want = direct
            .rotational_tick(&state.attitude, &state.body_rate, 0.002)
            .unwrap();
        let mut got = VdRotationalOutput::default();
        let status = unsafe {
            vd_cascade_rotational_tick(
                &mut *cascade,
                &c_state.attitude,
                &c_state.body_rate,
                0.002,
                &mut got,
                &mut err,
            )
        };
        assert_eq!(status, VdStatus::Ok);
        for (a, b) in got.commands.iter().zip(want.allocation.commands.iter()) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        let tau = want.observer.unwrap().torque;
        assert_eq!(got.torque_disturbance.x.to_bits(), tau.x.to_bits());
        assert_eq!(
            got.collective.to_bits(),
            want.allocation.collective.to_bits()
        );
    }
}

#[test]
fn null_pointers_and_uninitialised_storage_are_typed_errors() {
    let mut err = error();
    let p = params();
    let mut out = VdRotationalOutput::default();
    let q = VdQuat::default();
    let w = VdVec3::default();
    unsafe {
        assert_eq!(vd_cascade_params_default(null_mut()), VdStatus::NullPointer);
        assert_eq!(
            vd_cascade_init(null_mut(), &p, &mut err),
            VdStatus::NullPointer
        );
        assert_eq!(field(&err), "cascade");
        let mut cascade = zeroed::<VdCascade>();
        assert_eq!(
            vd_cascade_init(&mut *cascade, null(), null_mut()),
            VdStatus::NullPointer
        );
        // never initialised: all zero, no tag
        assert_eq!(
            vd_cascade_rotational_tick(&mut *cascade, &q, &w, 0.002, &mut out, &mut err),
            VdStatus::NotInitialised
        );
        assert_eq!(vd_cascade_init(&mut *cascade, &p, null_mut()), VdStatus::Ok);
        for (attitude, rate, output) in [
            (null(), &w as *const _, &mut out as *mut _),
            (&q as *const _, null(), &mut out as *mut _),
            (&q as *const _, &w as *const _, null_mut()),
        ] {
            assert_eq!(
                vd_cascade_rotational_tick(
                    &mut *cascade,
                    attitude,
                    rate,
                    0.002,
                    output,
                    null_mut()
                ),
                VdStatus::NullPointer
            );
        }
        let mut vdo = zeroed::<VdVdo>();
        let mut vout = VdVdoOutput::default();
        assert_eq!(
            vd_vdo_update(&mut *vdo, null(), &mut vout, null_mut()),
            VdStatus::NullPointer
        );
        let input = VdForceObserverInput {
            velocity: w,
            attitude: q,
            body_rate: w,
            applied_thrust: 27.0,
            dt: 0.01,
        };
        assert_eq!(
            vd_vdo_update(&mut *vdo, &input, &mut vout, null_mut()),
            VdStatus::NotInitialised
        );
    }
}

#[test]
fn bad_inputs_are_reported_with_field_and_value() {
    let mut err = error();
    let mut cascade = zeroed::<VdCascade>();
    let mut p = params();
    p.smo_l1 = -1.0;
    assert_eq!(
        unsafe { vd_cascade_init(&mut *cascade, &p, &mut err) },
        VdStatus::InvalidParameter
    );
    assert_eq!(err.status, VdStatus::InvalidParameter as u32);
    assert_eq!(field(&err), "smo.l1");
    assert_eq!(err.value, -1.0);
    let mut p = params();
    p.force_observer = 17;
    assert_eq!(
        unsafe { vd_cascade_params_validate(&p, &mut err) },
        VdStatus::InvalidParameter
    );
    assert_eq!((field(&err).as_str(), err.value), ("force_observer", 17.0));
    let mut p = params();
    p.smo_enabled = 2;
    assert_eq!(
        unsafe { vd_cascade_params_validate(&p, &mut err) },
        VdStatus::InvalidParameter
    );
    assert_eq!(field(&err), "smo_enabled");

    // a tick with a non-unit quaternion and a bad time step; nothing is written
    assert_eq!(
        unsafe { vd_cascade_init(&mut *cascade, &params(), &mut err) },
        VdStatus::Ok
    );
    let q = VdQuat {
        w: 2.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };
    let mut out = VdRotationalOutput {
        collective: 123.0,
        ..Default::default()
    };
    let w = VdVec3::default();
    let status =
        unsafe { vd_cascade_rotational_tick(&mut *cascade, &q, &w, 0.002, &mut out, &mut err) };
    assert_eq!(status, VdStatus::NotUnitQuaternion);
    assert_eq!(err.value, 2.0);
    assert_eq!(out.collective, 123.0);
    let status = unsafe {
        vd_cascade_rotational_tick(
            &mut *cascade,
            &VdQuat::default(),
            &w,
            -1.0,
            &mut out,
            &mut err,
        )
    };
    assert_eq!(status, VdStatus::InvalidTimeStep);

    let mut msg = [0 as std::ffi::c_char; 64];
    let n = unsafe { vd_error_message(&err, msg.as_mut_ptr(), msg.len()) };
    let text = unsafe { CStr::from_ptr(msg.as_ptr()) }.to_str().unwrap();
    assert_eq!(text, "invalid_time_step: dt = -1");
    assert_eq!(n, text.len());
    // truncated to the buffer, NUL-terminated, full length returned
    let mut short = [0x55 as std::ffi::c_char; 8];
    let n = unsafe { vd_error_message(&err, short.as_mut_ptr(), short.len()) };
    assert_eq!(n, text.len());
    let cut = unsafe { CStr::from_ptr(short.as_ptr()) }.to_str().unwrap();
    assert_eq!(cut, &text[..7]);
    let name = unsafe { CStr::from_ptr(vd_status_name(12345)) };
    assert_eq!(name.to_str().unwrap(), "unknown");
}

#[test]
fn standalone_observers_match_the_core_observers() {
    let mut vdo = zeroed::<VdVdo>();
    let vp = VdVdoParams {
        gain: 1.0,
        initial_estimate: 0.0,
        literal: 0,
        mass: 2.8,
        gravity: 9.81,
    };
    assert_eq!(
        unsafe { vd_vdo_init(&mut *vdo, &vp, null_mut()) },
        VdStatus::Ok
    );
    let mut core = vd_core::VoltageDropObserver::<f32>::new(
        vd_core::VdoParams::default(),
        vd_core::VdoVariant::Corrected,
        2.8,
        9.81,
    )
    .unwrap();
    let mut smo = zeroed::<VdSmo>();
    let sp = VdSmoParams {
        l1: 5.0,
        l2: 10.0,
        l3: 5.0,
        inertia: [0.045, 0.0, 0.0, 0.0, 0.045, 0.0, 0.0, 0.0, 0.08],
    };
    assert_eq!(
        unsafe { vd_smo_init(&mut *smo, &sp, null_mut()) },
        VdStatus::Ok
    );
    let mut core_smo = vd_core::SlidingModeObserver::<f32>::new(
        vd_core::SmoParams::default(),
        vd_core::VehicleParams::<f32>::default().inertia,
    )
    .unwrap();
    for k in 0..100 {
        let v = [0.01 * k as f32, 0.0, -0.02 * k as f32];
        let q = UnitQuaternion::new_normalize(Quaternion::new(1.0, 0.01, 0.0, 0.0));
        let input = VdForceObserverInput {
            velocity: vec3(v),
            attitude: VdQuat {
                w: q.w,
                x: q.i,
                y: q.j,
                z: q.k,
            },
            body_rate: vec3([0.1, 0.0, 0.0]),
            applied_thrust: 25.0,
            dt: 0.01,
        };
        let mut out = VdVdoOutput::default();
        assert_eq!(
            unsafe { vd_vdo_update(&mut *vdo, &input, &mut out, null_mut()) },
            VdStatus::Ok
        );
        let want = core
            .update(&vd_core::ForceObserverInput {
                velocity: Vector3::from(v),
                attitude: q,
                body_rate: Vector3::new(0.1, 0.0, 0.0),
                applied_thrust: 25.0,
                dt: 0.01,
            })
            .unwrap();
        assert_eq!(out.lift_loss.to_bits(), want.lift_loss.to_bits());

        let si = VdSmoInput {
            body_rate: vec3([0.1 * k as f32 * 0.01, -0.05, 0.0]),
            applied_torque: vec3([0.01, 0.0, -0.02]),
            dt: 0.002,
        };
        let mut so = VdSmoOutput::default();
        assert_eq!(
            unsafe { vd_smo_update(&mut *smo, &si, &mut so, null_mut()) },
            VdStatus::Ok
        );
        let want = core_smo
            .update(&vd_core::SmoInput {
                body_rate: Vector3::new(0.1 * k as f32 * 0.01, -0.05, 0.0),
                applied_torque: Vector3::new(0.01, 0.0, -0.02),
                dt: 0.002,
            })
            .unwrap();
        assert_eq!(so.torque.x.to_bits(), want.torque.x.to_bits());
        assert_eq!(so.rate_estimate.y.to_bits(), want.rate_estimate.y.to_bits());
    }
}
