//! Internal-resistance estimation of the battery compensations: recursive least squares (RLS) on
//! the cell model `V/n = V_oc − R I`.
//!
//! With the regressor `φ = [1, −I]` and `θ = [V_oc, R]`, one update is
//! `K = P φ / (λ_f + φᵀ P φ)`, `θ ← θ + K (V/n − φᵀ θ)`, `P ← (P − K φᵀ P)/λ_f`, with `λ_f` the
//! forgetting factor (0.95), `R̂` clamped to `[0, R_max]` and every entry of `P` to `±10³` (a long
//! stretch without excitation cannot blow it up). The first measurement only initialises
//! `V̂_oc = V/n + R₀ I`. The compensations add the sag `R̂ I` back to the measured voltage, as PX4
//! and ArduPilot do with their own resistance estimates.

use crate::check::{self, Interval, Named};
use crate::error::{Error, Result};
use crate::estimator::Estimator;
use crate::scalar::{Real, lit};

use super::PowerInput;

/// Parameters of the internal-resistance estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ResistanceParams<T: Real> {
    /// Cells in series `n` (count, as a real).
    pub cells: T,
    /// Configured resistance per cell `R₀` (Ω); used as the initial estimate, and alone if `online`
    /// is false.
    pub resistance: T,
    /// Fit `R` online by recursive least squares.
    pub online: bool,
    /// RLS forgetting factor `λ_f` (dimensionless, in (0, 1]).
    pub forgetting: T,
    /// Largest accepted estimate `R_max` (Ω per cell).
    pub max_resistance: T,
}

impl<T: Real> Default for ResistanceParams<T> {
    fn default() -> Self {
        Self {
            cells: lit(6.0),
            resistance: lit(0.01),
            online: true,
            forgetting: lit(0.95),
            max_resistance: lit(0.1),
        }
    }
}

impl<T: Real> ResistanceParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.cells).named("resistance.cells")?;
        check::non_negative(self.resistance).named("resistance.resistance")?;
        check::in_range(self.forgetting, Interval::left_open(0.0, 1.0))
            .named("resistance.forgetting")?;
        check::positive(self.max_resistance).named("resistance.max_resistance")
    }
}

/// One resistance estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResistanceEstimate<T: Real> {
    /// Open-circuit cell voltage `V̂_oc` (V).
    pub open_circuit_voltage: T,
    /// Resistance per cell `R̂` (Ω).
    pub resistance: T,
}

/// RLS estimate of `[V_oc, R]` for one cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResistanceEstimator<T: Real> {
    params: ResistanceParams<T>,
    /// `[V_oc (V), R (Ω)]`.
    theta: [T; 2],
    /// Covariance, row-major 2×2.
    p: [T; 4],
    initialised: bool,
}

impl<T: Real> ResistanceEstimator<T> {
    /// A new estimator.
    pub fn new(params: ResistanceParams<T>) -> Result<Self> {
        params.validate()?;
        Ok(Self {
            theta: [T::zero(), params.resistance],
            p: [lit(1.0), T::zero(), T::zero(), lit(1e-4)],
            params,
            initialised: false,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ResistanceParams<T> {
        &self.params
    }

    /// The current estimate of the resistance per cell (Ω).
    pub fn resistance(&self) -> T {
        self.theta[1]
    }

    /// `true` if every term of the estimate and its covariance is finite.
    pub fn is_finite(&self) -> bool {
        self.theta
            .iter()
            .chain(self.p.iter())
            .all(|x| x.is_finite())
    }

    /// The RLS step on validated inputs, without the finiteness check of the result (the battery
    /// compensations check it together with their own terms).
    #[must_use]
    pub(crate) fn step(&self, voltage: T, current: T) -> Self {
        let mut next = *self;
        let y = voltage / self.params.cells;
        if !self.initialised {
            next.theta = [y + self.params.resistance * current, self.params.resistance];
            next.initialised = true;
            return next;
        }
        if !self.params.online {
            return next;
        }
        // regressor φ = [1, −I]
        let (f0, f1) = (T::one(), -current);
        let [p00, p01, p10, p11] = self.p;
        let pf0 = p00 * f0 + p01 * f1;
        let pf1 = p10 * f0 + p11 * f1;
        let lam = self.params.forgetting;
        let denom = lam + f0 * pf0 + f1 * pf1;
        let (k0, k1) = (pf0 / denom, pf1 / denom);
        let innovation = y - (self.theta[0] * f0 + self.theta[1] * f1);
        let r = (self.theta[1] + k1 * innovation)
            .max(T::zero())
            .min(self.params.max_resistance);
        next.theta = [self.theta[0] + k0 * innovation, r];
        // P ← (P − K φᵀ P)/λ, bounded so that a long stretch without excitation cannot blow it up
        let cap = lit::<T>(1e3);
        let clampv = |x: T| x.max(-cap).min(cap);
        next.p = [
            clampv((p00 - k0 * pf0) / lam),
            clampv((p01 - k0 * pf1) / lam),
            clampv((p10 - k1 * pf0) / lam),
            clampv((p11 - k1 * pf1) / lam),
        ];
        next
    }
}

impl<T: Real> Estimator for ResistanceEstimator<T> {
    /// Bus voltage and current (`dt` is not used).
    type Input = PowerInput<T>;
    type Output = ResistanceEstimate<T>;
    type State = Self;

    fn evaluate(&self, input: &PowerInput<T>) -> Result<(ResistanceEstimate<T>, Self)> {
        input.validate()?;
        let next = self.step(input.bus_voltage, input.current);
        if !next.is_finite() {
            return Err(Error::NonFinite {
                field: "resistance.estimate",
            });
        }
        Ok((
            ResistanceEstimate {
                open_circuit_voltage: next.theta[0],
                resistance: next.theta[1],
            },
            next,
        ))
    }

    fn commit(&mut self, state: Self) {
        *self = state;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compensation::test_inputs;
    use crate::estimator::contract;

    #[test]
    fn rls_recovers_the_resistance_of_a_linear_cell() {
        // V/n = 4.0 − 0.012 I with a current that varies (excitation)
        let mut est = ResistanceEstimator::new(ResistanceParams::<f64>::default()).unwrap();
        for k in 0..2000 {
            let i = 20.0 + 10.0 * (k as f64 * 0.05).sin();
            let v = 6.0 * (4.0 - 0.012 * i);
            let out = est
                .update(&PowerInput {
                    bus_voltage: v,
                    current: i,
                    dt: 0.01,
                })
                .unwrap();
            assert_eq!(out.resistance, est.resistance());
        }
        assert!(
            (est.resistance() - 0.012).abs() < 1e-4,
            "{}",
            est.resistance()
        );
    }

    #[test]
    fn follows_the_estimator_contract() {
        for online in [true, false] {
            let est = ResistanceEstimator::new(ResistanceParams::<f64> {
                online,
                ..Default::default()
            })
            .unwrap();
            let accepted = contract::check(est, test_inputs::power(300), |e, out| {
                e.resistance() == out.resistance
            });
            assert!(accepted > 200 && accepted < 300, "{accepted}");
        }
    }

    #[test]
    fn forgetting_factor_is_in_its_interval() {
        for bad in [0.0, 1.01, f64::NAN] {
            let p = ResistanceParams {
                forgetting: bad,
                ..Default::default()
            };
            assert!(matches!(
                p.validate(),
                Err(Error::InvalidParameter {
                    field: "resistance.forgetting",
                    ..
                })
            ));
        }
    }
}
