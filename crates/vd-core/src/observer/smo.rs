//! Fixed-time sliding mode observer (SMO) of the rotational loop (paper §III-C-2, docs/DESIGN.md
//! §4.7).
//!
//! `e1 = μ − ω`,
//! `ξ1 = −l1 e1/‖e1‖^{1/2} − l2 e1 ‖e1‖ + ξ2`, `ξ̇2 = −l3 e1/‖e1‖`,
//! `μ̇ = J⁻¹(τ − ω×Jω) + ξ1`, `τ̂_dis = J ξ2`,
//!
//! with `e1/‖e1‖ := 0` at `e1 = 0`. The paper prints `μ̇ = −ω×Jω + J⁻¹τ + ξ1`; the gyroscopic term
//! must be multiplied by `J⁻¹` too for the units (rad/s²) to agree. `τ` is the torque actually
//! allocated after saturation. Units: `l1` (rad/s)^{1/2}/s, `l2` 1/(rad·s), `l3` rad/s².
//!
//! With explicit Euler at step `dt`, `ξ2` zig-zags by `l3·dt` per update once converged, so
//! `τ̂_dis` chatters by about `J l3 dt`; that is inherent to the discrete sign term.

use nalgebra::{Matrix3, Vector3};

use crate::check::{self, Named};
use crate::error::Result;
use crate::estimator::Estimator;
use crate::input;
use crate::scalar::{Real, lit};
use crate::vehicle::Matrix3Product;

/// SMO gains (Table I).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct SmoParams<T: Real> {
    /// `l1`, gain of the square-root term ((rad/s)^{1/2}/s).
    pub l1: T,
    /// `l2`, gain of the quadratic term (1/(rad s)).
    pub l2: T,
    /// `l3`, gain of the discontinuous integral term (rad/s²).
    pub l3: T,
}

impl<T: Real> Default for SmoParams<T> {
    fn default() -> Self {
        Self {
            l1: lit(5.0),
            l2: lit(10.0),
            l3: lit(5.0),
        }
    }
}

impl<T: Real> SmoParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.l1).named("smo.l1")?;
        check::positive(self.l2).named("smo.l2")?;
        check::positive(self.l3).named("smo.l3")
    }
}

/// What the SMO needs at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoInput<T: Real> {
    /// Measured body rate `ω` (rad/s).
    pub body_rate: Vector3<T>,
    /// Torque applied over the interval that ends now (N m), i.e. the allocated torque.
    pub applied_torque: Vector3<T>,
    /// Length of that interval (s).
    pub dt: T,
}

/// Every term of one SMO update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoOutput<T: Real> {
    /// Torque-disturbance estimate `τ̂_dis = J ξ2` (N m).
    pub torque: Vector3<T>,
    /// Sliding variable `e1 = μ − ω` (rad/s).
    pub error: Vector3<T>,
    /// Rate estimate `μ` (rad/s).
    pub rate_estimate: Vector3<T>,
    /// `ξ1` (rad/s²).
    pub xi1: Vector3<T>,
    /// `ξ2` (rad/s²).
    pub xi2: Vector3<T>,
}

/// The state an SMO update leaves (opaque): `μ`, `ξ2` and the previous drift and direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoState<T: Real> {
    mu: Vector3<T>,
    xi2: Vector3<T>,
    /// `−J⁻¹(ω×Jω) + ξ1` at the previous sample (rad/s²).
    drift: Vector3<T>,
    /// `e1/‖e1‖` at the previous sample.
    direction: Vector3<T>,
}

/// The fixed-time sliding mode observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingModeObserver<T: Real> {
    params: SmoParams<T>,
    inertia: Matrix3Product<T>,
    inverse_inertia: Matrix3Product<T>,
    state: Option<SmoState<T>>,
}

impl<T: Real> SlidingModeObserver<T> {
    /// An SMO for a body of inertia `inertia` (kg m², symmetric positive definite).
    pub fn new(params: SmoParams<T>, inertia: Matrix3<T>) -> Result<Self> {
        params.validate()?;
        let vehicle = crate::vehicle::VehicleParams {
            inertia,
            ..Default::default()
        };
        let inverse_inertia = vehicle.inverse_inertia()?;
        Ok(Self {
            params,
            inertia: Matrix3Product::new(inertia),
            inverse_inertia: Matrix3Product::new(inverse_inertia),
            state: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &SmoParams<T> {
        &self.params
    }

    /// The latest `τ̂_dis` (N m); zero before the first update.
    pub fn torque(&self) -> Vector3<T> {
        self.state
            .map_or(Vector3::zeros(), |s| self.inertia.mul(&s.xi2))
    }

    /// Forgets all history; the next update re-initialises (`μ = ω`, `ξ2 = 0`).
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// One update ([`Estimator::update`], callable without importing the trait).
    pub fn update(&mut self, input: &SmoInput<T>) -> Result<SmoOutput<T>> {
        Estimator::update(self, input)
    }

    /// [`Estimator::evaluate`] on an input the caller has validated, with `ω×Jω` of the input's
    /// body rate computed by the caller (the rotational law needs it too; the same `J` and `ω`, so
    /// the same value). Always inlined, so that the output is built in place; non-finite results
    /// are still errors.
    #[inline(always)]
    pub(crate) fn evaluate_with_gyroscopic(
        &self,
        input: &SmoInput<T>,
        gyroscopic: &Vector3<T>,
    ) -> Result<(SmoOutput<T>, SmoState<T>)> {
        let w = input.body_rate;
        let (mu, xi2) = match self.state {
            None => (w, Vector3::zeros()),
            Some(prev) => (
                prev.mu + (self.inverse_inertia.mul(&input.applied_torque) + prev.drift) * input.dt,
                prev.xi2 - prev.direction * (self.params.l3 * input.dt),
            ),
        };
        let e1 = mu - w;
        let norm = e1.norm();
        let (direction, xi1) = if norm > T::zero() {
            let direction = e1 / norm;
            let xi1 =
                -direction * (self.params.l1 * norm.sqrt()) - e1 * (self.params.l2 * norm) + xi2;
            (direction, xi1)
        } else {
            (Vector3::zeros(), xi2)
        };
        let drift = xi1 - self.inverse_inertia.mul(gyroscopic);
        let torque = self.inertia.mul(&xi2);
        // `ω` is finite, so a non-finite `μ` makes `e1 = μ − ω` non-finite: checking `e1` covers it
        input::finite_vecs("smo.state", [&drift, &e1, &torque])?;
        let state = SmoState {
            mu,
            xi2,
            drift,
            direction,
        };
        let out = SmoOutput {
            torque,
            error: e1,
            rate_estimate: mu,
            xi1,
            xi2,
        };
        Ok((out, state))
    }
}

impl<T: Real> Estimator for SlidingModeObserver<T> {
    type Input = SmoInput<T>;
    type Output = SmoOutput<T>;
    type State = SmoState<T>;

    fn evaluate(&self, input: &SmoInput<T>) -> Result<(SmoOutput<T>, SmoState<T>)> {
        input::time_step(input.dt)?;
        input::finite_vec("body_rate", &input.body_rate)?;
        input::finite_vec("applied_torque", &input.applied_torque)?;
        let w = input.body_rate;
        self.evaluate_with_gyroscopic(input, &w.cross(&self.inertia.mul(&w)))
    }

    fn commit(&mut self, state: SmoState<T>) {
        self.state = Some(state);
    }
}
