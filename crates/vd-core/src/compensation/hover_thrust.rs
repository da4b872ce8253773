//! PX4's hover-thrust estimator, `ZeroOrderHoverThrustEkf` (PX4-Autopilot
//! `src/modules/mc_hover_thrust_estimator/zero_order_hover_thrust_ekf.{hpp,cpp}`, with the
//! speed-dependent noise scale of `MulticopterHoverThrustEstimator.cpp` and the defaults of
//! `hover_thrust_estimator_params.c`).
//!
//! A one-state Kalman filter on the normalised hover thrust `T_h` (dimensionless, thrust over the
//! collective maximum `f_max`). Measurement model: `a_up = g T / T_h − g`, with `a_up` the measured
//! upward acceleration (m/s², `−a_z` in NED) and `T` the vertical component of the normalised
//! thrust set-point before battery scaling, as PX4 fuses it (the cascade passes `−F_d,z / f_max`
//! of the previous tick). One update over `dt`, in upstream's order:
//!
//! * predict (`predict`): `P ← P + q dt²`, `q = σ_p²` (`HTE_HT_NOISE = 0.0036`);
//! * noise scale (`MulticopterHoverThrustEstimator::Run`):
//!   `c = max(max(|v_z| − v_z,thr + 1, 1), max(‖v_xy‖ − v_xy,thr + 1, 1))` with
//!   `v_z,thr = 2 m/s` (`HTE_VZ_THR`), `v_xy,thr = 10 m/s` (`HTE_VXY_THR`); `R = σ_a² c²`;
//! * `H = −g T / T̂_h²`, `ν = a_up − (g T / T̂_h − g)`, `S = max(H P H + R, R)`, `K = P H / S`,
//!   test ratio `r = ν² / (γ² S)` (`γ = HTE_ACC_GATE = 3`);
//! * `r < 1`: `T̂_h ← clamp(T̂_h + K ν, T_min, T_max)` (`[0.1, 0.9]`),
//!   `P ← clamp((1 − K H) P, 10⁻¹⁰, 1)`, and the residual `ε` is the innovation recomputed with
//!   the new `T̂_h`; otherwise `ε = ν`, and if the low-passed signed test ratio `|r̄| > 0.2` (many
//!   rejections in a row, `isLargeOffsetDetected`), `P ← P + 10³ q dt` (`bumpStateVariance`);
//! * low-passes (`updateLpf`, `α = dt/(τ_b + dt)`, `τ_b = 1 s`): `ε̄ ← (1 − α) ε̄ + α ε`,
//!   `r̄ ← (1 − α) r̄ + α clamp(sign(ν) r, −1, 1)`;
//! * accelerometer noise (`updateMeasurementNoise`, `α_n = dt/(τ_n + dt)`, `τ_n = 2 s`):
//!   `σ_a² ← clamp((1 − α_n) σ_a² + α_n ((ε − ε̄)² + H P H), 1, 400)` (m/s²)².
//!
//! Initial state: `P = HTE_HT_ERR_INIT² = 0.01`, `σ_a² = 5` (`resetAccelNoise`), `ε̄ = r̄ = 0`.
//! The position controller then uses `T̂_h` as its hover thrust: its mass becomes
//! `m̂ = T̂_h f_max / g`.
//!
//! Not ported: the `valid` flag (PX4's position controller keeps `MPC_THR_HOVER` until
//! `P < 0.001` for 2 s; here the estimate is used from the start, which starts at the nominal
//! `m g / f_max`), the in-air / armed gating, and the `HTE_THR_RANGE` band around `MPC_THR_HOVER`
//! (the bounds are the fixed `[0.1, 0.9]`). The bump uses `dt` as in the upstream version the
//! issue cites; a later upstream revision multiplies by `dt²`.

use crate::check::{self, Named};
use crate::error::{Error, Result};
use crate::estimator::Estimator;
use crate::input;
use crate::scalar::{Real, lit};

/// PX4 hover-thrust estimator parameters; `Default` is PX4's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct HoverThrustParams<T: Real> {
    /// Process noise `σ_p` of `T_h` (1/s; PX4 `HTE_HT_NOISE` = 0.0036); `q = σ_p²`.
    pub process_noise: T,
    /// Initial standard deviation of `T_h` (dimensionless; PX4 `HTE_HT_ERR_INIT` = 0.1).
    pub initial_std: T,
    /// Initial accelerometer-noise standard deviation `σ_a` (m/s²; PX4 `resetAccelNoise`: √5).
    pub acceleration_noise: T,
    /// Innovation gate `γ` (in standard deviations; PX4 `HTE_ACC_GATE` = 3).
    pub gate: T,
    /// Time constant `τ_n` of the accelerometer-noise learning (s; PX4 2 s).
    pub noise_time_constant: T,
    /// Time constant `τ_b` of the residual-bias and test-ratio low-passes (s; PX4 1 s).
    pub bias_time_constant: T,
    /// Bounds of the learnt accelerometer-noise variance `σ_a²` ((m/s²)²; PX4 `[1, 400]`).
    pub noise_variance_min: T,
    /// Upper bound of `σ_a²` ((m/s²)²; PX4 400).
    pub noise_variance_max: T,
    /// `|r̄|` above which the state variance is bumped (dimensionless; PX4 0.2).
    pub offset_ratio: T,
    /// Lower bound `T_min` of `T̂_h` (dimensionless; PX4 0.1).
    pub min: T,
    /// Upper bound `T_max` of `T̂_h` (dimensionless, in (`min`, 1]; PX4 0.9).
    pub max: T,
    /// Horizontal speed above which the measurement noise is raised (m/s; PX4 `HTE_VXY_THR` = 10).
    pub horizontal_speed_threshold: T,
    /// Vertical speed above which the measurement noise is raised (m/s; PX4 `HTE_VZ_THR` = 2).
    pub vertical_speed_threshold: T,
}

impl<T: Real> Default for HoverThrustParams<T> {
    fn default() -> Self {
        Self {
            process_noise: lit(0.0036),
            initial_std: lit(0.1),
            acceleration_noise: lit::<T>(5.0).sqrt(),
            gate: lit(3.0),
            noise_time_constant: lit(2.0),
            bias_time_constant: lit(1.0),
            noise_variance_min: lit(1.0),
            noise_variance_max: lit(400.0),
            offset_ratio: lit(0.2),
            min: lit(0.1),
            max: lit(0.9),
            horizontal_speed_threshold: lit(10.0),
            vertical_speed_threshold: lit(2.0),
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
        check::positive(self.noise_time_constant).named("hover_thrust.noise_time_constant")?;
        check::positive(self.bias_time_constant).named("hover_thrust.bias_time_constant")?;
        check::positive(self.noise_variance_min).named("hover_thrust.noise_variance_min")?;
        check::positive(self.noise_variance_max).named("hover_thrust.noise_variance_max")?;
        check::that(
            self.noise_variance_max,
            self.noise_variance_min <= self.noise_variance_max,
            ">= hover_thrust.noise_variance_min",
        )
        .named("hover_thrust.noise_variance_max")?;
        check::positive(self.offset_ratio).named("hover_thrust.offset_ratio")?;
        check::positive(self.min).named("hover_thrust.min")?;
        check::in_range(self.max, check::Interval::left_open(0.0, 1.0))
            .named("hover_thrust.max")?;
        check::that(self.max, self.min < self.max, "> hover_thrust.min")
            .named("hover_thrust.max")?;
        check::non_negative(self.horizontal_speed_threshold)
            .named("hover_thrust.horizontal_speed_threshold")?;
        check::non_negative(self.vertical_speed_threshold)
            .named("hover_thrust.vertical_speed_threshold")
    }

    /// PX4's measurement-noise scale `c ≥ 1` for horizontal speed `‖v_xy‖` and vertical speed
    /// `|v_z|` (m/s): `max(‖v_xy‖ − v_xy,thr + 1, |v_z| − v_z,thr + 1, 1)`.
    pub fn noise_scale(&self, horizontal_speed: T, vertical_speed: T) -> T {
        let one = T::one();
        let xy = (horizontal_speed.abs() - self.horizontal_speed_threshold + one).max(one);
        let z = (vertical_speed.abs() - self.vertical_speed_threshold + one).max(one);
        xy.max(z)
    }
}

/// What one hover-thrust update needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverThrustInput<T: Real> {
    /// Normalised vertical thrust set-point `T` commanded over the interval (dimensionless).
    pub thrust: T,
    /// Measured upward acceleration `a_up` (m/s², `−a_z` in NED).
    pub up_acceleration: T,
    /// Horizontal speed `‖v_xy‖` (m/s), for the measurement-noise scale.
    pub horizontal_speed: T,
    /// Vertical speed `v_z` (m/s, either sign), for the measurement-noise scale.
    pub vertical_speed: T,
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
    /// Innovation test ratio `r = ν² / (γ² S)` (dimensionless; accepted if `< 1`).
    pub test_ratio: T,
    /// Learnt accelerometer-noise variance `σ_a²` after the update ((m/s²)²).
    pub noise_variance: T,
    /// Whether the measurement passed the gate.
    pub accepted: bool,
}

/// The hover-thrust Kalman filter with its state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverThrustEstimator<T: Real> {
    params: HoverThrustParams<T>,
    gravity: T,
    /// `T̂_h` (dimensionless).
    estimate: T,
    /// `P` (dimensionless²).
    variance: T,
    /// `σ_a²` ((m/s²)²).
    noise_variance: T,
    /// `ε̄` (m/s²).
    residual_lpf: T,
    /// `r̄` (dimensionless).
    ratio_lpf: T,
}

impl<T: Real> HoverThrustEstimator<T> {
    /// An estimator starting at `initial` (normalised hover thrust, clamped to the bounds),
    /// gravity `g` (m/s²).
    pub fn new(params: HoverThrustParams<T>, initial: T, gravity: T) -> Result<Self> {
        params.validate()?;
        check::positive(initial).named("hover_thrust.initial")?;
        check::positive(gravity).named("hover_thrust.gravity")?;
        Ok(Self {
            estimate: initial.max(params.min).min(params.max),
            variance: params.initial_std * params.initial_std,
            noise_variance: params.acceleration_noise * params.acceleration_noise,
            residual_lpf: T::zero(),
            ratio_lpf: T::zero(),
            params,
            gravity,
        })
    }

    /// The estimate `T̂_h` (normalised).
    pub fn estimate(&self) -> T {
        self.estimate
    }

    /// The state variance `P` (dimensionless²).
    pub fn variance(&self) -> T {
        self.variance
    }

    /// The learnt accelerometer-noise variance `σ_a²` ((m/s²)²).
    pub fn noise_variance(&self) -> T {
        self.noise_variance
    }

    /// The parameters.
    pub fn params(&self) -> &HoverThrustParams<T> {
        &self.params
    }
}

/// `−1`, `0` or `1` by the sign of `x` (PX4's `matrix::sign`).
#[inline]
fn sign<T: Real>(x: T) -> T {
    if x > T::zero() {
        T::one()
    } else if x < T::zero() {
        -T::one()
    } else {
        T::zero()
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
            horizontal_speed,
            vertical_speed,
            dt,
        } = *input;
        input::time_step(dt)?;
        input::finite("thrust", thrust)?;
        input::finite("acceleration", up_acceleration)?;
        input::finite("horizontal_speed", horizontal_speed)?;
        input::finite("vertical_speed", vertical_speed)?;
        let p = &self.params;
        let (one, g) = (T::one(), self.gravity);
        let q = p.process_noise * p.process_noise;
        let mut next = *self;
        // predict
        next.variance = self.variance + q * dt * dt;
        // fuse
        let c = p.noise_scale(horizontal_speed, vertical_speed);
        let r = self.noise_variance * c * c;
        let x = self.estimate;
        let h = -g * thrust / (x * x);
        let s = (h * next.variance * h + r).max(r);
        let innovation = up_acceleration - (g * thrust / x - g);
        let k = next.variance * h / s;
        let test_ratio = innovation * innovation / (p.gate * p.gate * s);
        let accepted = test_ratio < one;
        let residual = if accepted {
            next.estimate = (x + k * innovation).max(p.min).min(p.max);
            next.variance = ((one - k * h) * next.variance).max(lit(1e-10)).min(one);
            up_acceleration - (g * thrust / next.estimate - g)
        } else {
            if self.ratio_lpf.abs() > p.offset_ratio {
                next.variance += lit::<T>(1e3) * q * dt;
            }
            innovation
        };
        let alpha = dt / (p.bias_time_constant + dt);
        next.residual_lpf = (one - alpha) * self.residual_lpf + alpha * residual;
        let signed_ratio = (sign(innovation) * test_ratio).max(-one).min(one);
        next.ratio_lpf = (one - alpha) * self.ratio_lpf + alpha * signed_ratio;
        let alpha_n = dt / (p.noise_time_constant + dt);
        let unbiased = residual - next.residual_lpf;
        next.noise_variance = ((one - alpha_n) * self.noise_variance
            + alpha_n * (unbiased * unbiased + h * next.variance * h))
            .max(p.noise_variance_min)
            .min(p.noise_variance_max);
        // extreme accelerations overflow the squares: a typed error, the state kept
        if !(innovation.is_finite()
            && test_ratio.is_finite()
            && next.estimate.is_finite()
            && next.variance.is_finite()
            && next.residual_lpf.is_finite()
            && next.noise_variance.is_finite()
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
                test_ratio,
                noise_variance: next.noise_variance,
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
            horizontal_speed: 0.0,
            vertical_speed: 0.0,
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
            noise_variance_max: 0.5,
            ..Default::default()
        };
        assert!(matches!(
            p.validate(),
            Err(Error::InvalidParameter {
                field: "hover_thrust.noise_variance_max",
                ..
            })
        ));
    }

    #[test]
    fn noise_scale_rises_above_the_speed_thresholds() {
        let p = HoverThrustParams::<f64>::default();
        // hand values: below both thresholds 1; |v_z| = 3.5 → 3.5 − 2 + 1 = 2.5;
        // ‖v_xy‖ = 12 → 12 − 10 + 1 = 3; the larger of the two
        assert_eq!(p.noise_scale(9.9, 1.9), 1.0);
        assert_eq!(p.noise_scale(0.0, -3.5), 2.5);
        assert_eq!(p.noise_scale(12.0, 0.0), 3.0);
        assert_eq!(p.noise_scale(12.0, 3.5), 3.0);
    }
}
