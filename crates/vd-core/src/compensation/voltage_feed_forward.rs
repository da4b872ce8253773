//! Bus-voltage feed-forward of the ESC map (vdrone's hybrid with the VDO; not in the paper).
//!
//! The measured bus voltage `V` is low-passed with time constant `τ` (0.05 s) and limited to
//! `[ρ V_ref, V_ref]` (`ρ` = `min_fraction`, 0.7): `V̄ = clamp(lowpass(V), ρ V_ref, V_ref)`. The
//! ESC
//! map then uses `u_i = ω_i / (K_v V̄)` instead of the calibration voltage `V_ref`, so the commands
//! rise as the pack sags (by at most `1/ρ`).

use crate::check::{self, Interval, Named};
use crate::error::Result;
use crate::estimator::Estimator;
use crate::input;
use crate::scalar::{Real, lit};

use super::low_pass;

/// Bus-voltage feed-forward parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct VoltageFeedForwardParams<T: Real> {
    /// Low-pass time constant `τ` of the measured bus voltage (s).
    pub time_constant: T,
    /// Lowest voltage used, `ρ`, as a fraction of `V_ref` (dimensionless, in (0, 1]; the largest
    /// boost is its inverse).
    pub min_fraction: T,
}

impl<T: Real> Default for VoltageFeedForwardParams<T> {
    fn default() -> Self {
        Self {
            time_constant: lit(0.05),
            min_fraction: lit(0.7),
        }
    }
}

impl<T: Real> VoltageFeedForwardParams<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.time_constant).named("voltage_feed_forward.time_constant")?;
        check::in_range(self.min_fraction, Interval::left_open(0.0, 1.0))
            .named("voltage_feed_forward.min_fraction")
    }
}

/// What one feed-forward update needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusVoltageInput<T: Real> {
    /// Measured bus voltage `V` (V).
    pub bus_voltage: T,
    /// Time since the previous update (s).
    pub dt: T,
}

/// Terms of one feed-forward update.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoltageFeedForwardOutput<T: Real> {
    /// The voltage the ESC map uses, `V̄` (V).
    pub voltage: T,
    /// The low-passed measured voltage before the limits (V).
    pub filtered: T,
}

/// The filter state of the voltage feed-forward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoltageFeedForward<T: Real> {
    params: VoltageFeedForwardParams<T>,
    reference_voltage: T,
    filtered: Option<T>,
}

impl<T: Real> VoltageFeedForward<T> {
    /// A feed-forward for an ESC map calibrated at `reference_voltage` `V_ref` (V).
    pub fn new(params: VoltageFeedForwardParams<T>, reference_voltage: T) -> Result<Self> {
        params.validate()?;
        check::positive(reference_voltage).named("reference_voltage")?;
        Ok(Self {
            params,
            reference_voltage,
            filtered: None,
        })
    }

    /// The low-passed measured voltage (V); `None` before the first update.
    pub fn filtered(&self) -> Option<T> {
        self.filtered
    }
}

impl<T: Real> Estimator for VoltageFeedForward<T> {
    type Input = BusVoltageInput<T>;
    type Output = VoltageFeedForwardOutput<T>;
    type State = Self;

    fn evaluate(&self, input: &BusVoltageInput<T>) -> Result<(VoltageFeedForwardOutput<T>, Self)> {
        input::time_step(input.dt)?;
        check::positive(input.bus_voltage).named("bus_voltage")?;
        let mut next = *self;
        let filtered = low_pass(
            self.filtered,
            input.bus_voltage,
            input.dt,
            self.params.time_constant,
        );
        next.filtered = Some(filtered);
        let voltage = filtered
            .max(self.reference_voltage * self.params.min_fraction)
            .min(self.reference_voltage);
        Ok((VoltageFeedForwardOutput { voltage, filtered }, next))
    }

    fn commit(&mut self, state: Self) {
        *self = state;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::contract;

    fn at(bus_voltage: f64) -> BusVoltageInput<f64> {
        BusVoltageInput {
            bus_voltage,
            dt: 0.002,
        }
    }

    #[test]
    fn is_limited_and_filtered() {
        let f = VoltageFeedForward::new(VoltageFeedForwardParams::<f64>::default(), 25.2).unwrap();
        let (v, f) = f.evaluate(&at(22.0)).unwrap();
        assert_eq!(v.voltage, 22.0);
        let (v, _) = f.evaluate(&at(10.0)).unwrap();
        assert!(v.voltage < 22.0 && v.voltage > 0.7 * 25.2 - 1e-9);
        assert!(v.filtered == v.voltage);
        assert!(f.evaluate(&at(-1.0)).is_err());
        // a sustained low voltage: the filter follows it, the map stops at ρ V_ref
        let mut f = f;
        for _ in 0..1000 {
            f.update(&at(10.0)).unwrap();
        }
        let (v, _) = f.evaluate(&at(10.0)).unwrap();
        assert!((v.filtered - 10.0).abs() < 1e-6);
        assert_eq!(v.voltage, 0.7 * 25.2);
    }

    #[test]
    fn follows_the_estimator_contract() {
        let f = VoltageFeedForward::new(VoltageFeedForwardParams::<f64>::default(), 25.2).unwrap();
        let inputs = (0..200).map(|k| match k % 11 {
            3 => at(-2.0),
            7 => at(f64::NAN),
            _ => at(24.0 - 0.02 * k as f64),
        });
        let accepted = contract::check(f, inputs, |f, out| f.filtered() == Some(out.filtered));
        assert!(accepted > 150 && accepted < 200, "{accepted}");
    }
}
