//! Voltage drop observer (VDO), paper eq. (VDO) with the correction of docs/DESIGN.md §4.3.
//!
//! The lift lost to the voltage drop acts along the thrust axis, `ΔF = Δf Θ`, so the VDO estimates
//! the
//! scalar `Δf` (N, positive = lift lost) instead of a 3-vector:
//!
//! `℘̇ = −ζ(G + F + Θ Δf̂) − ζ̇ m v`, `Δf̂ = ℘ + ζ m v`, `ζ = λ Θᵀ`, `ζ̇ = λ Θ̇ᵀ`,
//! `Θ̇ = R (ω × e3)`,
//!
//! with `G = m g e3`, `F = −f Θ` the thrust that was commanded, and `λ > 0` (s⁻¹) the observer
//! bandwidth (the paper's `ζ = Θᵀ` is `λ = 1`). Then `Δf̃ = Δf̂ − Δf` obeys `Δf̃̇ = −λ Δf̃ − Δḟ`
//! exactly,
//! so `|Δf̃|` converges to within `sup|Δḟ| / λ`.
//!
//! The paper differentiates `ζ m v` as if `ζ` were constant; without the `− ζ̇ m v` term
//! ([`VdoVariant::PaperLiteral`]) the error has the extra drive `ζ̇ m v = λ Θ̇ᵀ m v`, which grows
//! with
//! speed × attitude rate. The literal form is kept to reproduce and compare.

use nalgebra::{UnitQuaternion, Vector3};

use super::ForceObserverInput;
use crate::check::{self, Named};
use crate::error::Result;
use crate::estimator::Estimator;
use crate::frames::{thrust_axis, thrust_axis_rate};
use crate::scalar::{Real, lit};

/// Which VDO is run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum VdoVariant {
    /// `℘̇` includes `− ζ̇ m v` (docs/DESIGN.md §4.3): the error dynamics are exactly first order.
    #[default]
    Corrected,
    /// The paper's equation as printed (no `ζ̇` term).
    PaperLiteral,
}

/// VDO parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct VdoParams<T: Real> {
    /// Observer bandwidth `λ` in `ζ = λ Θᵀ` (s⁻¹).
    pub gain: T,
    /// Initial estimate `Δf̂₀` (N).
    pub initial_estimate: T,
}

impl<T: Real> Default for VdoParams<T> {
    fn default() -> Self {
        Self {
            gain: T::one(),
            initial_estimate: T::zero(),
        }
    }
}

impl<T: Real> VdoParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.gain).named("vdo.gain")?;
        check::finite(self.initial_estimate).named("vdo.initial_estimate")
    }
}

/// Every term of one VDO update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdoOutput<T: Real> {
    /// Lift-loss estimate `Δf̂` (N, positive = lift lost).
    pub lift_loss: T,
    /// Force-disturbance estimate `ΔF̂ = Δf̂ Θ` (N, earth frame).
    pub force: Vector3<T>,
    /// Thrust axis `Θ = R e3` at this sample.
    pub thrust_axis: Vector3<T>,
    /// Observer gain `ζᵀ = λ Θ` (s⁻¹).
    pub gain: Vector3<T>,
    /// Gain rate `ζ̇ᵀ = λ Θ̇` (s⁻²).
    pub gain_rate: Vector3<T>,
    /// Auxiliary state `℘` (N).
    pub auxiliary: T,
    /// The correction drive `ζ̇ m v` of this sample (N/s); zero contribution in the literal
    /// variant.
    pub correction: T,
}

/// The state a VDO update leaves (opaque): `℘`, `Δf̂` and the previous rate, for the trapezoidal
/// step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdoState<T: Real> {
    auxiliary: T,
    estimate: T,
    /// `℘̇` at the previous sample without its thrust term: `−ζ G − λ Δf̂ − ζ̇ m v` (N/s).
    rate_without_thrust: T,
}

/// The voltage drop observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoltageDropObserver<T: Real> {
    params: VdoParams<T>,
    variant: VdoVariant,
    mass: T,
    gravity: T,
    state: Option<VdoState<T>>,
}

impl<T: Real> VoltageDropObserver<T> {
    /// A VDO of form `variant` for a vehicle of mass `mass` (kg) under gravity `gravity` (m/s²).
    pub fn new(params: VdoParams<T>, variant: VdoVariant, mass: T, gravity: T) -> Result<Self> {
        params.validate()?;
        check::positive(mass).named("vehicle.mass")?;
        check::positive(gravity).named("vehicle.gravity")?;
        Ok(Self {
            params,
            variant,
            mass,
            gravity,
            state: None,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &VdoParams<T> {
        &self.params
    }

    /// The form being run.
    pub fn variant(&self) -> VdoVariant {
        self.variant
    }

    /// The latest estimate `Δf̂` (N), or `Δf̂₀` before the first update.
    pub fn lift_loss(&self) -> T {
        self.state
            .map_or(self.params.initial_estimate, |s| s.estimate)
    }

    /// Forgets all history; the next update re-initialises.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// One update ([`Estimator::update`], callable without importing the trait):
    /// `input.applied_thrust` is the collective thrust that acted since the previous update.
    pub fn update(&mut self, input: &ForceObserverInput<T>) -> Result<VdoOutput<T>> {
        Estimator::update(self, input)
    }
}

impl<T: Real> VoltageDropObserver<T> {
    /// [`Estimator::evaluate`] on an input the caller has validated as
    /// [`ForceObserverInput::validate`] does (the cascade checks the state estimate and `dt`
    /// before its stages, and the applied thrust itself): the same operations, without checking
    /// the input a second time. Non-finite results are still errors.
    #[inline(always)]
    pub(crate) fn evaluate_validated(
        &self,
        input: &ForceObserverInput<T>,
    ) -> Result<(VdoOutput<T>, VdoState<T>)> {
        let lambda = self.params.gain;
        let m = self.mass;
        // the input is of unit norm only within `UNIT_NORM_TOLERANCE` (1e-3), and `Θ = R e3` of a
        // quaternion of norm 1 + ε has ‖Θ‖² ≈ 1 + 4ε where the law assumes ΘᵀΘ = 1: normalise
        // first (the norm is within 1e-3 of 1 after validation, so the division is safe)
        let attitude = UnitQuaternion::new_normalize(*input.attitude.as_ref());
        let axis = thrust_axis(&attitude);
        let axis_rate = thrust_axis_rate(&attitude, &input.body_rate);
        let momentum = input.velocity * m;
        let correction = match self.variant {
            VdoVariant::Corrected => lambda * axis_rate.dot(&momentum),
            VdoVariant::PaperLiteral => T::zero(),
        };
        // ζ G = λ Θᵀ m g e3; ζ F = −λ f ΘᵀΘ = −λ f
        let gravity_term = lambda * axis.z * m * self.gravity;
        let auxiliary = match self.state {
            None => self.params.initial_estimate - lambda * axis.dot(&momentum),
            Some(prev) => {
                // trapezoidal step of ℘̇ = −ζG + λf − λ(℘ + ζ m v) − ζ̇ m v, implicit in ℘_k
                let thrust_term = lambda * input.applied_thrust;
                let h = input.dt * lit::<T>(0.5);
                let previous = prev.rate_without_thrust + thrust_term;
                let current_explicit =
                    thrust_term - gravity_term - correction - lambda * lambda * axis.dot(&momentum);
                (prev.auxiliary + h * (previous + current_explicit)) / (T::one() + lambda * h)
            }
        };
        let estimate = auxiliary + lambda * axis.dot(&momentum);
        let rate_without_thrust = -gravity_term - lambda * estimate - correction;
        let gain_rate = axis_rate * lambda;
        // a huge λ can still overflow λ Θ
        let gain = axis * lambda;
        let force = axis * estimate;
        // every stored and returned term (an overflow here would poison the next update)
        if !(estimate.is_finite()
            && auxiliary.is_finite()
            && rate_without_thrust.is_finite()
            && gain_rate.iter().all(|x| x.is_finite())
            && gain.iter().all(|x| x.is_finite())
            && force.iter().all(|x| x.is_finite()))
        {
            return Err(crate::Error::NonFinite {
                field: "vdo.estimate",
            });
        }
        let state = VdoState {
            auxiliary,
            estimate,
            rate_without_thrust,
        };
        Ok((
            VdoOutput {
                lift_loss: estimate,
                force,
                thrust_axis: axis,
                gain,
                gain_rate,
                auxiliary,
                correction,
            },
            state,
        ))
    }
}

impl<T: Real> Estimator for VoltageDropObserver<T> {
    type Input = ForceObserverInput<T>;
    type Output = VdoOutput<T>;
    type State = VdoState<T>;

    #[inline]
    fn commit(&mut self, state: VdoState<T>) {
        self.state = Some(state);
    }

    #[inline]
    fn evaluate(&self, input: &ForceObserverInput<T>) -> Result<(VdoOutput<T>, VdoState<T>)> {
        input.validate()?;
        self.evaluate_validated(input)
    }
}
