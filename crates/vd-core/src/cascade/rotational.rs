//! The rotational tick of the cascade: SMO, rotational law, allocation.

use nalgebra::{UnitQuaternion, Vector3};

use super::{AuxiliaryMeasurements, CascadeController, RotationalTickOutput, required};
use crate::allocation::ROTOR_COUNT;
use crate::compensation::BusVoltageInput;
use crate::error::{Error, Result};
use crate::estimator::Estimator;
use crate::input;
use crate::observer::SmoInput;
use crate::rotational::RotationalInput;
use crate::scalar::{Real, lit};

impl<T: Real> CascadeController<T> {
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

    /// As [`CascadeController::rotational_tick`], with the bus voltage the voltage feed-forward
    /// needs.
    pub fn rotational_tick_with(
        &mut self,
        attitude: &UnitQuaternion<T>,
        body_rate: &Vector3<T>,
        aux: &AuxiliaryMeasurements<T>,
        dt: T,
    ) -> Result<RotationalTickOutput<T>> {
        input::time_step(dt)?;
        input::unit_quaternion("attitude", attitude)?;
        input::finite_vecs("body_rate", [body_rate])?;
        let (esc_voltage, next_vff) = match &self.voltage_feed_forward {
            Some(f) => {
                let input = BusVoltageInput {
                    bus_voltage: required(aux.bus_voltage, "bus_voltage")?,
                    dt,
                };
                let (out, next) = f.evaluate(&input)?;
                // the ESC map divides by K_v V
                if !(T::one() / (self.params.allocation.speed_constant * out.voltage)).is_finite() {
                    return Err(Error::NonFinite {
                        field: "bus_voltage",
                    });
                }
                (out.voltage, Some(next))
            }
            None => (self.params.allocation.reference_voltage, None),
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
        let thrust_bound = self.allocator.thrust_limits().1 * lit(2.0 * ROTOR_COUNT as f64);
        let thrust = self.setpoint.thrust;
        let thrust_command = if thrust < thrust_bound {
            thrust
        } else {
            thrust_bound
        };
        // a non-finite torque of the law is the one check of the torque
        let torque_command = control.torque;
        input::finite_vecs("rotational.torque", [&torque_command])?;
        let nominal =
            self.allocator
                .allocate_unchecked(thrust_command, &torque_command, esc_voltage);
        // the flight stacks' battery compensation acts on the normalised per-rotor outputs
        // (PX4: the scale before the THR_MDL_FAC inverse; ArduPilot: 1/lift_max in, lift_max and
        // 1/v in the thrust curve), i.e. after the allocation of the unscaled wrench
        let allocation = match &self.battery_compensation {
            Some(c) => self
                .allocator
                .remap_commands(&nominal, esc_voltage, |u| c.command(u)),
            None => nominal,
        };
        // commit
        if let (Some(o), Some(s)) = (&mut self.torque_observer, smo_state) {
            o.commit(s);
        }
        if next_vff.is_some() {
            self.voltage_feed_forward = next_vff;
        }
        self.rotational.commit(&control);
        self.allocated_torque = allocation.torque;
        self.allocated_thrust_sum += allocation.collective;
        self.allocated_thrust_count = self.allocated_thrust_count.saturating_add(1);
        if self.vertical.is_some() {
            // ArduPilot's motor limit flags: the collective could not be met, or a rotor sits at
            // an end of its command range after the battery compensation
            let (lo, hi) = (
                self.params.allocation.command_min,
                self.params.allocation.command_max,
            );
            self.collective_limited |= allocation.saturation.collective
                || allocation.commands.iter().any(|&u| u <= lo || u >= hi);
        }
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
