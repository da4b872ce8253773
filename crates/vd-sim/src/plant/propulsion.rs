//! Propulsion of the coaxial X8: open-loop ESCs, first-order motors with winding resistance, rotor
//! thrust, torque and drag, and the electrical power they draw (docs/DESIGN.md §5.2).
//!
//! Rotor layout, order and spin signs are `vd_core::allocation::coaxial_x8_geometry` (rotors `0..4`
//! upper, `4..8` lower), so plant and controller agree. Per rotor `i` (speeds in rad/s):
//!
//! * motor constants: `K_v,i = K_v (1 + δ_i)`, `δ_i ~ U[−mismatch, +mismatch]` drawn from a ChaCha8
//!   RNG seeded by the caller; torque constant `K_t,i = 1/K_v,i` (SI); winding resistance `R_m`
//! * upper rotor: thrust `T_i = k_T ω_i²` (N), drag torque `Q_i = k_Q ω_i²` (N m);
//!   lower rotor (in the upper rotor's wake): `T_i = κ k_T ω_i²`, `Q_i = c_Q k_Q ω_i²`
//!   (`c_Q` = `rotors.lower_torque_factor`, derived below)
//! * motor current (torque balance, rotor inertia neglected): `I_m,i = Q_i / K_t,i = K_v,i Q_i` (A)
//! * open-loop ESC with `u_i` clamped to `[u_min, u_max]`: the motor settles where its back-EMF
//!   `ω/K_v,i` equals the applied voltage minus the resistive drop,
//!   `ω_ss,i = K_v,i (u_i V_bus − I_m,i R_m)`. With `I_m,i = K_v,i c_i k_Q ω²` this is
//!   `a_i ω² + ω − K_v,i u_i V_bus = 0`, `a_i = K_v,i² R_m c_i k_Q`, whose positive root is taken
//!   in the cancellation-free form `ω_ss = 2 x / (1 + √(1 + 4 a x))`, `x = K_v,i u_i V_bus`
//!   (`R_m = 0` gives exactly `ω_ss = x`, the ideal ESC)
//! * motor: `ω̇_i = (ω_ss,i − ω_i) / τ_m`
//! * body wrench (FRD, thrust along `−z_B`): `f = Σ T_i`, `F_b = [0, 0, −f]`, `τx = Σ −y_i T_i`,
//!   `τy = Σ x_i T_i`, `τz = Σ s_i Q_i` (the same conventions as `vd_core::allocation`)
//! * rotor drag (blade flapping and induced drag, linear in airspeed; Martin & Salaün, ICRA 2010,
//!   "The true role of accelerometer feedback in quadrotor control"; the same form as the
//!   `rotorDragCoefficient` of the RotorS / PX4 Gazebo motor model): every rotor axis is `z_B`, so
//!   `F_i = −k_d |ω_i| [v_x, v_y, 0]` with `v` the body-frame velocity, applied at the rotor hub
//!   `(x_i, y_i, 0)`: `F_drag = −k_d Σ|ω_i| [v_x, v_y, 0]`, `τz,drag = Σ (x_i F_i,y − y_i F_i,x)`
//! * electrical: per motor `P_i = Q_i ω_i + I_m,i² R_m` (shaft + copper), bus power
//!   `P = Σ P_i / η + P_aux` (W, `η` the ESC and other motor losses), current `I = P / V_bus`
//!
//! Rotor speeds are non-negative: `T` and `Q` use `ω |ω|` so a negative speed (only reachable
//! through direct speed input) gives a reversed force instead of an unphysical one.
//!
//! # The lower rotor's torque factor `c_Q`
//!
//! Momentum theory of a coaxial pair with the lower rotor in the upper rotor's fully contracted
//! slipstream (Leishman, *Principles of Helicopter Aerodynamics*, 2nd ed., coaxial-rotor momentum
//! analysis; Leishman & Ananthan 2006; the section and page numbers were not re-checked here, the
//! equations are derived below and replayed by the test `tests/esc_droop.rs`):
//! the upper rotor (disk area `A`) has `T_u = 2ρA v_u²`; its wake reaches the lower rotor with
//! velocity `2 v_u` over `A/2`. The lower rotor adds a uniform `v_l`; its mass flow is
//! `ṁ = ρA(v_u + v_l)`, momentum gives `T_l = ṁ w − ρA v_u · 2 v_u`, energy gives
//! `T_l (v_u + v_l) = ½ ṁ w² − ½ ρA v_u (2 v_u)²` (`w` its far-wake velocity). With
//! `t = T_l/T_u` and `x = (v_u + v_l)/v_u` these reduce to `t x² + x − (1 + t)² = 0`, so the lower
//! rotor's induced power per unit thrust is `x(t) = (√(1 + 4t(1+t)²) − 1)/(2t)` times the upper's.
//! Check: equal thrust `t = 1` gives `x = (√17 − 1)/2 = 1.562` and the pair's interference factor
//! `κ_int = (1 + x)/2 = 1.281`.
//!
//! At equal speeds the lower rotor carries `t = κ` of the upper's thrust (`κ = 0.75`:
//! `x = 1.461`) with the same profile power. If `f_i` is the induced share of the upper rotor's
//! power, `c_Q = Q_l/Q_u = f_i κ x(κ) + (1 − f_i)` at equal speed (all terms scale as `ω³`, so the
//! factor holds at any common speed; with unequal speeds `t` moves and the constant factor is an
//! approximation). `f_i = 0.6` (our choice: a figure of merit of about 0.52 with an induced-power
//! factor of 1.15; the preset defines no rotor radius to derive it from) gives `c_Q = 1.0575`,
//! rounded to the default 1.058; `f_i` from 0.43 to 0.75 gives 1.041 to 1.072. The lower rotor's
//! `Q/T` is then `c_Q/κ = 1.41` times the upper's (it was `√κ = 0.87` with the former
//! `c_Q = κ^1.5`).

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vd_core::allocation::{ROTOR_COUNT, RotorGeometry, coaxial_x8_geometry};

use super::config::{ElectricalConfig, RotorConfig};
use crate::error::{Result, SimError};

/// Number of rotors (8).
pub const ROTORS: usize = ROTOR_COUNT;

/// One value per rotor, in the order of `coaxial_x8_geometry` (unit by context).
pub type PerRotor = [f64; ROTORS];

/// Collective thrust and body torque produced by the rotors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct RotorLoads {
    /// The rotor speeds (rad/s).
    pub speeds: PerRotor,
    /// Rotor thrusts `T_i` (N).
    pub thrusts: PerRotor,
    /// Collective thrust and body torque.
    pub wrench: Wrench,
    /// Shaft power `Σ Q_i ω_i` (W).
    pub shaft_power: f64,
    /// Motor currents `I_m,i = K_v,i Q_i` (A).
    pub currents: PerRotor,
    /// Copper loss `Σ I_m,i² R_m` (W).
    pub copper_power: f64,
}

fn shaft_power_of(drag: &PerRotor, speeds: &PerRotor) -> f64 {
    drag.iter().zip(speeds.iter()).map(|(q, w)| q * w).sum()
}

/// The motor currents `I_m,i = K_v,i Q_i` (A) for drag torques `drag` (N m).
fn currents_of(speed_constants: &PerRotor, drag: &PerRotor) -> PerRotor {
    core::array::from_fn(|i| speed_constants[i] * drag[i])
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
    /// Per rotor the droop coefficient `a_i = K_v,i² R_m c_i k_Q` of the ESC's steady speed
    /// (s/rad); all zero for `R_m = 0`.
    droop: PerRotor,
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
        let torque_factor: PerRotor = core::array::from_fn(|i| {
            let c = if geometry.get(i).is_some_and(|g| g.lower) {
                rotors.lower_torque_factor
            } else {
                1.0
            };
            c * rotors.torque_coefficient
        });
        let droop = core::array::from_fn(|i| {
            speed_constants[i] * speed_constants[i] * rotors.winding_resistance * torque_factor[i]
        });
        let mix = geometry.map(|g| ([1.0, -g.y], [g.x, g.spin]));
        Ok(Self {
            geometry,
            mix,
            droop,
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

    /// Per-rotor effective torque coefficients (`k_Q` upper, `c_Q k_Q` lower) (N m s²).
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
        // `f64::clamp` without its per-call `lo <= hi` assertion (the config guarantees it), as a
        // plain loop (`array::map` goes through `try_map` here and costs twice the instructions)
        let mut clamped = [lo; ROTORS];
        for (c, &u) in clamped.iter_mut().zip(commands) {
            if u.is_finite() && u >= lo {
                *c = if u > hi { hi } else { u };
            }
        }
        clamped
    }

    /// Steady rotor speeds (rad/s) for commands `commands` (clamped) at bus voltage `bus_voltage`
    /// (V, negative treated as 0): the positive root of `a_i ω² + ω − K_v,i u_i V_bus = 0`,
    /// `ω_ss,i = 2 x_i / (1 + √(1 + 4 a_i x_i))` with `x_i = K_v,i u_i V_bus`; exactly
    /// `K_v,i u_i V_bus` for `R_m = 0`.
    pub fn steady_speeds(&self, commands: &PerRotor, bus_voltage: f64) -> PerRotor {
        self.steady_speeds_clamped(&self.clamp_commands(commands), bus_voltage)
    }

    /// [`Propulsion::steady_speeds`] for commands that are already clamped
    /// ([`Propulsion::clamp_commands`]).
    pub(crate) fn steady_speeds_clamped(&self, clamped: &PerRotor, bus_voltage: f64) -> PerRotor {
        let v = bus_voltage.max(0.0);
        let ideal: PerRotor = core::array::from_fn(|i| self.speed_constants[i] * clamped[i] * v);
        self.drooped(&ideal)
    }

    /// The steady speeds (rad/s) of ideal speeds `ideal` (`x_i = K_v,i u_i V_bus`, rad/s, ≥ 0):
    /// `2 x / (1 + √(1 + 4 a x))`, or `x` itself without winding resistance.
    fn drooped(&self, ideal: &PerRotor) -> PerRotor {
        if self.rotors.winding_resistance == 0.0 {
            return *ideal;
        }
        core::array::from_fn(|i| {
            let x = ideal[i];
            2.0 * x / (1.0 + (1.0 + 4.0 * self.droop[i] * x).sqrt())
        })
    }

    /// Steady speeds (rad/s) of every rotor at the drive `s = u V_bus` (V, ≥ 0), the same for every
    /// rotor (no clamping).
    pub fn steady_speeds_at_drive(&self, drive: f64) -> PerRotor {
        let s = drive.max(0.0);
        self.drooped(&self.speed_constants.map(|k| k * s))
    }

    /// Per-rotor droop coefficients `a_i = K_v,i² R_m c_i k_Q` of the steady speed (s/rad).
    pub fn droop_coefficients(&self) -> &PerRotor {
        &self.droop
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

    /// Thrusts, drag torques, wrench, shaft power, motor currents and copper loss at `speeds`
    /// (rad/s) in one evaluation, with the same operations as [`Propulsion::thrusts`],
    /// [`Propulsion::drag_torques`], [`Propulsion::wrench`], [`Propulsion::shaft_power`],
    /// [`Propulsion::motor_currents`] and [`Propulsion::copper_power`].
    pub(crate) fn loads(&self, speeds: &PerRotor) -> RotorLoads {
        let mut loads = RotorLoads::default();
        self.loads_into(speeds, &mut loads);
        loads
    }

    /// [`Propulsion::loads`] written into `out` (no copy of the 30 floats).
    #[inline]
    pub(crate) fn loads_into(&self, speeds: &PerRotor, out: &mut RotorLoads) {
        let thrusts = self.thrusts(speeds);
        let drag = self.drag_torques(speeds);
        let currents = currents_of(&self.speed_constants, &drag);
        out.speeds = *speeds;
        out.wrench = self.wrench_of(&thrusts, &drag);
        out.shaft_power = shaft_power_of(&drag, speeds);
        out.copper_power = self.copper_of(&currents);
        out.currents = currents;
        out.thrusts = thrusts;
    }

    /// Bus power `(P_shaft + P_copper) / η + P_aux` (W) for the motors' shaft power `shaft_power`
    /// and copper loss `copper_power` (W).
    pub(crate) fn bus_power(&self, shaft_power: f64, copper_power: f64) -> f64 {
        (shaft_power + copper_power) / self.electrical.efficiency + self.electrical.aux_power
    }

    fn copper_of(&self, currents: &PerRotor) -> f64 {
        let r = self.rotors.winding_resistance;
        currents.iter().map(|i| i * i * r).sum()
    }

    /// Motor currents `I_m,i = Q_i / K_t,i = K_v,i Q_i` (A) at speeds `speeds` (rad/s): the torque
    /// balance of each motor, its rotor inertia neglected.
    pub fn motor_currents(&self, speeds: &PerRotor) -> PerRotor {
        currents_of(&self.speed_constants, &self.drag_torques(speeds))
    }

    /// Copper loss `Σ I_m,i² R_m` (W) at speeds `speeds` (rad/s).
    pub fn copper_power(&self, speeds: &PerRotor) -> f64 {
        self.copper_of(&self.motor_currents(speeds))
    }

    /// Rotor drag on the body at rotor speeds `speeds` (rad/s) and body-frame velocity
    /// `velocity_body` (m/s, FRD): `F = −k_d Σ|ω_i| [v_x, v_y, 0]` (N) and the yaw torque of the
    /// per-rotor forces at their hubs (N m). Zero when `rotors.drag_coefficient` is 0.
    pub fn rotor_drag(&self, speeds: &PerRotor, velocity_body: &Vector3<f64>) -> RotorDrag {
        let kd = self.rotors.drag_coefficient;
        let (mut sum, mut mx, mut my) = (0.0, 0.0, 0.0);
        for (g, w) in self.geometry.iter().zip(speeds.iter()) {
            let a = w.abs();
            sum += a;
            mx += a * g.x;
            my += a * g.y;
        }
        let (vx, vy) = (velocity_body.x, velocity_body.y);
        // τz = Σ (x_i F_i,y − y_i F_i,x), F_i = −k_d |ω_i| [v_x, v_y]
        RotorDrag {
            force: Vector3::new(-kd * sum * vx, -kd * sum * vy, 0.0),
            yaw_torque: -kd * (mx * vy - my * vx),
        }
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

    /// Electrical bus power `P = Σ (Q_i ω_i + I_m,i² R_m) / η + P_aux` (W).
    pub fn electrical_power(&self, speeds: &PerRotor) -> f64 {
        self.bus_power(self.shaft_power(speeds), self.copper_power(speeds))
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
    /// (`ω_u² = c_Q ω_l²`). Independent of voltage and motor mismatch.
    pub fn balanced_speeds(&self, collective: f64) -> Result<PerRotor> {
        if !(collective.is_finite() && collective >= 0.0) {
            return Err(SimError::invalid_input("collective", collective, ">= 0"));
        }
        let kappa = self.rotors.coaxial_factor;
        let cq = self.rotors.lower_torque_factor;
        let kt = self.rotors.thrust_coefficient;
        // arm thrust f/4 = kT ω_u² + κ kT ω_l² = kT ω_l² (c_Q + κ)
        let wl2 = collective / (4.0 * kt * (cq + kappa));
        let wl = wl2.sqrt();
        let wu = (cq * wl2).sqrt();
        Ok(core::array::from_fn(|i| {
            if self.geometry.get(i).is_some_and(|g| g.lower) {
                wl
            } else {
                wu
            }
        }))
    }

    /// Commands (dimensionless) whose steady speeds at `bus_voltage` (V) are `speeds` (rad/s):
    /// `u_i = ω_i (1 + a_i ω_i) / (K_v,i V_bus)` (back-EMF plus resistive drop). Fails if one falls
    /// outside `[u_min, u_max]`.
    pub fn commands_for_speeds(&self, speeds: &PerRotor, bus_voltage: f64) -> Result<PerRotor> {
        if !(bus_voltage.is_finite() && bus_voltage > 0.0) {
            return Err(SimError::invalid_input("bus_voltage", bus_voltage, "> 0"));
        }
        let mut u = [0.0; ROTORS];
        for (i, (ui, w)) in u.iter_mut().zip(speeds.iter()).enumerate() {
            *ui = w * (1.0 + self.droop[i] * w) / (self.speed_constants[i] * bus_voltage);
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

    /// The drive `s = u V_bus` (V, the same for every rotor) whose steady speeds produce collective
    /// thrust `collective` (N, ≥ 0): without winding resistance `s = √(f / Σ c_i k_T K_v,i²)`;
    /// with it, Newton's method on `Σ c_i k_T ω_i(s)² = f` from that value
    /// (`dω_i/ds = K_v,i / (1 + 2 a_i ω_i)`; the thrust is increasing in `s`).
    pub fn uniform_drive(&self, collective: f64) -> Result<f64> {
        if !(collective.is_finite() && collective >= 0.0) {
            return Err(SimError::invalid_input("collective", collective, ">= 0"));
        }
        let gain: f64 = self
            .thrust_factor
            .iter()
            .zip(self.speed_constants.iter())
            .map(|(c, k)| c * k * k)
            .sum();
        let mut s = (collective / gain).sqrt();
        if self.rotors.winding_resistance == 0.0 || collective == 0.0 {
            return Ok(s);
        }
        for _ in 0..100 {
            let w = self.steady_speeds_at_drive(s);
            let (mut f, mut df) = (0.0, 0.0);
            for (i, wi) in w.iter().enumerate() {
                let c = self.thrust_factor[i];
                f += c * wi * wi;
                df += 2.0 * c * wi * self.speed_constants[i] / (1.0 + 2.0 * self.droop[i] * wi);
            }
            let step = (f - collective) / df;
            if !step.is_finite() {
                break;
            }
            s -= step;
            if step.abs() <= 1e-14 * s.abs() {
                break;
            }
        }
        if s.is_finite() && s >= 0.0 {
            Ok(s)
        } else {
            Err(SimError::invalid_input(
                "collective",
                collective,
                "a reachable thrust",
            ))
        }
    }

    /// The single command `u` (dimensionless, the same for every rotor) whose steady state produces
    /// collective thrust `collective` (N) at `bus_voltage` (V): `u = s / V_bus` with `s` the
    /// [`Propulsion::uniform_drive`]. With motor mismatch the torque is then not exactly zero.
    pub fn uniform_command(&self, collective: f64, bus_voltage: f64) -> Result<f64> {
        if !(bus_voltage.is_finite() && bus_voltage > 0.0) {
            return Err(SimError::invalid_input("bus_voltage", bus_voltage, "> 0"));
        }
        let u = self.uniform_drive(collective)? / bus_voltage;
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

/// Rotor drag on the body ([`Propulsion::rotor_drag`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorDrag {
    /// Force in body FRD (N); no `z` component (the rotor axes are `z_B`).
    pub force: Vector3<f64>,
    /// Torque about body `z` from the forces acting at the rotor hubs (N m).
    pub yaw_torque: f64,
}

#[cfg(test)]
mod tests;
