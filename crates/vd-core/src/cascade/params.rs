//! The parameters of the cascade: every choice (observers, compensations) and every gain.

use crate::allocation::AllocationParams;
use crate::attitude_reference::AttitudeReferenceParams;
use crate::check::{self, Named};
use crate::compensation::{BatteryCompensation, EscVoltage, HoverThrust};
use crate::error::Result;
use crate::observer::{NdoParams, SmoParams, VdoParams, VdoVariant};
use crate::rotational::RotationalParams;
use crate::scalar::{Real, lit};
use crate::translational::TranslationalParams;
use crate::vehicle::VehicleParams;

use super::vertical::{AccelPidParams, VerticalGains, VerticalLaw};

/// Which observer compensates the force disturbance in the translational loop, with its
/// parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ForceObserver<T: Real> {
    /// None: the paper's baseline controller.
    None,
    /// Nonlinear disturbance observer (3-vector `ΔF̂`).
    Ndo(NdoParams<T>),
    /// Voltage drop observer (scalar `Δf̂` along the thrust axis).
    Vdo {
        /// Bandwidth and initial estimate.
        params: VdoParams<T>,
        /// The corrected form (docs/DESIGN.md §4.3, the default) or the paper's as printed.
        variant: VdoVariant,
        /// Axis along which `Δf̂` enters `F_d`.
        lift_loss_axis: LiftLossAxis,
    },
}

impl<T: Real> ForceObserver<T> {
    /// The VDO of `variant` with default parameters, along the paper's current thrust axis.
    pub fn vdo(variant: VdoVariant) -> Self {
        Self::Vdo {
            params: VdoParams::default(),
            variant,
            lift_loss_axis: LiftLossAxis::Current,
        }
    }

    /// The NDO with default parameters.
    pub fn ndo() -> Self {
        Self::Ndo(NdoParams::default())
    }

    /// Checks the chosen observer's parameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::None => Ok(()),
            Self::Ndo(p) => p.validate(),
            Self::Vdo { params, .. } => params.validate(),
        }
    }
}

impl<T: Real> Default for ForceObserver<T> {
    /// The corrected VDO with default parameters.
    fn default() -> Self {
        Self::vdo(VdoVariant::Corrected)
    }
}

/// Along which axis the VDO's lift-loss estimate `Δf̂` is added to the desired force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum LiftLossAxis {
    /// The paper's `ΔF̂ = Δf̂ Θ`, `Θ` the *current* thrust axis (default). While the attitude is
    /// still turning towards `R_d`, this tilts `F_d` towards the current attitude by an angle that
    /// grows with `Δf̂ / (m ‖a_d‖)`.
    #[default]
    Current,
    /// `ΔF̂ = Δf̂ Θ_d` with `Θ_d = −m a_d / ‖m a_d‖` the thrust axis being asked for, i.e.
    /// `F_d = m a_d (1 + Δf̂ / ‖m a_d‖)`: the lift loss is made up along the axis the rotors will
    /// push along. Measured in the study (docs/RESULTS.md): better with a very large lift loss in
    /// fast circles, worse in the paper's conditions, so it is an option, not the default.
    Desired,
}

/// Whether the rotational loop makes up for the torque authority a lift loss takes away (not in the
/// paper; docs/VDO_AXIS_COUPLING.md).
///
/// Voltage sag and the coaxial loss scale every rotor's thrust by one factor, so a lift loss `Δf`
/// of the collective `f` also removes the fraction `Δf/f` of every differential thrust: the rate
/// loop's gain drops to `K_pp (f − Δf)/f` (the allocation uses the nominal rotor model). The SMO
/// does not give it back at the attitude loop's frequencies (its `ξ₂` moves at most `l₃` per
/// second). With the VDO, which restores the full position-loop gain, the cascade then loses its
/// damping from `ρ = Δf/(f − Δf) ≈ 0.6` on (linear model and simulation agree).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum TorqueAuthority {
    /// The paper: `ĝ = 1`, the nominal rotor model's torque authority is assumed.
    #[default]
    Nominal,
    /// `ĝ = (m̂/m) · f/(f − Δf̂)`, clamped to `[1, max_gain]`: the estimated ratio of commanded to
    /// produced thrust, from the force observer's lift-loss estimate along the thrust axis (`Δf̂`,
    /// or `Θᵀ ΔF̂` for the NDO; 0 without one), the collective thrust `f` allocated over the last
    /// translational interval, and the hover-thrust estimator's mass `m̂ = T̂_h f_max/g` (`m̂ = m`
    /// without it). Updated at every translational tick, it multiplies `α_d` in the rotational law.
    LiftLossRatio,
}

/// Torque-authority compensation ([`TorqueAuthority`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct TorqueAuthorityParams<T: Real> {
    /// Which compensation (default: the paper's none).
    pub compensation: TorqueAuthority,
    /// Upper bound of `ĝ` (≥ 1; default 2.5, i.e. a lift loss of at most 60 % is made up).
    pub max_gain: T,
}

impl<T: Real> Default for TorqueAuthorityParams<T> {
    fn default() -> Self {
        Self {
            compensation: TorqueAuthority::Nominal,
            max_gain: crate::scalar::lit(2.5),
        }
    }
}

impl<T: Real> TorqueAuthorityParams<T> {
    /// Checks `max_gain` (finite, ≥ 1).
    pub fn validate(&self) -> Result<()> {
        check::at_least(self.max_gain, 1.0).named("torque_authority.max_gain")?;
        Ok(())
    }

    /// `ĝ` for the collective thrust `applied` (N), the lift-loss estimate `lift_loss` (N) and the
    /// hover-thrust estimator's mass ratio `mass_ratio = m̂/m` (1 without it):
    /// `mass_ratio · applied/(applied − lift_loss)` clamped to `[1, max_gain]`; `max_gain` when the
    /// estimate leaves too little thrust (`applied − lift_loss ≤ mass_ratio · applied/max_gain`), 1
    /// for no thrust or [`TorqueAuthority::Nominal`]. Never divides by zero; finite for finite
    /// inputs with `mass_ratio > 0`.
    pub fn gain(&self, applied: T, lift_loss: T, mass_ratio: T) -> T {
        let one = T::one();
        if self.compensation == TorqueAuthority::Nominal || applied <= T::zero() {
            return one;
        }
        let produced = applied - lift_loss;
        let demanded = applied * mass_ratio;
        if produced * self.max_gain <= demanded {
            self.max_gain
        } else {
            // produced > demanded / max_gain > 0, so the ratio is finite and below max_gain
            (demanded / produced).max(one)
        }
    }
}

/// A flight stack's position loop, position P → velocity PI, as the PD + position-integral law of
/// [`TranslationalParams`] (not in the paper; the whole-stack comparators `px4` and `ardupilot`).
///
/// The stack computes `v_sp = K_pos e_p + v_d` and `a = K_vel (v_sp − v) + K_vi ∫(v_sp − v) + p̈_d`.
/// With `∫e_v = e_p` (up to a constant taken by the integrator) this is exactly
/// `a = (K_vel K_pos + K_vi) e_p + K_vel e_v + K_vi K_pos ∫e_p + p̈_d`. The stock gains are
/// time-scaled to this airframe by `k` per axis (`K_pos k`, `K_vel k`, `K_vi k²`), which keeps the
/// stack's loop shape (damping, pole ratios) and moves its bandwidth; `k` is chosen so that the
/// natural frequency of the stack's proportional part, `k √(K_vel K_pos + K_vi)`, is the paper's
/// `√K_p` (Table I: 5.6 rad/s horizontal, 2.8 rad/s vertical).
///
/// Not modelled: the velocity-derivative term (PX4 `MPC_XY_VEL_D_ACC` = 0.2, ArduPilot
/// `PSC_VELXY_D` = 0.5), the velocity and acceleration limits, the integrators' own limits
/// (the law's `integral_limit` applies), and ArduCopter's vertical acceleration PID on the
/// *measured* acceleration (its `PSC_ACCZ_I` is taken as the velocity-error integral gain).
///
/// `Default` is PX4's ([`PositionCascadeGains::px4`]); a partial table of a config
/// (`[controller.px4_gains]` with some keys) takes the omitted keys from it, as every other
/// section does from its default.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct PositionCascadeGains<T: Real> {
    /// Position gain `K_pos` per axis (s⁻¹; PX4 `MPC_XY_P`/`MPC_Z_P`, ArduPilot `PSC_POSXY_P`/
    /// `PSC_POSZ_P`).
    pub position_p: nalgebra::Vector3<T>,
    /// Velocity gain `K_vel` per axis (s⁻¹; PX4 `MPC_XY_VEL_P_ACC`/`MPC_Z_VEL_P_ACC`, ArduPilot
    /// `PSC_VELXY_P`/`PSC_VELZ_P`).
    pub velocity_p: nalgebra::Vector3<T>,
    /// Velocity-error integral gain `K_vi` per axis (s⁻²; PX4 `MPC_XY_VEL_I_ACC`/
    /// `MPC_Z_VEL_I_ACC`, ArduPilot `PSC_VELXY_I`/`PSC_ACCZ_I`).
    pub velocity_i: nalgebra::Vector3<T>,
    /// Time scale `k` per axis (dimensionless, > 0) applied to the stock gains.
    pub time_scale: nalgebra::Vector3<T>,
}

/// The time scale `k = ω_paper / √(K_vel K_pos + K_vi)` per axis for the stock proportional
/// stiffness `xy` and `z` (s⁻²), with `ω_paper = √K_p` of Table I (5.6 rad/s horizontal, 2.8 rad/s
/// vertical).
fn paper_frequency_scale<T: Real>(xy: T, z: T) -> nalgebra::Vector3<T> {
    let kxy = lit::<T>(5.6) / xy.sqrt();
    nalgebra::Vector3::new(kxy, kxy, lit::<T>(2.8) / z.sqrt())
}

impl<T: Real> Default for PositionCascadeGains<T> {
    /// PX4's defaults ([`PositionCascadeGains::px4`]).
    fn default() -> Self {
        Self::px4()
    }
}

impl<T: Real> PositionCascadeGains<T> {
    /// PX4's defaults (`mc_pos_control_params.c`): `MPC_XY_P` 0.95, `MPC_Z_P` 1.0,
    /// `MPC_XY_VEL_P_ACC` 1.8, `MPC_Z_VEL_P_ACC` 4.0, `MPC_XY_VEL_I_ACC` 0.4, `MPC_Z_VEL_I_ACC`
    /// 2.0; `k = (5.6/√2.11, 5.6/√2.11, 2.8/√6) = (3.855, 3.855, 1.143)`.
    pub fn px4() -> Self {
        let v = |x: f64, z: f64| nalgebra::Vector3::new(lit(x), lit(x), lit(z));
        Self {
            position_p: v(0.95, 1.0),
            velocity_p: v(1.8, 4.0),
            velocity_i: v(0.4, 2.0),
            time_scale: paper_frequency_scale(lit(1.8 * 0.95 + 0.4), lit(4.0 + 2.0)),
        }
    }

    /// ArduCopter's defaults (`AC_PosControl.cpp`): `PSC_POSXY_P` 1.0, `PSC_POSZ_P` 1.0,
    /// `PSC_VELXY_P` 2.0, `PSC_VELZ_P` 5.0, `PSC_VELXY_I` 1.0, `PSC_ACCZ_I` 1.0;
    /// `k = (5.6/√3, 5.6/√3, 2.8/√6) = (3.233, 3.233, 1.143)`.
    pub fn ardupilot() -> Self {
        let v = |x: f64, z: f64| nalgebra::Vector3::new(lit(x), lit(x), lit(z));
        Self {
            position_p: v(1.0, 1.0),
            velocity_p: v(2.0, 5.0),
            velocity_i: v(1.0, 1.0),
            time_scale: paper_frequency_scale(lit(2.0 + 1.0), lit(5.0 + 1.0)),
        }
    }

    /// Checks every field (position and velocity gains and the time scale > 0, the integral
    /// gain ≥ 0).
    pub fn validate(&self) -> Result<()> {
        check::each(&self.position_p, check::positive).named("stack_gains.position_p")?;
        check::each(&self.velocity_p, check::positive).named("stack_gains.velocity_p")?;
        check::each(&self.velocity_i, check::non_negative).named("stack_gains.velocity_i")?;
        check::each(&self.time_scale, check::positive).named("stack_gains.time_scale")
    }

    /// The law's gains for this cascade: `K_p = k²(K_vel K_pos + K_vi)`, `K_v = k K_vel`,
    /// `K_i = k³ K_vi K_pos`, the rest of `base` kept.
    pub fn translational(&self, base: TranslationalParams<T>) -> TranslationalParams<T> {
        let k = &self.time_scale;
        let kp = self.time_scale.component_mul(&self.position_p);
        let kv = k.component_mul(&self.velocity_p);
        let ki = k.component_mul(k).component_mul(&self.velocity_i);
        TranslationalParams {
            kp: kv.component_mul(&kp) + ki,
            kv,
            ki: ki.component_mul(&kp),
            ..base
        }
    }
}

/// ArduCopter's position controller as it flies (`AC_PosControl`; the `ardupilot` controller):
/// horizontally position P → velocity PI (the PID law of [`TranslationalParams`], mapped as in
/// [`PositionCascadeGains`]), vertically position P → velocity P(I) → acceleration PID on the
/// measured acceleration ([`VerticalLaw::ArduCopterAccelPid`], `cascade/vertical.rs`).
///
/// `Default` is ArduCopter's Copter defaults: `PSC_POSXY_P` 1, `PSC_POSZ_P` 1, `PSC_VELXY_P` 2,
/// `PSC_VELZ_P` 5, `PSC_VELXY_I` 1, `PSC_VELZ_I` 0, and the acceleration PID of
/// [`AccelPidParams::default`]; scaled by the time scale `k` per axis: horizontally
/// `k = 5.6/√(K_vel K_pos + K_vi) = 5.6/√3` as [`PositionCascadeGains::ardupilot`], vertically
/// `k = 2.8/√(K_vel K_pos) = 2.8/√5 = 1.252`, so the natural frequency of the position and
/// velocity stages (with an ideal acceleration loop) is the paper's 2.8 rad/s. Every rate of the
/// vertical loop is scaled by the same `k` ([`AccelPidParams::time_scaled`]: the integral gain
/// and the filter cut-offs × `k`, the derivative gain / `k`); the proportional throttle per m/s²
/// and the limits are kept. Not modelled: `PSC_VELXY_D` (0.5) and the xy filters and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct ArduCopterGains<T: Real> {
    /// Position gain `K_pos` per axis (s⁻¹; `PSC_POSXY_P` 1, `PSC_POSZ_P` 1).
    pub position_p: nalgebra::Vector3<T>,
    /// Velocity gain `K_vel` per axis (s⁻¹; `PSC_VELXY_P` 2, `PSC_VELZ_P` 5).
    pub velocity_p: nalgebra::Vector3<T>,
    /// Velocity-error integral gain `K_vi` per axis (s⁻²; `PSC_VELXY_I` 1, `PSC_VELZ_I` 0).
    pub velocity_i: nalgebra::Vector3<T>,
    /// Time scale `k` per axis (dimensionless, > 0) applied to the stock gains.
    pub time_scale: nalgebra::Vector3<T>,
    /// The vertical acceleration PID and its filters, unscaled (SI; `PSC_ACCZ_*`).
    pub accel_z: AccelPidParams<T>,
}

impl<T: Real> Default for ArduCopterGains<T> {
    fn default() -> Self {
        let v = |x: f64, z: f64| nalgebra::Vector3::new(lit(x), lit(x), lit(z));
        let xy = PositionCascadeGains::<T>::ardupilot().time_scale.x;
        Self {
            position_p: v(1.0, 1.0),
            velocity_p: v(2.0, 5.0),
            velocity_i: v(1.0, 0.0),
            time_scale: nalgebra::Vector3::new(xy, xy, lit::<T>(2.8) / lit::<T>(5.0).sqrt()),
            accel_z: AccelPidParams::default(),
        }
    }
}

impl<T: Real> ArduCopterGains<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        self.cascade().validate().map_err(|e| match e {
            crate::Error::InvalidParameter {
                field,
                value,
                expected,
            } => crate::Error::InvalidParameter {
                field: match field {
                    "stack_gains.position_p" => "ardupilot_gains.position_p",
                    "stack_gains.velocity_p" => "ardupilot_gains.velocity_p",
                    "stack_gains.velocity_i" => "ardupilot_gains.velocity_i",
                    _ => "ardupilot_gains.time_scale",
                },
                value,
                expected,
            },
            other => other,
        })?;
        self.accel_z.validate()
    }

    /// The horizontal cascade as [`PositionCascadeGains`] (the `z` entries only feed the unused
    /// `z` row of the law).
    fn cascade(&self) -> PositionCascadeGains<T> {
        PositionCascadeGains {
            position_p: self.position_p,
            velocity_p: self.velocity_p,
            velocity_i: self.velocity_i,
            time_scale: self.time_scale,
        }
    }

    /// The law's gains ([`PositionCascadeGains::translational`]); the vertical row is replaced by
    /// [`ArduCopterGains::vertical`] in flight, its position integral is off (`K_i,z = 0`).
    pub fn translational(&self, base: TranslationalParams<T>) -> TranslationalParams<T> {
        let mut t = self.cascade().translational(base);
        t.ki.z = T::zero();
        t
    }

    /// The vertical law: `K_pz = k K_pos,z`, `K_vz = k K_vel,z`, `K_iv = k² K_vi,z`, the
    /// acceleration PID time-scaled by `k = time_scale.z`.
    pub fn vertical(&self) -> VerticalLaw<T> {
        let k = self.time_scale.z;
        VerticalLaw::ArduCopterAccelPid(VerticalGains {
            position_p: k * self.position_p.z,
            velocity_p: k * self.velocity_p.z,
            velocity_i: k * k * self.velocity_i.z,
            accel: self.accel_z.time_scaled(k),
        })
    }
}

/// Which observer compensates the torque disturbance in the rotational loop, with its
/// parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum TorqueObserver<T: Real> {
    /// None: `τ̂_dis = 0`.
    None,
    /// Fixed-time sliding mode observer.
    Smo(SmoParams<T>),
}

impl<T: Real> TorqueObserver<T> {
    /// Checks the chosen observer's parameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::None => Ok(()),
            Self::Smo(p) => p.validate(),
        }
    }
}

impl<T: Real> Default for TorqueObserver<T> {
    /// The SMO with Table I's gains.
    fn default() -> Self {
        Self::Smo(SmoParams::default())
    }
}

/// Frozen-sample detection of the translational tick (not in the paper; our choice).
///
/// Two state estimates are *identical* when every component of position, velocity, attitude
/// quaternion and body rate has the same bit pattern. After an accepted tick, up to
/// `tolerated_repeats` identical estimates in a row are accepted; the next one is rejected with
/// [`Error::StaleState`](crate::Error::StaleState) (and so is every further one until the estimate
/// changes), leaving the
/// controller unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct StaleStateParams {
    /// Whether the detector runs (default `true`).
    pub enabled: bool,
    /// Identical estimates in a row accepted after the first (count; default 0: the first repeat is
    /// rejected).
    pub tolerated_repeats: u32,
}

impl Default for StaleStateParams {
    fn default() -> Self {
        Self {
            enabled: true,
            tolerated_repeats: 0,
        }
    }
}

/// Every parameter of the cascade. `Default` is the paper's Table I plus the choices of
/// docs/DESIGN.md (the
/// corrected VDO and the SMO), with none of the flight-stack comparators.
///
/// Each choice is an enum that carries the chosen component's parameters: [`ForceObserver`],
/// [`TorqueObserver`], and the comparators [`BatteryCompensation`], [`HoverThrust`] and
/// [`EscVoltage`]. [`CascadeParams::validate`] checks the always-used parts and the chosen
/// variants, nothing else.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct CascadeParams<T: Real> {
    /// Mass properties the controller assumes.
    pub vehicle: VehicleParams<T>,
    /// Translational gains.
    pub translational: TranslationalParams<T>,
    /// Force observer of the translational loop (none, NDO or VDO).
    pub force_observer: ForceObserver<T>,
    /// Attitude-reference limits.
    pub attitude_reference: AttitudeReferenceParams<T>,
    /// Rotational gains.
    pub rotational: RotationalParams<T>,
    /// Torque observer of the rotational loop (none or SMO).
    pub torque_observer: TorqueObserver<T>,
    /// Torque-authority compensation of the rotational law (none in the paper).
    pub torque_authority: TorqueAuthorityParams<T>,
    /// Allocation and nominal propulsion model.
    pub allocation: AllocationParams<T>,
    /// Battery-voltage compensation of the set-points (PX4 / ArduPilot style; none in the paper).
    pub battery_compensation: BatteryCompensation<T>,
    /// Hover thrust assumed by the position controller (nominal `m g`, PX4's estimator or
    /// ArduCopter's learning).
    pub hover_thrust: HoverThrust<T>,
    /// Vertical law of the translational tick (the paper's `z` row, or ArduCopter's acceleration
    /// PID).
    pub vertical: VerticalLaw<T>,
    /// Voltage of the ESC map (`V_ref`, or the measured-bus-voltage feed-forward).
    pub esc_voltage: EscVoltage<T>,
    /// Frozen-sample detection of the state estimate.
    pub stale_state: StaleStateParams,
}

impl<T: Real> Default for CascadeParams<T> {
    fn default() -> Self {
        Self {
            vehicle: VehicleParams::default(),
            translational: TranslationalParams::default(),
            force_observer: ForceObserver::default(),
            attitude_reference: AttitudeReferenceParams::default(),
            rotational: RotationalParams::default(),
            torque_observer: TorqueObserver::default(),
            torque_authority: TorqueAuthorityParams::default(),
            allocation: AllocationParams::default(),
            battery_compensation: BatteryCompensation::None,
            hover_thrust: HoverThrust::Nominal,
            vertical: VerticalLaw::Paper,
            esc_voltage: EscVoltage::Reference,
            stale_state: StaleStateParams::default(),
        }
    }
}

impl<T: Real> CascadeParams<T> {
    /// Checks every field that is used: the model, the gains, and the chosen observers and
    /// compensations (the parameters of a component that is not chosen are not there to check).
    pub fn validate(&self) -> Result<()> {
        self.vehicle.validate()?;
        self.translational.validate()?;
        self.force_observer.validate()?;
        self.attitude_reference.validate()?;
        self.rotational.validate()?;
        self.torque_observer.validate()?;
        self.torque_authority.validate()?;
        self.allocation.validate()?;
        self.battery_compensation.validate()?;
        self.hover_thrust.validate()?;
        self.vertical.validate()?;
        self.esc_voltage.validate()
    }
}

#[cfg(test)]
mod tests;
