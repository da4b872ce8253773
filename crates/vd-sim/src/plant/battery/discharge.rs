//! Discharges of a pack on its own, without the plant: a current or a bus-power profile stepped
//! through [`Battery::step`] and sampled after each step, stopping where the plant would.

use super::{Battery, MAX_CURRENT, check_current};
use crate::error::{Result, check_finite_at, check_time_step};

/// Why a [`Battery::discharge`] or [`Battery::discharge_power`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DischargeEnd {
    /// Every step of the profile was taken.
    Completed,
    /// The next step would have started with a cell below the cut-off voltage (as the plant's
    /// `battery-cutoff`).
    CutOff,
    /// The next step would have taken the state of charge outside `[0, 1]`.
    SocLimit,
    /// The pack cannot deliver the next step's power (`discharge_power` only).
    PowerLimit,
    /// The next step would have taken the pack temperature outside `(−273.15, 1000]` °C.
    TemperatureLimit,
}

impl DischargeEnd {
    /// The name: `completed`, `cutoff`, `soc-limit`, `power-limit`, `temperature-limit`.
    pub fn name(self) -> &'static str {
        match self {
            DischargeEnd::Completed => "completed",
            DischargeEnd::CutOff => "cutoff",
            DischargeEnd::SocLimit => "soc-limit",
            DischargeEnd::PowerLimit => "power-limit",
            DischargeEnd::TemperatureLimit => "temperature-limit",
        }
    }
}

/// The result of a discharge: the samples taken and why it stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct Discharge {
    /// One sample per step taken.
    pub samples: Vec<DischargeSample>,
    /// Why the discharge stopped ([`DischargeEnd::Completed`] if every step was taken).
    pub end: DischargeEnd,
}

/// One sample of a discharge simulation ([`Battery::discharge`]), taken after a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DischargeSample {
    /// Time since the start of the discharge (s).
    pub time: f64,
    /// Discharge current during the step (A).
    pub current: f64,
    /// Bus voltage at that current after the step (V).
    pub bus_voltage: f64,
    /// Cell terminal voltage at that current after the step (V).
    pub cell_voltage: f64,
    /// State of charge after the step (dimensionless).
    pub soc: f64,
    /// Pack temperature after the step (°C).
    pub temperature: f64,
}

impl Battery {
    /// Takes the next step at `current` (A) over `dt` (s) unless it must not be taken: a cell
    /// starting it below the cut-off, or a state of charge or temperature leaving the domain
    /// (then the state is unchanged and the reason returned).
    fn step_or_stop(
        &mut self,
        cell_voltage: f64,
        current: f64,
        dt: f64,
    ) -> Result<Option<DischargeEnd>> {
        if cell_voltage < self.config().cutoff_cell_voltage {
            return Ok(Some(DischargeEnd::CutOff));
        }
        Ok(self.try_step(current, dt)?.err().map(|(end, _)| end))
    }

    /// Steps through a current profile (A, one value per step of `dt` s, each finite with
    /// `|I| ≤` [`MAX_CURRENT`], else an error naming `currents[i]` before any step) and samples
    /// after each step. Stops, as the plant does, before a step that would start with a cell
    /// below the cut-off or take the SoC outside `[0, 1]`; [`Discharge::end`] says why.
    pub fn discharge(&mut self, currents: &[f64], dt: f64) -> Result<Discharge> {
        check_time_step(dt)?;
        for (i, &current) in currents.iter().enumerate() {
            check_finite_at("currents", i, current)?;
            check_current(&format!("currents[{i}]"), current)?;
        }
        let mut out = Vec::with_capacity(currents.len());
        for (i, &current) in currents.iter().enumerate() {
            if let Some(end) = self.step_or_stop(self.cell_voltage_at(current), current, dt)? {
                return Ok(Discharge { samples: out, end });
            }
            out.push(self.sample_after(i, current, dt));
        }
        Ok(Discharge {
            samples: out,
            end: DischargeEnd::Completed,
        })
    }

    /// Steps through a bus-power profile (W, one value per step of `dt` s, each finite, else an
    /// error naming `powers[i]` before any step); stops early (fewer samples) when the pack cannot
    /// deliver the power, a cell would start the step below the cut-off, or the SoC would leave
    /// `[0, 1]`; [`Discharge::end`] says why.
    pub fn discharge_power(&mut self, powers: &[f64], dt: f64) -> Result<Discharge> {
        check_time_step(dt)?;
        for (i, &power) in powers.iter().enumerate() {
            check_finite_at("powers", i, power)?;
        }
        let mut out = Vec::with_capacity(powers.len());
        for (i, &power) in powers.iter().enumerate() {
            let Ok(load) = self.solve_load(power) else {
                return Ok(Discharge {
                    samples: out,
                    end: DischargeEnd::PowerLimit,
                });
            };
            if load.current.abs() > MAX_CURRENT {
                return Ok(Discharge {
                    samples: out,
                    end: DischargeEnd::PowerLimit,
                });
            }
            if let Some(end) = self.step_or_stop(load.cell_voltage, load.current, dt)? {
                return Ok(Discharge { samples: out, end });
            }
            out.push(self.sample_after(i, load.current, dt));
        }
        Ok(Discharge {
            samples: out,
            end: DischargeEnd::Completed,
        })
    }

    /// The sample after step `i` of a discharge at `current` (A) over `dt` (s).
    fn sample_after(&self, i: usize, current: f64, dt: f64) -> DischargeSample {
        DischargeSample {
            time: (i as f64 + 1.0) * dt,
            current,
            bus_voltage: self.terminal_voltage(),
            cell_voltage: self.cell_voltage(),
            soc: self.soc(),
            temperature: self.temperature(),
        }
    }
}
