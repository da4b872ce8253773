//! Issue 12 (reliability, round 2): files are never destroyed, configs are never silently wrong,
//! stdout failures are never silent. Every test works in its own temporary directory (FIFOs and
//! symlinks are made inside it); none touches `/dev`.

use crate::common;

use std::os::unix::fs::FileTypeExt as _;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{files_in, text, vd_sim, vd_sim_words};
use vd_sim::mcap_log::{FlightLogWriter, read_flight, write_flight};
use vd_sim::{BatchOptions, ControllerKind, Job, MAX_WORKERS, RunHooks, SimConfig, run_batch};

fn spawn(args: &[&str], cwd: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_vd-sim"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn vd-sim")
}

/// Exit code 2, one line on stderr starting `error: ` and containing every needle, nothing on
/// stdout.
fn assert_usage_error(out: &Output, needles: &[&str]) {
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: "), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    assert!(out.stdout.is_empty());
}

fn mkfifo(path: &Path) {
    let st = Command::new("mkfifo").arg(path).status().expect("mkfifo");
    assert!(st.success());
}

fn short_flight(duration: f64) -> vd_sim::Flight {
    let mut c = SimConfig::paper();
    c.scenario.duration = duration;
    vd_sim::simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap()
}

/// Item 1: an existing `--mcap` target that is not a new path is refused with exit 2 naming it,
/// and left exactly as it was: a regular file, a symlink to a file, a dangling symlink, a FIFO, a
/// directory. (On a0c1316 each was replaced by a regular file, exit 0.)
#[test]
fn existing_log_targets_are_refused_and_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("victim"), b"precious").unwrap();
    std::fs::write(d.join("old.mcap"), b"an older log").unwrap();
    std::os::unix::fs::symlink("victim", d.join("link.mcap")).unwrap();
    std::os::unix::fs::symlink("nowhere", d.join("dangling.mcap")).unwrap();
    // a FIFO inside the test's own temporary directory
    let fifo = d.join("fifo.mcap");
    mkfifo(&fifo);
    std::fs::create_dir(d.join("dir.mcap")).unwrap();
    let before = files_in(d);
    for (name, what) in [
        ("old.mcap", "regular file"),
        ("link.mcap", "symlink"),
        ("dangling.mcap", "symlink"),
        ("fifo.mcap", "FIFO"),
        ("dir.mcap", "directory"),
    ] {
        let out = vd_sim_words("run --controller vdo --duration 0.2 --mcap", &[name], d);
        assert_usage_error(&out, &[name, what]);
        // compare into a directory where the log's name is taken: the same refusal, before flying
        let sub = d.join("cmp");
        std::fs::create_dir_all(&sub).unwrap();
        let taken = sub.join("paper-vdo-seed1.mcap");
        let _ = std::fs::remove_file(&taken);
        let _ = std::fs::remove_dir(&taken);
        match name {
            "old.mcap" => std::fs::write(&taken, b"x").unwrap(),
            "link.mcap" => std::os::unix::fs::symlink("../victim", &taken).unwrap(),
            "dangling.mcap" => std::os::unix::fs::symlink("nowhere", &taken).unwrap(),
            "fifo.mcap" => mkfifo(&taken),
            _ => std::fs::create_dir(&taken).unwrap(),
        }
        let out = vd_sim_words(
            "compare --duration 0.2 --controllers ndo,vdo --out-dir cmp",
            &[],
            d,
        );
        assert_usage_error(&out, &["cmp/paper-vdo-seed1.mcap", what]);
        assert_eq!(files_in(&sub), ["paper-vdo-seed1.mcap"], "{name}");
    }
    std::fs::remove_dir_all(d.join("cmp")).unwrap();
    assert_eq!(files_in(d), before);
    assert_eq!(std::fs::read(d.join("victim")).unwrap(), b"precious");
    assert_eq!(std::fs::read(d.join("old.mcap")).unwrap(), b"an older log");
    assert_eq!(
        std::fs::read_link(d.join("link.mcap")).unwrap(),
        Path::new("victim")
    );
    assert_eq!(
        std::fs::read_link(d.join("dangling.mcap")).unwrap(),
        Path::new("nowhere")
    );
    let fifo = std::fs::symlink_metadata(d.join("fifo.mcap")).unwrap();
    assert!(fifo.file_type().is_fifo());
    assert!(d.join("dir.mcap").is_dir());
    // the library refuses the same, creating nothing
    let flight = short_flight(0.2);
    for name in [
        "old.mcap",
        "link.mcap",
        "dangling.mcap",
        "fifo.mcap",
        "dir.mcap",
    ] {
        let e = write_flight(&d.join(name), &flight)
            .unwrap_err()
            .to_string();
        assert!(e.contains(name), "{e}");
    }
    assert_eq!(files_in(d), before);
}

/// Item 2: the temporary file is created exclusively under a random name: a planted
/// `NAME.mcap.partial` symlink (the fixed name of a0c1316, which it followed and truncated) is
/// neither followed nor removed.
#[test]
fn a_planted_partial_symlink_is_not_followed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("victim"), b"precious").unwrap();
    std::os::unix::fs::symlink("victim", d.join("f.mcap.partial")).unwrap();
    let out = vd_sim_words("run --controller vdo --duration 0.5 --mcap f.mcap", &[], d);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(std::fs::read(d.join("victim")).unwrap(), b"precious");
    assert_eq!(
        std::fs::read_link(d.join("f.mcap.partial")).unwrap(),
        Path::new("victim")
    );
    assert_eq!(files_in(d), ["f.mcap", "f.mcap.partial", "victim"]);
    assert_eq!(read_flight(&d.join("f.mcap")).unwrap().record.len(), 50);
}

/// Item 2: two writers of one final name: the first to finish wins, the second gets an error
/// naming the path, its temporary file is removed and the first log is intact.
#[test]
fn a_second_writer_of_the_same_name_gets_an_error_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("same.mcap");
    let a = short_flight(0.3);
    let mut config_b = a.config.clone();
    config_b.seed = 9;
    let b = vd_sim::simulate(&config_b, ControllerKind::Vdo, RunHooks::default()).unwrap();
    let mut wa = FlightLogWriter::create(&path, &a.config).unwrap();
    let mut wb = FlightLogWriter::create(&path, &b.config).unwrap();
    // two distinct temporary files exist side by side
    assert_eq!(files_in(dir.path()).len(), 2, "{:?}", files_in(dir.path()));
    wa.write_samples(&a.record, 0).unwrap();
    wb.write_samples(&b.record, 0).unwrap();
    wa.finish(&a).unwrap();
    let e = wb.finish(&b).unwrap_err().to_string();
    assert!(
        e.contains("same.mcap") && e.contains("never replaces"),
        "{e}"
    );
    assert_eq!(files_in(dir.path()), ["same.mcap"]);
    assert_eq!(read_flight(&path).unwrap(), a);
}

/// Items 2 and 4: two `compare` runs into one `--out-dir` at once (3 of 3 trials corrupted each
/// other's logs with exit 0 on a0c1316): every log left is whole and readable, no temporary file
/// is left, and the run that lost a name exits non-zero naming it.
#[test]
fn concurrent_compares_into_one_dir_never_corrupt_a_log() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "compare",
        "--duration",
        "3",
        "--controllers",
        "ndo,vdo",
        "--out-dir",
        "out",
        "--json",
    ];
    let first = spawn(&args, dir.path());
    let second = spawn(&args, dir.path());
    let outs = [
        first.wait_with_output().unwrap(),
        second.wait_with_output().unwrap(),
    ];
    let out_dir = dir.path().join("out");
    assert_eq!(
        files_in(&out_dir),
        ["paper-ndo-seed1.mcap", "paper-vdo-seed1.mcap"]
    );
    for name in files_in(&out_dir) {
        let f = read_flight(&out_dir.join(&name)).unwrap();
        assert_eq!(f.record.len(), 300, "{name}");
    }
    assert!(
        outs.iter().any(|o| !o.status.success()),
        "both runs claimed all the logs"
    );
    for o in &outs {
        if !o.status.success() {
            let err = text(&o.stderr);
            assert!(matches!(o.status.code(), Some(1 | 2)), "{err}");
            assert!(err.contains("seed1.mcap"), "{err}");
            assert!(!err.contains("panicked"), "{err}");
        }
    }
}

/// Item 4: a log that cannot be written (here: its name is taken while the flight flies, as by
/// another writer; a full disk fails the same code path) does not discard the results: the table
/// of every flight is printed, every failed log is named, exit 1, no partial file is left, and
/// the file that took the name is untouched.
#[test]
fn one_failed_log_does_not_discard_the_other_results() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let child = spawn(
        &[
            "compare",
            "--duration",
            "300",
            "--controllers",
            "baseline,ndo,vdo",
            "--out-dir",
            "out",
            "--json",
        ],
        d,
    );
    // as soon as a flight's temporary file exists (it flies), take its final name
    let out_dir = d.join("out");
    let start = Instant::now();
    let mut taken = Vec::new();
    while taken.len() < 2 {
        assert!(start.elapsed() < Duration::from_secs(120), "no temp files");
        for c in ["baseline", "vdo"] {
            let name = format!("paper-{c}-seed1.mcap");
            let flying = files_in(&out_dir)
                .iter()
                .any(|n| n.starts_with(&format!(".{name}.")) && n.ends_with(".partial"));
            if flying && !taken.contains(&name) {
                std::fs::write(out_dir.join(&name), b"someone else's").unwrap();
                taken.push(name);
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let out = child.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    for name in ["paper-baseline-seed1.mcap", "paper-vdo-seed1.mcap"] {
        assert!(err.contains(name), "{name} not named: {err}");
        assert_eq!(
            std::fs::read(out_dir.join(name)).unwrap(),
            b"someone else's"
        );
    }
    assert!(!err.contains("paper-ndo-seed1.mcap"), "{err}");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("the JSON document");
    let runs = doc["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    for r in runs {
        assert!(r["duration_s"].as_f64().unwrap() > 0.0);
        let logged = r["controller"] == "ndo";
        assert_eq!(r["mcap"].is_null(), !logged, "{r}");
    }
    assert_eq!(
        files_in(&out_dir),
        [
            "paper-baseline-seed1.mcap",
            "paper-ndo-seed1.mcap",
            "paper-vdo-seed1.mcap"
        ]
    );
    let ndo = read_flight(&out_dir.join("paper-ndo-seed1.mcap")).unwrap();
    assert_eq!(ndo.record.len(), (ndo.duration * 100.0).round() as usize);
}

/// Item 3: a failed write of stdout is exit 1 with one line (a0c1316 exited 0). The pipe's read
/// end is closed before the child writes (EPIPE; Rust programs ignore SIGPIPE).
#[test]
fn a_failed_stdout_write_is_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["preset", "paper"][..],
        &["compare", "--duration", "0.3", "--no-log", "--json"][..],
        &["run", "--controller", "vdo", "--duration", "0.3"][..],
    ] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = Command::new(env!("CARGO_BIN_EXE_vd-sim"))
            .args(args)
            .current_dir(dir.path())
            .stdin(Stdio::null())
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains("standard output"), "{args:?}: {err}");
    }
    assert!(files_in(dir.path()).is_empty());
}

/// Item 3: an empty `--config` (what a failed `preset > file` leaves) is an error, not the
/// defaults; so is one with only comments, and a FIFO is not opened.
#[test]
fn an_empty_config_file_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("empty.toml"), b"").unwrap();
    std::fs::write(d.join("comments.toml"), b"# nothing\n\n  \n").unwrap();
    mkfifo(&d.join("fifo.toml"));
    for name in ["empty.toml", "comments.toml", "fifo.toml"] {
        let out = vd_sim_words(
            "compare --config",
            &[name, "--duration", "0.2", "--out-dir", "out"],
            d,
        );
        assert_usage_error(&out, &[name]);
    }
    assert!(!d.join("out").exists());
}

/// `vd-sim` with no subcommand: a one-line usage error, exit 2.
#[test]
fn no_subcommand_is_a_one_line_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    assert_usage_error(&vd_sim(&[], dir.path()), &["subcommand"]);
}

fn config_err(doc: &str) -> String {
    SimConfig::from_toml_str(doc).unwrap_err().to_string()
}

/// Item 5: an array longer (or shorter) than its field is an error naming the key and the
/// length found; a0c1316 kept the first elements and dropped the rest, junk included.
#[test]
fn arrays_of_the_wrong_length_are_errors_naming_the_key() {
    for (doc, key, found) in [
        (
            "[scenario]\nstep = [1.0, 0.0, -0.5, \"junk\", {a = 1}]\n",
            "scenario.step",
            "found 5",
        ),
        (
            "[faults]\nmotor_efficiency = [1, 1, 1, 1, 1, 1, 1, 1, 0.5]\n",
            "faults.motor_efficiency",
            "found 9",
        ),
        (
            "[vehicle]\ninertia = [[0.045, 0, 0, 7], [0, 0.045, 0], [0, 0, 0.08]]\n",
            "vehicle.inertia[0]",
            "found 4",
        ),
        (
            "[vehicle]\ninertia = [[0.045, 0, 0], [0, 0.045, 0], [0, 0, 0.08], [1, 1, 1]]\n",
            "vehicle.inertia",
            "found 4",
        ),
        (
            "[battery]\nocv_table = [[0.0, 3.0, 9, 9, 9], [1.0, 4.2]]\n",
            "battery.ocv_table[0]",
            "found 5",
        ),
        (
            "[sensors]\nfault_windows = [[1, 2, 3]]\n",
            "sensors.fault_windows[0]",
            "found 3",
        ),
    ] {
        let e = config_err(doc);
        assert!(e.contains(&format!("`{key}`")), "{doc}: {e}");
        assert!(e.contains(found), "{doc}: {e}");
    }
    // the exact lengths still parse
    let c = SimConfig::from_toml_str("[sensors]\nfault_windows = [[1, 2], [3, 4]]\n").unwrap();
    assert_eq!(c.sensors.fault_windows, vec![[1.0, 2.0], [3.0, 4.0]]);
}

/// Item 6: a table given as an array is an error (a0c1316 filled `cells` and `capacity_ah` by
/// position from `battery = [1, 2.0]`).
#[test]
fn a_table_given_as_an_array_is_an_error() {
    for (doc, key) in [
        ("battery = [1, 2.0]\n", "`battery`"),
        (
            "[battery]\nrc_branches = [[0.005, 2500.0]]\n",
            "`battery.rc_branches[0]`",
        ),
    ] {
        let e = config_err(doc);
        assert!(
            e.contains(key) && e.contains("expected a table"),
            "{doc}: {e}"
        );
    }
    // also through JSON (the Python path)
    let document: serde_json::Value = serde_json::json!({"battery": [1, 2.0]});
    let parsed: SimConfig = serde_json::from_value(document.clone()).unwrap();
    let e = vd_sim::config::check_shape(&document, &parsed)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`battery`"), "{e}");
}

/// Item 7: the plant rate, the duration and the record's memory are bounded, with the key named;
/// the batch's worker count too.
#[test]
fn rates_durations_memory_and_workers_are_bounded() {
    let e = config_err("[run]\nplant_hz = 1000000000\nrotational_hz = 500\n");
    assert!(e.contains("`run.plant_hz`") && e.contains("100000"), "{e}");
    // the bound itself is accepted
    SimConfig::from_toml_str("[run]\nplant_hz = 100000\n[scenario]\nduration = 0.1\n").unwrap();
    let e = config_err("[scenario]\nduration = 2e6\n");
    assert!(e.contains("`scenario.duration`"), "{e}");
    // the memory estimate: (duration × log_hz + 1) samples of every field, twice (hand-counted:
    // 49 floats and 1 flag per sample of the record)
    let mut c = SimConfig::paper();
    let per_sample: usize = vd_sim::record::FIELDS
        .iter()
        .map(|f| match f.kind {
            vd_sim::record::FieldKind::Float => 8 * f.width,
            vd_sim::record::FieldKind::Bool => f.width,
        })
        .sum();
    c.scenario.duration = 1e5;
    let expected = 2.0 * (1e5 * 100.0 + 1.0) * per_sample as f64;
    assert_eq!(c.record_bytes_estimate(), expected);
    let e = c.validate().unwrap_err().to_string();
    let mib = format!("{:.0} MiB", expected / 1048576.0);
    assert!(
        e.contains("`scenario.duration`") && e.contains("run.log_hz") && e.contains(&mib),
        "{e}"
    );
    // a lower log rate makes the same flight acceptable
    c.run.log_hz = 1;
    c.validate().unwrap();
    // the CLI: exit 2 before anything is flown or created
    let dir = tempfile::tempdir().unwrap();
    let out = vd_sim(
        &["compare", "--duration", "1e6", "--out-dir", "out"],
        dir.path(),
    );
    assert_usage_error(&out, &["scenario.duration", "MiB"]);
    assert!(files_in(dir.path()).is_empty());
    // workers
    let jobs = vec![Job::new(short_flight(0.01).config, ControllerKind::Vdo)];
    for n in [0, MAX_WORKERS + 1, usize::MAX] {
        let e = run_batch(
            &jobs,
            &BatchOptions {
                workers: Some(n),
                ..Default::default()
            },
        )
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
        assert!(e.contains("`workers`"), "{n}: {e}");
    }
    let ok = run_batch(
        &jobs,
        &BatchOptions {
            workers: Some(MAX_WORKERS),
            ..Default::default()
        },
    )
    .unwrap();
    assert!(ok[0].is_ok());
}

/// Item 8: a config whose hover the pack cannot power is a config error (exit 2) naming the keys,
/// before the output directory is created; the limit in the message is the closed-form maximum
/// power `E² / (4 R)` at take-off, computed here from the paper pack.
#[test]
fn an_impossible_hover_is_a_config_error_naming_the_keys() {
    // one cell at SoC 0.95: OCV from the table segment [0.846, 4.039] – [1.0, 4.173]
    let ocv = 4.039 + (0.95 - 0.846) / (1.0 - 0.846) * (4.173 - 4.039);
    let r = 0.008 + 0.008; // R0 (above the knee, 25 °C) + wire
    let p_max = ocv * ocv / (4.0 * r);
    let e = SimConfig::from_toml_str("[battery]\ncells = 1\n")
        .unwrap()
        .check_hover()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("battery.cells") && e.contains("vehicle.mass"),
        "{e}"
    );
    let shown: f64 = e
        .split("<= ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{e}"));
    assert!((shown - p_max).abs() < 1e-9 * p_max, "{shown} vs {p_max}");

    let dir = tempfile::tempdir().unwrap();
    for doc in [
        "[vehicle]\nmass = 28.0\n",
        "[battery]\ncells = 1\n",
        "[electrical]\naux_power = 1e12\n",
    ] {
        std::fs::write(dir.path().join("c.toml"), doc).unwrap();
        let out = vd_sim(
            &["compare", "--config", "c.toml", "--out-dir", "newdir"],
            dir.path(),
        );
        assert_usage_error(
            &out,
            &[
                "hover is impossible",
                "vehicle.mass",
                "electrical.aux_power",
            ],
        );
        assert!(!dir.path().join("newdir").exists(), "{doc}");
    }
    // a heavier but possible vehicle passes
    SimConfig::from_toml_str("[vehicle]\nmass = 5.0\n")
        .unwrap()
        .check_hover()
        .unwrap();
    // the batch runner (the Python API's path) refuses it before flying, naming the keys
    let mut heavy = SimConfig::paper();
    heavy.vehicle.mass = 28.0;
    let out = run_batch(
        &[Job::new(heavy, ControllerKind::Vdo)],
        &BatchOptions::default(),
    )
    .unwrap();
    let e = out[0].as_ref().unwrap_err().to_string();
    assert!(
        e.contains("invalid config") && e.contains("vehicle.mass"),
        "{e}"
    );
}
