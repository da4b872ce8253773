//! No tick allocates: a counting global allocator around the translational tick, the rotational
//! tick
//! and a plant step, after warm-up.
//!
//! The allocator counts per thread: only the allocations of the thread that runs the measured code
//! (the test's own). A global counter also saw the test harness's main thread, which may still be
//! allocating (the bookkeeping of the test it has just spawned) when a fast test starts measuring.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::Vector3;
use vd_benches::{flight_state, nudged, reference, warm_cascade};
use vd_sim::config::PlantConfig;
use vd_sim::plant::{Plant, RigidBodyInput};

struct Counting;

thread_local! {
    /// Allocations (and reallocations) made by this thread so far. Const-initialised and without a
    /// destructor, so the allocator can use it without allocating.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn note_allocation() {
    // `try_with`: a thread being torn down has no counter left, and is not measured
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_allocation();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_allocation();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations this thread makes while running `f`.
fn count<R>(f: impl FnOnce() -> R) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    std::hint::black_box(f());
    ALLOCATIONS.with(Cell::get) - before
}

// One test function for all of them (the setup is shared).
#[test]
fn ticks_and_plant_steps_do_not_allocate() {
    let mut c64 = warm_cascade::<f64>();
    let mut c32 = warm_cascade::<f32>();
    let (s64, s32) = (flight_state::<f64>(), flight_state::<f32>());
    let (r64, r32) = (reference::<f64>(1.0), reference::<f32>(1.0));
    let mut plant = Plant::new(&PlantConfig::default(), 1000.0, 1).unwrap();
    let u = plant.set_hover(Vector3::new(0.0, 0.0, -2.0)).unwrap();
    plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();

    let n = count(|| {
        for k in 0..1000 {
            // alternate two estimates: a bit-identical repeat would be rejected as frozen
            let (a64, a32) = (nudged(&s64, k % 2), nudged(&s32, k % 2));
            c64.translational_tick(&r64, &a64, 0.01).unwrap();
            c32.translational_tick(&r32, &a32, 0.01).unwrap();
        }
    });
    assert_eq!(n, 0, "translational tick allocated {n} times");
    let n = count(|| {
        for _ in 0..1000 {
            c64.rotational_tick(&s64.attitude, &s64.body_rate, 0.002)
                .unwrap();
            c32.rotational_tick(&s32.attitude, &s32.body_rate, 0.002)
                .unwrap();
        }
    });
    assert_eq!(n, 0, "rotational tick allocated {n} times");
    // error paths of the core do not allocate either
    let mut bad = s64;
    bad.velocity.x = f64::NAN;
    let n = count(|| c64.translational_tick(&r64, &bad, 0.01).is_err());
    assert_eq!(n, 0);
    let n = count(|| {
        for _ in 0..1000 {
            plant.step(&u, &RigidBodyInput::default(), 1e-3).unwrap();
        }
    });
    assert_eq!(n, 0, "plant step allocated {n} times");
}
