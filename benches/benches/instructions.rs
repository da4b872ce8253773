//! Instruction counts (callgrind, via gungraun) of the control ticks in f32 and f64.
//! Deterministic: `scripts/check_instructions.py` compares them with `benches/instructions.json`.
//!
//! `cargo bench -p vd-benches --bench instructions` (needs valgrind and gungraun-runner 0.20.0).

use std::hint::black_box;

use gungraun::{library_benchmark, library_benchmark_group, main};
use vd_benches::{flight_state, reference, warm_cascade};
use vd_core::CascadeController;

#[library_benchmark]
#[bench::f64(setup = warm_cascade::<f64>)]
fn translational_tick_f64(mut c: CascadeController<f64>) -> CascadeController<f64> {
    let s = flight_state::<f64>();
    let r = reference::<f64>(1.0);
    black_box(
        c.translational_tick(black_box(&r), black_box(&s), 0.01)
            .ok(),
    );
    c
}

#[library_benchmark]
#[bench::f32(setup = warm_cascade::<f32>)]
fn translational_tick_f32(mut c: CascadeController<f32>) -> CascadeController<f32> {
    let s = flight_state::<f32>();
    let r = reference::<f32>(1.0);
    black_box(
        c.translational_tick(black_box(&r), black_box(&s), 0.01)
            .ok(),
    );
    c
}

#[library_benchmark]
#[bench::f64(setup = warm_cascade::<f64>)]
fn rotational_tick_f64(mut c: CascadeController<f64>) -> CascadeController<f64> {
    let s = flight_state::<f64>();
    black_box(
        c.rotational_tick(black_box(&s.attitude), black_box(&s.body_rate), 0.002)
            .ok(),
    );
    c
}

#[library_benchmark]
#[bench::f32(setup = warm_cascade::<f32>)]
fn rotational_tick_f32(mut c: CascadeController<f32>) -> CascadeController<f32> {
    let s = flight_state::<f32>();
    black_box(
        c.rotational_tick(black_box(&s.attitude), black_box(&s.body_rate), 0.002)
            .ok(),
    );
    c
}

library_benchmark_group!(
    name = ticks;
    benchmarks = translational_tick_f64, translational_tick_f32, rotational_tick_f64, rotational_tick_f32
);

main!(library_benchmark_groups = ticks);
