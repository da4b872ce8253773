//! The stand-alone observers: the voltage drop observer (`vd_vdo_*`) and the sliding mode
//! observer (`vd_smo_*`).

use vd_core::nalgebra::Matrix3;
use vd_core::{
    ForceObserverInput, SlidingModeObserver, SmoInput, SmoParams, VdoParams, VdoVariant,
    VoltageDropObserver,
};

use crate::status::{VdError, VdStatus, fail, flag};
use crate::storage::{VdSmo, VdVdo, emplace, object};
use crate::types::{VdQuat, VdVec3, c3, quat, v3};

/// Parameters of a stand-alone voltage drop observer.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdVdoParams {
    /// Bandwidth `λ` (s⁻¹).
    pub gain: f32,
    /// Initial estimate `Δf̂₀` (N).
    pub initial_estimate: f32,
    /// 1: the paper's equation as printed; 0: the corrected form (docs/DESIGN.md §4.3).
    pub literal: u8,
    /// Vehicle mass `m` (kg).
    pub mass: f32,
    /// Gravitational acceleration `g` (m/s²).
    pub gravity: f32,
}

/// One sample for a force observer.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdForceObserverInput {
    /// Measured velocity, earth frame NED (m/s).
    pub velocity: VdVec3,
    /// Measured attitude, body → earth.
    pub attitude: VdQuat,
    /// Measured body rate, FRD (rad/s).
    pub body_rate: VdVec3,
    /// Collective thrust applied over the interval that ends now (N).
    pub applied_thrust: f32,
    /// Length of that interval (s).
    pub dt: f32,
}

/// What a VDO update computed.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VdVdoOutput {
    /// Lift-loss estimate `Δf̂` (N, positive = lift lost).
    pub lift_loss: f32,
    /// Force-disturbance estimate `ΔF̂ = Δf̂ Θ`, earth frame (N).
    pub force: VdVec3,
    /// Thrust axis `Θ = R e3`, earth frame (unit).
    pub thrust_axis: VdVec3,
}

/// Builds a voltage drop observer into `*vdo`.
///
/// # Safety
/// `vdo` is null or points to a writable `VdVdo`; `params` is null or points to a `VdVdoParams`;
/// `error` may be null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vd_vdo_init(
    vdo: *mut VdVdo,
    params: *const VdVdoParams,
    error: *mut VdError,
) -> VdStatus {
    // SAFETY: the caller's contract.
    let (Some(vdo), Some(p)) = (unsafe { vdo.as_mut() }, unsafe { params.as_ref() }) else {
        return fail(error, VdError::new(VdStatus::NullPointer, "", f64::NAN));
    };
    let variant = match flag("literal", p.literal) {
        Ok(true) => VdoVariant::PaperLiteral,
        Ok(false) => VdoVariant::Corrected,
        Err(e) => return fail(error, e),
    };
    let params = VdoParams {
        gain: p.gain,
        initial_estimate: p.initial_estimate,
    };
    match VoltageDropObserver::new(params, variant, p.mass, p.gravity) {
        Ok(o) => {
            emplace(vdo, o);
            VdStatus::Ok
        }
        Err(e) => fail(error, VdError::from_core(&e)),
    }
}

/// One VDO update (the first sample initialises it).
///
/// # Safety
/// Each pointer is null or points to a valid object of its type (`vdo`, `out` writable); `error`
/// may be null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vd_vdo_update(
    vdo: *mut VdVdo,
    input: *const VdForceObserverInput,
    out: *mut VdVdoOutput,
    error: *mut VdError,
) -> VdStatus {
    // SAFETY: the caller's contract.
    let (vdo, input, out) = unsafe { (vdo.as_mut(), input.as_ref(), out.as_mut()) };
    let (Some(vdo), Some(i), Some(out)) = (vdo, input, out) else {
        return fail(error, VdError::new(VdStatus::NullPointer, "", f64::NAN));
    };
    let Some(o) = object(vdo) else {
        return fail(
            error,
            VdError::new(VdStatus::NotInitialised, "vdo", f64::NAN),
        );
    };
    let input = ForceObserverInput {
        velocity: v3(&i.velocity),
        attitude: quat(&i.attitude),
        body_rate: v3(&i.body_rate),
        applied_thrust: i.applied_thrust,
        dt: i.dt,
    };
    match o.update(&input) {
        Ok(r) => {
            *out = VdVdoOutput {
                lift_loss: r.lift_loss,
                force: c3(&r.force),
                thrust_axis: c3(&r.thrust_axis),
            };
            VdStatus::Ok
        }
        Err(e) => fail(error, VdError::from_core(&e)),
    }
}

/// Parameters of a stand-alone sliding mode observer.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdSmoParams {
    /// `l1` ((rad/s)^½/s).
    pub l1: f32,
    /// `l2` (1/(rad s)).
    pub l2: f32,
    /// `l3` (rad/s²).
    pub l3: f32,
    /// Inertia `J`, body frame (kg m², row-major).
    pub inertia: [f32; 9],
}

/// One sample for the SMO.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdSmoInput {
    /// Measured body rate, FRD (rad/s).
    pub body_rate: VdVec3,
    /// Torque applied over the interval that ends now (the allocated torque), FRD (N m).
    pub applied_torque: VdVec3,
    /// Length of that interval (s).
    pub dt: f32,
}

/// What an SMO update computed.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VdSmoOutput {
    /// Torque-disturbance estimate `τ̂_dis = J ξ2`, FRD (N m).
    pub torque: VdVec3,
    /// Sliding variable `e1 = μ − ω` (rad/s).
    pub error: VdVec3,
    /// Rate estimate `μ` (rad/s).
    pub rate_estimate: VdVec3,
}

/// Builds a sliding mode observer into `*smo`.
///
/// # Safety
/// `smo` is null or points to a writable `VdSmo`; `params` is null or points to a `VdSmoParams`;
/// `error` may be null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vd_smo_init(
    smo: *mut VdSmo,
    params: *const VdSmoParams,
    error: *mut VdError,
) -> VdStatus {
    // SAFETY: the caller's contract.
    let (Some(smo), Some(p)) = (unsafe { smo.as_mut() }, unsafe { params.as_ref() }) else {
        return fail(error, VdError::new(VdStatus::NullPointer, "", f64::NAN));
    };
    let i = &p.inertia;
    let inertia = Matrix3::new(i[0], i[1], i[2], i[3], i[4], i[5], i[6], i[7], i[8]);
    let params = SmoParams {
        l1: p.l1,
        l2: p.l2,
        l3: p.l3,
    };
    match SlidingModeObserver::new(params, inertia) {
        Ok(o) => {
            emplace(smo, o);
            VdStatus::Ok
        }
        Err(e) => fail(error, VdError::from_core(&e)),
    }
}

/// One SMO update (the first sample initialises it).
///
/// # Safety
/// Each pointer is null or points to a valid object of its type (`smo`, `out` writable); `error`
/// may be null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vd_smo_update(
    smo: *mut VdSmo,
    input: *const VdSmoInput,
    out: *mut VdSmoOutput,
    error: *mut VdError,
) -> VdStatus {
    // SAFETY: the caller's contract.
    let (smo, input, out) = unsafe { (smo.as_mut(), input.as_ref(), out.as_mut()) };
    let (Some(smo), Some(i), Some(out)) = (smo, input, out) else {
        return fail(error, VdError::new(VdStatus::NullPointer, "", f64::NAN));
    };
    let Some(o) = object(smo) else {
        return fail(
            error,
            VdError::new(VdStatus::NotInitialised, "smo", f64::NAN),
        );
    };
    let input = SmoInput {
        body_rate: v3(&i.body_rate),
        applied_torque: v3(&i.applied_torque),
        dt: i.dt,
    };
    match o.update(&input) {
        Ok(r) => {
            *out = VdSmoOutput {
                torque: c3(&r.torque),
                error: c3(&r.error),
                rate_estimate: c3(&r.rate_estimate),
            };
            VdStatus::Ok
        }
        Err(e) => fail(error, VdError::from_core(&e)),
    }
}
