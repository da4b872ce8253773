//! Simulator throughput (criterion): one plant RK4 step, and a whole 300 s paper flight
//! (plant 1 kHz, controller 500/100 Hz, one thread; with the default on-reference start, so 30 s
//! of pre-flight and 300 s of flight are simulated), without a log, with the metrics-only record
//! of the sweeps, and with its MCAP log at
//! 100 Hz (written to a temporary directory, fsync included): CDR written while flying by a second
//! thread (`simulate_logged`, what the CLI and the wheel do), and CDR and JSON written after the
//! flight on the same thread (`write_flight`).
//! `cargo bench -p vd-benches --bench sim`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use vd_sim::config::PlantConfig;
use vd_sim::plant::{Plant, RigidBodyInput};
use vd_sim::{
    ControllerKind, LogEncoding, RecordMode, SimConfig, simulate, simulate_logged, write_flight,
};

fn plant_step(c: &mut Criterion) {
    let mut plant = Plant::new(&PlantConfig::default(), 1000.0, 1).unwrap();
    let u = plant.set_hover(Vector3::new(0.0, 0.0, -2.0)).unwrap();
    c.bench_function("plant_rk4_step", |b| {
        b.iter(|| plant.step(black_box(&u), &RigidBodyInput::default(), 1e-3))
    });
}

fn paper_flight(c: &mut Criterion) {
    let config = SimConfig::paper();
    let mut g = c.benchmark_group("paper_flight_300s");
    g.sample_size(10);
    g.bench_function("vdo_no_log", |b| {
        b.iter(|| simulate(black_box(&config), ControllerKind::Vdo, Default::default()))
    });
    // the metrics-only record of the sweeps (`run.record = "metrics"`: no sample is stored)
    let mut metrics_only = config.clone();
    metrics_only.run.record = RecordMode::Metrics;
    g.bench_function("vdo_metrics_only", |b| {
        b.iter(|| {
            simulate(
                black_box(&metrics_only),
                ControllerKind::Vdo,
                Default::default(),
            )
        })
    });
    let dir = tempfile::tempdir().expect("temporary directory");
    let live = dir.path().join("live.mcap");
    g.bench_function("vdo_mcap_100hz_cdr_while_flying", |b| {
        b.iter(|| {
            // logs never replace a file: remove the previous iteration's (an unlink, ~µs)
            let _ = std::fs::remove_file(&live);
            simulate_logged(
                black_box(&config),
                ControllerKind::Vdo,
                Default::default(),
                &live,
            )
            .expect("flight")
        })
    });
    for (name, encoding) in [("cdr", LogEncoding::Cdr), ("json", LogEncoding::Json)] {
        let mut config = config.clone();
        config.run.log_encoding = encoding;
        let path = dir.path().join(format!("{name}.mcap"));
        g.bench_function(format!("vdo_mcap_100hz_{name}_after"), |b| {
            b.iter(|| {
                let flight = simulate(black_box(&config), ControllerKind::Vdo, Default::default())
                    .expect("flight");
                let _ = std::fs::remove_file(&path);
                write_flight(&path, &flight).expect("log");
            })
        });
    }
    g.finish();
}

criterion_group!(benches, plant_step, paper_flight);
criterion_main!(benches);
