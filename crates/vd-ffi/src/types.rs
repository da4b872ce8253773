//! The plain value types shared by the functions ([`VdVec3`], [`VdQuat`], [`VdVehicleState`],
//! [`VdTrajectoryPoint`]) and their conversions to and from vd-core's.

use vd_core::nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// A 3-vector; the unit is the field's.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VdVec3 {
    /// x (north in NED / forward in FRD).
    pub x: f32,
    /// y (east / right).
    pub y: f32,
    /// z (down / down).
    pub z: f32,
}

/// A quaternion `w + x i + y j + z k` (dimensionless); an attitude is the unit quaternion of the
/// rotation body FRD → earth NED.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdQuat {
    /// Scalar part.
    pub w: f32,
    /// i component.
    pub x: f32,
    /// j component.
    pub y: f32,
    /// k component.
    pub z: f32,
}

impl Default for VdQuat {
    /// The identity (level, heading north).
    fn default() -> Self {
        Self {
            w: 1.0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }
    }
}

/// The state estimate (what the flight stack's estimator provides).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdVehicleState {
    /// Position `p`, earth frame NED (m).
    pub position: VdVec3,
    /// Velocity `v`, earth frame NED (m/s).
    pub velocity: VdVec3,
    /// Attitude `R`, body FRD → earth NED (unit quaternion).
    pub attitude: VdQuat,
    /// Body rate `ω`, body frame FRD (rad/s).
    pub body_rate: VdVec3,
}

/// One sample of the desired trajectory, earth frame NED.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdTrajectoryPoint {
    /// Desired position `p_d` (m).
    pub position: VdVec3,
    /// Desired velocity `v_d` (m/s).
    pub velocity: VdVec3,
    /// Desired acceleration `p̈_d` (m/s²).
    pub acceleration: VdVec3,
    /// Desired jerk `p⃛_d` (m/s³; the attitude-rate feed-forward).
    pub jerk: VdVec3,
    /// Desired yaw `ψ_d` (rad).
    pub yaw: f32,
    /// Desired yaw rate `ψ̇_d` (rad/s).
    pub yaw_rate: f32,
}

pub(crate) fn v3(v: &VdVec3) -> Vector3<f32> {
    Vector3::new(v.x, v.y, v.z)
}

pub(crate) fn c3(v: &Vector3<f32>) -> VdVec3 {
    VdVec3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

pub(crate) fn quat(q: &VdQuat) -> UnitQuaternion<f32> {
    // not normalised here: the ticks check the norm (NotUnitQuaternion) and use it as given
    UnitQuaternion::new_unchecked(Quaternion::new(q.w, q.x, q.y, q.z))
}

pub(crate) fn cq(q: &UnitQuaternion<f32>) -> VdQuat {
    VdQuat {
        w: q.w,
        x: q.i,
        y: q.j,
        z: q.k,
    }
}
