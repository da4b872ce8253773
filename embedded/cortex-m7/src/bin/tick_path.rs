//! Proof that no panic is reachable from the two ticks: this binary calls only
//! `CascadeController::<f32>::rotational_tick` and `translational_tick` (on inputs the optimiser
//! cannot see), and its panic handler calls a function that exists nowhere. If any panic path
//! survives optimisation in the tick code, the handler is kept and linking fails with an undefined
//! `vd_tick_path_can_panic`. Built (not run) by scripts/test.sh for thumbv7em-none-eabihf.
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]

#[cfg(target_os = "none")]
mod proof {
    use core::hint::black_box;
    use core::mem::MaybeUninit;

    use cortex_m_rt::entry;
    use vd_core::nalgebra::{UnitQuaternion, Vector3};
    use vd_core::{CascadeController, TrajectoryPoint, VehicleState};

    unsafe extern "C" {
        /// Deliberately undefined: referenced only by the panic handler.
        fn vd_tick_path_can_panic() -> !;
    }

    static mut CONTROLLER: MaybeUninit<CascadeController<f32>> = MaybeUninit::uninit();

    #[entry]
    fn main() -> ! {
        // The controller comes from outside the proof (a pointer the optimiser cannot see through,
        // as a flight stack hands it over after construction): only the ticks are linked in.
        let c: &mut CascadeController<f32> =
            unsafe { &mut *black_box(core::ptr::addr_of_mut!(CONTROLLER)).cast() };
        loop {
            let state: VehicleState<f32> = black_box(VehicleState::at_rest(Vector3::zeros()));
            let reference: TrajectoryPoint<f32> =
                black_box(TrajectoryPoint::hold(Vector3::zeros(), 0.0));
            let dt: f32 = black_box(0.01);
            let _ = black_box(c.translational_tick(&reference, &state, dt));
            let q: UnitQuaternion<f32> = black_box(UnitQuaternion::identity());
            let w: Vector3<f32> = black_box(Vector3::zeros());
            let _ = black_box(c.rotational_tick(&q, &w, black_box(0.002)));
        }
    }

    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        unsafe { vd_tick_path_can_panic() }
    }
}

#[cfg(not(target_os = "none"))]
fn main() {
    eprintln!("tick-path is a link-time proof for thumbv7em-none-eabihf");
    std::process::exit(2);
}
