//! Disturbance observers: the paper's voltage drop observer ([`VoltageDropObserver`], §III-A-2),
//! the nonlinear disturbance observer it is compared with ([`NonlinearDisturbanceObserver`], Chen's
//! DOBC) and the fixed-time sliding mode observer of the rotational loop ([`SlidingModeObserver`],
//! §III-C-2).
//!
//! # Discretisation
//! An update takes the input that was *applied* over the interval that ends now (the thrust or
//! torque
//! commanded at the previous tick, only known once the controller has used the previous estimate)
//! and
//! the current measurement, and returns the estimate for the current sample. The first update only
//! initialises the observer.
//!
//! * VDO and NDO integrate their auxiliary state with the trapezoidal rule (Crank–Nicolson), the
//!   implicit term solved in closed form. It is second-order accurate, and the discrete error
//!   dynamics
//!   `Δf̃_k = (1 − λh/2)/(1 + λh/2) Δf̃_{k−1} + O(h²)` are stable for every `λ dt`. Explicit Euler,
//!   with
//!   the same continuous equations, leaves an `O(dt)` bias of a few centinewtons in aggressive
//!   flight
//!   (the `ζ̇ m v` and `ζ G` terms change within a 10 ms step).
//! * The SMO uses explicit Euler: its sign term is discontinuous, and the resulting `l3·dt`
//!   zig-zag is the documented chattering.
//!
//! Each observer is an [`Estimator`](crate::Estimator): `evaluate` validates its inputs first and
//! returns the output with the next state, `commit` installs it; no state changes on error.

mod ndo;
mod smo;
mod vdo;

pub use ndo::{NdoOutput, NdoParams, NdoState, NonlinearDisturbanceObserver};
pub use smo::{SlidingModeObserver, SmoInput, SmoOutput, SmoParams, SmoState};
pub use vdo::{VdoOutput, VdoParams, VdoState, VdoVariant, VoltageDropObserver};

use nalgebra::{UnitQuaternion, Vector3};

use crate::error::Result;
use crate::input;
use crate::scalar::Real;

/// What a translational (force) observer needs at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceObserverInput<T: Real> {
    /// Measured velocity `v` in the earth frame (m/s).
    pub velocity: Vector3<T>,
    /// Measured attitude `R` (body → earth).
    pub attitude: UnitQuaternion<T>,
    /// Measured body rate `ω` (rad/s), used for `Θ̇` by the corrected VDO.
    pub body_rate: Vector3<T>,
    /// Collective thrust `f` applied over the interval that ends now (N).
    pub applied_thrust: T,
    /// Length of that interval (s).
    pub dt: T,
}

impl<T: Real> ForceObserverInput<T> {
    /// Checks every input.
    pub fn validate(&self) -> Result<()> {
        input::time_step(self.dt)?;
        input::finite_vec("velocity", &self.velocity)?;
        input::unit_quaternion("attitude", &self.attitude)?;
        input::finite_vec("body_rate", &self.body_rate)?;
        input::finite("applied_thrust", self.applied_thrust)
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Matrix3;
    use proptest::prelude::*;

    use super::*;
    use crate::estimator::contract;

    /// One force-observer input: usually valid, sometimes a NaN velocity, a non-unit quaternion
    /// or a zero step (which the observers reject).
    fn force_input() -> impl Strategy<Value = ForceObserverInput<f64>> {
        (
            proptest::array::uniform3(-8.0f64..8.0),
            proptest::array::uniform3(-0.6f64..0.6),
            proptest::array::uniform3(-3.0f64..3.0),
            0.0f64..60.0,
            0u8..20,
        )
            .prop_map(|(v, eta, w, f, fault)| {
                let mut input = ForceObserverInput {
                    velocity: Vector3::from(v),
                    attitude: crate::frames::quaternion_from_euler(&Vector3::from(eta)),
                    body_rate: Vector3::from(w),
                    applied_thrust: f,
                    dt: 0.01,
                };
                match fault {
                    0 => input.velocity.y = f64::NAN,
                    1 => {
                        input.attitude =
                            UnitQuaternion::new_unchecked(input.attitude.into_inner() * 1.1)
                    }
                    2 => input.dt = 0.0,
                    _ => {}
                }
                input
            })
    }

    fn smo_input() -> impl Strategy<Value = SmoInput<f64>> {
        (
            proptest::array::uniform3(-4.0f64..4.0),
            proptest::array::uniform3(-2.0f64..2.0),
            0u8..20,
        )
            .prop_map(|(w, tau, fault)| {
                let mut input = SmoInput {
                    body_rate: Vector3::from(w),
                    applied_torque: Vector3::from(tau),
                    dt: 0.002,
                };
                match fault {
                    0 => input.applied_torque.z = f64::INFINITY,
                    1 => input.dt = -1.0,
                    _ => {}
                }
                input
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn vdo_follows_the_estimator_contract(
            inputs in proptest::collection::vec(force_input(), 1..40),
            lambda in 0.1f64..20.0,
            literal in any::<bool>(),
        ) {
            let variant = if literal { VdoVariant::PaperLiteral } else { VdoVariant::Corrected };
            let params = VdoParams { gain: lambda, initial_estimate: 0.5 };
            let o = VoltageDropObserver::new(params, variant, 2.8, 9.81).unwrap();
            let valid = inputs.iter().filter(|i| i.validate().is_ok()).count();
            prop_assert_eq!(contract::check(o, inputs, |o, out| o.lift_loss() == out.lift_loss), valid);
        }

        #[test]
        fn ndo_follows_the_estimator_contract(
            inputs in proptest::collection::vec(force_input(), 1..40),
            gain in proptest::array::uniform3(0.1f64..20.0),
        ) {
            let params = NdoParams { gain: Vector3::from(gain), initial_estimate: Vector3::zeros() };
            let o = NonlinearDisturbanceObserver::new(params, 2.8, 9.81).unwrap();
            let valid = inputs.iter().filter(|i| i.validate().is_ok()).count();
            prop_assert_eq!(contract::check(o, inputs, |o, out| o.force() == out.force), valid);
        }

        #[test]
        fn smo_follows_the_estimator_contract(
            inputs in proptest::collection::vec(smo_input(), 1..60),
        ) {
            let j = Matrix3::from_diagonal(&Vector3::new(0.045, 0.045, 0.08));
            let o = SlidingModeObserver::new(SmoParams::default(), j).unwrap();
            let valid = inputs
                .iter()
                .filter(|i| i.dt > 0.0 && i.applied_torque.iter().all(|x| x.is_finite()))
                .count();
            let accepted = contract::check(o, inputs, |o, out| {
                o.torque() == out.torque
            });
            prop_assert_eq!(accepted, valid);
        }
    }
}
