//! Issue 26 (reliability, round 3): one domain for the battery, configs that are refused before
//! flying or fly to an end reason, config messages that name what they found, and no crash
//! scored as perfect. Every test works in its own temporary directory.

use crate::common;

use common::{files_in, text, vd_sim_words};
use vd_sim::config::BatteryConfig;
use vd_sim::plant::battery::Battery;
use vd_sim::record::metrics::{MIN_WINDOW_SPAN, TrackingMetrics};
use vd_sim::{ControllerKind, EndReason, SimConfig, simulate};

// --- the battery: one domain for every entry point -----------------------------------------------

#[test]
fn battery_step_has_the_domain_of_discharge_and_an_error_changes_nothing() {
    let mut b = Battery::new(&BatteryConfig::default()).unwrap();
    // before: step(1e5, 0.01) returned −778 V
    let e = b.step(1e5, 0.01).unwrap_err().to_string();
    assert!(
        e.contains("`current` = 100000") && e.contains("10000 A"),
        "{e}"
    );
    assert_eq!(b.soc(), BatteryConfig::default().soc0);
    // before: five step(9999, 1.0) ended at SoC −3.26 and 11 612 °C
    let mut errors = 0;
    for _ in 0..5 {
        let (soc, temperature) = (b.soc(), b.temperature());
        match b.step(9999.0, 1.0) {
            Ok(()) => {}
            Err(e) => {
                errors += 1;
                let e = e.to_string();
                assert!(e.contains("`current` = 9999"), "{e}");
                assert!(
                    e.contains("state of charge") || e.contains("temperature"),
                    "{e}"
                );
                assert_eq!((b.soc(), b.temperature()), (soc, temperature));
            }
        }
        assert!((0.0..=1.0).contains(&b.soc()), "SoC {}", b.soc());
        assert!(b.temperature() <= 1000.0, "{} °C", b.temperature());
    }
    assert!(errors >= 4, "{errors}");
    // before: from SoC 0 a discharge step went below 0
    let mut empty = Battery::new(&BatteryConfig::default()).unwrap();
    empty.set_soc(0.0).unwrap();
    assert!(empty.step(1.0, 0.01).is_err());
    assert_eq!(empty.soc(), 0.0);
    empty.step(0.0, 0.01).unwrap(); // resting is in the domain
    // and a discharge that would overheat the pack stops there, with its reason
    let mut hot = Battery::new(&BatteryConfig {
        capacity_ah: 1e6,
        thermal_capacity: 0.5, // J/K: ~150 W of I²R heat warms it by ~300 K/s
        heat_transfer: 1e-3,
        ..BatteryConfig::default()
    })
    .unwrap();
    let d = hot.discharge(&[50.0; 50], 1.0).unwrap();
    assert_eq!(d.end.name(), "temperature-limit");
    assert!(d.samples.iter().all(|s| s.temperature <= 1000.0));
}

// --- no crash scored as perfect ------------------------------------------------------------------

#[test]
fn a_window_of_too_short_a_span_is_not_a_score() {
    let t: Vec<f64> = (0..11).map(|k| k as f64 * 0.01).collect();
    let p = vec![[0.0; 3]; 11];
    let r = vec![[0.0, 0.0, 0.5]; 11];
    let z = vec![0.0; 11];
    let one = TrackingMetrics::compute(&t[..1], &p[..1], &r[..1], &z[..1], &z[..1], 0.0, 1.0);
    assert_eq!(one.samples, 1);
    assert!(one.z.rmse.is_nan() && one.norm.mae.is_nan()); // before: 0.5, a score
    let short =
        TrackingMetrics::compute(&t[..10], &p[..10], &r[..10], &z[..10], &z[..10], 0.0, 1.0);
    assert_eq!(short.samples, 10);
    assert!(short.z.rmse.is_nan(), "span 0.09 s < {MIN_WINDOW_SPAN}");
    let enough = TrackingMetrics::compute(&t, &p, &r, &z, &z, 0.0, 1.0);
    assert_eq!(enough.samples, 11);
    assert!((enough.z.rmse - 0.5).abs() < 1e-15); // 0.1 s span: scored, e = 0.5 m everywhere
}

fn paper(duration: f64) -> SimConfig {
    let mut c = SimConfig::paper();
    c.scenario.duration = duration;
    c
}

#[test]
fn flights_that_end_at_their_first_samples_score_null() {
    let mut cut = paper(5.0);
    cut.scenario.settle_duration = 0.0;
    cut.battery.soc0 = 0.04;
    let mut abort = paper(5.0);
    abort.run.abort_distance = 1e-9;
    for (c, end) in [
        (&cut, EndReason::BatteryCutoff),
        (&abort, EndReason::Diverged),
    ] {
        for kind in [ControllerKind::Baseline, ControllerKind::Vdo] {
            let Ok(f) = simulate(c, kind, Default::default()) else {
                continue; // refused by validation: not a perfect score either
            };
            assert_eq!(f.end_reason, end);
            let w = f.metrics_whole(); // 0 or a few samples
            // before: rmse 0.0 with `samples: 1`
            assert!(w.norm.rmse.is_nan() && w.z.rmse.is_nan(), "{kind:?}: {w:?}");
        }
    }
}

#[test]
fn the_cli_table_shows_an_unscored_window_as_a_dash() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("abort.toml");
    std::fs::write(&cfg, "[run]\nabort_distance = 1e-9\n").unwrap();
    let out = vd_sim_words(
        "compare --config abort.toml --duration 1 --no-log --json",
        &[],
        dir.path(),
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for run in doc["runs"].as_array().unwrap() {
        assert_eq!(run["end_reason"], "diverged");
        // every window's 3-D RMSE is null, never a 0.0 "score"
        assert!(!run.to_string().contains("\"rmse_3d_m\":0.0"), "{run}");
    }
    let out = vd_sim_words(
        "compare --config abort.toml --duration 1 --no-log",
        &[],
        dir.path(),
    );
    let table = text(&out.stdout);
    assert!(!table.contains(" 0.0000 "), "{table}");
    assert!(table.contains('—'), "{table}");
}

// --- configs: refused before flying (exit 2, the key named) or flown to an end reason -------------

#[test]
fn record_metrics_with_logs_is_refused_before_the_out_dir_is_made() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.toml"), "[run]\nrecord = \"metrics\"\n").unwrap();
    let out = vd_sim_words(
        "compare --config m.toml --duration 0.2 --out-dir out",
        &[],
        dir.path(),
    );
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}"); // before: exit 1 after creating `out`
    assert!(
        err.contains("run.record") && err.lines().count() == 1,
        "{err}"
    );
    assert!(!dir.path().join("out").exists());
}

#[test]
fn a_log_path_that_cannot_be_written_is_refused_before_flying() {
    let dir = tempfile::tempdir().unwrap();
    let long = format!("{}.mcap", "n".repeat(240)); // legal, but `.<name>.<random>.partial` is not
    for (path, ok) in [("newdir/", false), (long.as_str(), true)] {
        let out = vd_sim_words(
            "run --controller vdo --duration 0.2 --mcap",
            &[path, "--json"],
            dir.path(),
        );
        let err = text(&out.stderr);
        if ok {
            assert_eq!(out.status.code(), Some(0), "{path}: {err}");
            assert!(dir.path().join(path).is_file());
        } else {
            // before: exit 1 after flying, the flight lost
            assert_eq!(out.status.code(), Some(2), "{path}: {err}");
            assert!(err.contains("mcap") && out.stdout.is_empty(), "{err}");
        }
    }
    assert_eq!(files_in(dir.path()), vec![long]);
}

// --- config messages -------------------------------------------------------------------------------

fn parse_err(doc: &str) -> String {
    SimConfig::from_toml_str(doc).unwrap_err().to_string()
}

#[test]
fn a_partial_px4_gains_table_takes_the_omitted_keys_from_the_preset() {
    // before: `missing field velocity_p`
    let c =
        SimConfig::from_toml_str("[controller.px4_gains]\nposition_p = [1.0, 1.0, 2.0]\n").unwrap();
    let px4 = SimConfig::paper().controller.px4_gains;
    assert_eq!(c.controller.px4_gains.position_p.z, 2.0);
    assert_eq!(c.controller.px4_gains.velocity_p, px4.velocity_p);
    assert_eq!(c.controller.px4_gains.time_scale, px4.time_scale);
}

#[test]
fn array_and_duplicate_key_errors_name_what_was_found() {
    // before: "invalid length 3" (the length expected), not the 4 values given
    let e = parse_err("[scenario]\nstep = [1.0, 0.0, 0.0, 9.0]\n");
    assert!(e.contains("scenario.step") && e.contains("found 4"), "{e}");
    let e = parse_err("[scenario]\nstep = [1.0]\n");
    assert!(
        e.contains("scenario.step") && e.contains("invalid length 1"),
        "{e}"
    );
    // before: no key and no line
    let e = parse_err("[scenario]\nduration = 1.0\nperiod = 2.0\nduration = 3.0\n");
    assert!(e.contains("duration") && e.contains("line 4"), "{e}");
}

#[test]
fn configs_that_validate_fly_to_an_end_reason_or_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("drag", "[rotors]\ndrag_coefficient = 5.0\n"),
        ("amplitude", "[scenario]\nvertical_amplitude = 1e300\n"),
        ("thrust", "[rotors]\nthrust_coefficient = 1e300\n"),
        ("capacity", "[battery]\ncapacity_ah = 5e-324\n"),
        ("period", "[scenario]\nperiod = 0.05\n"),
        (
            "min_force",
            "[controller.attitude_reference]\nmin_force = 1e300\n",
        ),
        (
            "inverted",
            "[controller.attitude_reference]\ninverted_margin = 1e300\n",
        ),
        (
            "yaw",
            "[controller.attitude_reference]\nyaw_margin = 1e300\n",
        ),
    ];
    for (name, doc) in cases {
        let file = format!("{name}.toml");
        std::fs::write(dir.path().join(&file), doc).unwrap();
        let out = vd_sim_words(
            "compare --config",
            &[&file, "--duration", "1", "--no-log", "--json"],
            dir.path(),
        );
        let err = text(&out.stderr);
        match out.status.code() {
            // refused: one line naming the key, nothing created
            Some(2) => {
                let key = doc.lines().nth(1).unwrap().split(' ').next().unwrap();
                assert!(
                    err.contains(key) && err.lines().count() == 1,
                    "{name}: {err}"
                );
                assert!(!dir.path().join(name).exists(), "{name}");
            }
            // flown: every controller to an end reason, with its metrics (before: exit 1,
            // `{"runs": []}`)
            Some(0) => {
                let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
                let runs = doc["runs"].as_array().unwrap();
                assert_eq!(runs.len(), 3, "{name}: {doc}");
                for run in runs {
                    assert!(
                        run["end_reason"].is_string() && run["after_transient"].is_object(),
                        "{run}"
                    );
                }
            }
            code => panic!("{name}: exit {code:?}: {err}"),
        }
    }
}
