//! Disturbance observers: the paper's voltage drop observer ([`VoltageDropObserver`], §III-A-2),
//! the nonlinear disturbance observer it is compared with ([`NonlinearDisturbanceObserver`], Chen's
//! DOBC) and the fixed-time sliding mode observer of the rotational loop ([`SlidingModeObserver`], §III-C-2).
//!
//! # Discretisation
//! An update takes the input that was *applied* over the interval that ends now (the thrust or torque
//! commanded at the previous tick, only known once the controller has used the previous estimate) and
//! the current measurement, and returns the estimate for the current sample. The first update only
//! initialises the observer.
//!
//! * VDO and NDO integrate their auxiliary state with the trapezoidal rule (Crank–Nicolson), the
//!   implicit term solved in closed form. It is second-order accurate, and the discrete error dynamics
//!   `Δf̃_k = (1 − λh/2)/(1 + λh/2) Δf̃_{k−1} + O(h²)` are stable for every `λ dt`. Explicit Euler, with
//!   the same continuous equations, leaves an `O(dt)` bias of a few centinewtons in aggressive flight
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
