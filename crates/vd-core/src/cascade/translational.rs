//! The translational tick of the cascade, in named stages.
//!
//! Every stage reads the controller and returns what it computed together with the state it would
//! leave; only [`CascadeController::commit_translational`] writes, once every stage succeeded.

use nalgebra::Vector3;

use super::vertical::{ArduCopterVertical, VerticalInput, VerticalTerms};
use super::{
    AttitudeSetpoint, AuxiliaryMeasurements, CascadeController, ForceObserver, LiftLossAxis,
    TranslationalTickOutput, collective_thrust_max, identical_states, required,
};
use crate::attitude_reference::{AttitudeReference, attitude_reference};
use crate::compensation::{
    BatteryCompensator, CompensationTerms, HoverThrustEstimator, HoverThrustInput,
    HoverThrustTerms, PowerInput, ThrottleHover, ThrottleHoverInput, ThrottleHoverTerms,
};
use crate::error::{Error, Result};
use crate::estimator::Estimator;
use crate::input;
use crate::observer::{
    ForceObserverInput, NdoState, NonlinearDisturbanceObserver, VdoState, VoltageDropObserver,
};
use crate::scalar::{Real, lit};
use crate::translational::{TranslationalTerms, translational_law};
use crate::vehicle::{TrajectoryPoint, VehicleState};

/// The running force observer of the cascade ([`ForceObserver`](super::ForceObserver) built),
/// with its whole state.
///
/// Its [`Estimator::State`] is the next observer itself, so a commit cannot pair the state of one
/// observer with another (the commit is total).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum ForceEstimator<T: Real> {
    /// None: `ΔF̂ = 0`.
    None,
    /// The NDO.
    Ndo(NonlinearDisturbanceObserver<T>),
    /// The VDO (corrected or paper-literal).
    Vdo(VoltageDropObserver<T>),
}

/// What the force observer found at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ForceEstimate<T: Real> {
    /// `ΔF̂` (N, earth frame).
    pub(super) disturbance: Vector3<T>,
    /// Its component along the current thrust axis (N): `Δf̂` (VDO), `Θᵀ ΔF̂` (NDO), 0 (none).
    pub(super) lift_loss: T,
}

/// Evaluates `observer`, returning the output and the observer with the state committed.
#[inline(always)]
fn advanced<E: Estimator + Copy>(observer: &E, input: &E::Input) -> Result<(E::Output, E)> {
    let (output, state) = observer.evaluate(input)?;
    let mut next = *observer;
    next.commit(state);
    Ok((output, next))
}

/// The state one force-observer evaluation would leave: the observer's own state only, so that
/// the cascade's tick neither copies the observer (its parameters included) into a next observer
/// nor back at the commit. Paired with the observer it came from by
/// [`ForceEstimator::commit_step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum ForceStep<T: Real> {
    /// No observer: nothing to commit.
    None,
    /// The NDO's next state.
    Ndo(NdoState<T>),
    /// The VDO's next state.
    Vdo(VdoState<T>),
}

impl<T: Real> ForceEstimator<T> {
    /// [`Estimator::evaluate`] for the cascade, which has validated `dt`, the velocity, the
    /// attitude and the body rate of `input` before its stages (the same checks as
    /// [`ForceObserverInput::validate`]): only the applied thrust is checked here, where the
    /// observer's own validation would check it, so the errors, and the output, are the same.
    /// Returns the next state of the observer, not the next observer.
    #[inline(always)]
    fn evaluate_validated(
        &self,
        input: &ForceObserverInput<T>,
    ) -> Result<(ForceEstimate<T>, ForceStep<T>)> {
        Ok(match self {
            Self::None => (
                ForceEstimate {
                    disturbance: Vector3::zeros(),
                    lift_loss: T::zero(),
                },
                ForceStep::None,
            ),
            Self::Ndo(o) => {
                input::finite("applied_thrust", input.applied_thrust)?;
                let (out, state) = o.evaluate_validated(input)?;
                let estimate = ForceEstimate {
                    disturbance: out.force,
                    lift_loss: out.lift_loss,
                };
                (estimate, ForceStep::Ndo(state))
            }
            Self::Vdo(o) => {
                input::finite("applied_thrust", input.applied_thrust)?;
                let (out, state) = o.evaluate_validated(input)?;
                let estimate = ForceEstimate {
                    disturbance: out.force,
                    lift_loss: out.lift_loss,
                };
                (estimate, ForceStep::Vdo(state))
            }
        })
    }

    /// Commits a step returned by [`ForceEstimator::evaluate_validated`] of this observer (the
    /// same as committing the next observer [`Estimator::evaluate`] returns). A step of another
    /// kind of observer cannot come from this one; it would be ignored.
    #[inline(always)]
    fn commit_step(&mut self, step: ForceStep<T>) {
        match (self, step) {
            (Self::Ndo(o), ForceStep::Ndo(s)) => o.commit(s),
            (Self::Vdo(o), ForceStep::Vdo(s)) => o.commit(s),
            _ => {}
        }
    }
}

impl<T: Real> Estimator for ForceEstimator<T> {
    type Input = ForceObserverInput<T>;
    type Output = ForceEstimate<T>;
    type State = Self;

    #[inline]
    fn evaluate(&self, input: &ForceObserverInput<T>) -> Result<(ForceEstimate<T>, Self)> {
        Ok(match self {
            Self::None => (
                ForceEstimate {
                    disturbance: Vector3::zeros(),
                    lift_loss: T::zero(),
                },
                Self::None,
            ),
            Self::Ndo(o) => {
                let (out, next) = advanced(o, input)?;
                let estimate = ForceEstimate {
                    disturbance: out.force,
                    lift_loss: out.lift_loss,
                };
                (estimate, Self::Ndo(next))
            }
            Self::Vdo(o) => {
                let (out, next) = advanced(o, input)?;
                let estimate = ForceEstimate {
                    disturbance: out.force,
                    lift_loss: out.lift_loss,
                };
                (estimate, Self::Vdo(next))
            }
        })
    }

    #[inline]
    fn commit(&mut self, state: Self) {
        *self = state;
    }
}

/// Everything a successful translational tick leaves behind, applied at once.
///
/// The optional stages' next states are borrowed from the stages' results, so that only a
/// configured one is copied (into the controller).
struct TranslationalCommit<'a, T: Real> {
    force_observer: ForceStep<T>,
    battery_compensation: Option<&'a BatteryCompensator<T>>,
    hover_thrust: Option<&'a HoverThrustEstimator<T>>,
    throttle_hover: Option<&'a ThrottleHover<T>>,
    vertical: Option<&'a ArduCopterVertical<T>>,
    position_integral: Vector3<T>,
    vertical_thrust_setpoint: T,
    state: VehicleState<T>,
    state_repeats: u32,
    setpoint: AttitudeSetpoint<T>,
}

impl<T: Real> CascadeController<T> {
    /// Translational tick (100 Hz in the paper): observer update, translational law, attitude
    /// reference.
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
        let state_repeats = self.check_inputs(reference, state, dt)?;
        let applied_thrust = self.applied_thrust();
        let (force, force_observer) = self.force_observer_stage(state, applied_thrust, dt)?;
        // each optional stage is tested here, so that an unconfigured one (all of them on the
        // paper's path) is neither called nor moves its result
        let battery = match &self.battery_compensation {
            Some(c) => Some(self.battery_compensation_stage(c, aux, dt)?),
            None => None,
        };
        let hover = match &self.hover_thrust {
            Some(h) => Some(self.hover_thrust_stage(h, state, aux, dt)?),
            None => None,
        };
        let learnt = match &self.throttle_hover {
            Some(h) => Some(self.throttle_hover_stage(h, reference, state, dt)?),
            None => None,
        };
        let hover_estimate = hover
            .as_ref()
            .map(|(terms, _)| terms.estimate)
            .or(learnt.as_ref().map(|(terms, _)| terms.estimate));
        let effective_mass = self.effective_mass(hover_estimate);
        let compensation = battery.map(|(terms, _)| terms);
        let position_integral = self.params.translational.integrate(
            &self.position_integral,
            &(reference.position - state.position),
            dt,
        );
        let mut terms =
            self.law_stage(reference, state, &force, effective_mass, &position_integral)?;
        let vertical = match &self.vertical {
            Some(v) => Some(self.vertical_stage(v, reference, state, aux, hover_estimate, dt)?),
            None => None,
        };
        if let Some((v, _)) = &vertical {
            self.arducopter_terms(&mut terms, v, effective_mass);
        }
        let (force_rate, attitude) =
            self.attitude_stage(reference, &terms, effective_mass, vertical.is_some())?;
        let vertical_thrust_setpoint = match &vertical {
            // the vertical component of the collective the stack asks for
            Some(_) => terms.thrust * crate::frames::thrust_axis(&state.attitude).z,
            None => -terms.force.z,
        };
        let authority_gain = self.params.torque_authority.gain(
            applied_thrust,
            force.lift_loss,
            effective_mass / self.params.vehicle.mass,
        );
        self.commit_translational(TranslationalCommit {
            force_observer,
            battery_compensation: battery.as_ref().map(|(_, next)| next),
            hover_thrust: hover.as_ref().map(|(_, next)| next),
            throttle_hover: learnt.as_ref().map(|(_, next)| next),
            vertical: vertical.as_ref().map(|(_, next)| next),
            position_integral,
            vertical_thrust_setpoint,
            state: *state,
            state_repeats,
            setpoint: AttitudeSetpoint {
                euler: attitude.euler,
                body_rate: attitude.body_rate,
                thrust: terms.thrust,
                scale: compensation.map_or(T::one(), |c| c.scale),
                authority_gain,
            },
        });
        Ok(TranslationalTickOutput {
            terms,
            lift_loss: force.lift_loss,
            applied_thrust,
            force_rate,
            reference: attitude,
            position_integral,
            compensation,
            hover_thrust: hover.map(|(terms, _)| terms),
            throttle_hover: learnt.map(|(terms, _)| terms),
            vertical: vertical.map(|(terms, _)| terms),
            effective_mass,
            authority_gain,
        })
    }

    /// Stage 0, inputs: the time step, the reference and the state estimate are valid and the
    /// estimate is not frozen; returns the repeat count the estimate would leave.
    #[inline]
    fn check_inputs(
        &self,
        reference: &TrajectoryPoint<T>,
        state: &VehicleState<T>,
        dt: T,
    ) -> Result<u32> {
        input::time_step(dt)?;
        reference.validate()?;
        state.validate()?;
        self.stale_check(state)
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

    /// Stage 1, applied thrust: the mean collective thrust allocated by the rotational ticks since
    /// the previous translational tick (N), or the set-point before the first rotational tick.
    #[inline]
    fn applied_thrust(&self) -> T {
        if self.allocated_thrust_count > 0 {
            self.allocated_thrust_sum / lit::<T>(f64::from(self.allocated_thrust_count))
        } else {
            self.setpoint.thrust
        }
    }

    /// Stage 2, force observer: `ΔF̂` and the observer it would leave. The state estimate and
    /// `dt` were validated by stage 0, so the observer checks only the applied thrust.
    #[inline]
    fn force_observer_stage(
        &self,
        state: &VehicleState<T>,
        applied_thrust: T,
        dt: T,
    ) -> Result<(ForceEstimate<T>, ForceStep<T>)> {
        self.force_observer.evaluate_validated(&ForceObserverInput {
            velocity: state.velocity,
            attitude: state.attitude,
            body_rate: state.body_rate,
            applied_thrust,
            dt,
        })
    }

    /// Stage 3, battery compensation `c` (needs bus voltage and current): its terms and the
    /// compensator it would leave.
    #[inline]
    fn battery_compensation_stage(
        &self,
        c: &BatteryCompensator<T>,
        aux: &AuxiliaryMeasurements<T>,
        dt: T,
    ) -> Result<(CompensationTerms<T>, BatteryCompensator<T>)> {
        let input = PowerInput {
            bus_voltage: required(aux.bus_voltage, "bus_voltage")?,
            current: required(aux.current, "current")?,
            dt,
        };
        c.evaluate(&input)
    }

    /// Stage 4, hover-thrust estimate of `h` (needs the acceleration): its terms and the
    /// estimator it would leave.
    #[inline]
    fn hover_thrust_stage(
        &self,
        h: &HoverThrustEstimator<T>,
        state: &VehicleState<T>,
        aux: &AuxiliaryMeasurements<T>,
        dt: T,
    ) -> Result<(HoverThrustTerms<T>, HoverThrustEstimator<T>)> {
        let a = required(aux.acceleration, "acceleration")?;
        input::finite_vec("acceleration", &a)?;
        let thrust_max = collective_thrust_max(&self.allocator);
        // PX4 fuses the vertical component of its (unscaled) thrust set-point; the allocated
        // magnitude would overstate the lift by 1/cos(tilt) on a circle
        h.evaluate(&HoverThrustInput {
            thrust: self.vertical_thrust_setpoint / thrust_max,
            up_acceleration: -a.z,
            horizontal_speed: state.velocity.xy().norm(),
            vertical_speed: state.velocity.z,
            dt,
        })
    }

    /// Stage 4b, ArduCopter's hover-throttle learning (`Copter::update_throttle_hover`): fed the
    /// collective the rotational ticks flew since the previous tick (`get_throttle()`, before the
    /// lift compensation), the measured climb rate, roll and pitch, and the reference's climb
    /// rate; its terms and the learner `h` would leave.
    #[inline]
    fn throttle_hover_stage(
        &self,
        h: &ThrottleHover<T>,
        reference: &TrajectoryPoint<T>,
        state: &VehicleState<T>,
        dt: T,
    ) -> Result<(ThrottleHoverTerms<T>, ThrottleHover<T>)> {
        let euler = crate::frames::euler_from_quaternion(&state.attitude);
        h.evaluate(&ThrottleHoverInput {
            throttle: self.setpoint.thrust / collective_thrust_max(&self.allocator),
            climb_rate: state.velocity.z,
            desired_climb_rate: reference.velocity.z,
            roll: euler.x,
            pitch: euler.y,
            dt,
        })
    }

    /// The mass the law uses (kg): `m`, or `m̂ = T̂_h f_max / g` with a hover-thrust estimate
    /// (normalised, PX4's `T̂_h` or ArduCopter's learnt `MOT_THST_HOVER`).
    #[inline]
    fn effective_mass(&self, hover: Option<T>) -> T {
        let v = &self.params.vehicle;
        hover.map_or(v.mass, |h| {
            h * collective_thrust_max(&self.allocator) / v.gravity
        })
    }

    /// Stage 5b, ArduCopter's vertical loop `v` (needs the acceleration): its terms and the loop
    /// it would leave, with [`VerticalLaw::ArduCopterAccelPid`](super::VerticalLaw). The hover
    /// throttle is the learnt (or estimated) one, else the nominal `m g / f_max`.
    #[inline]
    fn vertical_stage(
        &self,
        v: &ArduCopterVertical<T>,
        reference: &TrajectoryPoint<T>,
        state: &VehicleState<T>,
        aux: &AuxiliaryMeasurements<T>,
        hover: Option<T>,
        dt: T,
    ) -> Result<(VerticalTerms<T>, ArduCopterVertical<T>)> {
        let a = required(aux.acceleration, "acceleration")?;
        input::finite_vec("acceleration", &a)?;
        let f_max = collective_thrust_max(&self.allocator);
        let throttle_hover = hover.unwrap_or(self.params.vehicle.weight() / f_max);
        // NED → up
        v.evaluate(&VerticalInput {
            position_error: state.position.z - reference.position.z,
            desired_velocity: -reference.velocity.z,
            velocity: -state.velocity.z,
            desired_acceleration: -reference.acceleration.z,
            measured_acceleration: -a.z,
            throttle_hover,
            cos_tilt: crate::frames::thrust_axis(&state.attitude).z,
            limited: self.collective_limited,
            dt,
        })
    }

    /// The law's terms with ArduCopter's vertical loop: `f = f_max · throttle`, the attitude from
    /// the horizontal acceleration against gravity alone, `F = (F_x, F_y, −m̂ g)`
    /// (`accel_to_lean_angles`), `a_d,z = −a_t − g`; in place, so that the paper's path keeps its
    /// terms where the law left them.
    #[inline]
    fn arducopter_terms(
        &self,
        t: &mut TranslationalTerms<T>,
        vertical: &VerticalTerms<T>,
        effective_mass: T,
    ) {
        let g = self.params.vehicle.gravity;
        t.force.z = -effective_mass * g;
        t.acceleration.z = -vertical.acceleration_target - g;
        t.integral_acceleration.z = T::zero();
        t.thrust = vertical.throttle * collective_thrust_max(&self.allocator);
    }

    /// Stage 5, the translational law: `F_d` and `f` from the errors, the feed-forward and `ΔF̂`
    /// (with [`LiftLossAxis::Desired`], the VDO's `Δf̂` along the thrust axis being asked for).
    #[inline]
    fn law_stage(
        &self,
        reference: &TrajectoryPoint<T>,
        state: &VehicleState<T>,
        force: &ForceEstimate<T>,
        effective_mass: T,
        position_integral: &Vector3<T>,
    ) -> Result<TranslationalTerms<T>> {
        let axis = crate::frames::thrust_axis(&state.attitude);
        let law = |disturbance: &Vector3<T>| {
            translational_law(
                &self.params.translational,
                effective_mass,
                self.params.vehicle.gravity,
                &state.position,
                &state.velocity,
                reference,
                &axis,
                disturbance,
                position_integral,
            )
        };
        let along_desired = matches!(
            self.params.force_observer,
            ForceObserver::Vdo {
                lift_loss_axis: LiftLossAxis::Desired,
                ..
            }
        );
        let terms = if along_desired {
            // compensate Δf̂ along the thrust axis being asked for, Θ_d = −m a_d/‖m a_d‖
            let uncompensated = law(&Vector3::zeros());
            let norm = uncompensated.force.norm();
            if norm > self.params.attitude_reference.min_force {
                law(&(uncompensated.force * (-force.lift_loss / norm)))
            } else {
                law(&force.disturbance)
            }
        } else {
            law(&force.disturbance)
        };
        // a finite but huge F_d can overflow the projection on the thrust axis
        input::finite("translational.thrust", terms.thrust)?;
        Ok(terms)
    }

    /// Stage 6, attitude reference: the force rate `Ḟ_d = m p⃛_d` (N/s; without its vertical
    /// component under ArduCopter's vertical law, whose `F_z = −m̂ g` is constant) and the Hopf
    /// reference `q_d`, `η_d`, `ω_d` of `F_d`. Always inlined, so that its result is not copied
    /// out of a return slot.
    #[inline(always)]
    fn attitude_stage(
        &self,
        reference: &TrajectoryPoint<T>,
        terms: &TranslationalTerms<T>,
        effective_mass: T,
        arducopter: bool,
    ) -> Result<(Vector3<T>, AttitudeReference<T>)> {
        let mut force_rate = reference.jerk * effective_mass;
        if arducopter {
            force_rate.z = T::zero();
        }
        let attitude = attitude_reference(
            &self.params.attitude_reference,
            &terms.force,
            &force_rate,
            reference.yaw,
            reference.yaw_rate,
        )?;
        Ok((force_rate, attitude))
    }

    /// Stage 7, commit: every state the stages computed, at once (cannot fail).
    ///
    /// An optional stage returns a next state exactly when its component is configured, so a
    /// `None` leaves a `None`: only a `Some` is written (the paper's path copies none of them).
    #[inline]
    fn commit_translational(&mut self, next: TranslationalCommit<'_, T>) {
        self.force_observer.commit_step(next.force_observer);
        if let Some(c) = next.battery_compensation {
            self.battery_compensation = Some(*c);
        }
        if let Some(h) = next.hover_thrust {
            self.hover_thrust = Some(*h);
        }
        if let Some(h) = next.throttle_hover {
            self.throttle_hover = Some(*h);
        }
        if let Some(v) = next.vertical {
            self.vertical = Some(*v);
        }
        self.collective_limited = false;
        self.position_integral = next.position_integral;
        self.vertical_thrust_setpoint = next.vertical_thrust_setpoint;
        self.last_state = Some(next.state);
        self.state_repeats = next.state_repeats;
        self.setpoint = next.setpoint;
        self.allocated_thrust_sum = T::zero();
        self.allocated_thrust_count = 0;
    }
}

#[cfg(test)]
mod tests;
