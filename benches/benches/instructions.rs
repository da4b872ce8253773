//! Instruction counts (callgrind, via gungraun) of the control ticks in f32 and f64: the paper's
//! VDO + SMO cascade (`*_tick_*`) and vdrone's recommended controller `vdrone`
//! (`recommended_*_tick_*`: VDO λ = 2 s⁻¹ + SMO + bus-voltage feed-forward + torque-authority
//! gain, with its measured bus voltage). Only the tick is measured: the warmed-up controller, the
//! state and the reference are built in `setup`.
//! Deterministic: `scripts/check_instructions.py` compares them with `benches/instructions.json`.
//!
//! `cargo bench -p vd-benches --bench instructions` (needs valgrind and gungraun-runner 0.20.0).

use std::hint::black_box;

use gungraun::{library_benchmark, library_benchmark_group, main};
use vd_benches::{bus_voltage, flight_state, reference, warm_cascade, warm_recommended};
use vd_core::{AuxiliaryMeasurements, CascadeController, Real, TrajectoryPoint, VehicleState};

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

/// The recommended controller, its state, reference and bus-voltage reading.
type RecommendedFixture<T> = Box<(
    CascadeController<T>,
    VehicleState<T>,
    TrajectoryPoint<T>,
    AuxiliaryMeasurements<T>,
)>;

fn recommended_fixture<T: Real + serde::de::DeserializeOwned>() -> RecommendedFixture<T> {
    Box::new((
        warm_recommended::<T>(),
        flight_state::<T>(),
        reference::<T>(1.0),
        bus_voltage::<T>(100),
    ))
}

/// One translational tick of the recommended controller, with its bus voltage.
#[inline(always)]
fn recommended_translational<T: Real>(fx: &mut RecommendedFixture<T>, dt: T) {
    let (c, s, r, aux) = &mut **fx;
    black_box(
        c.translational_tick_with(
            black_box(&*r),
            black_box(&*s),
            black_box(&*aux),
            black_box(dt),
        )
        .ok(),
    );
}

/// One rotational tick of the recommended controller, with its bus voltage.
#[inline(always)]
fn recommended_rotational<T: Real>(fx: &mut RecommendedFixture<T>, dt: T) {
    let (c, s, _, aux) = &mut **fx;
    black_box(
        c.rotational_tick_with(
            black_box(&s.attitude),
            black_box(&s.body_rate),
            black_box(&*aux),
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

#[library_benchmark]
#[bench::f64(setup = recommended_fixture::<f64>)]
fn recommended_translational_tick_f64(mut fx: RecommendedFixture<f64>) -> RecommendedFixture<f64> {
    recommended_translational(&mut fx, 0.01);
    fx
}

#[library_benchmark]
#[bench::f32(setup = recommended_fixture::<f32>)]
fn recommended_translational_tick_f32(mut fx: RecommendedFixture<f32>) -> RecommendedFixture<f32> {
    recommended_translational(&mut fx, 0.01);
    fx
}

#[library_benchmark]
#[bench::f64(setup = recommended_fixture::<f64>)]
fn recommended_rotational_tick_f64(mut fx: RecommendedFixture<f64>) -> RecommendedFixture<f64> {
    recommended_rotational(&mut fx, 0.002);
    fx
}

#[library_benchmark]
#[bench::f32(setup = recommended_fixture::<f32>)]
fn recommended_rotational_tick_f32(mut fx: RecommendedFixture<f32>) -> RecommendedFixture<f32> {
    recommended_rotational(&mut fx, 0.002);
    fx
}

library_benchmark_group!(
    name = ticks;
    benchmarks = translational_tick_f64, translational_tick_f32, rotational_tick_f64, rotational_tick_f32
);

library_benchmark_group!(
    name = recommended_ticks;
    benchmarks = recommended_translational_tick_f64, recommended_translational_tick_f32,
        recommended_rotational_tick_f64, recommended_rotational_tick_f32
);

main!(library_benchmark_groups = ticks, recommended_ticks);
