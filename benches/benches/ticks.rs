//! Time per call of every control component (criterion).
//! `cargo bench -p vd-benches --bench ticks`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use vd_benches::{flight_state, nudged, observer_input, reference, warm_cascade};
use vd_core::{
    AllocationParams, Allocator, NdoParams, NonlinearDisturbanceObserver, SlidingModeObserver,
    SmoInput, SmoParams, VdoParams, VdoVariant, VehicleParams, VoltageDropObserver,
};

fn observers(c: &mut Criterion) {
    let v = VehicleParams::<f64>::default();
    let input = observer_input::<f64>();
    let mut vdo = VoltageDropObserver::new(
        VdoParams::default(),
        VdoVariant::Corrected,
        v.mass,
        v.gravity,
    )
    .unwrap();
    vdo.update(&input).unwrap();
    c.bench_function("vdo_update_f64", |b| {
        b.iter(|| vdo.update(black_box(&input)))
    });
    let mut ndo =
        NonlinearDisturbanceObserver::new(NdoParams::default(), v.mass, v.gravity).unwrap();
    ndo.update(&input).unwrap();
    c.bench_function("ndo_update_f64", |b| {
        b.iter(|| ndo.update(black_box(&input)))
    });
    let mut smo = SlidingModeObserver::new(SmoParams::default(), v.inertia).unwrap();
    let si = SmoInput {
        body_rate: Vector3::new(0.3, -0.2, 0.1),
        applied_torque: Vector3::new(0.01, 0.0, 0.0),
        dt: 0.002,
    };
    smo.update(&si).unwrap();
    c.bench_function("smo_update_f64", |b| b.iter(|| smo.update(black_box(&si))));
    let alloc = Allocator::new(AllocationParams::<f64>::default()).unwrap();
    c.bench_function("allocation_f64", |b| {
        b.iter(|| alloc.allocate(black_box(30.0), black_box(&Vector3::new(0.2, -0.1, 0.01))))
    });
}

fn ticks(c: &mut Criterion) {
    let mut c64 = warm_cascade::<f64>();
    let s = flight_state::<f64>();
    let r = reference::<f64>(1.0);
    // alternate two estimates: a bit-identical repeat would be rejected as frozen
    let states = [s, nudged(&s, 1)];
    let mut k = 0;
    c.bench_function("translational_tick_f64", |b| {
        b.iter(|| {
            k ^= 1;
            c64.translational_tick(black_box(&r), black_box(&states[k]), 0.01)
        })
    });
    c.bench_function("rotational_tick_f64", |b| {
        b.iter(|| c64.rotational_tick(black_box(&s.attitude), black_box(&s.body_rate), 0.002))
    });
    let mut c32 = warm_cascade::<f32>();
    let s = flight_state::<f32>();
    let r = reference::<f32>(1.0);
    // alternate two estimates: a bit-identical repeat would be rejected as frozen
    let states = [s, nudged(&s, 1)];
    let mut k = 0;
    c.bench_function("translational_tick_f32", |b| {
        b.iter(|| {
            k ^= 1;
            c32.translational_tick(black_box(&r), black_box(&states[k]), 0.01)
        })
    });
    c.bench_function("rotational_tick_f32", |b| {
        b.iter(|| c32.rotational_tick(black_box(&s.attitude), black_box(&s.body_rate), 0.002))
    });
}

criterion_group!(benches, observers, ticks);
criterion_main!(benches);
