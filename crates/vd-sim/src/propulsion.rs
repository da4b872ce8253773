//! Propulsion of the coaxial X8: open-loop ESCs, first-order motors, rotor thrust and torque, and
//! the
//! electrical power they draw (docs/DESIGN.md §5).
//!
//! Rotor layout, order and spin signs are `vd_core::allocation::coaxial_x8_geometry` (rotors `0..4`
//! upper, `4..8` lower), so plant and controller agree. Per rotor `i` (speeds in rad/s):
//!
//! * ESC: `ω_ss,i = K_v,i u_i V_bus` with `u_i` clamped to `[u_min, u_max]` and
//!   `K_v,i = K_v (1 + δ_i)`, `δ_i ~ U[−mismatch, +mismatch]` drawn from a ChaCha8 RNG seeded by
//!   the caller
//! * motor: `ω̇_i = (ω_ss,i − ω_i) / τ_m`
//! * upper rotor: thrust `T_i = k_T ω_i²` (N), drag torque `Q_i = k_Q ω_i²` (N m);
//!   lower rotor (in the upper rotor's wake): `T_i = κ k_T ω_i²`, `Q_i = κ^1.5 k_Q ω_i²`
//! * body wrench (FRD, thrust along `−z_B`): `f = Σ T_i`, `F_b = [0, 0, −f]`, `τx = Σ −y_i T_i`,
//!   `τy = Σ x_i T_i`, `τz = Σ s_i Q_i` (the same conventions as `vd_core::allocation`)
//! * electrical: shaft power `P_shaft = Σ Q_i ω_i`, bus power `P = P_shaft / η + P_aux` (W),
//!   current `I = P / V_bus`
//!
//! Rotor speeds are non-negative: `T` and `Q` use `ω |ω|` so a negative speed (only reachable
//! through
//! direct speed input) gives a reversed force instead of an unphysical one.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vd_core::allocation::{ROTOR_COUNT, RotorGeometry, coaxial_x8_geometry};

use crate::config::{ElectricalConfig, RotorConfig};
use crate::error::{Result, SimError};

/// Number of rotors (8).
pub const ROTORS: usize = ROTOR_COUNT;

/// One value per rotor, in the order of `coaxial_x8_geometry` (unit by context).
pub type PerRotor = [f64; ROTORS];

/// Collective thrust and body torque produced by the rotors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Collective thrust `f = Σ T_i` along `−z_B` (N).
    pub collective: f64,
    /// Body torque `τ` (FRD) (N m).
    pub torque: Vector3<f64>,
}

impl Wrench {
    /// The thrust as a body-frame force `[0, 0, −f]` (N).
    pub fn force_body(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, -self.collective)
    }
}

/// Everything the rotors produce at one set of speeds ([`Propulsion::loads`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RotorLoads {
    /// The rotor speeds (rad/s).
    pub speeds: PerRotor,
    /// Rotor thrusts `T_i` (N).
    pub thrusts: PerRotor,
    /// Collective thrust and body torque.
    pub wrench: Wrench,
    /// Shaft power `Σ Q_i ω_i` (W).
    pub shaft_power: f64,
}

fn shaft_power_of(drag: &PerRotor, speeds: &PerRotor) -> f64 {
    drag.iter().zip(speeds.iter()).map(|(q, w)| q * w).sum()
}

/// The propulsion model: geometry, per-motor speed constants, rotor and electrical parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Propulsion {
    geometry: [RotorGeometry<f64>; ROTORS],
    speed_constants: PerRotor,
    thrust_factor: PerRotor,
    torque_factor: PerRotor,
    /// Per rotor `([1, −y_i], [x_i, s_i])`: the factors of [`Propulsion::wrench`].
    mix: [([f64; 2], [f64; 2]); ROTORS],
    rotors: RotorConfig,
    electrical: ElectricalConfig,
}

impl Propulsion {
    /// Builds the model, drawing the per-motor mismatch `δ_i` from a ChaCha8 RNG seeded with
    /// `seed`.
    pub fn new(rotors: &RotorConfig, electrical: &ElectricalConfig, seed: u64) -> Result<Self> {
        rotors.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let speed_constants: PerRotor = core::array::from_fn(|_| {
            let u: f64 = rng.random(); // [0, 1)
            rotors.speed_constant * (1.0 + rotors.mismatch * (2.0 * u - 1.0))
        });
        Self::with_speed_constants(rotors, electrical, speed_constants)
    }

    /// Builds the model with given per-motor speed constants `K_v,i` (rad/s/V); ignores `mismatch`.
    pub fn with_speed_constants(
        rotors: &RotorConfig,
        electrical: &ElectricalConfig,
        speed_constants: PerRotor,
    ) -> Result<Self> {
        rotors.validate()?;
        electrical.validate()?;
        for (i, k) in speed_constants.iter().enumerate() {
            if !(k.is_finite() && *k > 0.0) {
                return Err(SimError::invalid_input(
                    format!("speed_constants[{i}]"),
                    k,
                    "> 0",
                ));
            }
        }
        let geometry = coaxial_x8_geometry(rotors.arm_length);
        let kappa = rotors.coaxial_factor;
        let thrust_factor = core::array::from_fn(|i| {
            let c = if geometry.get(i).is_some_and(|g| g.lower) {
                kappa
            } else {
                1.0
            };
            c * rotors.thrust_coefficient
        });
        let torque_factor = core::array::from_fn(|i| {
            let c = if geometry.get(i).is_some_and(|g| g.lower) {
                kappa.powf(1.5)
            } else {
                1.0
            };
            c * rotors.torque_coefficient
        });
        let mix = geometry.map(|g| ([1.0, -g.y], [g.x, g.spin]));
        Ok(Self {
            geometry,
            mix,
            speed_constants,
            thrust_factor,
            torque_factor,
            rotors: rotors.clone(),
            electrical: electrical.clone(),
        })
    }

    /// Rotor layout (shared with `vd_core`).
    pub fn geometry(&self) -> &[RotorGeometry<f64>; ROTORS] {
        &self.geometry
    }

    /// Per-motor speed constants `K_v,i` (rad/s/V).
    pub fn speed_constants(&self) -> &PerRotor {
        &self.speed_constants
    }

    /// Per-rotor effective thrust coefficients (`k_T` upper, `κ k_T` lower) (N s²).
    pub fn thrust_coefficients(&self) -> &PerRotor {
        &self.thrust_factor
    }

    /// Multiplies rotor `i`'s thrust coefficient by `efficiency[i]` (each in (0, 1]).
    pub fn degrade_thrust(&mut self, efficiency: &PerRotor) -> Result<()> {
        for (i, e) in efficiency.iter().enumerate() {
            if !(e.is_finite() && *e > 0.0 && *e <= 1.0) {
                return Err(SimError::invalid_input(
                    format!("efficiency[{i}]"),
                    e,
                    "in (0, 1]",
                ));
            }
        }
        for (c, e) in self.thrust_factor.iter_mut().zip(efficiency) {
            *c *= e;
        }
        Ok(())
    }

    /// Per-rotor effective torque coefficients (`k_Q` upper, `κ^1.5 k_Q` lower) (N m s²).
    pub fn torque_coefficients(&self) -> &PerRotor {
        &self.torque_factor
    }

    /// Rotor parameters.
    pub fn rotor_config(&self) -> &RotorConfig {
        &self.rotors
    }

    /// Electrical parameters.
    pub fn electrical_config(&self) -> &ElectricalConfig {
        &self.electrical
    }

    /// Commands clamped to `[u_min, u_max]` (dimensionless). Non-finite commands map to `u_min`.
    pub fn clamp_commands(&self, commands: &PerRotor) -> PerRotor {
        let (lo, hi) = (self.rotors.command_min, self.rotors.command_max);
        // `f64::clamp` without its per-call `lo <= hi` assertion (the config guarantees it)
        commands.map(|u| {
            if !u.is_finite() || u < lo {
                lo
            } else if u > hi {
                hi
            } else {
                u
            }
        })
    }

    /// Steady rotor speeds `ω_ss,i = K_v,i u_i V_bus` (rad/s) for commands `commands` (clamped) at
    /// bus voltage `bus_voltage` (V, negative treated as 0).
    pub fn steady_speeds(&self, commands: &PerRotor, bus_voltage: f64) -> PerRotor {
        self.steady_speeds_clamped(&self.clamp_commands(commands), bus_voltage)
    }

    /// [`Propulsion::steady_speeds`] for commands that are already clamped
    /// ([`Propulsion::clamp_commands`]).
    pub(crate) fn steady_speeds_clamped(&self, clamped: &PerRotor, bus_voltage: f64) -> PerRotor {
        let v = bus_voltage.max(0.0);
        core::array::from_fn(|i| self.speed_constants[i] * clamped[i] * v)
    }

    /// Rotor accelerations `ω̇_i = (ω_ss,i − ω_i) / τ_m` (rad/s²).
    pub fn speed_derivatives(&self, speeds: &PerRotor, steady: &PerRotor) -> PerRotor {
        let tau = self.rotors.time_constant;
        core::array::from_fn(|i| (steady[i] - speeds[i]) / tau)
    }

    /// Rotor thrusts `T_i` (N) at speeds `speeds` (rad/s).
    pub fn thrusts(&self, speeds: &PerRotor) -> PerRotor {
        core::array::from_fn(|i| self.thrust_factor[i] * speeds[i] * speeds[i].abs())
    }

    /// Rotor drag torques `Q_i ≥ 0` (N m, magnitude about the spin axis) at speeds `speeds`
    /// (rad/s).
    pub fn drag_torques(&self, speeds: &PerRotor) -> PerRotor {
        core::array::from_fn(|i| self.torque_factor[i] * speeds[i] * speeds[i].abs())
    }

    /// Collective thrust and body torque at rotor speeds `speeds` (rad/s).
    pub fn wrench(&self, speeds: &PerRotor) -> Wrench {
        self.wrench_of(&self.thrusts(speeds), &self.drag_torques(speeds))
    }

    /// Thrusts, drag torques, wrench and shaft power at `speeds` (rad/s) in one evaluation, with
    /// the
    /// same operations as [`Propulsion::thrusts`], [`Propulsion::drag_torques`],
    /// [`Propulsion::wrench`] and [`Propulsion::shaft_power`].
    pub(crate) fn loads(&self, speeds: &PerRotor) -> RotorLoads {
        let thrusts = self.thrusts(speeds);
        let drag = self.drag_torques(speeds);
        RotorLoads {
            speeds: *speeds,
            wrench: self.wrench_of(&thrusts, &drag),
            shaft_power: shaft_power_of(&drag, speeds),
            thrusts,
        }
    }

    /// Bus power `P_shaft / η + P_aux` (W) for a shaft power `shaft_power` (W).
    pub(crate) fn bus_power(&self, shaft_power: f64) -> f64 {
        shaft_power / self.electrical.efficiency + self.electrical.aux_power
    }

    /// `f = Σ T_i`, `τx = Σ −y_i T_i`, `τy = Σ x_i T_i`, `τz = Σ s_i Q_i`, accumulated in rotor
    /// order.
    ///
    /// Written as two pairs of sums over the per-rotor factors `[1, −y_i]` and `[x_i, s_i]` so that
    /// they map onto packed arithmetic; every operation is exactly that of the plain form
    /// (`1 · T = T`, `a + (−y) T = a − y T`).
    fn wrench_of(&self, t: &PerRotor, q: &PerRotor) -> Wrench {
        let (mut f, mut tx, mut ty, mut tz) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..ROTORS {
            let ([m0, m1], [m2, m3]) = self.mix[i];
            f += t[i] * m0;
            tx += t[i] * m1;
            ty += t[i] * m2;
            tz += q[i] * m3;
        }
        Wrench {
            collective: f,
            torque: Vector3::new(tx, ty, tz),
        }
    }

    /// Mechanical shaft power `Σ Q_i ω_i` (W).
    pub fn shaft_power(&self, speeds: &PerRotor) -> f64 {
        shaft_power_of(&self.drag_torques(speeds), speeds)
    }

    /// Electrical bus power `P = Σ Q_i ω_i / η + P_aux` (W).
    pub fn electrical_power(&self, speeds: &PerRotor) -> f64 {
        self.bus_power(self.shaft_power(speeds))
    }

    /// Bus current `I = P / V_bus` (A) at `bus_voltage` (V, must be > 0).
    pub fn current(&self, speeds: &PerRotor, bus_voltage: f64) -> Result<f64> {
        if !(bus_voltage.is_finite() && bus_voltage > 0.0) {
            return Err(SimError::invalid_input("bus_voltage", bus_voltage, "> 0"));
        }
        Ok(self.electrical_power(speeds) / bus_voltage)
    }

    /// Rotor speeds (rad/s) that produce collective thrust `collective` (N, ≥ 0) with **zero** body
    /// torque: every arm carries `f/4`, split so that its upper and lower drag torques cancel
    /// (`ω_u² = κ^1.5 ω_l²`). Independent of voltage and motor mismatch.
    pub fn balanced_speeds(&self, collective: f64) -> Result<PerRotor> {
        if !(collective.is_finite() && collective >= 0.0) {
            return Err(SimError::invalid_input("collective", collective, ">= 0"));
        }
        let kappa = self.rotors.coaxial_factor;
        let k15 = kappa.powf(1.5);
        let kt = self.rotors.thrust_coefficient;
        // arm thrust f/4 = kT ω_u² + κ kT ω_l² = kT ω_l² (κ^1.5 + κ)
        let wl2 = collective / (4.0 * kt * (k15 + kappa));
        let wl = wl2.sqrt();
        let wu = (k15 * wl2).sqrt();
        Ok(core::array::from_fn(|i| {
            if self.geometry.get(i).is_some_and(|g| g.lower) {
                wl
            } else {
                wu
            }
        }))
    }

    /// Commands (dimensionless) whose steady speeds at `bus_voltage` (V) are `speeds` (rad/s):
    /// `u_i = ω_i / (K_v,i V_bus)`. Fails if one falls outside `[u_min, u_max]`.
    pub fn commands_for_speeds(&self, speeds: &PerRotor, bus_voltage: f64) -> Result<PerRotor> {
        if !(bus_voltage.is_finite() && bus_voltage > 0.0) {
            return Err(SimError::invalid_input("bus_voltage", bus_voltage, "> 0"));
        }
        let mut u = [0.0; ROTORS];
        for (i, (ui, w)) in u.iter_mut().zip(speeds.iter()).enumerate() {
            *ui = w / (self.speed_constants[i] * bus_voltage);
            if !(ui.is_finite() && *ui >= self.rotors.command_min && *ui <= self.rotors.command_max)
            {
                return Err(SimError::invalid_input(
                    format!("commands[{i}]"),
                    *ui,
                    format!(
                        "in [{}, {}] (rotors.command_min, rotors.command_max)",
                        self.rotors.command_min, self.rotors.command_max
                    ),
                ));
            }
        }
        Ok(u)
    }

    /// The single command `u` (dimensionless, the same for every rotor) whose steady state produces
    /// collective thrust `collective` (N) at `bus_voltage` (V):
    /// `u = √(f / (V² Σ c_i k_T K_v,i²))`. With motor mismatch the torque is then not exactly zero.
    pub fn uniform_command(&self, collective: f64, bus_voltage: f64) -> Result<f64> {
        if !(collective.is_finite() && collective >= 0.0) {
            return Err(SimError::invalid_input("collective", collective, ">= 0"));
        }
        if !(bus_voltage.is_finite() && bus_voltage > 0.0) {
            return Err(SimError::invalid_input("bus_voltage", bus_voltage, "> 0"));
        }
        let gain: f64 = self
            .thrust_factor
            .iter()
            .zip(self.speed_constants.iter())
            .map(|(c, k)| c * k * k)
            .sum();
        let u = (collective / (gain * bus_voltage * bus_voltage)).sqrt();
        if u < self.rotors.command_min || u > self.rotors.command_max {
            return Err(SimError::invalid_input(
                "command",
                u,
                format!(
                    "in [{}, {}]",
                    self.rotors.command_min, self.rotors.command_max
                ),
            ));
        }
        Ok(u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn nominal() -> Propulsion {
        let r = RotorConfig {
            mismatch: 0.0,
            ..RotorConfig::default()
        };
        Propulsion::new(&r, &ElectricalConfig::default(), 0).unwrap()
    }

    #[test]
    fn balanced_speeds_give_the_thrust_and_no_torque() {
        let p = Propulsion::new(&RotorConfig::default(), &ElectricalConfig::default(), 3).unwrap();
        let w = p.wrench(&p.balanced_speeds(27.468).unwrap());
        assert_relative_eq!(w.collective, 27.468, epsilon = 1e-12);
        assert!(w.torque.norm() < 1e-14);
    }

    #[test]
    fn wrench_signs_match_vd_core_allocation() {
        // A rotor on the right (y > 0) pushing up (along −z) rolls left: τx < 0; front (x > 0): τy > 0
        let p = nominal();
        let mut w = [0.0; ROTORS];
        w[0] = 500.0; // front-right upper, spin +1
        let out = p.wrench(&w);
        let g = p.geometry()[0];
        assert!(g.x > 0.0 && g.y > 0.0);
        let t = 1.2e-5 * 500.0 * 500.0;
        assert_relative_eq!(out.collective, t, epsilon = 1e-12);
        assert_relative_eq!(out.torque.x, -g.y * t, epsilon = 1e-12);
        assert_relative_eq!(out.torque.y, g.x * t, epsilon = 1e-12);
        assert_relative_eq!(out.torque.z, 2.4e-7 * 500.0 * 500.0, epsilon = 1e-15);
        // and against the allocator's effectiveness matrix for an upper rotor (k_Q/k_T T = Q)
        let a = vd_core::allocation::Allocator::new(
            vd_core::allocation::AllocationParams::<f64>::default(),
        )
        .unwrap();
        let b = a.effectiveness();
        let thrusts = nalgebra::SVector::<f64, 8>::from_fn(|i, _| if i == 0 { t } else { 0.0 });
        let wr = b * thrusts;
        assert_relative_eq!(wr.x, out.collective, epsilon = 1e-12);
        assert_relative_eq!(wr.y, out.torque.x, epsilon = 1e-12);
        assert_relative_eq!(wr.z, out.torque.y, epsilon = 1e-12);
        assert_relative_eq!(wr.w, out.torque.z, epsilon = 1e-12);
    }

    #[test]
    fn uniform_command_reaches_the_thrust() {
        let p = Propulsion::new(&RotorConfig::default(), &ElectricalConfig::default(), 9).unwrap();
        let u = p.uniform_command(27.468, 23.0).unwrap();
        let w = p.wrench(&p.steady_speeds(&[u; ROTORS], 23.0));
        assert_relative_eq!(w.collective, 27.468, epsilon = 1e-10);
        assert!(p.uniform_command(1e6, 23.0).is_err());
    }

    #[test]
    fn commands_are_clamped_and_nan_safe() {
        let p = nominal();
        let s = p.steady_speeds(&[2.0, -1.0, f64::NAN, 0.5, 0.5, 0.5, 0.5, 0.5], 20.0);
        assert_relative_eq!(s[0], 43.6 * 20.0);
        assert_eq!(s[1], 0.0);
        assert_eq!(s[2], 0.0);
    }
}
