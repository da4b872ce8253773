//! 6-DoF rigid body with a quaternion attitude, integrated with classical RK4 (docs/DESIGN.md §5).
//!
//! Frames: earth NED (position `p`, velocity `v`), body FRD (body rate `ω`, body force `F_b`,
//! torque
//! `τ`); the attitude `q` maps body to earth (`R = R(q)`). With mass `m` (kg), inertia `J` (kg m²)
//! and
//! gravity `g` (m/s²) along earth `+z`:
//!
//! * `ṗ = v` (m/s)
//! * `m v̇ = R F_b + F_e + m g e3` (N), `F_e` an optional earth-frame external force
//! * `J ω̇ = −ω × J ω + τ` (N m)
//! * `q̇ = ½ q ⊗ [0, ω]`
//!
//! Inputs are held constant over a step. The quaternion is integrated as a plain 4-vector (the
//! rotation inside a stage uses its normalised value) and renormalised after every step.
//! There is no ground contact and no aerodynamic drag.

use nalgebra::{Matrix3, Quaternion, SVector, UnitQuaternion, Vector3};

use super::config::VehicleConfig;
use crate::error::{Result, SimError, check_time_step};

/// Length of the packed state `[p, v, q (w, x, y, z), ω]`.
pub const STATE_LEN: usize = 13;

/// Packed rigid-body state `[p (m), v (m/s), q (w, x, y, z), ω (rad/s)]`.
pub type StateVector = SVector<f64, STATE_LEN>;

/// Kinematic state of the body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBodyState {
    /// Position of the centre of mass, earth NED (m).
    pub position: Vector3<f64>,
    /// Velocity of the centre of mass, earth NED (m/s).
    pub velocity: Vector3<f64>,
    /// Attitude, body FRD → earth NED.
    pub attitude: UnitQuaternion<f64>,
    /// Body angular rate, body FRD (rad/s).
    pub body_rate: Vector3<f64>,
}

impl Default for RigidBodyState {
    fn default() -> Self {
        Self::at_rest(Vector3::zeros())
    }
}

impl RigidBodyState {
    /// Level, at rest, at `position` (m, NED).
    pub fn at_rest(position: Vector3<f64>) -> Self {
        Self {
            position,
            velocity: Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
            body_rate: Vector3::zeros(),
        }
    }

    /// Packs the state as `[p, v, q (w, x, y, z), ω]`.
    pub fn to_vector(&self) -> StateVector {
        let q = self.attitude.quaternion();
        let mut x = StateVector::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&self.position);
        x.fixed_rows_mut::<3>(3).copy_from(&self.velocity);
        x[6] = q.w;
        x[7] = q.i;
        x[8] = q.j;
        x[9] = q.k;
        x.fixed_rows_mut::<3>(10).copy_from(&self.body_rate);
        x
    }

    /// [`RigidBodyState::to_vector`] as an array.
    pub(crate) fn packed(&self) -> [f64; STATE_LEN] {
        let q = self.attitude.quaternion();
        let (p, v, w) = (&self.position, &self.velocity, &self.body_rate);
        [
            p.x, p.y, p.z, v.x, v.y, v.z, q.w, q.i, q.j, q.k, w.x, w.y, w.z,
        ]
    }

    /// Unpacks `[p, v, q, ω]`, normalising the quaternion; fails on a non-finite entry or a zero
    /// quaternion.
    pub fn from_vector(x: &StateVector) -> Result<Self> {
        let x: &[f64; STATE_LEN] = &x.data.0[0];
        Self::from_array(x)
    }

    /// As [`RigidBodyState::from_vector`], from the packed components (inlined into the plant
    /// step, its caller once per step).
    #[inline(always)]
    pub(crate) fn from_array(x: &[f64; STATE_LEN]) -> Result<Self> {
        // one cheap pass; the message (which allocates) is only built on failure
        if !all_finite(x) {
            return Err(non_finite_state(x));
        }
        let q = Quaternion::new(x[6], x[7], x[8], x[9]);
        // normalises with the norm it returns (the same operations as `UnitQuaternion::from_quaternion`)
        let (attitude, n) = UnitQuaternion::new_and_get(q);
        if n.is_nan() || n <= 1e-9 {
            return Err(zero_attitude(n));
        }
        Ok(Self {
            position: Vector3::new(x[0], x[1], x[2]),
            velocity: Vector3::new(x[3], x[4], x[5]),
            attitude,
            body_rate: Vector3::new(x[10], x[11], x[12]),
        })
    }

    /// `true` if every component is finite.
    pub fn is_finite(&self) -> bool {
        let (p, v, w) = (&self.position, &self.velocity, &self.body_rate);
        let q = self.attitude.quaternion();
        all_finite(&[
            p.x, p.y, p.z, v.x, v.y, v.z, q.w, q.i, q.j, q.k, w.x, w.y, w.z,
        ])
    }
}

/// The error of a state with a non-finite component (off the hot path: it allocates).
#[cold]
#[inline(never)]
fn non_finite_state(x: &[f64; STATE_LEN]) -> SimError {
    let (i, v) = x
        .iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite())
        .map_or((0, f64::NAN), |(i, v)| (i, *v));
    SimError::invalid_input(format!("state[{i}]"), v, "a finite number")
}

/// The error of a state whose quaternion has (nearly) zero norm `n`.
#[cold]
#[inline(never)]
fn zero_attitude(n: f64) -> SimError {
    SimError::invalid_input("state.attitude norm", n, "> 0")
}

/// `true` if every element is finite: one branch-free pass (no early exit), cheap on the hot path.
///
/// `x · 0` is `±0` for a finite `x` and NaN for an infinite or NaN one, and a sum of zeros stays
/// zero while a NaN in it stays NaN; two lanes so that it maps onto packed arithmetic.
#[inline]
pub(crate) fn all_finite(xs: &[f64]) -> bool {
    let mut acc = [0.0f64; 2];
    let mut pairs = xs.chunks_exact(2);
    for p in &mut pairs {
        if let [a, b] = p {
            acc[0] += a * 0.0;
            acc[1] += b * 0.0;
        }
    }
    for a in pairs.remainder() {
        acc[0] += a * 0.0;
    }
    acc[0] + acc[1] == 0.0
}

/// Forces and torques acting on the body, held constant over a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RigidBodyInput {
    /// Force in body FRD axes (rotor thrust is `[0, 0, −f]`) (N).
    pub force_body: Vector3<f64>,
    /// External force in earth NED axes (e.g. a disturbance), gravity excluded (N).
    pub force_earth: Vector3<f64>,
    /// Torque about the centre of mass in body FRD axes (N m).
    pub torque_body: Vector3<f64>,
}

/// Mass properties and gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    mass: f64,
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    /// The diagonals of `J` and `J⁻¹` when both matrices are diagonal (the usual case).
    diagonal: Option<([f64; 3], [f64; 3])>,
    gravity: f64,
}

impl RigidBody {
    /// Builds the body from `vehicle` (validated).
    pub fn new(vehicle: &VehicleConfig) -> Result<Self> {
        vehicle.validate()?;
        let inertia = vehicle.inertia_matrix();
        let inertia_inv = inertia.cholesky().map(|c| c.inverse()).ok_or_else(|| {
            SimError::invalid_config(
                "vehicle.inertia",
                format!("{:?}", vehicle.inertia),
                "a positive-definite matrix",
            )
        })?;
        let off_diagonal_zero =
            |m: &Matrix3<f64>| (0..3).all(|i| (0..3).all(|j| i == j || m[(i, j)] == 0.0));
        let diagonal =
            (off_diagonal_zero(&inertia) && off_diagonal_zero(&inertia_inv)).then(|| {
                (
                    [inertia[(0, 0)], inertia[(1, 1)], inertia[(2, 2)]],
                    [
                        inertia_inv[(0, 0)],
                        inertia_inv[(1, 1)],
                        inertia_inv[(2, 2)],
                    ],
                )
            });
        Ok(Self {
            mass: vehicle.mass,
            inertia,
            inertia_inv,
            diagonal,
            gravity: vehicle.gravity,
        })
    }

    /// Mass `m` (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Inertia `J` (kg m²), body axes.
    pub fn inertia(&self) -> &Matrix3<f64> {
        &self.inertia
    }

    /// Gravity `g` (m/s²).
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// Time derivative of the packed state `x` under `input`.
    pub fn derivative(&self, x: &StateVector, input: &RigidBodyInput) -> StateVector {
        let x: &[f64; STATE_LEN] = &x.data.0[0];
        let mut d = [0.0; STATE_LEN];
        self.derivative_into(x, input, &mut d);
        StateVector::from(d)
    }

    /// [`RigidBody::derivative`] on packed arrays, written into `d` (no intermediate vectors).
    ///
    /// Always inlined: the plant's RK4 calls it four times per step, and inlined its inputs and
    /// outputs stay in registers (no call, no spill of the packed state).
    #[inline(always)]
    pub(crate) fn derivative_into(
        &self,
        x: &[f64; STATE_LEN],
        input: &RigidBodyInput,
        d: &mut [f64; STATE_LEN],
    ) {
        // The general expressions are `R(q) F_b`, `½ q ⊗ [0, ω]` and `J⁻¹ (τ − ω × J ω)` with
        // nalgebra's operations. The scalar forms below are those operations in the same order
        // (`UnitQuaternion::new_normalize`: the norm `√((x² + z²) + (y² + w²))` of nalgebra's
        // unrolled 4-vector dot product, then four divisions; `Vector3::cross`), dropping only the
        // terms that are products with an exact zero (a body force along z_B only, the zero scalar
        // part of `[0, ω]`, the zero off-diagonal entries of `J` and `J⁻¹`): the results are the
        // same numbers (at most the sign of an exact zero can differ), which
        // `special_forms_give_the_general_expressions_bit_for_bit` checks.
        let [_, _, _, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz] = *x;
        let f = &input.force_body;
        let (rx, ry, rz) = {
            let n = ((qx * qx + qz * qz) + (qy * qy + qw * qw)).sqrt();
            let (s, ux, uy, uz) = (qw / n, qx / n, qy / n, qz / n);
            if f.x == 0.0 && f.y == 0.0 {
                rotate_z(s, ux, uy, uz, f.z)
            } else {
                let rot = UnitQuaternion::new_unchecked(Quaternion::new(s, ux, uy, uz));
                let r = rot * f;
                (r.x, r.y, r.z)
            }
        };
        let fe = &input.force_earth;
        let m = self.mass;
        // `(R F_b + F_e) / m + [0, 0, g]`
        let acc = [
            (rx + fe.x) / m + 0.0,
            (ry + fe.y) / m + 0.0,
            (rz + fe.z) / m + self.gravity,
        ];
        // ½ q ⊗ [0, ω] (nalgebra's product without the terms of the zero scalar part)
        let qdot = [
            (-(qx * wx) - qy * wy - qz * wz) * 0.5,
            (qw * wx + qy * wz - qz * wy) * 0.5,
            (qw * wy - qx * wz + qz * wx) * 0.5,
            (qw * wz + qx * wy - qy * wx) * 0.5,
        ];
        let t = &input.torque_body;
        let wdot = match &self.diagonal {
            Some((j, j_inv)) => {
                let (jx, jy, jz) = (j[0] * wx, j[1] * wy, j[2] * wz);
                // τ − ω × J ω
                let (r0, r1, r2) = (
                    t.x - (wy * jz - wz * jy),
                    t.y - (wz * jx - wx * jz),
                    t.z - (wx * jy - wy * jx),
                );
                [j_inv[0] * r0, j_inv[1] * r1, j_inv[2] * r2]
            }
            None => {
                let w = Vector3::new(wx, wy, wz);
                let r = self.inertia_inv * (t - w.cross(&(self.inertia * w)));
                [r.x, r.y, r.z]
            }
        };
        *d = [
            vx, vy, vz, acc[0], acc[1], acc[2], qdot[0], qdot[1], qdot[2], qdot[3], wdot[0],
            wdot[1], wdot[2],
        ];
    }

    /// One RK4 step of `dt` (s) from `state` with `input` held; the quaternion is renormalised.
    /// Fails (and returns no state) on a bad `dt` or if the result is not finite.
    pub fn step(
        &self,
        state: &RigidBodyState,
        input: &RigidBodyInput,
        dt: f64,
    ) -> Result<RigidBodyState> {
        check_time_step(dt)?;
        // `rk4_step`'s operations, in its order, on packed arrays
        let x0 = state.packed();
        let (half, sixth) = (0.5 * dt, dt / 6.0);
        let mut k = [0.0; STATE_LEN];
        let mut x = [0.0; STATE_LEN];
        self.derivative_into(&x0, input, &mut k);
        let mut sum = k; // k1 + 2 k2 + 2 k3 + k4, accumulated in that order
        for ((xi, x0i), ki) in x.iter_mut().zip(&x0).zip(&k) {
            *xi = x0i + ki * half;
        }
        // k2 (the next stage at dt/2) and k3 (the next at dt)
        for stage_dt in [half, dt] {
            self.derivative_into(&x, input, &mut k);
            for (((xi, x0i), ki), si) in x.iter_mut().zip(&x0).zip(&k).zip(sum.iter_mut()) {
                *si += ki * 2.0;
                *xi = x0i + ki * stage_dt;
            }
        }
        self.derivative_into(&x, input, &mut k);
        for (((xi, x0i), ki), si) in x.iter_mut().zip(&x0).zip(&k).zip(&sum) {
            *xi = x0i + (si + ki) * sixth;
        }
        RigidBodyState::from_array(&x)
    }

    /// Angular momentum in the earth frame `R J ω` (kg m²/s).
    pub fn angular_momentum_earth(&self, state: &RigidBodyState) -> Vector3<f64> {
        state.attitude * (self.inertia * state.body_rate)
    }

    /// Rotational kinetic energy `½ ωᵀ J ω` (J).
    pub fn rotational_energy(&self, state: &RigidBodyState) -> f64 {
        0.5 * state.body_rate.dot(&(self.inertia * state.body_rate))
    }
}

/// `R(q) [0, 0, f_z]` for the unit quaternion `(s, u)` with nalgebra's `UnitQuaternion ×
/// Vector3` (`t = 2 u × v`, `t s + u × t + v`) without the products with the zero components of
/// `v`.
#[inline(always)]
fn rotate_z(s: f64, ux: f64, uy: f64, uz: f64, fz: f64) -> (f64, f64, f64) {
    let tx = (uy * fz) * 2.0;
    let ty = (-(ux * fz)) * 2.0;
    (tx * s - uz * ty, ty * s + uz * tx, (ux * ty - uy * tx) + fz)
}

/// One classical fourth-order Runge–Kutta step of `dt` for `ẋ = f(x)`.
pub fn rk4_step<const N: usize>(
    x: &SVector<f64, N>,
    dt: f64,
    mut f: impl FnMut(&SVector<f64, N>) -> SVector<f64, N>,
) -> SVector<f64, N> {
    let k1 = f(x);
    let k2 = f(&(x + k1 * (0.5 * dt)));
    let k3 = f(&(x + k2 * (0.5 * dt)));
    let k4 = f(&(x + k3 * dt));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn pack_round_trip() {
        let s = RigidBodyState {
            position: Vector3::new(1.0, 2.0, 3.0),
            velocity: Vector3::new(-1.0, 0.5, 0.2),
            attitude: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
            body_rate: Vector3::new(0.3, 0.2, 0.1),
        };
        let back = RigidBodyState::from_vector(&s.to_vector()).unwrap();
        assert_relative_eq!(back.position, s.position);
        assert_relative_eq!(
            back.attitude.quaternion().coords,
            s.attitude.quaternion().coords,
            epsilon = 1e-15
        );
        assert_relative_eq!(back.body_rate, s.body_rate);
    }

    #[test]
    fn body_force_is_rotated_to_earth() {
        // pitched nose-up by 90°: body +z points north, so the thrust (−z_B) points south (−x earth)
        let body = RigidBody::new(&VehicleConfig {
            gravity: 0.0,
            ..VehicleConfig::default()
        })
        .unwrap();
        let s = RigidBodyState {
            attitude: UnitQuaternion::from_euler_angles(0.0, core::f64::consts::FRAC_PI_2, 0.0),
            ..RigidBodyState::default()
        };
        let input = RigidBodyInput {
            force_body: Vector3::new(0.0, 0.0, -2.8),
            ..Default::default()
        };
        let d = body.derivative(&s.to_vector(), &input);
        assert_relative_eq!(
            d.fixed_rows::<3>(3).into_owned(),
            Vector3::new(-1.0, 0.0, 0.0),
            epsilon = 1e-12
        );
    }

    #[test]
    fn special_forms_give_the_general_expressions_bit_for_bit() {
        let body = RigidBody::new(&VehicleConfig::default()).unwrap();
        assert!(body.diagonal.is_some());
        let s = RigidBodyState {
            position: Vector3::new(1.0, -2.0, -3.0),
            velocity: Vector3::new(0.4, -0.3, 0.2),
            attitude: UnitQuaternion::from_euler_angles(0.1, -0.2, 2.3),
            body_rate: Vector3::new(0.7, -0.5, 0.3),
        };
        let input = RigidBodyInput {
            force_body: Vector3::new(0.0, 0.0, -27.3),
            force_earth: Vector3::new(0.5, -0.25, 1.5),
            torque_body: Vector3::new(0.01, -0.02, 0.003),
        };
        let x = s.to_vector();
        let d = body.derivative(&x, &input);
        // the plain nalgebra expressions
        let q = Quaternion::new(x[6], x[7], x[8], x[9]);
        let w: Vector3<f64> = x.fixed_rows::<3>(10).into_owned();
        let rot = UnitQuaternion::new_normalize(q);
        let acc = (rot * input.force_body + input.force_earth) / body.mass
            + Vector3::new(0.0, 0.0, body.gravity);
        let qdot = q * Quaternion::from_parts(0.0, w) * 0.5;
        let wdot = body.inertia_inv * (input.torque_body - w.cross(&(body.inertia * w)));
        let expected = [
            x[3], x[4], x[5], acc.x, acc.y, acc.z, qdot.w, qdot.i, qdot.j, qdot.k, wdot.x, wdot.y,
            wdot.z,
        ];
        assert_eq!(d.as_slice(), &expected[..]);
        // a general body force and a non-diagonal inertia take the general path
        let mut general = body;
        general.diagonal = None;
        let input = RigidBodyInput {
            force_body: Vector3::new(0.3, -0.1, -27.3),
            ..input
        };
        let a = body.derivative(&x, &input);
        let b = general.derivative(&x, &input);
        assert_eq!(a, b);
    }

    #[test]
    fn step_is_rk4_step_of_the_derivative_bit_for_bit() {
        // the packed-array step against the generic nalgebra RK4 of `derivative`, renormalised
        let s = RigidBodyState {
            position: Vector3::new(0.5, -1.0, -2.0),
            velocity: Vector3::new(0.3, 0.1, -0.2),
            attitude: UnitQuaternion::from_euler_angles(0.2, -0.1, 1.3),
            body_rate: Vector3::new(1.5, -0.7, 0.4),
        };
        let axial = RigidBodyInput {
            force_body: Vector3::new(0.0, 0.0, -30.1),
            force_earth: Vector3::new(0.2, 0.0, -0.1),
            torque_body: Vector3::new(0.03, -0.01, 0.002),
        };
        let general = RigidBodyInput {
            force_body: Vector3::new(0.4, -0.2, -30.1),
            ..axial
        };
        let mut non_diagonal = VehicleConfig::default();
        non_diagonal.inertia[0][1] = 0.002;
        non_diagonal.inertia[1][0] = 0.002;
        for vehicle in [VehicleConfig::default(), non_diagonal] {
            let body = RigidBody::new(&vehicle).unwrap();
            for input in [axial, general] {
                for dt in [1e-3, 2.5e-4, 0.01] {
                    let got = body.step(&s, &input, dt).unwrap();
                    let x = rk4_step(&s.to_vector(), dt, |x| body.derivative(x, &input));
                    let expected = RigidBodyState::from_vector(&x).unwrap();
                    assert_eq!(got, expected, "dt {dt}");
                }
            }
        }
    }

    #[test]
    fn all_finite_finds_every_non_finite_entry() {
        for n in 0..6 {
            let mut xs = vec![1.5; n];
            assert!(all_finite(&xs));
            for i in 0..n {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    xs[i] = bad;
                    assert!(!all_finite(&xs), "n {n} i {i} {bad}");
                    xs[i] = -0.0;
                    assert!(all_finite(&xs));
                }
            }
        }
    }

    #[test]
    fn non_finite_results_are_errors() {
        let body = RigidBody::new(&VehicleConfig::default()).unwrap();
        let input = RigidBodyInput {
            force_body: Vector3::new(f64::INFINITY, 0.0, 0.0),
            ..Default::default()
        };
        assert!(body.step(&RigidBodyState::default(), &input, 1e-3).is_err());
        assert!(
            body.step(
                &RigidBodyState::default(),
                &RigidBodyInput::default(),
                f64::NAN
            )
            .is_err()
        );
    }
}
