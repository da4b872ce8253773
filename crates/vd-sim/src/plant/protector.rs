//! The pack protector: ends a flight `battery-cutoff` on a **filtered** loaded cell voltage, so a
//! millisecond dip under a current peak does not end it (docs/DESIGN.md §5.3).
//!
//! Per plant step of `dt` (s), with the loaded cell terminal voltage `v` (V) of that step:
//!
//! * the first step sets the filter to `v` (PX4 resets its filter to the first sample);
//! * then `v_f ← v_f + α (v − v_f)`, `α = dt / (τ + dt)`, `τ = battery.cutoff_filter_s`: PX4's
//!   first-order "alpha" filter (PX4-Autopilot `src/lib/mathlib/math/filter/AlphaFilter.hpp`,
//!   `setParameters(sample_interval, time_constant)`); with `τ = 0`, `α = 1` (no filtering: the
//!   instantaneous voltage, the simulator's behaviour before the protector);
//! * the pack is cut off, for good, at the first step with `v_f < battery.cutoff_cell_voltage`.
//!
//! On a constant voltage `v₁` after a first sample `v₀` the filter is, after `n` further steps,
//! `v_f = v₁ + (v₀ − v₁) (τ / (τ + dt))ⁿ` (the closed form the tests check).
//!
//! Source of the default `τ = 1 s`: PX4-Autopilot `src/lib/battery/battery.cpp`, constructor
//! `Battery::Battery`, `_voltage_filter_v.setParameters(expected_filter_dt, 1.f)` (the current
//! filter uses 0.5 s). What PX4 does with it is not a voltage cut-off: `estimateStateOfCharge`
//! adds `BAT_R_INTERNAL × filtered current` (or `throttle × BAT_V_LOAD_DROP`) to the filtered cell
//! voltage, maps it linearly between `BAT_V_EMPTY` and `BAT_V_CHARGED` to a state of charge (fused
//! with the coulomb count when the capacity is known), and `determineWarning` compares that
//! `remaining` with `BAT_CRIT_THR` (0.07) and `BAT_EMERGEN_THR` (0.05,
//! `src/lib/battery/battery_params_common.c`), which trigger the failsafe (RTL, land), not a
//! power cut. The simulator keeps the cell-voltage cut-off of a pack's protection circuit and
//! takes from PX4 only that the decision is made on the 1 s-filtered voltage.

use crate::error::{Result, SimError};

/// What one [`PackProtector::update`] saw and decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProtectorOutput {
    /// The loaded cell terminal voltage of the step (V).
    pub cell_voltage: f64,
    /// The filtered cell voltage after the step (V).
    pub filtered_cell_voltage: f64,
    /// The cut-off voltage it is compared with (V).
    pub cutoff_cell_voltage: f64,
    /// `true` once the filtered voltage has been below the cut-off (the flight ends).
    pub tripped: bool,
}

/// The pack protector (module docs): a first-order low-pass of the loaded cell voltage and a
/// threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct PackProtector {
    cutoff_cell_voltage: f64,
    time_constant: f64,
    filtered: Option<f64>,
    tripped: bool,
}

impl PackProtector {
    /// A protector cutting off below `cutoff_cell_voltage` (V, > 0) filtered with time constant
    /// `time_constant` (s, ≥ 0; 0 = no filtering).
    pub fn new(cutoff_cell_voltage: f64, time_constant: f64) -> Result<Self> {
        if !(cutoff_cell_voltage.is_finite() && cutoff_cell_voltage > 0.0) {
            return Err(SimError::invalid_input(
                "cutoff_cell_voltage",
                cutoff_cell_voltage,
                "> 0 V",
            ));
        }
        if !(time_constant.is_finite() && time_constant >= 0.0) {
            return Err(SimError::invalid_input(
                "cutoff_filter_s",
                time_constant,
                ">= 0 s",
            ));
        }
        Ok(Self {
            cutoff_cell_voltage,
            time_constant,
            filtered: None,
            tripped: false,
        })
    }

    /// The protector of `battery` (`battery.cutoff_cell_voltage`, `battery.cutoff_filter_s`).
    pub fn of(battery: &super::config::BatteryConfig) -> Result<Self> {
        Self::new(battery.cutoff_cell_voltage, battery.cutoff_filter_s)
    }

    /// The filtered cell voltage (V), `None` before the first step.
    pub fn filtered(&self) -> Option<f64> {
        self.filtered
    }

    /// Whether the pack has been cut off.
    pub fn tripped(&self) -> bool {
        self.tripped
    }

    /// Feeds the loaded cell voltage `cell_voltage` (V) of a step of `dt` (s). A non-finite
    /// voltage trips the protector (a pack that cannot be read is not flown on).
    pub fn update(&mut self, cell_voltage: f64, dt: f64) -> ProtectorOutput {
        let filtered = match self.filtered {
            None => cell_voltage,
            Some(f) => {
                let alpha = if self.time_constant > 0.0 {
                    dt / (self.time_constant + dt)
                } else {
                    1.0
                };
                f + alpha * (cell_voltage - f)
            }
        };
        self.filtered = Some(filtered);
        // a NaN voltage trips it too
        if filtered.is_nan() || filtered < self.cutoff_cell_voltage {
            self.tripped = true;
        }
        ProtectorOutput {
            cell_voltage,
            filtered_cell_voltage: filtered,
            cutoff_cell_voltage: self.cutoff_cell_voltage,
            tripped: self.tripped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1e-3;

    /// Feeds `v0` once, then `dip` for `n` steps, then `v0` for a second; whether it tripped.
    fn dip(v0: f64, dip: f64, n: usize) -> bool {
        let mut p = PackProtector::new(3.0, 1.0).unwrap();
        p.update(v0, DT);
        for _ in 0..n {
            p.update(dip, DT);
        }
        for _ in 0..1000 {
            p.update(v0, DT);
        }
        p.tripped()
    }

    #[test]
    fn short_dips_below_the_cutoff_do_not_cut_off() {
        // 1 ms at 2.5 V from 3.2 V: v_f = 3.2 − 0.7 · dt/(τ + dt) = 3.1993 V
        assert!(!dip(3.2, 2.5, 1));
        // 100 ms: v_f = 3.2 − 0.7 (1 − (1/1.001)^100) = 3.1334 V
        assert!(!dip(3.2, 2.5, 100));
        // without the filter the same 1 ms dip cuts off (the simulator before the protector)
        let mut p = PackProtector::new(3.0, 0.0).unwrap();
        p.update(3.2, DT);
        assert!(p.update(2.5, DT).tripped);
    }

    #[test]
    fn a_sustained_low_voltage_cuts_off_when_the_closed_form_says() {
        // 3.2 V, then 2.9 V held: v_f,n = 2.9 + 0.3 (1/1.001)^n < 3.0 first at
        // n > ln 3 / ln 1.001 = 1099.16, i.e. n = 1100 (v_f,1099 = 3.000016 V,
        // v_f,1100 = 2.999917 V)
        let mut p = PackProtector::new(3.0, 1.0).unwrap();
        assert!(!p.update(3.2, DT).tripped);
        for n in 1..=1099 {
            let out = p.update(2.9, DT);
            assert!(!out.tripped, "step {n}: {out:?}");
        }
        let out = p.update(2.9, DT);
        assert!(out.tripped);
        assert!(
            (out.filtered_cell_voltage - 2.999_917).abs() < 1e-6,
            "{out:?}"
        );
        // a cut-off is for good
        assert!(p.update(4.0, DT).tripped);
    }

    #[test]
    fn the_first_sample_sets_the_filter_and_nan_trips() {
        let mut p = PackProtector::new(3.0, 1.0).unwrap();
        assert_eq!(p.filtered(), None);
        assert!(p.update(2.9, DT).tripped);
        let mut p = PackProtector::new(3.0, 1.0).unwrap();
        p.update(3.5, DT);
        assert!(p.update(f64::NAN, DT).tripped);
        assert!(PackProtector::new(3.0, -1.0).is_err());
        assert!(PackProtector::new(0.0, 1.0).is_err());
    }
}
