//! Thevenin equivalent-circuit battery pack with voltage sag (docs/DESIGN.md §5).
//!
//! Per cell: open-circuit voltage `OCV(SoC)` (piecewise linear table, clamped outside), an ohmic
//! resistance `R0(SoC, T)` and one or two RC branches `(R_k, C_k)`. `N` identical cells in series
//! plus a wiring resistance give the bus voltage at discharge current `I` (A, positive =
//! discharge):
//!
//! * `V_bus = N (OCV(SoC) − I R0(SoC, T) − Σ v_k) − I R_wire` (V)
//! * `v̇_k = −v_k / (R_k C_k) + I / C_k` (V/s), per cell
//! * `SoĊ = −I / (3600 Q)` with `Q` in A h (coulomb counting; SoC may leave `[0, 1]`, the tables
//!   clamp)
//! * `R0(SoC, T) = R0 (1 + ρ max(0, (s_k − SoC)/s_k)) exp(k (T_ref − T))`: linear rise by `ρ` below
//!   the
//!   knee `s_k` (+60 % at SoC 0 below 30 % by default), Arrhenius-like temperature factor
//! * `C_th Ṫ = I² N R0 + N Σ v_k² / R_k − hA (T − T_amb)` (W), temperatures in °C
//!
//! The electrical load is a power `P` (W) drawn at the bus, so `I V_bus = P` closes an algebraic
//! loop.
//! With `E = N (OCV − Σ v_k)` and `R = N R0 + R_wire`, `V_bus = E − I R` and `R I² − E I + P = 0`;
//! the physical (smaller) root is `I = (E − √(E² − 4 R P)) / (2 R) = 2P / (E + √(E² − 4 R P))`
//! (the second form has no cancellation and also covers `R = 0`). If `E² < 4 R P` the pack cannot
//! deliver `P` at all (`P_max = E² / (4 R)`): [`Battery::solve_load`] reports it instead of a NaN.
//!
//! [`Battery::step`] advances the state over `dt` at constant current with the *exact* solution of
//! the linear RC and thermal equations (heat input evaluated at the start of the step) and exact
//! coulomb counting.

mod discharge;
mod ocv;

pub use discharge::{Discharge, DischargeEnd, DischargeSample};
pub use ocv::OcvTable;

use crate::error::{Result, check_finite, check_finite_at, check_time_step};
use crate::plant::config::{BatteryConfig, RcBranch};

/// Largest number of RC branches per cell.
pub const MAX_RC_BRANCHES: usize = 2;

/// Largest discharge (or charge) current magnitude the model accepts (A): `|I| ≤ 10⁴ A`, far
/// beyond any pack it describes, low enough that `I² R` and the heat stay finite.
pub const MAX_CURRENT: f64 = 1e4;

/// Accepted pack temperatures (°C): above absolute zero, at most 1000 °C (as the config's).
const TEMPERATURE_DOMAIN: (f64, f64) = (-273.15, 1000.0);

/// A current of the model's domain: finite, `|I| ≤` [`MAX_CURRENT`]; else an error naming `name`.
pub(super) fn check_current(name: &str, current: f64) -> Result<()> {
    check_finite(name, current)?;
    if current.abs() > MAX_CURRENT {
        return Err(crate::error::SimError::invalid_input(
            name,
            current,
            format!("|current| <= {MAX_CURRENT} A"),
        ));
    }
    Ok(())
}

/// Solution of the load loop `I V_bus = P`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    /// Discharge current `I` (A).
    pub current: f64,
    /// Bus voltage `V_bus` at that current (V).
    pub bus_voltage: f64,
    /// Cell terminal voltage `OCV − I R0 − Σ v_k` at that current (V).
    pub cell_voltage: f64,
    /// The power that was asked for `P` (W).
    pub power: f64,
}

/// Why the pack cannot deliver a demanded power.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLimit {
    /// The demanded power `P` (W).
    pub demanded_power: f64,
    /// The largest power the pack can deliver now, `E² / (4 R)` (W); `∞` for `R = 0` with `E > 0`.
    pub max_power: f64,
    /// Current at the maximum-power point, `E / (2 R)` (A).
    pub current_at_max_power: f64,
    /// Bus voltage at the maximum-power point, `E / 2` (V).
    pub voltage_at_max_power: f64,
}

/// `E² / (4 R)` (W), `∞` for `R ≤ 0`, 0 for `E ≤ 0`.
fn max_power_of(e: f64, r: f64) -> f64 {
    if e <= 0.0 {
        0.0
    } else if r <= 0.0 {
        f64::INFINITY
    } else {
        e * e / (4.0 * r)
    }
}

/// The battery pack: parameters and state (SoC, RC voltages, temperature, last current).
#[derive(Debug, Clone, PartialEq)]
pub struct Battery {
    config: BatteryConfig,
    ocv: OcvTable,
    branches: [RcBranch; MAX_RC_BRANCHES],
    branch_count: usize,
    soc: f64,
    rc_voltages: [f64; MAX_RC_BRANCHES],
    temperature: f64,
    current: f64,
    cache: StepCache,
}

/// The state-dependent quantities of the circuit, evaluated once ([`Battery::operating_point`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct OperatingPoint {
    /// `OCV(SoC)` per cell (V).
    pub ocv: f64,
    /// `R0(SoC, T)` per cell (Ω).
    pub r0: f64,
    /// `Σ v_k` per cell (V).
    pub rc_sum: f64,
    /// `E = N (OCV − Σ v_k)` (V).
    pub emf: f64,
    /// The OCV table segment of `ocv` ([`OcvTable::voltage_near`]).
    segment: usize,
    /// `R = N R0 + R_wire` (Ω).
    pub resistance: f64,
}

impl OperatingPoint {
    /// Cell terminal voltage `OCV − I R0 − Σ v_k` at `current` (A) (V).
    pub fn cell_voltage_at(&self, current: f64) -> f64 {
        self.ocv - current * self.r0 - self.rc_sum
    }
}

/// Values kept between steps only to save work, never changing a result: the step-length-only
/// factors of [`Battery::step`] (`1 − e^{−dt/τ_k}` and the thermal one) for the last `dt` (a
/// fixed-step run computes them once; `dt` itself passed [`check_time_step`] when they were
/// computed), which of the two thermal updates that `dt` takes, and the OCV segment of the last
/// operating point. A cache only: it never makes two packs compare unequal.
#[derive(Debug, Clone, Copy)]
struct StepCache {
    dt: f64,
    branch: [f64; MAX_RC_BRANCHES],
    thermal: f64,
    /// `hA dt / C_th > 1e-12`: the exact exponential update (else the explicit Euler one).
    thermal_exact: bool,
    ocv_segment: usize,
}

impl StepCache {
    const EMPTY: Self = Self {
        dt: f64::NAN,
        branch: [0.0; MAX_RC_BRANCHES],
        thermal: 0.0,
        thermal_exact: false,
        ocv_segment: usize::MAX,
    };
}

impl PartialEq for StepCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl Battery {
    /// A fresh pack at `soc0`, relaxed RC branches, temperature `T0`, no current. Validates
    /// `config`.
    pub fn new(config: &BatteryConfig) -> Result<Self> {
        config.validate()?;
        let mut branches = [RcBranch { r: 1.0, c: 1.0 }; MAX_RC_BRANCHES];
        for (dst, src) in branches.iter_mut().zip(config.rc_branches.iter()) {
            *dst = *src;
        }
        Ok(Self {
            ocv: OcvTable {
                points: config.ocv_table.clone(),
            },
            branches,
            branch_count: config.rc_branches.len().min(MAX_RC_BRANCHES),
            soc: config.soc0,
            rc_voltages: [0.0; MAX_RC_BRANCHES],
            temperature: config.initial_temperature(),
            current: 0.0,
            cache: StepCache::EMPTY,
            config: config.clone(),
        })
    }

    /// The parameters.
    pub fn config(&self) -> &BatteryConfig {
        &self.config
    }

    /// The OCV table.
    pub fn ocv_table(&self) -> &OcvTable {
        &self.ocv
    }

    /// State of charge (dimensionless; 1 = full).
    pub fn soc(&self) -> f64 {
        self.soc
    }

    /// RC branch voltages per cell `v_k` (V), one per branch.
    pub fn rc_voltages(&self) -> &[f64] {
        self.rc_voltages.get(..self.branch_count).unwrap_or(&[])
    }

    /// Pack temperature `T` (°C).
    pub fn temperature(&self) -> f64 {
        self.temperature
    }

    /// Discharge current of the last [`Battery::step`] (A); 0 for a fresh pack.
    pub fn current(&self) -> f64 {
        self.current
    }

    /// Number of cells in series `N`.
    pub fn cells(&self) -> f64 {
        f64::from(self.config.cells)
    }

    /// Open-circuit voltage per cell `OCV(SoC)` (V).
    pub fn ocv(&self) -> f64 {
        self.ocv.voltage(self.soc)
    }

    /// Ohmic resistance per cell `R0(SoC, T)` (Ω).
    pub fn r0(&self) -> f64 {
        let c = &self.config;
        let soc = self.soc.clamp(0.0, 1.0);
        let rise = c.r0_rise_at_empty * ((c.r0_knee_soc - soc) / c.r0_knee_soc).max(0.0);
        let thermal = (c.r0_temperature_coefficient
            * (c.reference_temperature_c - self.temperature))
            .clamp(-50.0, 50.0)
            .exp();
        c.r0_per_cell * (1.0 + rise) * thermal
    }

    /// OCV, R0, `Σ v_k`, EMF and series resistance now, each evaluated once (the same operations as
    /// [`Battery::ocv`], [`Battery::r0`], [`Battery::emf`] and [`Battery::series_resistance`]).
    /// Always inlined: the plant step calls it once per step (a call costs more than its body's
    /// bookkeeping).
    #[inline(always)]
    pub(crate) fn operating_point(&self) -> OperatingPoint {
        let (ocv, segment) = self.ocv.voltage_near(self.soc, self.cache.ocv_segment);
        let r0 = self.r0();
        let rc_sum = self.rc_voltages().iter().sum::<f64>();
        OperatingPoint {
            ocv,
            r0,
            rc_sum,
            emf: self.cells() * (ocv - rc_sum),
            segment,
            resistance: self.cells() * r0 + self.config.wire_resistance,
        }
    }

    /// Internal EMF of the pack `E = N (OCV − Σ v_k)` (V).
    pub fn emf(&self) -> f64 {
        self.cells() * (self.ocv() - self.rc_voltages().iter().sum::<f64>())
    }

    /// Total series resistance seen by the load `R = N R0 + R_wire` (Ω).
    pub fn series_resistance(&self) -> f64 {
        self.cells() * self.r0() + self.config.wire_resistance
    }

    /// Cell terminal voltage `OCV − I R0 − Σ v_k` at discharge current `current` (A) (V).
    pub fn cell_voltage_at(&self, current: f64) -> f64 {
        self.ocv() - current * self.r0() - self.rc_voltages().iter().sum::<f64>()
    }

    /// Bus voltage `V_bus = E − I R` at discharge current `current` (A) (V).
    pub fn bus_voltage_at(&self, current: f64) -> f64 {
        self.emf() - current * self.series_resistance()
    }

    /// Cell terminal voltage at the last step's current (V).
    pub fn cell_voltage(&self) -> f64 {
        self.cell_voltage_at(self.current)
    }

    /// Bus (terminal) voltage at the last step's current (V).
    pub fn terminal_voltage(&self) -> f64 {
        self.bus_voltage_at(self.current)
    }

    /// `true` if the cell terminal voltage at the last step's current is below the cut-off.
    pub fn is_cut_off(&self) -> bool {
        self.cell_voltage() < self.config.cutoff_cell_voltage
    }

    /// `true` if the cell terminal voltage at `current` (A) would be below the cut-off.
    pub fn is_cut_off_at(&self, current: f64) -> bool {
        self.cell_voltage_at(current) < self.config.cutoff_cell_voltage
    }

    /// Largest power the pack can deliver now, `E² / (4 R)` (W) (`∞` for `R = 0`, 0 for `E ≤ 0`).
    pub fn max_power(&self) -> f64 {
        max_power_of(self.emf(), self.series_resistance())
    }

    /// Solves `I V_bus = P` for the power `power` (W) drawn at the bus (closed form, module docs).
    ///
    /// `Err(PowerLimit)` if the pack cannot deliver `power` (or `power` is not finite, or `E ≤ 0`).
    /// Does not change the state.
    pub fn solve_load(&self, power: f64) -> Result<Load, PowerLimit> {
        Self::solve_load_at(&self.operating_point(), power)
    }

    /// [`Battery::solve_load`] at an operating point from [`Battery::operating_point`].
    pub(crate) fn solve_load_at(op: &OperatingPoint, power: f64) -> Result<Load, PowerLimit> {
        let e = op.emf;
        let r = op.resistance;
        let limit = || {
            let (i_max, v_max) = if r > 0.0 && e > 0.0 {
                (e / (2.0 * r), e / 2.0)
            } else {
                (0.0, e.max(0.0))
            };
            PowerLimit {
                demanded_power: power,
                max_power: max_power_of(e, r),
                current_at_max_power: i_max,
                voltage_at_max_power: v_max,
            }
        };
        if !power.is_finite() || e <= 0.0 {
            return Err(limit());
        }
        let disc = e * e - 4.0 * r * power;
        if disc < 0.0 {
            return Err(limit());
        }
        let current = 2.0 * power / (e + disc.sqrt());
        Ok(Load {
            current,
            bus_voltage: e - current * r,
            cell_voltage: op.cell_voltage_at(current),
            power,
        })
    }

    /// Advances the state over `dt` (s) at constant discharge current `current` (A):
    /// exact RC and thermal exponentials, exact coulomb counting.
    ///
    /// The model's domain, the same as [`Battery::discharge`]'s: `current` finite with
    /// `|I| ≤` [`MAX_CURRENT`], `dt` in `(0, 1]` s, and a step that keeps the state of charge in
    /// `[0, 1]` and the temperature in `(−273.15, 1000]` °C; else an error naming `current` (or
    /// `dt`) and the state is unchanged.
    pub fn step(&mut self, current: f64, dt: f64) -> Result<()> {
        check_time_step(dt)?;
        check_current("current", current)?;
        match self.try_step(current, dt)? {
            Ok(()) => Ok(()),
            Err((end, value)) => Err(crate::error::SimError::invalid_input(
                "current",
                current,
                match end {
                    DischargeEnd::SocLimit => format!(
                        "a step of {dt} s that keeps the state of charge in [0, 1] (it would \
                         take it from {} to {value})",
                        self.soc
                    ),
                    _ => format!(
                        "a step of {dt} s that keeps the temperature in (-273.15, 1000] °C (it \
                         would take it from {} to {value} °C)",
                        self.temperature
                    ),
                },
            )),
        }
    }

    /// Takes the step of [`Battery::step`] if it stays in the model's domain; else leaves the
    /// state unchanged and returns why not (and the SoC or temperature it would have reached).
    fn try_step(&mut self, current: f64, dt: f64) -> Result<Result<(), (DischargeEnd, f64)>> {
        let op = self.operating_point();
        let mut next = self.clone();
        next.step_at(&op, current, dt)?;
        if !(0.0..=1.0).contains(&next.soc) {
            return Ok(Err((DischargeEnd::SocLimit, next.soc)));
        }
        let (lo, hi) = TEMPERATURE_DOMAIN;
        if !(next.temperature > lo && next.temperature <= hi) {
            return Ok(Err((DischargeEnd::TemperatureLimit, next.temperature)));
        }
        *self = next;
        Ok(Ok(()))
    }

    /// [`Battery::step`] from `op`, this pack's [`Battery::operating_point`] now (for its `R0`).
    /// An inlining hint: the plant step calls it once per step.
    #[inline]
    pub(crate) fn step_at(&mut self, op: &OperatingPoint, current: f64, dt: f64) -> Result<()> {
        // The cached `dt` passed `check_time_step` (> 0, finite) when the cache was filled; an
        // equal `dt` (for such values `==` is bit identity; NaN, the empty cache's, equals
        // nothing) needs no new check.
        if dt != self.cache.dt {
            check_time_step(dt)?;
            check_finite("current", current)?;
            self.cache = StepCache {
                ocv_segment: self.cache.ocv_segment,
                ..self.decay_factors(dt)
            };
        } else {
            check_finite("current", current)?;
        }
        let r0 = op.r0;
        self.cache.ocv_segment = op.segment;
        let n = self.cells();
        // heat input at the start of the step (W)
        let branch_heat: f64 = self
            .rc_voltages()
            .iter()
            .zip(self.branches.iter())
            .map(|(v, b)| v * v / b.r)
            .sum();
        let heat = current * current * n * r0 + n * branch_heat;
        // RC branches: v(t+dt) = v e^{-dt/τ} + I R (1 − e^{-dt/τ})
        for k in 0..self.branch_count {
            if let (Some(v), Some(b), Some(decay)) = (
                self.rc_voltages.get_mut(k),
                self.branches.get(k),
                self.cache.branch.get(k),
            ) {
                *v += (current * b.r - *v) * decay;
            }
        }
        // coulomb counting
        self.soc -= current * dt / (3600.0 * self.config.capacity_ah);
        // thermal: C Ṫ = heat − hA (T − T_amb), exact for constant heat
        let c = &self.config;
        if self.cache.thermal_exact {
            let target = c.ambient_temperature_c + heat / c.heat_transfer;
            self.temperature += (target - self.temperature) * self.cache.thermal;
        } else {
            self.temperature += dt
                * (heat - c.heat_transfer * (self.temperature - c.ambient_temperature_c))
                / c.thermal_capacity;
        }
        self.current = current;
        Ok(())
    }

    /// The factors `1 − e^{−dt/τ_k}` and `1 − e^{−hA dt / C_th}` for a step of `dt` (s).
    fn decay_factors(&self, dt: f64) -> StepCache {
        let mut branch = [0.0; MAX_RC_BRANCHES];
        for (d, b) in branch.iter_mut().zip(self.branches.iter()) {
            *d = -(-dt / (b.r * b.c)).exp_m1(); // 1 − e^{−dt/τ}
        }
        let c = &self.config;
        let x = c.heat_transfer * dt / c.thermal_capacity;
        StepCache {
            dt,
            branch,
            thermal: -(-x).exp_m1(),
            thermal_exact: x > 1e-12,
            ocv_segment: usize::MAX,
        }
    }

    /// Draws the power `power` (W) for `dt` (s): solves the load, then steps at that current.
    /// Returns the load at the start of the step; on `Err(PowerLimit)` the state is unchanged.
    pub fn step_power(&mut self, power: f64, dt: f64) -> Result<Result<Load, PowerLimit>> {
        check_time_step(dt)?;
        match self.solve_load(power) {
            Ok(load) => {
                self.step(load.current, dt)?;
                Ok(Ok(load))
            }
            Err(limit) => Ok(Err(limit)),
        }
    }

    /// Sets the state of charge (dimensionless, in `[0, 1]`: the model's domain).
    pub fn set_soc(&mut self, soc: f64) -> Result<()> {
        check_finite("soc", soc)?;
        if !(0.0..=1.0).contains(&soc) {
            return Err(crate::error::SimError::invalid_input(
                "soc",
                soc,
                "0 <= soc <= 1",
            ));
        }
        self.soc = soc;
        Ok(())
    }

    /// Sets the pack temperature (°C, in `(−273.15, 1000]`: above absolute zero, the config's
    /// range).
    pub fn set_temperature(&mut self, temperature: f64) -> Result<()> {
        check_finite("temperature", temperature)?;
        let (lo, hi) = TEMPERATURE_DOMAIN;
        if !(temperature > lo && temperature <= hi) {
            return Err(crate::error::SimError::invalid_input(
                "temperature",
                temperature,
                format!("{lo} < temperature <= {hi} °C"),
            ));
        }
        self.temperature = temperature;
        Ok(())
    }

    // --- added for `scenario.start = "on-reference"` (issue 13 §2, simulation.rs) ---
    /// Sets the RC branch voltages per cell `v_k` (V, finite), one per branch: the polarisation
    /// of a pack taken over from another flight (the pre-flight of `scenario.start`).
    pub fn set_rc_voltages(&mut self, voltages: &[f64]) -> Result<()> {
        if voltages.len() != self.branch_count {
            return Err(crate::error::SimError::invalid_input(
                "rc_voltages",
                format!("{} values", voltages.len()),
                format!("{} values (one per RC branch)", self.branch_count),
            ));
        }
        for (i, v) in voltages.iter().enumerate() {
            check_finite_at("rc_voltages", i, *v)?;
        }
        for (dst, v) in self.rc_voltages.iter_mut().zip(voltages) {
            *dst = *v;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
