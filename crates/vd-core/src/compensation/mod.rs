//! What flight stacks ship against battery sag, implemented from their documented behaviour so they
//! can be flown beside the paper's observers on the same flights (the study, docs/RESULTS.md).
//!
//! Unlike the VDO, these use the measured bus voltage `V` (V) and current `I` (A), or a measured
//! acceleration. One file per component, each an [`Estimator`] with a plain
//! parameter struct (`Default` + `validate()`):
//!
//! * [`resistance`]: [`ResistanceEstimator`], recursive least squares on the cell model
//!   `V/n = V_oc − R I`, forgetting factor `λ_f` (0.95), giving `R̂` (Ω per cell) and `V̂_oc` (V).
//! * [`px4_battery`]: PX4 battery scaling ([`Px4BatteryScaling`], PX4 `MC_BAT_SCALE_EN`):
//!   `V_cell = V/n + R̂ I` (the sag added back), low-passed with time constant `τ` (1 s),
//!   `s = clamp(V_charged / max(V̄_cell, V_empty), 1, 1.3)`; the scale multiplies the normalised
//!   per-rotor thrust before PX4's thrust model `THR_MDL_FAC` is inverted.
//! * [`ardupilot_lift`]: ArduPilot lift compensation ([`ArduPilotLift`], ArduPilot
//!   `AP_MotorsMulticopter`): resting voltage `V_rest = V + I R̂ n`,
//!   `v = lowpass(V_rest / V_max)`, `lift_max = v (1 − e) + e v²` (`e = MOT_THST_EXPO = 0.65`);
//!   the inputs are multiplied by `1 / lift_max`, and the output is `curve⁻¹(lift_max t) / v`.
//!
//!   Both are a [`SagCompensation`] under their [`SagLaw`] (implemented by the parameter struct):
//!   the resistance estimate, one low-passed quantity, its scale and the map from the nominal ESC
//!   command to the stack's command ([`SagLaw::command`]), which the cascade applies to every
//!   rotor after allocation.
//! * [`hover_thrust`]: [`HoverThrustEstimator`] (PX4 `mc_hover_thrust_estimator`), a one-state
//!   Kalman filter on the normalised hover thrust `T_h`; the position controller uses `T̂_h` as its
//!   hover thrust.
//! * [`throttle_hover`]: [`ThrottleHover`] (ArduCopter `MOT_THST_HOVER` learning,
//!   `AP_MotorsMulticopter::update_throttle_hover`): `T_h ← T_h + dt/(dt + 10 s) (throttle − T_h)`
//!   in level, steady hover, bounded to `[0.125, 0.6875]`; the position controller uses `T_h` as
//!   its hover thrust.
//! * [`voltage_feed_forward`]: [`VoltageFeedForward`] (vdrone's hybrid): the ESC map uses a
//!   low-passed, limited measured bus voltage instead of `V_ref`, `u_i = ω_i / (K_v V̄)`.
//!
//! The cascade chooses them in [`CascadeParams`](crate::CascadeParams) by the enums of this module:
//! [`BatteryCompensation`], [`HoverThrust`] and [`EscVoltage`]; only the chosen component's
//! parameters are validated and used.

pub mod ardupilot_lift;
pub mod hover_thrust;
pub mod px4_battery;
pub mod resistance;
pub mod throttle_hover;
pub mod voltage_feed_forward;

pub use ardupilot_lift::{ArduPilotLift, LiftCompensationParams};
pub use hover_thrust::{
    HoverThrustEstimator, HoverThrustInput, HoverThrustParams, HoverThrustTerms,
};
pub use px4_battery::{BatteryScalingParams, Px4BatteryScaling};
pub use resistance::{ResistanceEstimate, ResistanceEstimator, ResistanceParams};
pub use throttle_hover::{
    HoverGate, HoverLearn, ThrottleHover, ThrottleHoverInput, ThrottleHoverParams,
    ThrottleHoverStart, ThrottleHoverTerms,
};
pub use voltage_feed_forward::{
    BusVoltageInput, VoltageFeedForward, VoltageFeedForwardOutput, VoltageFeedForwardParams,
};

use crate::check::{self, Named};
use crate::error::{Error, Result};
use crate::estimator::Estimator;
use crate::input;
use crate::scalar::Real;

/// The power-module measurement of one update of the battery compensations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerInput<T: Real> {
    /// Measured bus voltage `V` (V).
    pub bus_voltage: T,
    /// Measured battery current `I` (A).
    pub current: T,
    /// Time since the previous update (s).
    pub dt: T,
}

impl<T: Real> PowerInput<T> {
    /// Checks every input: `dt` a valid step, `V > 0`, `I` finite.
    pub fn validate(&self) -> Result<()> {
        input::time_step(self.dt)?;
        check::positive(self.bus_voltage).named("bus_voltage")?;
        input::finite("current", self.current)
    }
}

/// Terms of one battery-compensation update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensationTerms<T: Real> {
    /// The compensation's scale of the normalised thrust and torque (dimensionless, ≥ 1 when
    /// boosting): PX4's battery scale `s`, ArduPilot's compensation gain `1 / lift_max`. Applied
    /// through the stack's output map ([`SagLaw::command`]), not to the set-points in newtons.
    pub scale: T,
    /// Estimated resistance per cell `R̂` (Ω).
    pub resistance: T,
    /// The filtered quantity: compensated cell voltage (V, PX4) or `V_rest/V_max` (ArduPilot,
    /// dimensionless).
    pub filtered: T,
}

/// Which battery-voltage compensation scales the set-points, with its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum BatteryCompensation<T: Real> {
    /// No scaling (the paper).
    #[default]
    None,
    /// PX4-style battery scaling.
    Px4Scaling {
        /// Scaling parameters.
        scaling: BatteryScalingParams<T>,
        /// Internal-resistance estimation.
        resistance: ResistanceParams<T>,
    },
    /// ArduPilot-style lift compensation.
    ArduPilotLift {
        /// Lift-compensation parameters.
        lift: LiftCompensationParams<T>,
        /// Internal-resistance estimation.
        resistance: ResistanceParams<T>,
    },
}

impl<T: Real> BatteryCompensation<T> {
    /// Checks the parameters of the chosen compensation (nothing for `None`).
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::None => Ok(()),
            Self::Px4Scaling {
                scaling,
                resistance,
            } => scaling.validate().and_then(|_| resistance.validate()),
            Self::ArduPilotLift { lift, resistance } => {
                lift.validate().and_then(|_| resistance.validate())
            }
        }
    }
}

/// Which hover thrust the position controller assumes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum HoverThrust<T: Real> {
    /// `m g` from the nominal model (the paper).
    #[default]
    Nominal,
    /// PX4-style hover-thrust estimator.
    Estimator(HoverThrustParams<T>),
    /// ArduCopter's `MOT_THST_HOVER` learning ([`ThrottleHover`]).
    ArduPilotLearning(ThrottleHoverParams<T>),
}

impl<T: Real> HoverThrust<T> {
    /// Checks the estimator's parameters (nothing for `Nominal`).
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::Nominal => Ok(()),
            Self::Estimator(p) => p.validate(),
            Self::ArduPilotLearning(p) => p.validate(),
        }
    }
}

/// Which voltage the ESC map divides by.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum EscVoltage<T: Real> {
    /// The calibration voltage `V_ref` (the paper).
    #[default]
    Reference,
    /// The low-passed, limited measured bus voltage ([`VoltageFeedForward`]).
    FeedForward(VoltageFeedForwardParams<T>),
}

impl<T: Real> EscVoltage<T> {
    /// Checks the feed-forward's parameters (nothing for `Reference`).
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::Reference => Ok(()),
            Self::FeedForward(p) => p.validate(),
        }
    }
}

/// The running battery compensation of the cascade: the chosen compensator with its state.
///
/// Its [`Estimator::State`] is the whole next compensator, so a commit can never pair the state of
/// one compensation with another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BatteryCompensator<T: Real> {
    /// PX4-style battery scaling.
    Px4Scaling(Px4BatteryScaling<T>),
    /// ArduPilot-style lift compensation.
    ArduPilotLift(ArduPilotLift<T>),
}

impl<T: Real> BatteryCompensator<T> {
    /// The compensator `choice` asks for (`None` for [`BatteryCompensation::None`]).
    pub fn new(choice: &BatteryCompensation<T>) -> Result<Option<Self>> {
        Ok(match choice {
            BatteryCompensation::None => None,
            BatteryCompensation::Px4Scaling {
                scaling,
                resistance,
            } => Some(Self::Px4Scaling(Px4BatteryScaling::new(
                *scaling,
                *resistance,
            )?)),
            BatteryCompensation::ArduPilotLift { lift, resistance } => {
                Some(Self::ArduPilotLift(ArduPilotLift::new(*lift, *resistance)?))
            }
        })
    }

    /// The ESC command the stack sends for the nominal command `nominal` (dimensionless, what
    /// the allocation asks of a rotor at `V_ref`), before the `[u_min, u_max]` clamp.
    #[inline]
    pub fn command(&self, nominal: T) -> T {
        match self {
            Self::Px4Scaling(c) => c.command(nominal),
            Self::ArduPilotLift(c) => c.command(nominal),
        }
    }
}

impl<T: Real> Estimator for BatteryCompensator<T> {
    type Input = PowerInput<T>;
    type Output = CompensationTerms<T>;
    type State = Self;

    fn evaluate(&self, input: &PowerInput<T>) -> Result<(CompensationTerms<T>, Self)> {
        Ok(match self {
            Self::Px4Scaling(c) => {
                let (terms, next) = c.evaluate(input)?;
                (terms, Self::Px4Scaling(next))
            }
            Self::ArduPilotLift(c) => {
                let (terms, next) = c.evaluate(input)?;
                (terms, Self::ArduPilotLift(next))
            }
        })
    }

    fn commit(&mut self, state: Self) {
        *self = state;
    }
}

/// The law of a battery compensation: from the measured bus voltage `V` (V), current `I` (A),
/// the resistance estimate `R̂` (Ω per cell) and the cell count `n`, the quantity that is
/// low-passed, its filter time constant, and the set-point scale of the filtered value.
/// Implemented by each compensation's parameter struct ([`BatteryScalingParams`],
/// [`LiftCompensationParams`]); [`SagCompensation`] runs it.
pub trait SagLaw<T: Real>: Copy {
    /// Checks the parameters.
    fn validate(&self) -> Result<()>;
    /// Time constant `τ` of the low-pass (s).
    fn time_constant(&self) -> T;
    /// The low-pass gain of one step of `dt` (s): `1 − e^{−dt/τ}` unless the stack's filter is
    /// another first-order discretisation.
    fn filter_gain(&self, dt: T) -> T {
        T::one() - (-dt / self.time_constant()).exp()
    }
    /// The quantity to low-pass.
    fn measured(&self, voltage: T, current: T, resistance: T, cells: T) -> T;
    /// The scale of the normalised thrust and torque for the filtered quantity (dimensionless).
    fn scale(&self, filtered: T) -> T;
    /// The ESC command for the nominal command `nominal` (dimensionless, what the allocation
    /// asks of the rotor at `V_ref`) at the filtered quantity: the stack's output path.
    fn command(&self, filtered: T, nominal: T) -> T;
}

/// A battery compensation with its state: the resistance estimate `R̂` and one low-passed
/// quantity, under the law `L` ([`Px4BatteryScaling`], [`ArduPilotLift`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SagCompensation<T: Real, L> {
    law: L,
    cells: T,
    estimator: ResistanceEstimator<T>,
    /// The low-passed quantity; `None` before the first update.
    filtered: Option<T>,
}

impl<T: Real, L: SagLaw<T>> SagCompensation<T, L> {
    /// A new compensation for a pack of `resistance.cells` cells.
    pub fn new(law: L, resistance: ResistanceParams<T>) -> Result<Self> {
        law.validate()?;
        Ok(Self {
            law,
            cells: resistance.cells,
            estimator: ResistanceEstimator::new(resistance)?,
            filtered: None,
        })
    }

    /// The last scale (1 before the first update).
    pub fn scale(&self) -> T {
        self.filtered.map_or(T::one(), |x| self.law.scale(x))
    }

    /// The ESC command for the nominal command `nominal` at the last filtered quantity
    /// ([`SagLaw::command`]; `nominal` itself before the first update).
    pub fn command(&self, nominal: T) -> T {
        self.filtered
            .map_or(nominal, |x| self.law.command(x, nominal))
    }
}

impl<T: Real, L: SagLaw<T>> Estimator for SagCompensation<T, L> {
    type Input = PowerInput<T>;
    type Output = CompensationTerms<T>;
    type State = Self;

    /// `R̂` from the measurement, then the law's quantity low-passed, then its scale; an extreme
    /// measurement that overflows is a typed error (the state kept).
    fn evaluate(&self, input: &PowerInput<T>) -> Result<(CompensationTerms<T>, Self)> {
        input.validate()?;
        let (voltage, current) = (input.bus_voltage, input.current);
        let mut next = *self;
        next.estimator = self.estimator.step(voltage, current);
        let r = next.estimator.resistance();
        let x = self.law.measured(voltage, current, r, self.cells);
        let filtered = match self.filtered {
            None => x,
            Some(y) => y + (x - y) * self.law.filter_gain(input.dt),
        };
        let scale = self.law.scale(filtered);
        next.filtered = Some(filtered);
        if !(next.estimator.is_finite() && filtered.is_finite() && scale.is_finite()) {
            return Err(Error::NonFinite {
                field: "battery_compensation",
            });
        }
        let terms = CompensationTerms {
            scale,
            resistance: r,
            filtered,
        };
        Ok((terms, next))
    }

    fn commit(&mut self, state: Self) {
        *self = state;
    }
}

/// First-order low-pass `y += (x − y)(1 − e^{−dt/τ})`, initialised on the first sample.
#[inline]
pub(crate) fn low_pass<T: Real>(previous: Option<T>, x: T, dt: T, tau: T) -> T {
    match previous {
        None => x,
        Some(y) => y + (x - y) * (T::one() - (-dt / tau).exp()),
    }
}

/// Input sequences for the [`Estimator`] contract tests of the compensations.
#[cfg(test)]
pub(crate) mod test_inputs {
    use super::PowerInput;

    /// Power measurements with excitation, a few invalid ones among them.
    pub(crate) fn power(n: usize) -> impl Iterator<Item = PowerInput<f64>> {
        (0..n).map(|k| {
            let i = 20.0 + 10.0 * (k as f64 * 0.05).sin();
            let bus_voltage = match k % 17 {
                5 => -1.0,
                11 => f64::NAN,
                _ => 6.0 * (4.0 - 0.012 * i),
            };
            let current = if k % 13 == 7 { f64::INFINITY } else { i };
            let dt = if k % 19 == 3 { 0.0 } else { 0.01 };
            PowerInput {
                bus_voltage,
                current,
                dt,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::contract;

    #[test]
    fn battery_compensator_follows_the_estimator_contract() {
        for choice in [
            BatteryCompensation::Px4Scaling {
                scaling: BatteryScalingParams::default(),
                resistance: ResistanceParams::default(),
            },
            BatteryCompensation::ArduPilotLift {
                lift: LiftCompensationParams::default(),
                resistance: ResistanceParams::default(),
            },
        ] {
            let c = BatteryCompensator::new(&choice).unwrap().unwrap();
            let accepted = contract::check(c, test_inputs::power(300), |c, out| match c {
                BatteryCompensator::Px4Scaling(p) => p.scale() == out.scale,
                BatteryCompensator::ArduPilotLift(a) => a.scale() == out.scale,
            });
            assert!(accepted > 200 && accepted < 300, "{accepted}");
        }
        assert!(
            BatteryCompensator::<f64>::new(&BatteryCompensation::None)
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn only_the_chosen_compensation_is_validated() {
        let bad_resistance = ResistanceParams {
            forgetting: 2.0,
            ..Default::default()
        };
        assert!(BatteryCompensation::<f64>::None.validate().is_ok());
        let e = BatteryCompensation::Px4Scaling {
            scaling: BatteryScalingParams::default(),
            resistance: bad_resistance,
        }
        .validate()
        .unwrap_err();
        assert!(
            matches!(
                e,
                crate::Error::InvalidParameter {
                    field: "resistance.forgetting",
                    value: 2.0,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(HoverThrust::<f64>::Nominal.validate().is_ok());
        let bad_hover = HoverThrustParams {
            gate: -1.0,
            ..Default::default()
        };
        assert!(HoverThrust::Estimator(bad_hover).validate().is_err());
        assert!(EscVoltage::<f64>::Reference.validate().is_ok());
        let bad_vff = VoltageFeedForwardParams {
            min_fraction: 1.5,
            ..Default::default()
        };
        assert!(EscVoltage::FeedForward(bad_vff).validate().is_err());
    }
}
