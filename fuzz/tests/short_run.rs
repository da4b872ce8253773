//! The test command's short fuzz run (docs/RELIABILITY.md): the stable driver `vd-fuzz` over the
//! committed corpus (`fuzz/corpus/<target>`), seeded, 20 000 inputs per target, in the test profile
//! (overflow checks and debug assertions on). One test per target, so the targets run side by side.
//! A crash fails the test with the driver's report; its input is kept in the printed directory
//! (under Cargo's `CARGO_TARGET_TMPDIR`) for `vd-fuzz --replay`.

use std::process::{Command, Stdio};

/// Runs `vd-fuzz --target <target> --runs 20000` over the committed corpus; fails on a crash.
fn short_run(target: &str) {
    let artifacts = tempfile::Builder::new()
        .prefix(&format!("fuzz-{target}-"))
        .tempdir_in(env!("CARGO_TARGET_TMPDIR"))
        .expect("a temporary directory for the crash inputs");
    let corpus = concat!(env!("CARGO_MANIFEST_DIR"), "/corpus");
    let out = Command::new(env!("CARGO_BIN_EXE_vd-fuzz"))
        .args([
            "--target",
            target,
            "--runs",
            "20000",
            "--corpus",
            corpus,
            "--artifacts",
        ])
        .arg(artifacts.path())
        .stdin(Stdio::null())
        .output()
        .expect("run vd-fuzz");
    let report = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{report}");
    if !out.status.success() {
        let kept = artifacts.keep();
        panic!(
            "vd-fuzz --target {target} failed ({}); crash inputs in {}:\n{report}",
            out.status,
            kept.display()
        );
    }
    assert!(report.contains("no crashes"), "{report}");
}

/// The targets with a test below, in `Target::ALL`'s order.
const TESTED: [&str; 8] = [
    "translational_tick",
    "rotational_tick",
    "vdo",
    "ndo",
    "smo",
    "attitude_reference",
    "allocation",
    "config",
];

#[test]
fn every_target_has_a_short_run() {
    let names: Vec<_> = vd_fuzz::Target::ALL.iter().map(|t| t.name()).collect();
    assert_eq!(names, TESTED, "add a test for the new target");
}

#[test]
fn translational_tick() {
    short_run("translational_tick");
}

#[test]
fn rotational_tick() {
    short_run("rotational_tick");
}

#[test]
fn vdo() {
    short_run("vdo");
}

#[test]
fn ndo() {
    short_run("ndo");
}

#[test]
fn smo() {
    short_run("smo");
}

#[test]
fn attitude_reference() {
    short_run("attitude_reference");
}

#[test]
fn allocation() {
    short_run("allocation");
}

#[test]
fn config() {
    short_run("config");
}
