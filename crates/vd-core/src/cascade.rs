//! The cascade controller of the paper (Fig. 2): a translational tick (100 Hz) and a rotational tick
//! (500 Hz), called by the flight stack at its own rates.
//!
//! ```text
//!  p_d, v_d, p̈_d, p⃛_d, ψ_d ──► translational law ──F_d──► Hopf reference ──η_d, ω_d, f──┐
//!             ▲                     ▲ ΔF̂                                                  │
//!             │               force observer (none | NDO | VDO | VDO-literal)             ▼
//!   p, v, R, ω (100 Hz)                                    η, ω (500 Hz) ──► rotational law ──τ_d──► allocation ──► u₁…u₈
//!                                                                         ▲ τ̂_dis               │ allocated [f, τ]
//!                                                                   torque observer (none | SMO) ◄┘
//! ```
//!
//! * The force observer is fed the collective thrust actually allocated by the rotational ticks since
//!   the previous translational tick (their mean), so saturation is not mistaken for lift loss.
//! * The SMO is fed the torque actually allocated at the previous rotational tick.
//! * Until the first translational tick the rotational loop holds a level attitude, yaw 0, at hover
//!   thrust `m g`.
//! * A tick that returns an error changes nothing: the previous set-point stays in force, so a flight
//!   stack can keep flying on it while it handles the fault.
//! * A frozen estimator is caught: a translational tick whose state estimate is bit-identical to the
//!   previous accepted tick's is rejected with [`Error::StaleState`] once more than
//!   [`StaleStateParams::tolerated_repeats`] such repeats came in a row (default: the first repeat).
//!   A real vehicle's estimate changes in some bit over a 10 ms tick; a stuck one does not.

use nalgebra::{UnitQuaternion, Vector3};

use crate::allocation::{AllocationOutput, AllocationParams, Allocator};
use crate::attitude_reference::{AttitudeReference, AttitudeReferenceParams, attitude_reference};
use crate::check;
use crate::compensation::{
    BatteryCompensation, BatteryCompensationKind, BatteryScalingParams, CompensationTerms,
    HoverThrustEstimator, HoverThrustKind, HoverThrustParams, HoverThrustTerms,
    LiftCompensationParams, ResistanceParams, VoltageFeedForward, VoltageFeedForwardParams,
};
use crate::error::{Error, Result};
use crate::observer::{
    ForceObserverInput, NdoParams, NonlinearDisturbanceObserver, SlidingModeObserver, SmoInput,
    SmoOutput, SmoParams, VdoParams, VdoVariant, VoltageDropObserver,
};
use crate::rotational::{
    RotationalController, RotationalInput, RotationalOutput, RotationalParams,
};
use crate::scalar::Real;
use crate::translational::{TranslationalParams, TranslationalTerms, translational_law};
use crate::vehicle::{TrajectoryPoint, VehicleParams, VehicleState};

/// Which observer compensates the force disturbance in the translational loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ForceObserverKind {
    /// None: the paper's baseline controller.
    None,
    /// Nonlinear disturbance observer (3-vector `ΔF̂`).
    Ndo,
    /// Voltage drop observer, corrected form (DESIGN §4.3).
    #[default]
    Vdo,
    /// Voltage drop observer exactly as printed in the paper (no `ζ̇ m v` term).
    VdoLiteral,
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
    /// push along. Measured (study): better with a very large lift loss in fast circles (low SoC,
    /// T = 5 s: z RMSE 0.18 m against 0.38 m), worse in the paper's conditions (17.6 mm against
    /// 6.7 mm at T = 10 s), so it is an option, not the default.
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
        check::positive("torque_authority.max_gain", self.max_gain)?;
        if self.max_gain < T::one() {
            return Err(Error::InvalidParameter {
                field: "torque_authority.max_gain",
                value: crate::scalar::to_f64(self.max_gain),
                expected: ">= 1",
            });
        }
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

/// Which observer compensates the torque disturbance in the rotational loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum TorqueObserverKind {
    /// None: `τ̂_dis = 0`.
    None,
    /// Fixed-time sliding mode observer.
    #[default]
    Smo,
}

/// Frozen-sample detection of the translational tick (not in the paper; our choice).
///
/// Two state estimates are *identical* when every component of position, velocity, attitude
/// quaternion and body rate has the same bit pattern. After an accepted tick, up to
/// `tolerated_repeats` identical estimates in a row are accepted; the next one is rejected with
/// [`Error::StaleState`] (and so is every further one until the estimate changes), leaving the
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

/// Every parameter of the cascade. `Default` is the paper's Table I plus DESIGN's choices.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct CascadeParams<T: Real> {
    /// Mass properties the controller assumes.
    pub vehicle: VehicleParams<T>,
    /// Translational gains.
    pub translational: TranslationalParams<T>,
    /// Force observer choice.
    pub force_observer: ForceObserverKind,
    /// VDO parameters (used by `Vdo` and `VdoLiteral`).
    pub vdo: VdoParams<T>,
    /// Axis along which the VDO's `Δf̂` enters `F_d`.
    pub lift_loss_axis: LiftLossAxis,
    /// NDO parameters (used by `Ndo`).
    pub ndo: NdoParams<T>,
    /// Attitude-reference limits.
    pub attitude_reference: AttitudeReferenceParams<T>,
    /// Rotational gains.
    pub rotational: RotationalParams<T>,
    /// Torque observer choice.
    pub torque_observer: TorqueObserverKind,
    /// SMO gains.
    pub smo: SmoParams<T>,
    /// Torque-authority compensation of the rotational law (none in the paper).
    pub torque_authority: TorqueAuthorityParams<T>,
    /// Allocation and nominal propulsion model.
    pub allocation: AllocationParams<T>,
    /// Battery-voltage compensation of the set-points (PX4 / ArduPilot style; none in the paper).
    pub battery_compensation: BatteryCompensationKind,
    /// PX4-style battery scaling.
    pub px4_scaling: BatteryScalingParams<T>,
    /// ArduPilot-style lift compensation.
    pub ardupilot_lift: LiftCompensationParams<T>,
    /// Internal-resistance estimation used by both compensations.
    pub resistance: ResistanceParams<T>,
    /// Hover thrust assumed by the position controller.
    pub hover_thrust: HoverThrustKind,
    /// PX4-style hover-thrust estimator.
    pub hover_thrust_estimator: HoverThrustParams<T>,
    /// Measured-bus-voltage feed-forward in the ESC map.
    pub voltage_feed_forward: VoltageFeedForwardParams<T>,
    /// Frozen-sample detection of the state estimate.
    pub stale_state: StaleStateParams,
}

impl<T: Real> Default for CascadeParams<T> {
    fn default() -> Self {
        Self {
            vehicle: VehicleParams::default(),
            translational: TranslationalParams::default(),
            force_observer: ForceObserverKind::default(),
            vdo: VdoParams::default(),
            lift_loss_axis: LiftLossAxis::Current,
            ndo: NdoParams::default(),
            attitude_reference: AttitudeReferenceParams::default(),
            rotational: RotationalParams::default(),
            torque_observer: TorqueObserverKind::default(),
            smo: SmoParams::default(),
            torque_authority: TorqueAuthorityParams::default(),
            allocation: AllocationParams::default(),
            battery_compensation: BatteryCompensationKind::None,
            px4_scaling: BatteryScalingParams::default(),
            ardupilot_lift: LiftCompensationParams::default(),
            resistance: ResistanceParams::default(),
            hover_thrust: HoverThrustKind::Nominal,
            hover_thrust_estimator: HoverThrustParams::default(),
            voltage_feed_forward: VoltageFeedForwardParams::default(),
            stale_state: StaleStateParams::default(),
        }
    }
}

impl<T: Real> CascadeParams<T> {
    /// Checks every field of every part.
    pub fn validate(&self) -> Result<()> {
        self.vehicle.validate()?;
        self.translational.validate()?;
        self.vdo.validate()?;
        self.ndo.validate()?;
        self.attitude_reference.validate()?;
        self.rotational.validate()?;
        self.smo.validate()?;
        self.torque_authority.validate()?;
        self.allocation.validate()?;
        self.px4_scaling.validate()?;
        self.ardupilot_lift.validate()?;
        self.resistance.validate()?;
        self.hover_thrust_estimator.validate()?;
        self.voltage_feed_forward.validate()
    }
}

enum PendingForceState<T: Real> {
    None,
    Ndo(crate::observer::NdoState<T>),
    Vdo(crate::observer::VdoState<T>),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum ForceObserver<T: Real> {
    None,
    Ndo(NonlinearDisturbanceObserver<T>),
    Vdo(VoltageDropObserver<T>),
}

/// Measurements beyond the state estimate, needed only by the flight-stack comparators
/// (battery compensation, hover-thrust estimator, voltage feed-forward). The paper's controllers
/// need none of them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AuxiliaryMeasurements<T: Real> {
    /// Measured bus voltage (V).
    pub bus_voltage: Option<T>,
    /// Measured battery current (A).
    pub current: Option<T>,
    /// Measured acceleration in the earth frame (m/s², NED; kinematic, gravity not included).
    pub acceleration: Option<Vector3<T>>,
}

impl<T: Real> Default for AuxiliaryMeasurements<T> {
    fn default() -> Self {
        Self {
            bus_voltage: None,
            current: None,
            acceleration: None,
        }
    }
}

/// The set-point the translational tick hands to the rotational ticks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeSetpoint<T: Real> {
    /// Desired Euler angles `η_d` (rad).
    pub euler: Vector3<T>,
    /// Desired body rate `ω_d` (rad/s).
    pub body_rate: Vector3<T>,
    /// Collective thrust command `f` (N).
    pub thrust: T,
    /// Multiplier of thrust and torque set-points from the battery compensation (1 without).
    pub scale: T,
    /// Torque-authority gain `ĝ` on `α_d` ([`TorqueAuthority`]; 1 without).
    pub authority_gain: T,
}

/// Everything one translational tick computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TranslationalTickOutput<T: Real> {
    /// Errors, `a_d`, `ΔF̂`, `F_d` and `f`.
    pub terms: TranslationalTerms<T>,
    /// Lift-loss estimate along the current thrust axis (N): `Δf̂` (VDO), `Θᵀ ΔF̂` (NDO), 0 (none).
    pub lift_loss: T,
    /// Collective thrust the observer was told acted over the last interval (N).
    pub applied_thrust: T,
    /// Force rate `Ḟ_d` used for the rate feed-forward (N/s).
    pub force_rate: Vector3<T>,
    /// Desired attitude `q_d`, `η_d`, `ω_d`.
    pub reference: AttitudeReference<T>,
    /// Position-error integral `∫e_p` after this tick (m s).
    pub position_integral: Vector3<T>,
    /// Battery-compensation terms, if configured.
    pub compensation: Option<CompensationTerms<T>>,
    /// Hover-thrust-estimator terms, if configured.
    pub hover_thrust: Option<HoverThrustTerms<T>>,
    /// Mass used by the translational law (kg): `m`, or `T̂_h f_max / g` with the hover-thrust estimator.
    pub effective_mass: T,
    /// Torque-authority gain `ĝ` handed to the rotational ticks (1 without compensation).
    pub authority_gain: T,
}

/// Everything one rotational tick computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationalTickOutput<T: Real> {
    /// `η`, `e_η`, `q_d`, `e_q`, `∫e_q`, `α_d`, `ω×Jω`, `τ̂_dis`, `τ_d`.
    pub control: RotationalOutput<T>,
    /// SMO terms, if the SMO runs.
    pub observer: Option<SmoOutput<T>>,
    /// Collective thrust requested from allocation (N), after the battery-compensation scale.
    pub thrust_command: T,
    /// Battery-compensation scale applied to thrust and torque (1 without).
    pub thrust_scale: T,
    /// Voltage the ESC map used (V): `V_ref`, or the filtered measured voltage with feed-forward.
    pub esc_voltage: T,
    /// Rotor thrusts, speeds, ESC commands, allocated wrench and saturation flags.
    pub allocation: AllocationOutput<T>,
}

/// The cascade controller.
#[derive(Debug, Clone, PartialEq)]
pub struct CascadeController<T: Real> {
    params: CascadeParams<T>,
    force_observer: ForceObserver<T>,
    torque_observer: Option<SlidingModeObserver<T>>,
    rotational: RotationalController<T>,
    allocator: Allocator<T>,
    setpoint: AttitudeSetpoint<T>,
    allocated_torque: Vector3<T>,
    allocated_thrust_sum: T,
    allocated_thrust_count: u32,
    position_integral: Vector3<T>,
    battery_compensation: BatteryCompensation<T>,
    hover_thrust: Option<HoverThrustEstimator<T>>,
    voltage_feed_forward: VoltageFeedForward<T>,
    /// State estimate of the last accepted translational tick.
    last_state: Option<VehicleState<T>>,
    /// `−F_d,z` of the last accepted translational tick (N, up): the hover-thrust estimator's
    /// thrust input, the vertical component of the set-point before battery scaling and
    /// saturation, as PX4 feeds its estimator.
    vertical_thrust_setpoint: T,
    /// Identical estimates accepted in a row since it changed.
    state_repeats: u32,
}

impl<T: Real> CascadeController<T> {
    /// Builds the controller; fails with the first invalid parameter.
    pub fn new(params: CascadeParams<T>) -> Result<Self> {
        params.validate()?;
        let v = &params.vehicle;
        let force_observer = match params.force_observer {
            ForceObserverKind::None => ForceObserver::None,
            ForceObserverKind::Ndo => ForceObserver::Ndo(NonlinearDisturbanceObserver::new(
                params.ndo, v.mass, v.gravity,
            )?),
            ForceObserverKind::Vdo => ForceObserver::Vdo(VoltageDropObserver::new(
                params.vdo,
                VdoVariant::Corrected,
                v.mass,
                v.gravity,
            )?),
            ForceObserverKind::VdoLiteral => ForceObserver::Vdo(VoltageDropObserver::new(
                params.vdo,
                VdoVariant::PaperLiteral,
                v.mass,
                v.gravity,
            )?),
        };
        let torque_observer = match params.torque_observer {
            TorqueObserverKind::None => None,
            TorqueObserverKind::Smo => Some(SlidingModeObserver::new(params.smo, v.inertia)?),
        };
        let allocator = Allocator::new(params.allocation)?;
        let hover_thrust = match params.hover_thrust {
            HoverThrustKind::Nominal => None,
            HoverThrustKind::Estimator => {
                let max = allocator.thrust_limits().1 * nalgebra::convert::<f64, T>(8.0);
                Some(HoverThrustEstimator::new(
                    params.hover_thrust_estimator,
                    v.weight() / max,
                    v.gravity,
                )?)
            }
        };
        Ok(Self {
            force_observer,
            torque_observer,
            rotational: RotationalController::new(params.rotational, v.inertia)?,
            allocator,
            setpoint: AttitudeSetpoint {
                euler: Vector3::zeros(),
                body_rate: Vector3::zeros(),
                thrust: v.weight(),
                scale: T::one(),
                authority_gain: T::one(),
            },
            allocated_torque: Vector3::zeros(),
            allocated_thrust_sum: T::zero(),
            allocated_thrust_count: 0,
            position_integral: Vector3::zeros(),
            battery_compensation: BatteryCompensation::new(
                params.battery_compensation,
                params.px4_scaling,
                params.ardupilot_lift,
                params.resistance,
            )?,
            hover_thrust,
            voltage_feed_forward: VoltageFeedForward::new(
                params.voltage_feed_forward,
                params.allocation.reference_voltage,
            )?,
            last_state: None,
            state_repeats: 0,
            vertical_thrust_setpoint: v.weight(),
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &CascadeParams<T> {
        &self.params
    }

    /// The allocator (geometry, effectiveness, limits).
    pub fn allocator(&self) -> &Allocator<T> {
        &self.allocator
    }

    /// The set-point currently used by the rotational ticks.
    pub fn setpoint(&self) -> &AttitudeSetpoint<T> {
        &self.setpoint
    }

    /// Translational tick (100 Hz in the paper): observer update, translational law, attitude reference.
    ///
    /// `dt` is the time since the previous translational tick (s).
    pub fn translational_tick(
        &mut self,
        reference: &TrajectoryPoint<T>,
        state: &VehicleState<T>,
        dt: T,
    ) -> Result<TranslationalTickOutput<T>> {
        self.translational_tick_with(reference, state, &AuxiliaryMeasurements::default(), dt)
    }

    /// As [`CascadeController::translational_tick`], with the measurements the flight-stack
    /// comparators need (bus voltage and current for battery compensation, acceleration for the
    /// hover-thrust estimator).
    pub fn translational_tick_with(
        &mut self,
        reference: &TrajectoryPoint<T>,
        state: &VehicleState<T>,
        aux: &AuxiliaryMeasurements<T>,
        dt: T,
    ) -> Result<TranslationalTickOutput<T>> {
        check::time_step(dt)?;
        reference.validate()?;
        state.validate()?;
        let state_repeats = self.stale_check(state)?;
        let v = &self.params.vehicle;
        let applied_thrust = if self.allocated_thrust_count > 0 {
            self.allocated_thrust_sum
                / nalgebra::convert::<f64, T>(f64::from(self.allocated_thrust_count))
        } else {
            self.setpoint.thrust
        };
        let input = ForceObserverInput {
            velocity: state.velocity,
            attitude: state.attitude,
            body_rate: state.body_rate,
            applied_thrust,
            dt,
        };
        let axis = crate::frames::thrust_axis(&state.attitude);
        let (disturbance, lift_loss, pending) = match &self.force_observer {
            ForceObserver::None => (Vector3::zeros(), T::zero(), PendingForceState::None),
            ForceObserver::Ndo(o) => {
                let (out, s) = o.evaluate(&input)?;
                (out.force, out.lift_loss, PendingForceState::Ndo(s))
            }
            ForceObserver::Vdo(o) => {
                let (out, s) = o.evaluate(&input)?;
                (out.force, out.lift_loss, PendingForceState::Vdo(s))
            }
        };
        // battery compensation (needs V and I)
        let (compensation, next_compensation) = match self.params.battery_compensation {
            BatteryCompensationKind::None => (None, self.battery_compensation),
            _ => {
                let voltage = aux.bus_voltage.ok_or(Error::MissingMeasurement {
                    field: "bus_voltage",
                })?;
                let current = aux
                    .current
                    .ok_or(Error::MissingMeasurement { field: "current" })?;
                let (terms, next) = self.battery_compensation.evaluate(voltage, current, dt)?;
                (Some(terms), next)
            }
        };
        // hover-thrust estimator (needs the acceleration)
        let thrust_max = self.allocator.thrust_limits().1 * nalgebra::convert::<f64, T>(8.0);
        let (hover_thrust, next_hover, effective_mass) = match &self.hover_thrust {
            None => (None, None, v.mass),
            Some(h) => {
                let a = aux.acceleration.ok_or(Error::MissingMeasurement {
                    field: "acceleration",
                })?;
                check::finite_vec("acceleration", &a)?;
                // PX4 fuses the vertical component of its (unscaled) thrust set-point; the
                // allocated magnitude would overstate the lift by 1/cos(tilt) on a circle
                let (terms, next) =
                    h.evaluate(self.vertical_thrust_setpoint / thrust_max, -a.z, dt)?;
                (
                    Some(terms),
                    Some(next),
                    terms.estimate * thrust_max / v.gravity,
                )
            }
        };
        let position_error = reference.position - state.position;
        let position_integral =
            self.params
                .translational
                .integrate(&self.position_integral, &position_error, dt);
        let law = |disturbance: &Vector3<T>| {
            translational_law(
                &self.params.translational,
                effective_mass,
                v.gravity,
                &state.position,
                &state.velocity,
                reference,
                &axis,
                disturbance,
                &position_integral,
            )
        };
        let terms = match (&self.force_observer, self.params.lift_loss_axis) {
            (ForceObserver::Vdo(_), LiftLossAxis::Desired) => {
                // compensate Δf̂ along the thrust axis being asked for, Θ_d = −m a_d/‖m a_d‖
                let uncompensated = law(&Vector3::zeros());
                let norm = uncompensated.force.norm();
                if norm > self.params.attitude_reference.min_force {
                    law(&(uncompensated.force * (-lift_loss / norm)))
                } else {
                    law(&disturbance)
                }
            }
            _ => law(&disturbance),
        };
        // a finite but huge F_d can overflow the projection on the thrust axis
        check::finite("translational.thrust", terms.thrust)?;
        let force_rate = reference.jerk * effective_mass;
        let attitude = attitude_reference(
            &self.params.attitude_reference,
            &terms.force,
            &force_rate,
            reference.yaw,
            reference.yaw_rate,
        )?;
        // commit
        match (&mut self.force_observer, pending) {
            (ForceObserver::Ndo(o), PendingForceState::Ndo(s)) => o.commit(s),
            (ForceObserver::Vdo(o), PendingForceState::Vdo(s)) => o.commit(s),
            _ => {}
        }
        self.battery_compensation = next_compensation;
        if next_hover.is_some() {
            self.hover_thrust = next_hover;
        }
        self.position_integral = position_integral;
        self.vertical_thrust_setpoint = -terms.force.z;
        self.last_state = Some(*state);
        self.state_repeats = state_repeats;
        let authority_gain =
            self.params
                .torque_authority
                .gain(applied_thrust, lift_loss, effective_mass / v.mass);
        self.setpoint = AttitudeSetpoint {
            euler: attitude.euler,
            body_rate: attitude.body_rate,
            thrust: terms.thrust,
            scale: compensation.map_or(T::one(), |c| c.scale),
            authority_gain,
        };
        self.allocated_thrust_sum = T::zero();
        self.allocated_thrust_count = 0;
        Ok(TranslationalTickOutput {
            terms,
            lift_loss,
            applied_thrust,
            force_rate,
            reference: attitude,
            position_integral,
            compensation,
            hover_thrust,
            effective_mass,
            authority_gain,
        })
    }

    /// The repeat count this state estimate would leave, or [`Error::StaleState`].
    #[inline]
    fn stale_check(&self, state: &VehicleState<T>) -> Result<u32> {
        let p = &self.params.stale_state;
        match &self.last_state {
            Some(prev) if p.enabled && identical_states(prev, state) => {
                let repeats = self.state_repeats.saturating_add(1);
                if repeats > p.tolerated_repeats {
                    Err(Error::StaleState { repeats })
                } else {
                    Ok(repeats)
                }
            }
            _ => Ok(0),
        }
    }

    /// Rotational tick (500 Hz in the paper): SMO update, rotational law, allocation.
    ///
    /// `dt` is the time since the previous rotational tick (s).
    pub fn rotational_tick(
        &mut self,
        attitude: &UnitQuaternion<T>,
        body_rate: &Vector3<T>,
        dt: T,
    ) -> Result<RotationalTickOutput<T>> {
        self.rotational_tick_with(attitude, body_rate, &AuxiliaryMeasurements::default(), dt)
    }

    /// As [`CascadeController::rotational_tick`], with the bus voltage the voltage feed-forward needs.
    pub fn rotational_tick_with(
        &mut self,
        attitude: &UnitQuaternion<T>,
        body_rate: &Vector3<T>,
        aux: &AuxiliaryMeasurements<T>,
        dt: T,
    ) -> Result<RotationalTickOutput<T>> {
        check::time_step(dt)?;
        check::unit_quaternion("attitude", attitude)?;
        check::finite_vecs("body_rate", [body_rate])?;
        let (esc_voltage, next_vff) = if self.voltage_feed_forward.enabled() {
            let voltage = aux.bus_voltage.ok_or(Error::MissingMeasurement {
                field: "bus_voltage",
            })?;
            let (v, next) = self.voltage_feed_forward.evaluate(voltage, dt)?;
            // the ESC map divides by K_v V
            if !(T::one() / (self.params.allocation.speed_constant * v)).is_finite() {
                return Err(Error::NonFinite {
                    field: "bus_voltage",
                });
            }
            (v, Some(next))
        } else {
            (self.params.allocation.reference_voltage, None)
        };
        // the Euler angles first: the libm calls clobber every vector register, so nothing else
        // should be live across them
        let euler = crate::frames::euler_with_rate_terms(attitude);
        // ω×Jω once, for the SMO and the law (both hold the vehicle's J)
        let gyroscopic = self.rotational.gyroscopic(body_rate);
        let (observer, smo_state) = match &self.torque_observer {
            Some(o) => {
                let (out, state) = o.evaluate_with_gyroscopic(
                    &SmoInput {
                        body_rate: *body_rate,
                        applied_torque: self.allocated_torque,
                        dt,
                    },
                    &gyroscopic,
                )?;
                (Some(out), Some(state))
            }
            None => (None, None),
        };
        let disturbance = observer.map_or(Vector3::zeros(), |o| o.torque);
        let control = self.rotational.evaluate_unchecked(
            &RotationalInput {
                attitude: *attitude,
                body_rate: *body_rate,
                euler_reference: self.setpoint.euler,
                rate_feed_forward: self.setpoint.body_rate,
                disturbance,
                authority_gain: self.setpoint.authority_gain,
                dt,
            },
            &euler,
            &gyroscopic,
        );
        let scale = self.setpoint.scale;
        // bounded by twice what the rotors can produce, so a huge (finite) set-point cannot
        // overflow; allocation saturates far below the bound anyway (both finite: plain min)
        let thrust_bound = self.allocator.thrust_limits().1 * nalgebra::convert::<f64, T>(16.0);
        let thrust = self.setpoint.thrust * scale;
        let thrust_command = if thrust < thrust_bound {
            thrust
        } else {
            thrust_bound
        };
        // a non-finite torque of the law, or a huge finite one times the battery scale (found by
        // cargo-fuzz), makes this non-finite: the one check of the torque
        let torque_command = control.torque * scale;
        check::finite_vecs("rotational.torque", [&torque_command])?;
        let allocation =
            self.allocator
                .allocate_unchecked(thrust_command, &torque_command, esc_voltage);
        // commit
        if let (Some(o), Some(s)) = (&mut self.torque_observer, smo_state) {
            o.commit(s);
        }
        if let Some(next) = next_vff {
            self.voltage_feed_forward = next;
        }
        self.rotational.commit(&control);
        self.allocated_torque = allocation.torque;
        self.allocated_thrust_sum += allocation.collective;
        self.allocated_thrust_count = self.allocated_thrust_count.saturating_add(1);
        Ok(RotationalTickOutput {
            control,
            observer,
            thrust_command,
            thrust_scale: scale,
            esc_voltage,
            allocation,
        })
    }
}

/// `true` if every component of the two (validated, finite) estimates has the same bit pattern.
#[inline(always)]
fn identical_states<T: Real>(a: &VehicleState<T>, b: &VehicleState<T>) -> bool {
    check::bit_identical(&a.position, &b.position)
        && check::bit_identical(&a.velocity, &b.velocity)
        && check::bit_identical(&a.attitude.as_ref().coords, &b.attitude.as_ref().coords)
        && check::bit_identical(&a.body_rate, &b.body_rate)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn authority_gain_is_the_clamped_lift_loss_ratio() {
        let p = TorqueAuthorityParams {
            compensation: TorqueAuthority::LiftLossRatio,
            max_gain: 2.5f64,
        };
        // hand-computed: 30 / (30 − 10) = 1.5; 40 / (40 − 8) = 1.25
        assert_eq!(p.gain(30.0, 10.0, 1.0), 1.5);
        assert_eq!(p.gain(40.0, 8.0, 1.0), 1.25);
        // the hover-thrust estimator's m̂/m alone, and both: 1.2 · 1.5 = 1.8
        assert_eq!(p.gain(30.0, 0.0, 1.4), 1.4);
        assert_eq!(p.gain(30.0, 10.0, 1.2), 1.8);
        // more lift than modelled never lowers the gain; no thrust, no scaling
        assert_eq!(p.gain(30.0, -5.0, 1.0), 1.0);
        assert_eq!(p.gain(30.0, 0.0, 0.8), 1.0);
        assert_eq!(p.gain(0.0, 3.0, 1.0), 1.0);
        assert_eq!(p.gain(-1.0, 3.0, 1.0), 1.0);
        // the bound: 30 / (30 − 18) = 2.5 exactly, and everything beyond it, incl. Δf̂ ≥ f
        assert_eq!(p.gain(30.0, 18.0, 1.0), 2.5);
        assert_eq!(p.gain(30.0, 25.0, 1.0), 2.5);
        assert_eq!(p.gain(30.0, 30.0, 1.0), 2.5);
        assert_eq!(p.gain(30.0, 1e300, 1.0), 2.5);
        assert_eq!(p.gain(30.0, 0.0, 1e300), 2.5);
        assert_eq!(p.gain(1e-300, 1e-301, 1.0), 1e-300 / (1e-300 - 1e-301));
        // the paper's law
        let nominal = TorqueAuthorityParams::<f64>::default();
        assert_eq!(nominal.compensation, TorqueAuthority::Nominal);
        assert_eq!(nominal.gain(30.0, 10.0, 1.4), 1.0);
    }

    #[test]
    fn authority_gain_bound_is_validated() {
        for bad in [0.5, 0.0, -1.0, f64::NAN, f64::INFINITY] {
            let p = TorqueAuthorityParams {
                max_gain: bad,
                ..Default::default()
            };
            let e = p.validate().unwrap_err();
            assert!(
                matches!(
                    e,
                    Error::InvalidParameter {
                        field: "torque_authority.max_gain",
                        ..
                    }
                ),
                "{e:?}"
            );
        }
        assert!(TorqueAuthorityParams::<f64>::default().validate().is_ok());
    }
}
