//! Links vd-core into a `#![no_std]` staticlib and exports C entry points that run both ticks in
//! `f32`, so the whole controller is compiled and linked (not just type-checked) without `std`.
#![no_std]

use core::panic::PanicInfo;
use vd_core::nalgebra::{UnitQuaternion, Vector3};
use vd_core::{CascadeController, CascadeParams, TrajectoryPoint, VehicleState};

#[panic_handler]
fn panic(_info: &PanicInfo) -> ! {
    loop {}
}

/// Builds a default controller and runs one translational and one rotational tick; returns the
/// first ESC command, or a negative value on error. Exists only so the linker keeps the code.
#[unsafe(no_mangle)]
pub extern "C" fn vd_core_nostd_check(z: f32) -> f32 {
    let Ok(mut c) = CascadeController::<f32>::new(CascadeParams::default()) else {
        return -1.0;
    };
    let r = TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let s = VehicleState::at_rest(Vector3::new(0.0, 0.0, z));
    if c.translational_tick(&r, &s, 0.01).is_err() {
        return -2.0;
    }
    match c.rotational_tick(&UnitQuaternion::identity(), &Vector3::zeros(), 0.002) {
        Ok(out) => out.allocation.commands[0],
        Err(_) => -3.0,
    }
}
