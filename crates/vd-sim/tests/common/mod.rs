//! Helpers shared by the integration tests: those that drive the `vd-sim` binary (`cli.rs`,
//! `reliability.rs`, `reliability3.rs`) and the plant fixtures (`plant.rs`, `esc_droop.rs`);
//! each test file uses the ones it needs.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output, Stdio};

use vd_sim::config::{BatteryConfig, RcBranch};

/// Runs the `vd-sim` binary with `args` in `cwd`, stdin closed.
pub fn vd_sim(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vd-sim"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .output()
        .expect("run vd-sim")
}

/// Runs the `vd-sim` binary in `cwd` with the arguments `words` (split at whitespace) followed by
/// `extra` (taken as they are), stdin closed: [`vd_sim`] with a readable command line.
pub fn vd_sim_words(words: &str, extra: &[&str], cwd: &Path) -> Output {
    let args: Vec<&str> = words
        .split_whitespace()
        .chain(extra.iter().copied())
        .collect();
    vd_sim(&args, cwd)
}

/// `b` as text (lossy UTF-8).
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Every entry of `dir` (hidden ones included), sorted; empty if `dir` does not exist.
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// A battery whose voltage does not sag: no resistance to speak of, practically infinite capacity.
pub fn stiff_battery() -> BatteryConfig {
    BatteryConfig {
        capacity_ah: 1e9,
        r0_per_cell: 0.0,
        wire_resistance: 0.0,
        rc_branches: vec![RcBranch {
            r: 1e-12,
            c: 2500.0,
        }],
        ..BatteryConfig::default()
    }
}
