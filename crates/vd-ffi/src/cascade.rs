//! The cascade controller: [`VdCascadeParams`], its outputs and the `vd_cascade_*` functions.

use vd_core::nalgebra::Matrix3;
use vd_core::{
    CascadeController, CascadeParams, ForceObserver, LiftLossAxis, NdoParams, SmoParams,
    StaleStateParams, TorqueObserver, TrajectoryPoint, VdoParams, VdoVariant, VehicleState,
};

use crate::status::{VdError, VdStatus, fail, flag};
use crate::storage::{VdCascade, emplace, object};
use crate::types::{VdQuat, VdTrajectoryPoint, VdVec3, VdVehicleState, c3, cq, quat, v3};

/// Force observer choice (`VdCascadeParams.force_observer`): the paper's baseline (none).
pub const VD_FORCE_OBSERVER_NONE: u32 = 0;
/// The voltage drop observer, corrected form (the default; docs/DESIGN.md §4.3).
pub const VD_FORCE_OBSERVER_VDO: u32 = 1;
/// The voltage drop observer as printed in the paper.
pub const VD_FORCE_OBSERVER_VDO_LITERAL: u32 = 2;
/// The nonlinear disturbance observer.
pub const VD_FORCE_OBSERVER_NDO: u32 = 3;

/// The cascade's parameters: the paper's (vd-core `CascadeParams`), flattened. Fill it with
/// `vd_cascade_params_default` and change what differs. Matrices are row-major.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdCascadeParams {
    /// Mass `m` (kg).
    pub mass: f32,
    /// Gravitational acceleration `g` (m/s²).
    pub gravity: f32,
    /// Inertia `J`, body frame (kg m², row-major, symmetric positive definite).
    pub inertia: [f32; 9],
    /// Position gain `K_p` (diagonal, s⁻²).
    pub kp: VdVec3,
    /// Velocity gain `K_v` (diagonal, s⁻¹).
    pub kv: VdVec3,
    /// Position-error integral gain `K_i` (diagonal, s⁻³; 0 disables the integrator).
    pub ki: VdVec3,
    /// Anti-windup bound of `|K_i ∫e_p|` per axis (m/s²).
    pub position_integral_limit: VdVec3,
    /// `VD_FORCE_OBSERVER_*`.
    pub force_observer: u32,
    /// VDO bandwidth `λ` (s⁻¹).
    pub vdo_gain: f32,
    /// VDO initial estimate `Δf̂₀` (N).
    pub vdo_initial_estimate: f32,
    /// NDO gains `l` (s⁻¹).
    pub ndo_gain: VdVec3,
    /// NDO initial estimate `ΔF̂₀` (N, earth frame).
    pub ndo_initial_estimate: VdVec3,
    /// Smallest `‖F_d‖` that defines a thrust direction (N).
    pub min_force: f32,
    /// Smallest `1 + c` accepted by the attitude reference (dimensionless).
    pub inverted_margin: f32,
    /// Smallest `A² + B²` accepted by the attitude reference (dimensionless).
    pub yaw_margin: f32,
    /// Attitude gain `K_η` (diagonal, s⁻¹).
    pub k_eta: VdVec3,
    /// Rate proportional gain `K_pp` (diagonal, s⁻¹).
    pub kpp: VdVec3,
    /// Rate integral gain `K_ii` (diagonal, s⁻²).
    pub kii: VdVec3,
    /// Delay after the first rotational tick before the rate integrator starts (s).
    pub integrator_delay: f32,
    /// Per-axis bound of `∫e_q` (rad).
    pub rate_integral_limit: VdVec3,
    /// 1: the fixed-time sliding mode observer compensates the torque disturbance; 0: none.
    pub smo_enabled: u8,
    /// SMO `l1` ((rad/s)^½/s).
    pub smo_l1: f32,
    /// SMO `l2` (1/(rad s)).
    pub smo_l2: f32,
    /// SMO `l3` (rad/s²).
    pub smo_l3: f32,
    /// Arm length `l` (m).
    pub arm_length: f32,
    /// Rotor thrust coefficient `k_T`, `T = k_T ω²` (N s²).
    pub thrust_coefficient: f32,
    /// Rotor drag-torque coefficient `k_Q`, `Q = k_Q ω²` (N m s²).
    pub torque_coefficient: f32,
    /// ESC/motor speed constant `K_v` (rad/s per unit command per volt).
    pub speed_constant: f32,
    /// Bus voltage `V_ref` of the ESC map (V).
    pub reference_voltage: f32,
    /// Lowest normalised ESC command `u_min` (dimensionless, `[0, 1)`).
    pub command_min: f32,
    /// Highest normalised ESC command `u_max` (dimensionless, `(u_min, 1]`).
    pub command_max: f32,
    /// 1: reject a state estimate repeated bit for bit (frozen estimator); 0: accept it.
    pub stale_state_enabled: u8,
    /// Identical estimates in a row that are still accepted.
    pub stale_state_tolerated_repeats: u32,
}

/// Everything the C caller gets from a translational tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VdTranslationalOutput {
    /// Collective thrust command `f` (N, ≥ 0).
    pub thrust: f32,
    /// Lift-loss estimate along the current thrust axis `Δf̂` (N; 0 without a force observer).
    pub lift_loss: f32,
    /// Collective thrust the observer was told acted over the last interval (N).
    pub applied_thrust: f32,
    /// Desired force `F_d = m a_d − ΔF̂`, earth frame NED (N).
    pub force: VdVec3,
    /// Disturbance compensation `ΔF̂`, earth frame NED (N).
    pub disturbance: VdVec3,
    /// Desired acceleration `a_d`, with `−g e3` (m/s², NED).
    pub acceleration: VdVec3,
    /// Position error `e_p = p_d − p` (m).
    pub position_error: VdVec3,
    /// Velocity error `e_v = v_d − v` (m/s).
    pub velocity_error: VdVec3,
    /// Desired attitude `q_d`, body → earth.
    pub attitude_setpoint: VdQuat,
    /// Desired Euler angles `η_d` = roll, pitch, yaw (rad, ZYX).
    pub euler_setpoint: VdVec3,
    /// Desired body rate `ω_d`, FRD (rad/s).
    pub body_rate_setpoint: VdVec3,
    /// Mass used by the law (kg).
    pub effective_mass: f32,
}

/// Saturation bit of `VdRotationalOutput.saturation`: the roll/pitch torque was scaled down.
pub const VD_SATURATION_ROLL_PITCH: u32 = 1;
/// The collective thrust differs from the request.
pub const VD_SATURATION_COLLECTIVE: u32 = 2;
/// The yaw torque was scaled down.
pub const VD_SATURATION_YAW: u32 = 4;

/// Everything the C caller gets from a rotational tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VdRotationalOutput {
    /// Normalised ESC commands `u_1 … u_8` in `[u_min, u_max]` (dimensionless; rotor order of
    /// vd-core's coaxial X8 geometry).
    pub commands: [f32; 8],
    /// Rotor thrusts `T_i` (N).
    pub rotor_thrusts: [f32; 8],
    /// Rotor speeds `ω_i` (rad/s).
    pub rotor_speeds: [f32; 8],
    /// Collective thrust actually allocated `Σ T_i` (N).
    pub collective: f32,
    /// Body torque actually allocated, FRD (N m).
    pub torque: VdVec3,
    /// Desired torque `τ_d` of the law, FRD (N m).
    pub torque_setpoint: VdVec3,
    /// SMO torque-disturbance estimate `τ̂_dis`, FRD (N m; zero without the SMO).
    pub torque_disturbance: VdVec3,
    /// Measured Euler angles `η` (rad, ZYX).
    pub euler: VdVec3,
    /// Attitude error `e_η` (rad, wrapped).
    pub attitude_error: VdVec3,
    /// Rate error `e_q` (rad/s).
    pub rate_error: VdVec3,
    /// Collective thrust requested from allocation (N).
    pub thrust_command: f32,
    /// `VD_SATURATION_*` bits.
    pub saturation: u32,
}

impl VdCascadeParams {
    /// vd-core's defaults (the paper's values, corrected VDO, SMO on).
    pub fn from_core(p: &CascadeParams<f32>) -> Self {
        let (vdo_gain, vdo_initial_estimate, force_observer) = match p.force_observer {
            ForceObserver::Vdo {
                params, variant, ..
            } => (
                params.gain,
                params.initial_estimate,
                match variant {
                    VdoVariant::Corrected => VD_FORCE_OBSERVER_VDO,
                    VdoVariant::PaperLiteral => VD_FORCE_OBSERVER_VDO_LITERAL,
                },
            ),
            ForceObserver::Ndo(_) => (1.0, 0.0, VD_FORCE_OBSERVER_NDO),
            ForceObserver::None => (1.0, 0.0, VD_FORCE_OBSERVER_NONE),
        };
        let ndo = match p.force_observer {
            ForceObserver::Ndo(n) => n,
            _ => NdoParams::default(),
        };
        let (smo_enabled, smo) = match p.torque_observer {
            TorqueObserver::Smo(s) => (1, s),
            TorqueObserver::None => (0, SmoParams::default()),
        };
        let j = p.vehicle.inertia;
        let a = &p.allocation;
        Self {
            mass: p.vehicle.mass,
            gravity: p.vehicle.gravity,
            inertia: [
                j.m11, j.m12, j.m13, j.m21, j.m22, j.m23, j.m31, j.m32, j.m33,
            ],
            kp: c3(&p.translational.kp),
            kv: c3(&p.translational.kv),
            ki: c3(&p.translational.ki),
            position_integral_limit: c3(&p.translational.integral_limit),
            force_observer,
            vdo_gain,
            vdo_initial_estimate,
            ndo_gain: c3(&ndo.gain),
            ndo_initial_estimate: c3(&ndo.initial_estimate),
            min_force: p.attitude_reference.min_force,
            inverted_margin: p.attitude_reference.inverted_margin,
            yaw_margin: p.attitude_reference.yaw_margin,
            k_eta: c3(&p.rotational.k_eta),
            kpp: c3(&p.rotational.kpp),
            kii: c3(&p.rotational.kii),
            integrator_delay: p.rotational.integrator_delay,
            rate_integral_limit: c3(&p.rotational.integral_limit),
            smo_enabled,
            smo_l1: smo.l1,
            smo_l2: smo.l2,
            smo_l3: smo.l3,
            arm_length: a.arm_length,
            thrust_coefficient: a.thrust_coefficient,
            torque_coefficient: a.torque_coefficient,
            speed_constant: a.speed_constant,
            reference_voltage: a.reference_voltage,
            command_min: a.command_min,
            command_max: a.command_max,
            stale_state_enabled: u8::from(p.stale_state.enabled),
            stale_state_tolerated_repeats: p.stale_state.tolerated_repeats,
        }
    }

    /// The vd-core parameters (checked with their `validate()`), or the first invalid field.
    pub fn to_core(&self) -> Result<CascadeParams<f32>, VdError> {
        let mut p = CascadeParams::<f32>::default();
        let i = &self.inertia;
        p.vehicle.mass = self.mass;
        p.vehicle.gravity = self.gravity;
        p.vehicle.inertia = Matrix3::new(i[0], i[1], i[2], i[3], i[4], i[5], i[6], i[7], i[8]);
        p.translational.kp = v3(&self.kp);
        p.translational.kv = v3(&self.kv);
        p.translational.ki = v3(&self.ki);
        p.translational.integral_limit = v3(&self.position_integral_limit);
        let vdo = |variant| ForceObserver::Vdo {
            params: VdoParams {
                gain: self.vdo_gain,
                initial_estimate: self.vdo_initial_estimate,
            },
            variant,
            lift_loss_axis: LiftLossAxis::Current,
        };
        p.force_observer = match self.force_observer {
            VD_FORCE_OBSERVER_NONE => ForceObserver::None,
            VD_FORCE_OBSERVER_VDO => vdo(VdoVariant::Corrected),
            VD_FORCE_OBSERVER_VDO_LITERAL => vdo(VdoVariant::PaperLiteral),
            VD_FORCE_OBSERVER_NDO => ForceObserver::Ndo(NdoParams {
                gain: v3(&self.ndo_gain),
                initial_estimate: v3(&self.ndo_initial_estimate),
            }),
            other => {
                return Err(VdError::new(
                    VdStatus::InvalidParameter,
                    "force_observer",
                    f64::from(other),
                ));
            }
        };
        p.attitude_reference.min_force = self.min_force;
        p.attitude_reference.inverted_margin = self.inverted_margin;
        p.attitude_reference.yaw_margin = self.yaw_margin;
        p.rotational.k_eta = v3(&self.k_eta);
        p.rotational.kpp = v3(&self.kpp);
        p.rotational.kii = v3(&self.kii);
        p.rotational.integrator_delay = self.integrator_delay;
        p.rotational.integral_limit = v3(&self.rate_integral_limit);
        p.torque_observer = if flag("smo_enabled", self.smo_enabled)? {
            TorqueObserver::Smo(SmoParams {
                l1: self.smo_l1,
                l2: self.smo_l2,
                l3: self.smo_l3,
            })
        } else {
            TorqueObserver::None
        };
        let a = &mut p.allocation;
        a.arm_length = self.arm_length;
        a.thrust_coefficient = self.thrust_coefficient;
        a.torque_coefficient = self.torque_coefficient;
        a.speed_constant = self.speed_constant;
        a.reference_voltage = self.reference_voltage;
        a.command_min = self.command_min;
        a.command_max = self.command_max;
        p.stale_state = StaleStateParams {
            enabled: flag("stale_state_enabled", self.stale_state_enabled)?,
            tolerated_repeats: self.stale_state_tolerated_repeats,
        };
        p.validate().map_err(|e| VdError::from_core(&e))?;
        Ok(p)
    }
}

/// Fills `*params` with the defaults: the paper's values, the corrected VDO and the SMO.
///
/// # Safety
/// `params` is null or points to a writable `VdCascadeParams`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vd_cascade_params_default(params: *mut VdCascadeParams) -> VdStatus {
    // SAFETY: the caller's contract.
    match unsafe { params.as_mut() } {
        Some(p) => {
            *p = VdCascadeParams::from_core(&CascadeParams::default());
            VdStatus::Ok
        }
        None => VdStatus::NullPointer,
    }
}

/// Checks `*params` as `vd_cascade_init` does, without building anything.
///
/// # Safety
/// `params` is null or points to a `VdCascadeParams`; `error` is null or points to a writable
/// `VdError`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vd_cascade_params_validate(
    params: *const VdCascadeParams,
    error: *mut VdError,
) -> VdStatus {
    // SAFETY: the caller's contract.
    let Some(params) = (unsafe { params.as_ref() }) else {
        return fail(
            error,
            VdError::new(VdStatus::NullPointer, "params", f64::NAN),
        );
    };
    match params.to_core() {
        Ok(_) => VdStatus::Ok,
        Err(e) => fail(error, e),
    }
}

/// Builds a cascade controller from `*params` into `*cascade` (any previous content is
/// overwritten). On failure `*cascade` is left as it was.
///
/// # Safety
/// `cascade` is null or points to a writable `VdCascade` not in use by another thread; `params`
/// is null or points to a `VdCascadeParams`; `error` is null or points to a writable `VdError`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vd_cascade_init(
    cascade: *mut VdCascade,
    params: *const VdCascadeParams,
    error: *mut VdError,
) -> VdStatus {
    // SAFETY: the caller's contract.
    let (Some(cascade), Some(params)) = (unsafe { cascade.as_mut() }, unsafe { params.as_ref() })
    else {
        let which = if cascade.is_null() {
            "cascade"
        } else {
            "params"
        };
        return fail(error, VdError::new(VdStatus::NullPointer, which, f64::NAN));
    };
    let built = params
        .to_core()
        .and_then(|p| CascadeController::new(p).map_err(|e| VdError::from_core(&e)));
    match built {
        Ok(c) => {
            emplace(cascade, c);
            VdStatus::Ok
        }
        Err(e) => fail(error, e),
    }
}

/// The translational tick (100 Hz in the paper): position law with the force observer, attitude
/// reference; hands `η_d`, `ω_d`, `f` to the following rotational ticks. `dt` is the time since
/// the previous translational tick (s). On failure nothing changes and `*out` is not written.
///
/// # Safety
/// Each pointer is null or points to a valid object of its type (`cascade` and `out` writable,
/// `cascade` not in use by another thread); `error` may be null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vd_cascade_translational_tick(
    cascade: *mut VdCascade,
    reference: *const VdTrajectoryPoint,
    state: *const VdVehicleState,
    dt: f32,
    out: *mut VdTranslationalOutput,
    error: *mut VdError,
) -> VdStatus {
    // SAFETY: the caller's contract.
    let (cascade, reference, state, out) = unsafe {
        (
            cascade.as_mut(),
            reference.as_ref(),
            state.as_ref(),
            out.as_mut(),
        )
    };
    let (Some(cascade), Some(r), Some(s), Some(out)) = (cascade, reference, state, out) else {
        return fail(error, VdError::new(VdStatus::NullPointer, "", f64::NAN));
    };
    let Some(c) = object(cascade) else {
        return fail(
            error,
            VdError::new(VdStatus::NotInitialised, "cascade", f64::NAN),
        );
    };
    let reference = TrajectoryPoint {
        position: v3(&r.position),
        velocity: v3(&r.velocity),
        acceleration: v3(&r.acceleration),
        jerk: v3(&r.jerk),
        yaw: r.yaw,
        yaw_rate: r.yaw_rate,
    };
    let state = VehicleState {
        position: v3(&s.position),
        velocity: v3(&s.velocity),
        attitude: quat(&s.attitude),
        body_rate: v3(&s.body_rate),
    };
    match c.translational_tick(&reference, &state, dt) {
        Ok(o) => {
            *out = VdTranslationalOutput {
                thrust: o.terms.thrust,
                lift_loss: o.lift_loss,
                applied_thrust: o.applied_thrust,
                force: c3(&o.terms.force),
                disturbance: c3(&o.terms.disturbance),
                acceleration: c3(&o.terms.acceleration),
                position_error: c3(&o.terms.position_error),
                velocity_error: c3(&o.terms.velocity_error),
                attitude_setpoint: cq(&o.reference.attitude),
                euler_setpoint: c3(&o.reference.euler),
                body_rate_setpoint: c3(&o.reference.body_rate),
                effective_mass: o.effective_mass,
            };
            VdStatus::Ok
        }
        Err(e) => fail(error, VdError::from_core(&e)),
    }
}

/// The rotational tick (500 Hz in the paper): SMO, attitude/rate law, allocation to the eight
/// ESC commands. `attitude` is the measured attitude (body → earth), `body_rate` the gyro rate
/// (rad/s, FRD), `dt` the time since the previous rotational tick (s). On failure nothing changes
/// and `*out` is not written.
///
/// # Safety
/// Each pointer is null or points to a valid object of its type (`cascade` and `out` writable,
/// `cascade` not in use by another thread); `error` may be null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vd_cascade_rotational_tick(
    cascade: *mut VdCascade,
    attitude: *const VdQuat,
    body_rate: *const VdVec3,
    dt: f32,
    out: *mut VdRotationalOutput,
    error: *mut VdError,
) -> VdStatus {
    // SAFETY: the caller's contract.
    let (cascade, attitude, body_rate, out) = unsafe {
        (
            cascade.as_mut(),
            attitude.as_ref(),
            body_rate.as_ref(),
            out.as_mut(),
        )
    };
    let (Some(cascade), Some(q), Some(w), Some(out)) = (cascade, attitude, body_rate, out) else {
        return fail(error, VdError::new(VdStatus::NullPointer, "", f64::NAN));
    };
    let Some(c) = object(cascade) else {
        return fail(
            error,
            VdError::new(VdStatus::NotInitialised, "cascade", f64::NAN),
        );
    };
    match c.rotational_tick(&quat(q), &v3(w), dt) {
        Ok(o) => {
            let a = &o.allocation;
            let s = &a.saturation;
            let torque_disturbance = o.observer.map(|s| s.torque).unwrap_or_default();
            *out = VdRotationalOutput {
                commands: a.commands.into(),
                rotor_thrusts: a.thrusts.into(),
                rotor_speeds: a.rotor_speeds.into(),
                collective: a.collective,
                torque: c3(&a.torque),
                torque_setpoint: c3(&o.control.torque),
                torque_disturbance: c3(&torque_disturbance),
                euler: c3(&o.control.euler),
                attitude_error: c3(&o.control.attitude_error),
                rate_error: c3(&o.control.rate_error),
                thrust_command: o.thrust_command,
                saturation: (u32::from(s.roll_pitch) * VD_SATURATION_ROLL_PITCH)
                    | (u32::from(s.collective) * VD_SATURATION_COLLECTIVE)
                    | (u32::from(s.yaw) * VD_SATURATION_YAW),
            };
            VdStatus::Ok
        }
        Err(e) => fail(error, VdError::from_core(&e)),
    }
}
