//! Metrics accumulated while flying (`run.record = "metrics"`, `run.record_hz`) against the
//! metrics of the full record, bit for bit, and empty windows as NaN / null.

use vd_sim::record::metrics::{ErrorStats, FlightMetrics, TrackingMetrics};
use vd_sim::report::json_document;
use vd_sim::{ControllerKind, EndReason, Flight, RecordMode, SimConfig, simulate};

fn config(duration: f64) -> SimConfig {
    let mut c = SimConfig::paper();
    c.scenario.duration = duration;
    c.scenario.transient = 1.0;
    c
}

fn fly(c: &SimConfig, k: ControllerKind) -> Flight {
    simulate(c, k, Default::default()).unwrap()
}

fn stats_bits(s: &ErrorStats) -> [u64; 3] {
    [s.rmse.to_bits(), s.mae.to_bits(), s.max.to_bits()]
}

fn tracking_bits(m: &TrackingMetrics) -> Vec<u64> {
    let mut v = vec![m.from.to_bits(), m.to.to_bits(), m.samples as u64];
    for s in [&m.x, &m.y, &m.z, &m.norm, &m.lift_loss] {
        v.extend(stats_bits(s));
    }
    v
}

fn bits(m: &FlightMetrics) -> Vec<u64> {
    let b = &m.battery;
    let mut v = tracking_bits(&m.whole);
    v.extend(tracking_bits(&m.after_transient));
    v.extend([
        b.samples as u64,
        b.v_start.to_bits(),
        b.v_end.to_bits(),
        b.soc_end.to_bits(),
        b.temperature_end.to_bits(),
        b.mean_current.to_bits(),
    ]);
    v
}

/// An independent replay of the paper's definitions over the stored samples (plain loops, in
/// sample order): z RMSE / MAE / max after `from`, the mean current.
fn replay(f: &Flight, from: f64) -> (usize, f64, f64, f64, f64) {
    let r = &f.record;
    let (mut n, mut sq, mut abs, mut max) = (0usize, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..r.len() {
        if r.t[i] >= from && r.t[i] <= f.duration {
            let e = r.position_ref[i][2] - r.position[i][2];
            n += 1;
            sq += e * e;
            abs += e.abs();
            max = max.max(e.abs());
        }
    }
    let mut current = 0.0;
    for &c in &r.battery_current {
        current += c;
    }
    (
        n,
        (sq / n as f64).sqrt(),
        abs / n as f64,
        max,
        current / r.len() as f64,
    )
}

#[test]
fn metrics_while_flying_equal_the_full_records_bit_for_bit() {
    for k in [
        ControllerKind::Vdo,
        ControllerKind::Ndo,
        ControllerKind::Baseline,
    ] {
        let c = config(3.0);
        let full = fly(&c, k);
        assert_eq!(full.end_reason, EndReason::Completed);
        let of_record = FlightMetrics::of_record(&full.record, c.scenario.transient, full.duration);
        assert_eq!(bits(&full.metrics), bits(&of_record), "{k:?}");
        let (n, rmse, mae, max, mean_current) = replay(&full, c.scenario.transient);
        let a = full.metrics.after_transient;
        assert_eq!(a.samples, n);
        assert_eq!(a.z.rmse.to_bits(), rmse.to_bits());
        assert_eq!(a.z.mae.to_bits(), mae.to_bits());
        assert_eq!(a.z.max.to_bits(), max.to_bits());
        assert_eq!(
            full.metrics.battery.mean_current.to_bits(),
            mean_current.to_bits()
        );
        assert_eq!(full.metrics.whole.samples, full.record.len());
        assert_eq!(
            full.metrics.battery.v_end,
            *full.record.battery_voltage.last().unwrap()
        );

        let mut m = c.clone();
        m.run.record = RecordMode::Metrics;
        let only = fly(&m, k);
        assert!(only.record.is_empty());
        // no sample buffer was ever grown: memory independent of the flight's length
        assert_eq!(only.record.t.capacity(), 0);
        assert_eq!(only.record.position.capacity(), 0);
        assert_eq!(bits(&only.metrics), bits(&full.metrics), "{k:?}");
        assert_eq!(only.duration, full.duration);
        assert_eq!(only.end_reason, full.end_reason);
    }
}

#[test]
fn a_decimated_record_keeps_every_nth_sample_and_the_full_metrics() {
    let c = config(2.0);
    let full = fly(&c, ControllerKind::Vdo);
    let mut d = c.clone();
    d.run.record_hz = Some(10); // log_hz 100: every 10th sample
    let dec = fly(&d, ControllerKind::Vdo);
    let picked: Vec<f64> = full.record.t.iter().copied().step_by(10).collect();
    assert_eq!(dec.record.t, picked);
    let p: Vec<[f64; 3]> = full.record.position.iter().copied().step_by(10).collect();
    assert_eq!(dec.record.position, p);
    dec.record.check_lengths().unwrap();
    assert_eq!(bits(&dec.metrics), bits(&full.metrics));
}

#[test]
fn record_rate_is_validated() {
    let mut c = config(1.0);
    c.run.record_hz = Some(30); // not a divisor of log_hz = 100
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("run.record_hz"), "{e}");
    c.run.record_hz = Some(0);
    assert!(
        c.validate()
            .unwrap_err()
            .to_string()
            .contains("run.record_hz")
    );
    c.run.record_hz = Some(50);
    c.validate().unwrap();
    c.run.record = RecordMode::Metrics;
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("run.record_hz"), "{e}");
    // the TOML key round-trips
    let mut t = config(1.0);
    t.run.record = RecordMode::Metrics;
    let back = SimConfig::from_toml_str(&t.to_toml_string().unwrap()).unwrap();
    assert_eq!(back.run.record, RecordMode::Metrics);
    assert_eq!(back.run.record_hz, None);
}

#[test]
fn a_metrics_only_flight_cannot_be_logged() {
    let mut c = config(0.5);
    c.run.record = RecordMode::Metrics;
    let dir = std::env::temp_dir().join(format!("vd-metrics-log-{}", std::process::id()));
    let job = vd_sim::Job::new(c, ControllerKind::Vdo).with_log(dir.join("x.mcap"));
    let e = job.run(Default::default()).unwrap_err().to_string();
    assert!(e.contains("run.record"), "{e}");
    assert!(!dir.join("x.mcap").exists());
}

#[test]
fn empty_windows_are_nan_and_null_not_zero() {
    // ends before the transient: the after-transient window is empty
    let mut c = config(0.5);
    c.scenario.transient = 10.0;
    let f = fly(&c, ControllerKind::Vdo);
    let a = f.metrics_after_transient();
    assert_eq!(a.samples, 0);
    assert!(a.z.rmse.is_nan() && a.norm.mae.is_nan() && a.lift_loss.max.is_nan());
    assert!(f.metrics_whole().samples > 0);
    // interrupted before its first step: no sample at all, no battery figure either
    let cancel = std::sync::atomic::AtomicBool::new(true);
    let hooks = vd_sim::RunHooks {
        cancel: Some(&cancel),
        ..Default::default()
    };
    let g = simulate(&config(1.0), ControllerKind::Vdo, hooks).unwrap();
    assert_eq!(g.end_reason, EndReason::Interrupted);
    let doc: serde_json::Value =
        serde_json::from_str(&json_document(&[(f, None), (g.clone(), None)])).unwrap();
    let run = &doc["runs"][0];
    assert!(run["after_transient"]["rmse_m"]["z"].is_null(), "{run}");
    assert!(run["after_transient"]["lift_loss_error_n"]["rmse"].is_null());
    assert_eq!(run["after_transient"]["samples"], 0);
    assert!(run["rmse_m"]["z"].is_number());
    if g.record.is_empty() {
        let run = &doc["runs"][1];
        assert_eq!(run["samples"], 0);
        assert!(run["rmse_m"]["z"].is_null());
        for k in [
            "v_start",
            "v_end",
            "soc_end",
            "temperature_end",
            "mean_current",
        ] {
            assert!(
                run["battery"][k].is_null(),
                "battery.{k}: {}",
                run["battery"][k]
            );
        }
        assert_eq!(run["battery"]["samples"], 0);
    } else {
        panic!(
            "expected a flight without samples, got {} ({:?})",
            g.record.len(),
            g.end_reason
        );
    }
}
