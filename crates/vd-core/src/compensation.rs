//! What flight stacks ship against battery sag, implemented from their documented behaviour so they
//! can be flown beside the paper's observers on the same flights (issue: the study).
//!
//! Unlike the VDO, these use the measured bus voltage `V` (V) and current `I` (A), or a measured
//! acceleration:
//!
//! * [`ResistanceEstimator`]: recursive least squares on the cell model `V/n = V_oc − R I`, forgetting
//!   factor `λ_f` (0.95), giving `R̂` (Ω per cell) and `V̂_oc` (V).
//! * PX4 battery scaling ([`BatteryScalingParams`], PX4 `MC_BAT_SCALE_EN`): `V_cell = V/n + R̂ I`
//!   (the sag added back), low-passed with time constant `τ` (1 s),
//!   `scale = clamp(V_charged / V_cell, 1, 1.3)`; thrust and torque set-points are multiplied by
//!   `scale`.
//! * ArduPilot lift compensation ([`LiftCompensationParams`], ArduPilot `MOT_THST_EXPO` /
//!   `MOT_BAT_VOLT_MAX`): resting voltage `V_rest = V + I R̂ n`, `v = lowpass(V_rest / V_max)`,
//!   `lift_max = v (1 − e) + e v²` (`e = 0.65`); set-points are multiplied by `1 / lift_max`.
//! * [`HoverThrustEstimator`] (PX4 `mc_hover_thrust_estimator`): a one-state Kalman filter on the
//!   normalised hover thrust `T_h`, measurement `a_up = g T / T_h − g` with `T` the vertical
//!   component of the normalised thrust set-point before battery scaling (as PX4 fuses it; the
//!   cascade passes `−F_d,z / f_max` of the previous tick), process noise on `T_h`, a 3σ innovation gate and a measurement noise
//!   adapted from the innovations. The position controller uses `T̂_h` as its hover thrust.
//! * [`VoltageFeedForward`] (vdrone's hybrid): the ESC map uses a low-passed, limited measured bus
//!   voltage instead of `V_ref`, `u_i = ω_i / (K_v V̄)`.
//!
//! Each is a plain parameter struct (`Default` + `validate()`) and a small state with a pure
//! `evaluate` that returns the next state, so the cascade can commit all or nothing.

use crate::check;
use crate::error::{Error, Result};
use crate::scalar::{Real, lit, to_f64};

/// Which battery-voltage compensation scales the set-points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum BatteryCompensationKind {
    /// No scaling.
    #[default]
    None,
    /// PX4-style battery scaling.
    Px4Scaling,
    /// ArduPilot-style lift compensation.
    ArduPilotLift,
}

/// Which hover thrust the position controller assumes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum HoverThrustKind {
    /// `m g` from the nominal model.
    #[default]
    Nominal,
    /// PX4-style hover-thrust estimator.
    Estimator,
}

/// Parameters of the internal-resistance estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ResistanceParams<T: Real> {
    /// Cells in series `n`.
    pub cells: T,
    /// Configured resistance per cell (Ω); used as the initial estimate, and alone if `online` is false.
    pub resistance: T,
    /// Fit `R` online by recursive least squares.
    pub online: bool,
    /// RLS forgetting factor `λ_f` (dimensionless, in (0, 1]).
    pub forgetting: T,
    /// Largest accepted estimate (Ω per cell).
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
        check::positive("resistance.cells", self.cells)?;
        check::non_negative("resistance.resistance", self.resistance)?;
        check::positive("resistance.forgetting", self.forgetting)?;
        if self.forgetting > T::one() {
            return Err(Error::InvalidParameter {
                field: "resistance.forgetting",
                value: to_f64(self.forgetting),
                expected: "<= 1",
            });
        }
        check::positive("resistance.max_resistance", self.max_resistance)
    }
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

    /// One measurement of bus voltage `voltage` (V) and current `current` (A); returns the next state.
    #[must_use]
    pub fn evaluate(&self, voltage: T, current: T) -> Self {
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

/// PX4-style battery scaling parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct BatteryScalingParams<T: Real> {
    /// `V_charged`, the cell voltage at which the scale is 1 (V). PX4's `BAT_V_CHARGED` defaults to
    /// 4.05 V; ours is the 4.2 V at which the ESC map was calibrated, so the scale is 1 at `V_ref`.
    pub charged_cell_voltage: T,
    /// Low-pass time constant `τ` of the compensated cell voltage (s).
    pub time_constant: T,
    /// Largest scale (dimensionless).
    pub max_scale: T,
}

impl<T: Real> Default for BatteryScalingParams<T> {
    fn default() -> Self {
        Self {
            charged_cell_voltage: lit(4.2),
            time_constant: lit(1.0),
            max_scale: lit(1.3),
        }
    }
}

impl<T: Real> BatteryScalingParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(
            "px4_scaling.charged_cell_voltage",
            self.charged_cell_voltage,
        )?;
        check::positive("px4_scaling.time_constant", self.time_constant)?;
        if !(self.max_scale >= T::one() && self.max_scale.is_finite()) {
            return Err(Error::InvalidParameter {
                field: "px4_scaling.max_scale",
                value: to_f64(self.max_scale),
                expected: ">= 1",
            });
        }
        Ok(())
    }
}

/// ArduPilot-style lift compensation parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct LiftCompensationParams<T: Real> {
    /// `V_max`, `MOT_BAT_VOLT_MAX` (V, whole pack).
    pub max_voltage: T,
    /// Thrust-curve exponent `e`, `MOT_THST_EXPO` (dimensionless, in [0, 1]).
    pub thrust_expo: T,
    /// Low-pass cut-off of `V_rest / V_max` (Hz; ArduPilot uses 0.5 Hz).
    pub filter_hz: T,
}

impl<T: Real> Default for LiftCompensationParams<T> {
    fn default() -> Self {
        Self {
            max_voltage: lit(25.2),
            thrust_expo: lit(0.65),
            filter_hz: lit(0.5),
        }
    }
}

impl<T: Real> LiftCompensationParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive("ardupilot_lift.max_voltage", self.max_voltage)?;
        check::non_negative("ardupilot_lift.thrust_expo", self.thrust_expo)?;
        if self.thrust_expo > T::one() {
            return Err(Error::InvalidParameter {
                field: "ardupilot_lift.thrust_expo",
                value: to_f64(self.thrust_expo),
                expected: "<= 1",
            });
        }
        check::positive("ardupilot_lift.filter_hz", self.filter_hz)
    }
}

/// First-order low-pass `y += (x − y)(1 − e^{−dt/τ})`, initialised on the first sample.
#[inline]
fn low_pass<T: Real>(previous: Option<T>, x: T, dt: T, tau: T) -> T {
    match previous {
        None => x,
        Some(y) => y + (x - y) * (T::one() - (-dt / tau).exp()),
    }
}

/// The state of the battery compensations (scaling or lift compensation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryCompensation<T: Real> {
    kind: BatteryCompensationKind,
    px4: BatteryScalingParams<T>,
    ardupilot: LiftCompensationParams<T>,
    cells: T,
    estimator: ResistanceEstimator<T>,
    filtered: Option<T>,
}

/// Terms of one battery-compensation update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensationTerms<T: Real> {
    /// Multiplier applied to thrust and torque set-points (dimensionless, ≥ 1 when boosting).
    pub scale: T,
    /// Estimated resistance per cell (Ω).
    pub resistance: T,
    /// The filtered quantity: compensated cell voltage (V, PX4) or `V_rest/V_max` (ArduPilot).
    pub filtered: T,
}

impl<T: Real> BatteryCompensation<T> {
    /// A compensator of kind `kind`.
    pub fn new(
        kind: BatteryCompensationKind,
        px4: BatteryScalingParams<T>,
        ardupilot: LiftCompensationParams<T>,
        resistance: ResistanceParams<T>,
    ) -> Result<Self> {
        px4.validate()?;
        ardupilot.validate()?;
        Ok(Self {
            kind,
            px4,
            ardupilot,
            cells: resistance.cells,
            estimator: ResistanceEstimator::new(resistance)?,
            filtered: None,
        })
    }

    /// The kind.
    pub fn kind(&self) -> BatteryCompensationKind {
        self.kind
    }

    /// The last scale (1 before the first update or with no compensation).
    pub fn scale(&self) -> T {
        match (self.kind, self.filtered) {
            (BatteryCompensationKind::None, _) | (_, None) => T::one(),
            (BatteryCompensationKind::Px4Scaling, Some(v)) => self.px4_scale(v),
            (BatteryCompensationKind::ArduPilotLift, Some(v)) => self.ardupilot_scale(v),
        }
    }

    fn px4_scale(&self, cell_voltage: T) -> T {
        (self.px4.charged_cell_voltage / cell_voltage)
            .max(T::one())
            .min(self.px4.max_scale)
    }

    fn ardupilot_scale(&self, v: T) -> T {
        let e = self.ardupilot.thrust_expo;
        let lift_max = v * (T::one() - e) + e * v * v;
        // ArduPilot bounds the filtered ratio to its valid range before this; so do we
        T::one() / lift_max.max(lit(0.25))
    }

    /// One measurement of bus voltage (V) and current (A) over `dt` (s): the terms and the next state.
    pub fn evaluate(&self, voltage: T, current: T, dt: T) -> Result<(CompensationTerms<T>, Self)> {
        check::positive("bus_voltage", voltage)?;
        check::finite("current", current)?;
        let mut next = *self;
        next.estimator = self.estimator.evaluate(voltage, current);
        let r = next.estimator.resistance();
        let (filtered, scale) = match self.kind {
            BatteryCompensationKind::None => (voltage, T::one()),
            BatteryCompensationKind::Px4Scaling => {
                let cell = voltage / self.cells + r * current;
                let f = low_pass(self.filtered, cell, dt, self.px4.time_constant);
                (f, self.px4_scale(f))
            }
            BatteryCompensationKind::ArduPilotLift => {
                let rest = (voltage + current * r * self.cells) / self.ardupilot.max_voltage;
                let tau = T::one() / (T::two_pi() * self.ardupilot.filter_hz);
                let f = low_pass(self.filtered, rest.max(lit(0.5)).min(T::one()), dt, tau);
                (f, self.ardupilot_scale(f))
            }
        };
        next.filtered = Some(filtered);
        // extreme measurements overflow the estimator: a typed error, the state kept
        if !(next.estimator.is_finite() && filtered.is_finite() && scale.is_finite()) {
            return Err(crate::Error::NonFinite {
                field: "battery_compensation",
            });
        }
        Ok((
            CompensationTerms {
                scale,
                resistance: r,
                filtered,
            },
            next,
        ))
    }
}

/// PX4-style hover-thrust estimator parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct HoverThrustParams<T: Real> {
    /// Process noise of `T_h` (1/√s; PX4 `HTE_HT_NOISE` = 0.0036).
    pub process_noise: T,
    /// Initial standard deviation of `T_h` (PX4 `HTE_HT_ERR_INIT` = 0.1).
    pub initial_std: T,
    /// Initial measurement-noise standard deviation of the acceleration (m/s²).
    pub acceleration_noise: T,
    /// Innovation gate (σ; PX4 `HTE_ACC_GATE` = 3).
    pub gate: T,
    /// Forgetting factor of the measurement-noise adaptation (dimensionless, in (0, 1)).
    pub noise_adaptation: T,
    /// Bounds of `T_h` (dimensionless).
    pub min: T,
    /// Upper bound of `T_h`.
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
        check::positive("hover_thrust.process_noise", self.process_noise)?;
        check::positive("hover_thrust.initial_std", self.initial_std)?;
        check::positive("hover_thrust.acceleration_noise", self.acceleration_noise)?;
        check::positive("hover_thrust.gate", self.gate)?;
        check::positive("hover_thrust.noise_adaptation", self.noise_adaptation)?;
        check::positive("hover_thrust.min", self.min)?;
        check::positive("hover_thrust.max", self.max)?;
        if self.noise_adaptation >= T::one() || self.min >= self.max || self.max > T::one() {
            return Err(Error::InvalidParameter {
                field: "hover_thrust",
                value: to_f64(self.max),
                expected: "noise_adaptation < 1 and 0 < min < max <= 1",
            });
        }
        Ok(())
    }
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

/// Terms of one hover-thrust update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverThrustTerms<T: Real> {
    /// Estimate `T̂_h` (normalised).
    pub estimate: T,
    /// Its standard deviation.
    pub std: T,
    /// Innovation `a_up − (g T / T̂_h − g)` (m/s²).
    pub innovation: T,
    /// Whether the measurement passed the gate.
    pub accepted: bool,
}

impl<T: Real> HoverThrustEstimator<T> {
    /// An estimator starting at `initial` (normalised hover thrust), gravity `g` (m/s²).
    pub fn new(params: HoverThrustParams<T>, initial: T, gravity: T) -> Result<Self> {
        params.validate()?;
        check::positive("hover_thrust.initial", initial)?;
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

    /// One update with the normalised vertical thrust `thrust` commanded over the last `dt` (s) and
    /// the measured upward acceleration `up_acceleration` (m/s², `−a_z` in NED).
    pub fn evaluate(
        &self,
        thrust: T,
        up_acceleration: T,
        dt: T,
    ) -> Result<(HoverThrustTerms<T>, Self)> {
        check::finite("acceleration", up_acceleration)?;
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
            return Err(crate::Error::NonFinite {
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
}

/// Bus-voltage feed-forward of the ESC map (vdrone's hybrid with the VDO).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct VoltageFeedForwardParams<T: Real> {
    /// Use the measured voltage in the ESC map.
    pub enabled: bool,
    /// Low-pass time constant of the measured bus voltage (s).
    pub time_constant: T,
    /// Lowest voltage used, as a fraction of `V_ref` (the largest boost is its inverse).
    pub min_fraction: T,
}

impl<T: Real> Default for VoltageFeedForwardParams<T> {
    fn default() -> Self {
        Self {
            enabled: false,
            time_constant: lit(0.05),
            min_fraction: lit(0.7),
        }
    }
}

impl<T: Real> VoltageFeedForwardParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive("voltage_feed_forward.time_constant", self.time_constant)?;
        check::positive("voltage_feed_forward.min_fraction", self.min_fraction)?;
        if self.min_fraction > T::one() {
            return Err(Error::InvalidParameter {
                field: "voltage_feed_forward.min_fraction",
                value: to_f64(self.min_fraction),
                expected: "<= 1",
            });
        }
        Ok(())
    }
}

/// The filter state of the voltage feed-forward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoltageFeedForward<T: Real> {
    params: VoltageFeedForwardParams<T>,
    reference_voltage: T,
    filtered: Option<T>,
}

impl<T: Real> VoltageFeedForward<T> {
    /// A feed-forward for an ESC map calibrated at `reference_voltage` (V).
    pub fn new(params: VoltageFeedForwardParams<T>, reference_voltage: T) -> Result<Self> {
        params.validate()?;
        check::positive("reference_voltage", reference_voltage)?;
        Ok(Self {
            params,
            reference_voltage,
            filtered: None,
        })
    }

    /// Whether it is enabled.
    pub fn enabled(&self) -> bool {
        self.params.enabled
    }

    /// The voltage to map at (V) and the next state, for a measured bus voltage (V) over `dt` (s).
    pub fn evaluate(&self, voltage: T, dt: T) -> Result<(T, Self)> {
        check::positive("bus_voltage", voltage)?;
        let mut next = *self;
        let f = low_pass(self.filtered, voltage, dt, self.params.time_constant);
        next.filtered = Some(f);
        let v = f
            .max(self.reference_voltage * self.params.min_fraction)
            .min(self.reference_voltage);
        Ok((v, next))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rls_recovers_the_resistance_of_a_linear_cell() {
        // V/n = 4.0 − 0.012 I with a current that varies (excitation)
        let mut est = ResistanceEstimator::new(ResistanceParams::<f64>::default()).unwrap();
        for k in 0..2000 {
            let i = 20.0 + 10.0 * (k as f64 * 0.05).sin();
            let v = 6.0 * (4.0 - 0.012 * i);
            est = est.evaluate(v, i);
        }
        assert!(
            (est.resistance() - 0.012).abs() < 1e-4,
            "{}",
            est.resistance()
        );
    }

    #[test]
    fn px4_scale_is_one_at_full_charge_and_limited() {
        let c = BatteryCompensation::new(
            BatteryCompensationKind::Px4Scaling,
            BatteryScalingParams::<f64>::default(),
            LiftCompensationParams::default(),
            ResistanceParams {
                online: false,
                resistance: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        let (t, _) = c.evaluate(25.2, 0.0, 0.01).unwrap();
        assert!((t.scale - 1.0).abs() < 1e-12);
        let (t, _) = c.evaluate(6.0 * 3.7, 0.0, 0.01).unwrap();
        assert!((t.scale - 4.2 / 3.7).abs() < 1e-12);
        let (t, _) = c.evaluate(6.0 * 3.0, 0.0, 0.01).unwrap();
        assert!((t.scale - 1.3).abs() < 1e-12);
    }

    #[test]
    fn ardupilot_lift_matches_its_formula() {
        let c = BatteryCompensation::new(
            BatteryCompensationKind::ArduPilotLift,
            BatteryScalingParams::<f64>::default(),
            LiftCompensationParams::default(),
            ResistanceParams {
                online: false,
                resistance: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        let (t, _) = c.evaluate(0.9 * 25.2, 0.0, 0.01).unwrap();
        let lift = 0.9 * 0.35 + 0.65 * 0.81;
        assert!((t.scale - 1.0 / lift).abs() < 1e-12);
    }

    #[test]
    fn hover_thrust_estimator_converges_to_the_true_hover_thrust() {
        // true: a_up = g T / 0.45 − g; the estimator starts at 0.35
        let g = 9.81;
        let mut h =
            HoverThrustEstimator::new(HoverThrustParams::<f64>::default(), 0.35, g).unwrap();
        for k in 0..3000 {
            let thrust = 0.45 + 0.05 * (k as f64 * 0.02).sin();
            let a = g * thrust / 0.45 - g;
            h = h.evaluate(thrust, a, 0.01).unwrap().1;
        }
        assert!((h.estimate() - 0.45).abs() < 2e-3, "{}", h.estimate());
    }

    #[test]
    fn feed_forward_is_limited_and_filtered() {
        let f = VoltageFeedForward::new(
            VoltageFeedForwardParams::<f64> {
                enabled: true,
                ..Default::default()
            },
            25.2,
        )
        .unwrap();
        let (v, f) = f.evaluate(22.0, 0.002).unwrap();
        assert_eq!(v, 22.0);
        let (v, _) = f.evaluate(10.0, 0.002).unwrap();
        assert!(v < 22.0 && v > 0.7 * 25.2 - 1e-9);
        assert!(f.evaluate(-1.0, 0.002).is_err());
    }
}
