//! The `vd-sim` binary: presets, JSON output, logs, error handling, interruption.

use crate::common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{files_in, text, vd_sim};
use vd_sim::mcap_log::read_flight;
use vd_sim::{EndReason, SimConfig};

#[test]
fn preset_paper_parses_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = vd_sim(&["preset", "paper"], dir.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let config = SimConfig::from_toml_str(&text(&out.stdout)).unwrap();
    assert_eq!(config, SimConfig::paper());
    // the default preset is `paper`
    assert_eq!(vd_sim(&["preset"], dir.path()).stdout, out.stdout);
}

#[test]
fn compare_json_document() {
    let dir = tempfile::tempdir().unwrap();
    let out = vd_sim(
        &["compare", "--json", "--duration", "3", "--no-log"],
        dir.path(),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("only JSON on stdout");
    let runs = doc["runs"].as_array().unwrap();
    let names: Vec<&str> = runs
        .iter()
        .map(|r| r["controller"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["baseline", "ndo", "vdo"]);
    for r in runs {
        assert_eq!(r["duration_s"].as_f64().unwrap(), 3.0);
        assert_eq!(r["end_reason"], "completed");
        for k in ["rmse_m", "mae_m"] {
            for a in ["x", "y", "z"] {
                let v = r[k][a].as_f64().unwrap();
                assert!(v.is_finite() && v >= 0.0, "{k}.{a}");
            }
        }
        for k in ["v_start", "v_end", "soc_end"] {
            assert!(r["battery"][k].as_f64().unwrap() > 0.0, "battery.{k}");
        }
        assert!(r["mcap"].is_null());
        // 3 s < scenario.transient = 10 s: an empty window is null, not a perfect 0
        assert!(r["after_transient"]["rmse_m"]["z"].is_null());
        assert_eq!(r["after_transient"]["samples"], 0);
    }
    assert!(files_in(dir.path()).is_empty(), "--no-log wrote files");
}

#[test]
fn compare_writes_one_log_per_controller() {
    let dir = tempfile::tempdir().unwrap();
    let out = vd_sim(
        &[
            "compare",
            "--duration",
            "2",
            "--controllers",
            "ndo,vdo-literal",
            "--out-dir",
            "logs/a",
            "--seed",
            "7",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let table = text(&out.stdout);
    assert!(
        table.contains("vdo-literal") && table.contains("Table II"),
        "{table}"
    );
    let logs = dir.path().join("logs/a");
    assert_eq!(
        files_in(&logs),
        ["paper-ndo-seed7.mcap", "paper-vdo-literal-seed7.mcap"]
    );
    let f = read_flight(&logs.join("paper-ndo-seed7.mcap")).unwrap();
    assert_eq!(f.config.seed, 7);
    assert_eq!(f.record.len(), 200);
    assert_eq!(f.end_reason, EndReason::Completed);
}

#[test]
fn run_one_controller() {
    let dir = tempfile::tempdir().unwrap();
    let out = vd_sim(
        &[
            "run",
            "--controller",
            "vdo",
            "--duration",
            "1",
            "--scenario",
            "hover",
            "--mcap",
            "sub/one.mcap",
            "--json",
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["runs"].as_array().unwrap().len(), 1);
    assert_eq!(doc["runs"][0]["controller"], "vdo");
    assert_eq!(files_in(&dir.path().join("sub")), ["one.mcap"]);
    let f = read_flight(&dir.path().join("sub/one.mcap")).unwrap();
    assert_eq!(f.record.len(), 100);

    let out = vd_sim(
        &["run", "--controller", "baseline", "--duration", "1"],
        dir.path(),
    );
    assert!(out.status.success());
    assert!(text(&out.stdout).contains("baseline"));
}

#[test]
fn help_and_version_exit_zero() {
    let dir = tempfile::tempdir().unwrap();
    let out = vd_sim(&["--help"], dir.path());
    assert!(out.status.success());
    assert!(text(&out.stdout).contains("compare"));
    let out = vd_sim(&["compare", "--help"], dir.path());
    assert!(out.status.success());
    assert!(text(&out.stdout).contains("--controllers"));
    let out = vd_sim(&["--version"], dir.path());
    assert!(out.status.success());
    assert!(text(&out.stdout).contains(env!("CARGO_PKG_VERSION")));
}

#[test]
fn bad_inputs_exit_2_with_one_line_and_no_files() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("unknown_key.toml"),
        "[battery]\ncapacity_ahh = 3.0\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("bad_value.toml"),
        "[battery]\ncapacity_ah = -1\n",
    )
    .unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["compare", "--controllers", "baseline,lqr"], "lqr"),
        (&["compare", "--controllers", "vdo,vdo"], "vdo"),
        (&["compare", "--duration", "-1"], "scenario.duration"),
        (&["compare", "--duration", "nan"], "scenario.duration"),
        (&["compare", "--duration", "abc"], "--duration"),
        (&["compare", "--period", "0"], "scenario.period"),
        (&["compare", "--config", "unknown_key.toml"], "capacity_ahh"),
        (
            &["compare", "--config", "bad_value.toml"],
            "battery.capacity_ah",
        ),
        (&["compare", "--config", "missing.toml"], "missing.toml"),
        (&["compare", "--preset", "fast"], "preset"),
        (&["compare", "--scenario", "loop"], "scenario"),
        (&["compare", "--bogus"], "--bogus"),
        (&["run", "--controller", "lqr"], "lqr"),
        (&["run", "--duration", "1"], "--controller"),
        (&["preset", "fast"], "fast"),
    ];
    for (args, needle) in cases {
        let mut full: Vec<&str> = args.to_vec();
        full.extend(["--out-dir", "out"].iter().filter(|_| args[0] == "compare"));
        let out = vd_sim(&full, dir.path());
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err} lacks {needle}");
        assert!(!err.contains("panicked") && !err.contains("backtrace"));
        assert!(out.stdout.is_empty(), "{args:?}");
        assert!(
            !dir.path().join("out").exists(),
            "{args:?} created the out dir"
        );
    }
    assert_eq!(files_in(dir.path()), ["bad_value.toml", "unknown_key.toml"]);

    // an out dir that cannot be created (a file is in the way)
    std::fs::write(dir.path().join("blocker"), b"").unwrap();
    let out = vd_sim(
        &["compare", "--duration", "1", "--out-dir", "blocker/x"],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("blocker"));
}

#[cfg(unix)]
#[test]
fn sigterm_writes_finished_logs_of_partial_flights() {
    signal_writes_finished_logs_of_partial_flights("TERM");
}

#[test]
fn sigint_writes_finished_logs_of_partial_flights() {
    // Ctrl-C in a terminal
    signal_writes_finished_logs_of_partial_flights("INT");
}

fn signal_writes_finished_logs_of_partial_flights(signal: &str) {
    let dir = tempfile::tempdir().unwrap();
    // a pack that cannot run flat and a flight far longer than the test: only the signal ends it
    std::fs::write(
        dir.path().join("long.toml"),
        "[battery]\ncapacity_ah = 10000.0\n",
    )
    .unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_vd-sim"))
        .args([
            "compare",
            "--config",
            "long.toml",
            "--duration",
            "10000",
            "--out-dir",
            "out",
            "--json",
        ])
        .current_dir(dir.path())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    let killed = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let started = Instant::now();
    let out = child.wait_with_output().unwrap();
    assert!(started.elapsed() < Duration::from_secs(60));
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("interrupted"), "{err}");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["runs"].as_array().unwrap().len(), 3);
    let logs = dir.path().join("out");
    let names = files_in(&logs);
    assert_eq!(
        names,
        [
            "long-baseline-seed1.mcap",
            "long-ndo-seed1.mcap",
            "long-vdo-seed1.mcap"
        ]
    );
    for n in names {
        let f = read_flight(&logs.join(&n)).unwrap();
        assert_eq!(f.end_reason, EndReason::Interrupted, "{n}");
        assert!(f.duration < 10000.0);
    }
}
