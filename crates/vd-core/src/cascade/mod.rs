//! The cascade controller of the paper (Fig. 2): a translational tick (100 Hz) and a rotational
//! tick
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
//! * The force observer is fed the collective thrust actually allocated by the rotational ticks
//!   since
//!   the previous translational tick (their mean), so saturation is not mistaken for lift loss.
//! * The SMO is fed the torque actually allocated at the previous rotational tick.
//! * Until the first translational tick the rotational loop holds a level attitude, yaw 0, at hover
//!   thrust `m g`.
//! * A tick that returns an error changes nothing: the previous set-point stays in force, so a
//!   flight
//!   stack can keep flying on it while it handles the fault.
//! * A frozen estimator is caught: a translational tick whose state estimate is bit-identical to
//!   the
//!   previous accepted tick's is rejected with [`Error::StaleState`] once more than
//!   [`StaleStateParams::tolerated_repeats`] such repeats came in a row (default: the first
//!   repeat).
//!   A real vehicle's estimate changes in some bit over a 10 ms tick; a stuck one does not.

//!
//! # Layout
//! * `params` (private, re-exported): [`CascadeParams`] and the choice enums;
//! * `translational` (private): the translational tick, in named stages (applied thrust, force
//!   observer, battery compensation, hover-thrust estimate, law, attitude reference, commit);
//! * `rotational` (private): the rotational tick;
//! * `vertical` (private, re-exported): the vertical law ([`VerticalLaw`]: the paper's `z` row, or
//!   ArduCopter's position P → velocity P → acceleration PID, [`ArduCopterVertical`]).
//!
//! Every stateful component is an [`Estimator`](crate::Estimator): a tick evaluates them all, then
//! commits them all at once, so it is all or nothing.

mod params;
mod rotational;
mod translational;
mod vertical;

pub use params::{
    ArduCopterGains, CascadeParams, ForceObserver, LiftLossAxis, PositionCascadeGains,
    StaleStateParams, TorqueAuthority, TorqueAuthorityParams, TorqueObserver,
};
pub use vertical::{
    AccelPidParams, ArduCopterVertical, VerticalGains, VerticalInput, VerticalLaw, VerticalTerms,
    filter_alpha,
};

use nalgebra::Vector3;

use crate::allocation::{AllocationOutput, Allocator, ROTOR_COUNT};
use crate::attitude_reference::AttitudeReference;
use crate::compensation::{
    BatteryCompensator, CompensationTerms, EscVoltage, HoverThrust, HoverThrustEstimator,
    HoverThrustTerms, ThrottleHover, ThrottleHoverTerms, VoltageFeedForward,
};
use crate::error::{Error, Result};
use crate::input;
use crate::observer::{
    NonlinearDisturbanceObserver, SlidingModeObserver, SmoOutput, VoltageDropObserver,
};
use crate::rotational::{RotationalController, RotationalOutput};
use crate::scalar::{Real, lit};
use crate::translational::TranslationalTerms;
use crate::vehicle::VehicleState;

use translational::ForceEstimator;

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
    /// The battery compensation's scale of the normalised thrust and torque (1 without): PX4's
    /// `s`, ArduPilot's `1/lift_max`; applied through the stack's output map after allocation.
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
    /// ArduCopter hover-throttle learning terms, if configured.
    pub throttle_hover: Option<ThrottleHoverTerms<T>>,
    /// ArduCopter vertical-loop terms, with [`VerticalLaw::ArduCopterAccelPid`].
    pub vertical: Option<VerticalTerms<T>>,
    /// Mass used by the translational law (kg): `m`, or `T̂_h f_max / g` with the hover-thrust
    /// estimator or the learnt hover throttle.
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
    /// Collective thrust requested from allocation (N), bounded at `16 T_max`.
    pub thrust_command: T,
    /// The battery compensation's scale of the normalised thrust and torque (1 without), applied
    /// through its output map ([`BatteryCompensator::command`]) after allocation.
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
    force_observer: ForceEstimator<T>,
    torque_observer: Option<SlidingModeObserver<T>>,
    rotational: RotationalController<T>,
    allocator: Allocator<T>,
    setpoint: AttitudeSetpoint<T>,
    allocated_torque: Vector3<T>,
    allocated_thrust_sum: T,
    allocated_thrust_count: u32,
    position_integral: Vector3<T>,
    battery_compensation: Option<BatteryCompensator<T>>,
    hover_thrust: Option<HoverThrustEstimator<T>>,
    throttle_hover: Option<ThrottleHover<T>>,
    vertical: Option<ArduCopterVertical<T>>,
    /// Whether any rotational tick since the previous translational tick saturated the
    /// collective (ArduPilot's `limit.throttle_lower || limit.throttle_upper`).
    collective_limited: bool,
    voltage_feed_forward: Option<VoltageFeedForward<T>>,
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
            ForceObserver::None => ForceEstimator::None,
            ForceObserver::Ndo(p) => {
                ForceEstimator::Ndo(NonlinearDisturbanceObserver::new(p, v.mass, v.gravity)?)
            }
            ForceObserver::Vdo {
                params: p, variant, ..
            } => ForceEstimator::Vdo(VoltageDropObserver::new(p, variant, v.mass, v.gravity)?),
        };
        let torque_observer = match params.torque_observer {
            TorqueObserver::None => None,
            TorqueObserver::Smo(p) => Some(SlidingModeObserver::new(p, v.inertia)?),
        };
        let allocator = Allocator::new(params.allocation)?;
        let nominal_hover = v.weight() / collective_thrust_max(&allocator);
        let (hover_thrust, throttle_hover) = match params.hover_thrust {
            HoverThrust::Nominal => (None, None),
            HoverThrust::Estimator(p) => (
                Some(HoverThrustEstimator::new(p, nominal_hover, v.gravity)?),
                None,
            ),
            HoverThrust::ArduPilotLearning(p) => {
                (None, Some(ThrottleHover::new(p, nominal_hover)?))
            }
        };
        let vertical = match params.vertical {
            VerticalLaw::Paper => None,
            VerticalLaw::ArduCopterAccelPid(g) => Some(ArduCopterVertical::new(g)?),
        };
        let voltage_feed_forward = match params.esc_voltage {
            EscVoltage::Reference => None,
            EscVoltage::FeedForward(p) => Some(VoltageFeedForward::new(
                p,
                params.allocation.reference_voltage,
            )?),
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
            battery_compensation: BatteryCompensator::new(&params.battery_compensation)?,
            hover_thrust,
            throttle_hover,
            vertical,
            collective_limited: false,
            voltage_feed_forward,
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
}

/// The largest collective thrust `f_max = 8 T_max` of the nominal rotor model (N).
#[inline]
fn collective_thrust_max<T: Real>(allocator: &Allocator<T>) -> T {
    allocator.thrust_limits().1 * lit(ROTOR_COUNT as f64)
}

/// `true` if every component of the two (validated, finite) estimates has the same bit pattern.
#[inline(always)]
fn identical_states<T: Real>(a: &VehicleState<T>, b: &VehicleState<T>) -> bool {
    input::bit_identical(&a.position, &b.position)
        && input::bit_identical(&a.velocity, &b.velocity)
        && input::bit_identical(&a.attitude.as_ref().coords, &b.attitude.as_ref().coords)
        && input::bit_identical(&a.body_rate, &b.body_rate)
}

/// A missing auxiliary measurement.
#[inline]
fn required<U>(measurement: Option<U>, field: &'static str) -> Result<U> {
    measurement.ok_or(Error::MissingMeasurement { field })
}
