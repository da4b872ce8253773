//! The two ticks in a fixed-rate loop, as a flight stack calls them: 500 Hz rotational, 100 Hz
//! translational, here closing the loop on a tiny point-mass-plus-attitude model with a 10 % lift
//! loss so the VDO has something to find.
//!
//! `cargo run -p vd-core --example fixed_rate_loop`

use vd_core::nalgebra::{UnitQuaternion, Vector3};
use vd_core::{
    CascadeController, CascadeParams, ForceObserver, TrajectoryPoint, VdoVariant, VehicleState,
};

fn main() -> Result<(), vd_core::Error> {
    let params = CascadeParams::<f32> {
        force_observer: ForceObserver::vdo(VdoVariant::Corrected),
        ..Default::default()
    };
    let (m, g) = (params.vehicle.mass, params.vehicle.gravity);
    let inertia = params.vehicle.inertia;
    let mut ctrl = CascadeController::new(params)?;
    let reference = TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let mut state = VehicleState::at_rest(Vector3::new(0.0, 0.0, -1.0));
    let mut thrust = m * g;
    let dt = 0.002f32; // the rotational rate drives the loop
    for k in 0..5000 {
        if k % 5 == 0 {
            let out = ctrl.translational_tick(&reference, &state, 5.0 * dt)?;
            if k % 500 == 0 {
                println!(
                    "t = {:4.1} s  z = {:+.3} m  Δf̂ = {:.2} N  f = {:.2} N",
                    k as f32 * dt,
                    state.position.z,
                    out.lift_loss,
                    out.terms.thrust
                );
            }
        }
        let out = ctrl.rotational_tick(&state.attitude, &state.body_rate, dt)?;
        thrust = out.allocation.collective;
        let torque = out.allocation.torque;
        // toy plant: 10 % of the thrust is lost, explicit Euler
        let axis = state.attitude.transform_vector(&Vector3::z());
        let accel = -axis * (0.9 * thrust / m) + Vector3::new(0.0, 0.0, g);
        state.position += state.velocity * dt;
        state.velocity += accel * dt;
        let w = state.body_rate;
        let wdot = inertia.try_inverse().unwrap_or_default() * (torque - w.cross(&(inertia * w)));
        state.attitude *= UnitQuaternion::from_scaled_axis(w * dt);
        state.body_rate += wdot * dt;
    }
    println!(
        "final z = {:+.4} m (reference −2), last thrust {thrust:.2} N",
        state.position.z
    );
    Ok(())
}
