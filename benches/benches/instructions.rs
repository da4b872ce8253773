//! Instruction counts (callgrind, via gungraun) of the control ticks in f32 and f64. Only the tick
//! is measured: the warmed-up controller, the state and the reference are built in `setup`.
//! Deterministic: `scripts/check_instructions.py` compares them with `benches/instructions.json`.
//!
//! `cargo bench -p vd-benches --bench instructions` (needs valgrind and gungraun-runner 0.20.0).

use std::hint::black_box;

use gungraun::{library_benchmark, library_benchmark_group, main};
use vd_benches::{flight_state, reference, warm_cascade};
use vd_core::{CascadeController, Real, TrajectoryPoint, VehicleState};

type Fixture<T> = Box<(CascadeController<T>, VehicleState<T>, TrajectoryPoint<T>)>;

fn fixture<T: Real>() -> Fixture<T> {
    Box::new((
        warm_cascade::<T>(),
        flight_state::<T>(),
        reference::<T>(1.0),
    ))
}

/// One translational tick on the fixture (inlined into each benchmark, so only the tick counts).
#[inline(always)]
fn translational<T: Real>(fx: &mut Fixture<T>, dt: T) {
    let (c, s, r) = &mut **fx;
    black_box(
        c.translational_tick(black_box(&*r), black_box(&*s), black_box(dt))
            .ok(),
    );
}

/// One rotational tick on the fixture (inlined into each benchmark, so only the tick counts).
#[inline(always)]
fn rotational<T: Real>(fx: &mut Fixture<T>, dt: T) {
    let (c, s, _) = &mut **fx;
    black_box(
        c.rotational_tick(
            black_box(&s.attitude),
            black_box(&s.body_rate),
            black_box(dt),
        )
        .ok(),
    );
}

#[library_benchmark]
#[bench::f64(setup = fixture::<f64>)]
fn translational_tick_f64(mut fx: Fixture<f64>) -> Fixture<f64> {
    translational(&mut fx, 0.01);
    fx
}

#[library_benchmark]
#[bench::f32(setup = fixture::<f32>)]
fn translational_tick_f32(mut fx: Fixture<f32>) -> Fixture<f32> {
    translational(&mut fx, 0.01);
    fx
}

#[library_benchmark]
#[bench::f64(setup = fixture::<f64>)]
fn rotational_tick_f64(mut fx: Fixture<f64>) -> Fixture<f64> {
    rotational(&mut fx, 0.002);
    fx
}

#[library_benchmark]
#[bench::f32(setup = fixture::<f32>)]
fn rotational_tick_f32(mut fx: Fixture<f32>) -> Fixture<f32> {
    rotational(&mut fx, 0.002);
    fx
}

library_benchmark_group!(
    name = ticks;
    benchmarks = translational_tick_f64, translational_tick_f32, rotational_tick_f64, rotational_tick_f32
);

main!(library_benchmark_groups = ticks);
