//! The sample of one log instant: what the closed loop feeds the flight's metrics and, when the
//! record keeps it, the [`FlightRecord`](crate::record::FlightRecord) — the true state, the
//! reference, the latest tick outputs, the plant's load and battery, and the true disturbances
//! `Δf = f_alloc − f_produced` (N) and `τ_dis = τ_produced − τ_alloc` (N m).

use nalgebra::Vector3;

use super::simulation::Simulation;
use crate::plant::{ROTORS, RigidBodyState};
use crate::record::metrics::MetricsSample;

impl Simulation {
    /// Takes the sample at `t`: into the metrics, and into the record if it is kept.
    pub(super) fn push_sample(&mut self, t: f64, truth: &RigidBodyState) {
        let (plant, trans, rot) = (&self.plant, &self.last.trans, &self.last.rot);
        let load = self.plant.load();
        let (bus_voltage, current) = (load.voltage, load.current);
        let a = |v: &Vector3<f64>| [v.x, v.y, v.z];
        let wrench = plant.wrench();
        let (f_alloc, tau_alloc, tau_cmd, tau_hat, sat) = match rot {
            Some(o) => (
                o.allocation.collective,
                o.allocation.torque,
                o.control.torque,
                o.control.disturbance,
                o.allocation.saturation.any(),
            ),
            None => (
                wrench.collective,
                wrench.torque,
                Vector3::zeros(),
                Vector3::zeros(),
                false,
            ),
        };
        let battery = plant.battery();
        let reference = &self.last.reference;
        let sample = MetricsSample {
            t,
            position: a(&truth.position),
            position_ref: a(&reference.position),
            lift_loss: f_alloc - wrench.collective,
            lift_loss_estimate: trans.map_or(0.0, |o| o.lift_loss),
            battery_voltage: bus_voltage,
            battery_current: current,
            soc: battery.soc(),
            battery_temperature: battery.temperature(),
        };
        self.metrics.push(&sample);
        let every = self.schedule.record_every;
        let kept = every != 0 && self.log_samples.is_multiple_of(every);
        self.log_samples += 1;
        if !kept {
            return;
        }
        let q = truth.attitude.quaternion();
        let (roll, pitch, yaw) = truth.attitude.euler_angles();
        let r = &mut self.record;
        r.t.push(t);
        r.position.push(sample.position);
        r.position_ref.push(sample.position_ref);
        r.velocity.push(a(&truth.velocity));
        r.velocity_ref.push(a(&reference.velocity));
        r.attitude.push([q.w, q.i, q.j, q.k]);
        r.euler.push([roll, pitch, yaw]);
        r.euler_ref
            .push(trans.map_or([0.0; 3], |o| a(&o.reference.euler)));
        r.body_rate.push(a(&truth.body_rate));
        r.thrust_command
            .push(trans.map_or(f_alloc, |o| o.terms.thrust));
        r.torque_command.push(a(&tau_cmd));
        r.throttle
            .push(rot.map_or([0.0; ROTORS], |o| o.allocation.commands.into()));
        r.rotor_speed.push(*plant.rotor_speeds());
        r.battery_voltage.push(sample.battery_voltage);
        r.battery_current.push(sample.battery_current);
        r.soc.push(sample.soc);
        r.battery_temperature.push(sample.battery_temperature);
        r.battery_ocv.push(battery.ocv() * battery.cells());
        r.lift_loss.push(sample.lift_loss);
        r.lift_loss_estimate.push(sample.lift_loss_estimate);
        r.force_estimate
            .push(trans.map_or([0.0; 3], |o| a(&o.terms.disturbance)));
        r.torque_disturbance.push(a(&(wrench.torque - tau_alloc)));
        r.torque_disturbance_estimate.push(a(&tau_hat));
        r.saturated.push(sat);
        // T̂_h = m̂ g / f_max with f_max = 8 T_max of the controller's rotor model (nominal mass
        // before the first translational tick)
        let f_max = self.ctrl.allocator().thrust_limits().1 * ROTORS as f64;
        let mass = trans.map_or(self.config.vehicle.mass, |o| o.effective_mass);
        r.hover_throttle
            .push(mass * self.config.vehicle.gravity / f_max);
        r.battery_scale
            .push(trans.and_then(|o| o.compensation).map_or(1.0, |c| c.scale));
    }
}
