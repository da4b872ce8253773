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

use nalgebra::{UnitQuaternion, Vector3};

use crate::allocation::{AllocationOutput, AllocationParams, Allocator};
use crate::attitude_reference::{AttitudeReference, AttitudeReferenceParams, attitude_reference};
use crate::check;
use crate::error::Result;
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
    /// Allocation and nominal propulsion model.
    pub allocation: AllocationParams<T>,
}

impl<T: Real> Default for CascadeParams<T> {
    fn default() -> Self {
        Self {
            vehicle: VehicleParams::default(),
            translational: TranslationalParams::default(),
            force_observer: ForceObserverKind::default(),
            vdo: VdoParams::default(),
            ndo: NdoParams::default(),
            attitude_reference: AttitudeReferenceParams::default(),
            rotational: RotationalParams::default(),
            torque_observer: TorqueObserverKind::default(),
            smo: SmoParams::default(),
            allocation: AllocationParams::default(),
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
        self.allocation.validate()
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

/// The set-point the translational tick hands to the rotational ticks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeSetpoint<T: Real> {
    /// Desired Euler angles `η_d` (rad).
    pub euler: Vector3<T>,
    /// Desired body rate `ω_d` (rad/s).
    pub body_rate: Vector3<T>,
    /// Collective thrust command `f` (N).
    pub thrust: T,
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
}

/// Everything one rotational tick computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationalTickOutput<T: Real> {
    /// `η`, `e_η`, `q_d`, `e_q`, `∫e_q`, `α_d`, `ω×Jω`, `τ̂_dis`, `τ_d`.
    pub control: RotationalOutput<T>,
    /// SMO terms, if the SMO runs.
    pub observer: Option<SmoOutput<T>>,
    /// Collective thrust requested from allocation (N).
    pub thrust_command: T,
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
        Ok(Self {
            force_observer,
            torque_observer,
            rotational: RotationalController::new(params.rotational, v.inertia)?,
            allocator: Allocator::new(params.allocation)?,
            setpoint: AttitudeSetpoint {
                euler: Vector3::zeros(),
                body_rate: Vector3::zeros(),
                thrust: v.weight(),
            },
            allocated_torque: Vector3::zeros(),
            allocated_thrust_sum: T::zero(),
            allocated_thrust_count: 0,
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
        check::time_step(dt)?;
        reference.validate()?;
        state.validate()?;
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
        let terms = translational_law(
            &self.params.translational,
            v.mass,
            v.gravity,
            &state.position,
            &state.velocity,
            reference,
            &axis,
            &disturbance,
        );
        let force_rate = reference.jerk * v.mass;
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
        self.setpoint = AttitudeSetpoint {
            euler: attitude.euler,
            body_rate: attitude.body_rate,
            thrust: terms.thrust,
        };
        self.allocated_thrust_sum = T::zero();
        self.allocated_thrust_count = 0;
        Ok(TranslationalTickOutput {
            terms,
            lift_loss,
            applied_thrust,
            force_rate,
            reference: attitude,
        })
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
        self.rotational_tick_at_voltage(attitude, body_rate, dt, None)
    }

    /// As [`CascadeController::rotational_tick`], optionally mapping rotor speeds to ESC commands at a
    /// measured bus voltage (V) instead of the calibration voltage `V_ref` (voltage feed-forward).
    pub fn rotational_tick_at_voltage(
        &mut self,
        attitude: &UnitQuaternion<T>,
        body_rate: &Vector3<T>,
        dt: T,
        bus_voltage: Option<T>,
    ) -> Result<RotationalTickOutput<T>> {
        check::time_step(dt)?;
        check::unit_quaternion("attitude", attitude)?;
        check::finite_vec("body_rate", body_rate)?;
        let (observer, smo_state) = match &self.torque_observer {
            Some(o) => {
                let (out, state) = o.evaluate(&SmoInput {
                    body_rate: *body_rate,
                    applied_torque: self.allocated_torque,
                    dt,
                })?;
                (Some(out), Some(state))
            }
            None => (None, None),
        };
        let disturbance = observer.map_or(Vector3::zeros(), |o| o.torque);
        let control = self.rotational.evaluate(&RotationalInput {
            attitude: *attitude,
            body_rate: *body_rate,
            euler_reference: self.setpoint.euler,
            rate_feed_forward: self.setpoint.body_rate,
            disturbance,
            dt,
        })?;
        let thrust_command = self.setpoint.thrust;
        let voltage = match bus_voltage {
            Some(v) => {
                check::positive("bus_voltage", v)?;
                v
            }
            None => self.params.allocation.reference_voltage,
        };
        // the torque is finite (checked by the rotational law) and the set-point came from a valid tick
        let allocation =
            self.allocator
                .allocate_unchecked(thrust_command, &control.torque, voltage);
        // commit
        if let (Some(o), Some(s)) = (&mut self.torque_observer, smo_state) {
            o.commit(s);
        }
        self.rotational.commit(&control);
        self.allocated_torque = allocation.torque;
        self.allocated_thrust_sum += allocation.collective;
        self.allocated_thrust_count = self.allocated_thrust_count.saturating_add(1);
        Ok(RotationalTickOutput {
            control,
            observer,
            thrust_command,
            allocation,
        })
    }
}
