//! One classical RK4 step of the rigid body driven by the rotors' wrench at the stage times, with
//! the rotor drag of each stage's speeds and body velocity (docs/DESIGN.md §5.5).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::Dynamics;
use crate::plant::propulsion::{PerRotor, Wrench};
#[cfg(doc)]
use crate::plant::rigid_body::rk4_step;
use crate::plant::rigid_body::{RigidBodyInput, STATE_LEN};

impl Dynamics {
    /// One classical RK4 step of the rigid body (the operations of [`rk4_step`], on packed arrays
    /// without intermediate copies), the rotors producing `wrenches[0]` at the start of the step,
    /// `wrenches[1]` at its middle (stages 2 and 3) and `wrenches[2]` at its end. With
    /// `drag_speeds` (the rotor speeds at those three times, rad/s) each stage adds the rotor
    /// drag of those speeds at its own state's body velocity ([`Propulsion::rotor_drag`]).
    pub(super) fn rk4(
        &self,
        wrenches: [&Wrench; 3],
        drag_speeds: Option<[&PerRotor; 3]>,
        external: &RigidBodyInput,
        dt: f64,
    ) -> [f64; STATE_LEN] {
        // the body's input at the start, middle and end of the step (the middle one serves
        // stages 2 and 3), built once
        let [start, mid, end] = wrenches.map(|w| input(w, external));
        // the derivative `k` at stage state `x` with rotor input `base` (plus the drag of speeds
        // `n` of drag_speeds; without drag `base` is used as it is, not copied)
        let stage =
            |x: &[f64; STATE_LEN], base: &RigidBodyInput, n: usize, k: &mut [f64; STATE_LEN]| {
                match drag_speeds.and_then(|d| d.get(n).copied()) {
                    Some(speeds) => {
                        self.body
                            .derivative_into(x, &self.with_drag(*base, x, speeds), k)
                    }
                    None => self.body.derivative_into(x, base, k),
                }
            };
        let x0 = {
            let q = self.state.attitude.quaternion();
            let (p, v, w) = (
                &self.state.position,
                &self.state.velocity,
                &self.state.body_rate,
            );
            [
                p.x, p.y, p.z, v.x, v.y, v.z, q.w, q.i, q.j, q.k, w.x, w.y, w.z,
            ]
        };
        let half = 0.5 * dt;
        let sixth = dt / 6.0;
        let mut x = [0.0; STATE_LEN];
        let mut k = [0.0; STATE_LEN];
        // k1
        stage(&x0, &start, 0, &mut k);
        let mut sum = k; // k1 + 2 k2 + 2 k3 + k4, accumulated in that order
        for i in 0..STATE_LEN {
            x[i] = x0[i] + k[i] * half;
        }
        // k2
        stage(&x, &mid, 1, &mut k);
        for i in 0..STATE_LEN {
            sum[i] += k[i] * 2.0;
            x[i] = x0[i] + k[i] * half;
        }
        // k3
        stage(&x, &mid, 1, &mut k);
        for i in 0..STATE_LEN {
            sum[i] += k[i] * 2.0;
            x[i] = x0[i] + k[i] * dt;
        }
        // k4
        stage(&x, &end, 2, &mut k);
        for i in 0..STATE_LEN {
            x[i] = x0[i] + (sum[i] + k[i]) * sixth;
        }
        x
    }
}

impl Dynamics {
    /// `input` plus the rotor drag of rotor speeds `speeds` (rad/s) at the body velocity of the
    /// packed state `x` (earth velocity rotated into FRD by its normalised quaternion).
    fn with_drag(
        &self,
        mut input: RigidBodyInput,
        x: &[f64; STATE_LEN],
        speeds: &PerRotor,
    ) -> RigidBodyInput {
        let (v, q) = match (x.get(3..6), x.get(6..10)) {
            (Some(&[vx, vy, vz]), Some(&[w, i, j, k])) => (
                Vector3::new(vx, vy, vz),
                UnitQuaternion::new_normalize(Quaternion::new(w, i, j, k)),
            ),
            _ => return input,
        };
        let drag = self
            .propulsion
            .rotor_drag(speeds, &q.inverse_transform_vector(&v));
        input.force_body += drag.force;
        input.torque_body.z += drag.yaw_torque;
        input
    }
}

/// The body's input: the rotors producing `wrench`, plus `external`.
fn input(wrench: &Wrench, external: &RigidBodyInput) -> RigidBodyInput {
    RigidBodyInput {
        force_body: wrench.force_body() + external.force_body,
        force_earth: external.force_earth,
        torque_body: wrench.torque + external.torque_body,
    }
}
