//! Nonlinear disturbance observer (NDO, Chen's DOBC), the paper's comparator (docs/DESIGN.md §4.4).
//!
//! `ΔF̂ = z + L m v`, `ż = −L (z + L m v) − L (G + F)`, `L = diag(l) > 0` (s⁻¹),
//! so `ΔF̃̇ = −L ΔF̃ − ΔḞ` per axis. It estimates a full 3-vector and does not use that the lift
//! loss
//! acts along the thrust axis. The fair comparison with the VDO is `L = λ I`.

use nalgebra::Vector3;

use super::ForceObserverInput;
use crate::check::{self, Named};
use crate::error::Result;
use crate::estimator::Estimator;
use crate::frames::thrust_axis;
use crate::input;
use crate::scalar::{Real, lit};

/// NDO parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct NdoParams<T: Real> {
    /// Observer gains `l` of `L = diag(l)` (s⁻¹).
    pub gain: Vector3<T>,
    /// Initial estimate `ΔF̂₀` (N, earth frame).
    pub initial_estimate: Vector3<T>,
}

impl<T: Real> Default for NdoParams<T> {
    fn default() -> Self {
        Self {
            gain: Vector3::repeat(T::one()),
            initial_estimate: Vector3::zeros(),
        }
    }
}

impl<T: Real> NdoParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::each(&self.gain, check::positive).named("ndo.gain")?;
        check::each(&self.initial_estimate, check::finite).named("ndo.initial_estimate")
    }
}

/// Every term of one NDO update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NdoOutput<T: Real> {
    /// Force-disturbance estimate `ΔF̂` (N, earth frame).
    pub force: Vector3<T>,
    /// Its component along the thrust axis, `Θᵀ ΔF̂` (N): comparable with the VDO's `Δf̂`.
    pub lift_loss: T,
    /// Thrust axis `Θ` at this sample.
    pub thrust_axis: Vector3<T>,
    /// Auxiliary state `z` (N).
    pub auxiliary: Vector3<T>,
}

/// The state an NDO update leaves (opaque): `z`, `ΔF̂`, `Θ` and the previous rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NdoState<T: Real> {
    auxiliary: Vector3<T>,
    estimate: Vector3<T>,
    axis: Vector3<T>,
    /// `ż` at the previous sample without its thrust term: `−L (ΔF̂ + G)` (N/s).
    rate_without_thrust: Vector3<T>,
}

/// The nonlinear disturbance observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonlinearDisturbanceObserver<T: Real> {
    params: NdoParams<T>,
    mass: T,
    gravity: T,
    state: Option<NdoState<T>>,
}

impl<T: Real> NonlinearDisturbanceObserver<T> {
    /// An NDO for a vehicle of mass `mass` (kg) under gravity `gravity` (m/s²).
    pub fn new(params: NdoParams<T>, mass: T, gravity: T) -> Result<Self> {
        params.validate()?;
        check::positive(mass).named("vehicle.mass")?;
        check::positive(gravity).named("vehicle.gravity")?;
        Ok(Self {
            params,
            mass,
            gravity,
            state: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &NdoParams<T> {
        &self.params
    }

    /// The latest estimate `ΔF̂` (N), or `ΔF̂₀` before the first update.
    pub fn force(&self) -> Vector3<T> {
        self.state
            .map_or(self.params.initial_estimate, |s| s.estimate)
    }

    /// Forgets all history; the next update re-initialises.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// One update ([`Estimator::update`], callable without importing the trait):
    /// `input.applied_thrust` is the collective thrust that acted since the previous update.
    pub fn update(&mut self, input: &ForceObserverInput<T>) -> Result<NdoOutput<T>> {
        Estimator::update(self, input)
    }
}

impl<T: Real> NonlinearDisturbanceObserver<T> {
    /// [`Estimator::evaluate`] on an input the caller has validated as
    /// [`ForceObserverInput::validate`] does (the cascade checks the state estimate and `dt`
    /// before its stages, and the applied thrust itself): the same operations, without checking
    /// the input a second time. Non-finite results are still errors.
    #[inline(always)]
    pub(crate) fn evaluate_validated(
        &self,
        input: &ForceObserverInput<T>,
    ) -> Result<(NdoOutput<T>, NdoState<T>)> {
        let l = &self.params.gain;
        let m = self.mass;
        let axis = thrust_axis(&input.attitude);
        let momentum = input.velocity * m;
        let mut gravity = Vector3::zeros();
        gravity.z = m * self.gravity;
        let auxiliary = match self.state {
            None => self.params.initial_estimate - l.component_mul(&momentum),
            Some(prev) => {
                // trapezoidal step of ż = −L (z + L m v + G + F), F = −f Θ, implicit in z_k
                let h = input.dt * lit::<T>(0.5);
                let previous =
                    prev.rate_without_thrust + l.component_mul(&prev.axis) * input.applied_thrust;
                let current_explicit = -l.component_mul(
                    &(l.component_mul(&momentum) + gravity - axis * input.applied_thrust),
                );
                (prev.auxiliary + (previous + current_explicit) * h)
                    .component_div(&l.map(|x| T::one() + x * h))
            }
        };
        let estimate = auxiliary + l.component_mul(&momentum);
        let rate_without_thrust = -l.component_mul(&(estimate + gravity));
        // every stored and returned term (an overflow here would poison the next update)
        input::finite_vec("ndo.estimate", &estimate)?;
        input::finite_vec("ndo.estimate", &auxiliary)?;
        input::finite_vec("ndo.estimate", &rate_without_thrust)?;
        let lift_loss = axis.dot(&estimate);
        input::finite("ndo.estimate", lift_loss)?;
        let state = NdoState {
            auxiliary,
            estimate,
            axis,
            rate_without_thrust,
        };
        Ok((
            NdoOutput {
                force: estimate,
                lift_loss,
                thrust_axis: axis,
                auxiliary,
            },
            state,
        ))
    }
}

impl<T: Real> Estimator for NonlinearDisturbanceObserver<T> {
    type Input = ForceObserverInput<T>;
    type Output = NdoOutput<T>;
    type State = NdoState<T>;

    #[inline]
    fn commit(&mut self, state: NdoState<T>) {
        self.state = Some(state);
    }

    #[inline]
    fn evaluate(&self, input: &ForceObserverInput<T>) -> Result<(NdoOutput<T>, NdoState<T>)> {
        input.validate()?;
        self.evaluate_validated(input)
    }
}
