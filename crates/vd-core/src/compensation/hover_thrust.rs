//! PX4-style hover-thrust estimator (PX4 `mc_hover_thrust_estimator`).
//!
//! A one-state Kalman filter on the normalised hover thrust `T_h` (dimensionless, thrust over the
//! collective maximum `f_max`). Measurement model: `a_up = g T / T_h − g`, with `a_up` the measured
//! upward acceleration (m/s², `−a_z` in NED) and `T` the vertical component of the normalised
//! thrust
//! set-point before battery scaling, as PX4 fuses it (the cascade passes `−F_d,z / f_max` of the
//! previous tick). One update over `dt`:
//!
//! * prior `P⁻ = P + σ_p² dt` (process noise `σ_p`, PX4 `HTE_HT_NOISE`);
//! * `H = −g T / T̂_h²`, innovation `ν = a_up − (g T / T̂_h − g)`, `S = H² P⁻ + R`;
//! * the measurement is accepted if `ν² ≤ γ² S` (gate `γ = 3σ`, PX4 `HTE_ACC_GATE`): then
//!   `K = P⁻ H / S`, `T̂_h ← clamp(T̂_h + K ν, T_min, T_max)`, `P = (1 − K H) P⁻`; else `P = P⁻`;
//! * the measurement noise adapts to the innovations, `R ← β R + (1 − β) max(ν² − H² P⁻, 10⁻⁴)`.
//!
//! The position controller then uses `T̂_h` as its hover thrust: its mass becomes
//! `m̂ = T̂_h f_max / g`.

use crate::check::{self, Interval, Named};
use crate::error::{Error, Result};
use crate::estimator::Estimator;
use crate::input;
use crate::scalar::{Real, lit};

/// PX4-style hover-thrust estimator parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct HoverThrustParams<T: Real> {
    /// Process noise `σ_p` of `T_h` (1/√s; PX4 `HTE_HT_NOISE` = 0.0036).
    pub process_noise: T,
    /// Initial standard deviation of `T_h` (dimensionless; PX4 `HTE_HT_ERR_INIT` = 0.1).
    pub initial_std: T,
    /// Initial measurement-noise standard deviation `√R` of the acceleration (m/s²).
    pub acceleration_noise: T,
    /// Innovation gate `γ` (in standard deviations; PX4 `HTE_ACC_GATE` = 3).
    pub gate: T,
    /// Forgetting factor `β` of the measurement-noise adaptation (dimensionless, in (0, 1)).
    pub noise_adaptation: T,
    /// Lower bound `T_min` of `T̂_h` (dimensionless, > 0).
    pub min: T,
    /// Upper bound `T_max` of `T̂_h` (dimensionless, in (`min`, 1]).
    pub max: T,
}

impl<T: Real> Default for HoverThrustParams<T> {
    fn default() -> Self {
        Self {
            process_noise: lit(0.0036),
            initial_std: lit(0.1),
            acceleration_noise: lit(0.5),
            gate: lit(3.0),
            noise_adaptation: lit(0.99),
            min: lit(0.05),
            max: lit(0.9),
        }
    }
}

impl<T: Real> HoverThrustParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.process_noise).named("hover_thrust.process_noise")?;
        check::positive(self.initial_std).named("hover_thrust.initial_std")?;
        check::positive(self.acceleration_noise).named("hover_thrust.acceleration_noise")?;
        check::positive(self.gate).named("hover_thrust.gate")?;
        check::in_range(self.noise_adaptation, Interval::open(0.0, 1.0))
            .named("hover_thrust.noise_adaptation")?;
        check::positive(self.min).named("hover_thrust.min")?;
        check::in_range(self.max, Interval::left_open(0.0, 1.0)).named("hover_thrust.max")?;
        check::that(self.max, self.min < self.max, "> hover_thrust.min").named("hover_thrust.max")
    }
}

/// What one hover-thrust update needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverThrustInput<T: Real> {
    /// Normalised vertical thrust set-point `T` commanded over the interval (dimensionless).
    pub thrust: T,
    /// Measured upward acceleration `a_up` (m/s², `−a_z` in NED).
    pub up_acceleration: T,
    /// Length of the interval (s).
    pub dt: T,
}

/// Terms of one hover-thrust update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverThrustTerms<T: Real> {
    /// Estimate `T̂_h` (normalised, dimensionless).
    pub estimate: T,
    /// Its standard deviation `√P` (dimensionless).
    pub std: T,
    /// Innovation `ν = a_up − (g T / T̂_h − g)` (m/s²).
    pub innovation: T,
    /// Whether the measurement passed the gate.
    pub accepted: bool,
}

/// The hover-thrust Kalman filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverThrustEstimator<T: Real> {
    params: HoverThrustParams<T>,
    gravity: T,
    estimate: T,
    variance: T,
    noise: T,
}

impl<T: Real> HoverThrustEstimator<T> {
    /// An estimator starting at `initial` (normalised hover thrust), gravity `g` (m/s²).
    pub fn new(params: HoverThrustParams<T>, initial: T, gravity: T) -> Result<Self> {
        params.validate()?;
        check::positive(initial).named("hover_thrust.initial")?;
        Ok(Self {
            estimate: initial.max(params.min).min(params.max),
            variance: params.initial_std * params.initial_std,
            noise: params.acceleration_noise * params.acceleration_noise,
            params,
            gravity,
        })
    }

    /// The estimate `T̂_h` (normalised).
    pub fn estimate(&self) -> T {
        self.estimate
    }
}

impl<T: Real> Estimator for HoverThrustEstimator<T> {
    type Input = HoverThrustInput<T>;
    type Output = HoverThrustTerms<T>;
    type State = Self;

    fn evaluate(&self, input: &HoverThrustInput<T>) -> Result<(HoverThrustTerms<T>, Self)> {
        let HoverThrustInput {
            thrust,
            up_acceleration,
            dt,
        } = *input;
        input::time_step(dt)?;
        input::finite("thrust", thrust)?;
        input::finite("acceleration", up_acceleration)?;
        let p = &self.params;
        let g = self.gravity;
        let mut next = *self;
        let x = self.estimate;
        let prior = self.variance + p.process_noise * p.process_noise * dt;
        let h = -g * thrust / (x * x);
        let innovation = up_acceleration - (g * thrust / x - g);
        let s = h * h * prior + self.noise;
        let accepted = innovation * innovation <= p.gate * p.gate * s;
        if accepted {
            let k = prior * h / s;
            next.estimate = (x + k * innovation).max(p.min).min(p.max);
            next.variance = (T::one() - k * h) * prior;
        } else {
            next.variance = prior;
        }
        // measurement noise from the innovations: E[ν²] = H² P + R
        let floor = lit::<T>(1e-4);
        let sample = (innovation * innovation - h * h * prior).max(floor);
        let beta = p.noise_adaptation;
        next.noise = beta * self.noise + (T::one() - beta) * sample;
        // extreme accelerations overflow the squares: a typed error, the state kept
        if !(innovation.is_finite()
            && next.estimate.is_finite()
            && next.variance.is_finite()
            && next.noise.is_finite()
            && next.variance >= T::zero())
        {
            return Err(Error::NonFinite {
                field: "hover_thrust",
            });
        }
        Ok((
            HoverThrustTerms {
                estimate: next.estimate,
                std: next.variance.sqrt(),
                innovation,
                accepted,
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
    use crate::estimator::contract;

    const G: f64 = 9.81;

    fn input(k: usize) -> HoverThrustInput<f64> {
        let thrust = 0.45 + 0.05 * (k as f64 * 0.02).sin();
        HoverThrustInput {
            thrust,
            up_acceleration: G * thrust / 0.45 - G,
            dt: 0.01,
        }
    }

    #[test]
    fn converges_to_the_true_hover_thrust() {
        // true: a_up = g T / 0.45 − g; the estimator starts at 0.35
        let mut h =
            HoverThrustEstimator::new(HoverThrustParams::<f64>::default(), 0.35, G).unwrap();
        for k in 0..3000 {
            h.update(&input(k)).unwrap();
        }
        assert!((h.estimate() - 0.45).abs() < 2e-3, "{}", h.estimate());
    }

    #[test]
    fn follows_the_estimator_contract() {
        let h = HoverThrustEstimator::new(HoverThrustParams::<f64>::default(), 0.35, G).unwrap();
        // outliers (gated), a NaN and an overflowing acceleration among good samples
        let inputs = (0..400).map(|k| match k % 23 {
            4 => HoverThrustInput {
                up_acceleration: 40.0,
                ..input(k)
            },
            9 => HoverThrustInput {
                up_acceleration: f64::NAN,
                ..input(k)
            },
            15 => HoverThrustInput {
                up_acceleration: -1e300,
                ..input(k)
            },
            _ => input(k),
        });
        let accepted = contract::check(h, inputs, |h, out| h.estimate() == out.estimate);
        assert!(accepted > 300 && accepted < 400, "{accepted}");
    }

    #[test]
    fn bounds_are_ordered() {
        let p = HoverThrustParams {
            min: 0.5,
            max: 0.4,
            ..Default::default()
        };
        assert!(matches!(
            p.validate(),
            Err(Error::InvalidParameter {
                field: "hover_thrust.max",
                ..
            })
        ));
        let p = HoverThrustParams {
            noise_adaptation: 1.0,
            ..Default::default()
        };
        assert!(matches!(
            p.validate(),
            Err(Error::InvalidParameter {
                field: "hover_thrust.noise_adaptation",
                ..
            })
        ));
    }
}
