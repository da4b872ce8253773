//! MCAP logs: layout read back with the mcap crate's reader, exact round trip, atomic writes.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

use mcap::records::Record;
use vd_sim::mcap_log::{SCHEMA_NAMES, TOPICS, partial_path, read_flight, write_flight};
use vd_sim::{ControllerKind, EndReason, Flight, RunHooks, SimConfig, simulate};

fn short_flight(controller: ControllerKind, duration: f64) -> Flight {
    let mut config = SimConfig::paper();
    config.scenario.duration = duration;
    simulate(&config, controller, RunHooks::default()).unwrap()
}

fn files_in(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn layout_topics_schemas_counts_and_metadata() {
    let flight = short_flight(ControllerKind::Vdo, 2.0);
    let n = flight.record.len();
    assert_eq!(n, 200);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    write_flight(&path, &flight).unwrap();
    assert_eq!(files_in(dir.path()), ["f.mcap"]);
    let bytes = std::fs::read(&path).unwrap();

    // summary: channels, schemas, statistics
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let stats = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.message_count, (n * TOPICS.len()) as u64);
    assert_eq!(stats.metadata_count, 2);
    let mut topics = BTreeMap::new();
    for (id, ch) in &summary.channels {
        let schema = ch.schema.as_ref().expect("schema");
        assert_eq!(ch.message_encoding, "json");
        assert_eq!(schema.encoding, "jsonschema");
        let js: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(js["type"], "object", "{}", schema.name);
        assert_eq!(js["title"], schema.name.as_str());
        assert!(js["properties"].as_object().unwrap().len() >= 3);
        assert_eq!(stats.channel_message_counts[id], n as u64, "{}", ch.topic);
        topics.insert(ch.topic.clone(), schema.name.clone());
    }
    let expected: BTreeMap<String, String> = TOPICS
        .iter()
        .zip(SCHEMA_NAMES)
        .map(|(t, s)| (t.to_string(), s.to_string()))
        .collect();
    assert_eq!(topics, expected);
    assert_eq!(stats.message_start_time, 0);
    let t_last = *flight.record.t.last().unwrap();
    assert_eq!(stats.message_end_time, (t_last * 1e9).round() as u64);

    // messages: every sample on every topic, log time = publish time = t in ns
    let mut per_topic: BTreeMap<String, Vec<serde_json::Value>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.log_time, m.publish_time);
        let i = m.sequence as usize;
        assert_eq!(m.log_time, (flight.record.t[i] * 1e9).round() as u64);
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        per_topic
            .entry(m.channel.topic.clone())
            .or_default()
            .push(v);
    }
    for t in TOPICS {
        assert_eq!(per_topic[t].len(), n, "{t}");
    }
    let i = 150;
    let r = &flight.record;
    let tf = &per_topic["/tf"][i];
    assert_eq!(tf["parent_frame_id"], "ned");
    assert_eq!(tf["child_frame_id"], "base_link");
    assert_eq!(tf["timestamp"]["sec"], 1);
    assert_eq!(tf["timestamp"]["nsec"], 500_000_000);
    assert_eq!(tf["translation"]["z"], r.position[i][2]);
    assert_eq!(tf["rotation"]["w"], r.attitude[i][0]);
    assert_eq!(tf["rotation"]["x"], r.attitude[i][1]);
    let pose = &per_topic["/pose"][i];
    assert_eq!(pose["frame_id"], "ned");
    assert_eq!(pose["pose"]["position"]["x"], r.position[i][0]);
    assert_eq!(pose["pose"]["orientation"]["z"], r.attitude[i][3]);
    let rp = &per_topic["/reference/pose"][i];
    assert_eq!(rp["pose"]["position"]["y"], r.position_ref[i][1]);
    let q = &rp["pose"]["orientation"];
    let norm: f64 = ["x", "y", "z", "w"]
        .iter()
        .map(|k| q[k].as_f64().unwrap().powi(2))
        .sum();
    assert!((norm - 1.0).abs() < 1e-12);
    let state = &per_topic["/state"][i];
    for k in [
        "t",
        "position",
        "velocity",
        "attitude",
        "euler",
        "body_rate",
    ] {
        assert!(state.get(k).is_some(), "/state.{k}");
    }
    let control = &per_topic["/control"][i];
    assert_eq!(control["throttle"].as_array().unwrap().len(), 8);
    assert_eq!(control["rotor_speed"].as_array().unwrap().len(), 8);
    assert!(control["saturated"].is_boolean());
    let battery = &per_topic["/battery"][i];
    assert_eq!(battery["voltage"], r.battery_voltage[i]);
    for k in ["t", "current", "soc", "temperature", "ocv"] {
        assert!(battery[k].is_number(), "/battery.{k}");
    }
    let obs = &per_topic["/observers"][i];
    assert_eq!(obs["lift_loss"], r.lift_loss[i]);
    assert_eq!(obs["lift_loss_estimate"], r.lift_loss_estimate[i]);
    for k in [
        "force_estimate",
        "torque_disturbance",
        "torque_disturbance_estimate",
    ] {
        assert_eq!(obs[k].as_array().unwrap().len(), 3, "/observers.{k}");
    }
    assert_eq!(per_topic["/reference"][i]["t"], r.t[i]);

    // metadata
    let mut meta = BTreeMap::new();
    for rec in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let Record::Metadata(m) = rec.unwrap() {
            meta.insert(m.name, m.metadata);
        }
    }
    let v = &meta["vdrone"];
    assert_eq!(v["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(v["controller"], "vdo");
    assert_eq!(v["seed"], "1");
    assert_eq!(v["end_reason"], "completed");
    assert_eq!(v["duration_s"].parse::<f64>().unwrap(), flight.duration);
    assert_eq!(v["controller_faults"], "0");
    assert!(v["wall_time_s"].parse::<f64>().unwrap() >= 0.0);
    let toml = &meta["config"]["toml"];
    assert_eq!(SimConfig::from_toml_str(toml).unwrap(), flight.config);
}

#[test]
fn round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    for controller in [ControllerKind::Baseline, ControllerKind::VdoLiteral] {
        let flight = short_flight(controller, 1.5);
        let path = dir.path().join(format!("{controller}.mcap"));
        write_flight(&path, &flight).unwrap();
        let back = read_flight(&path).unwrap();
        assert_eq!(back, flight);
    }
}

#[test]
fn early_ended_flights_give_finished_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = SimConfig::paper();
    config.scenario.duration = 30.0;

    // interrupted part-way
    let cancel = AtomicBool::new(false);
    let progress = |t: f64| {
        if t >= 1.0 {
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let hooks = RunHooks {
        progress: Some(&progress),
        cancel: Some(&cancel),
    };
    let flight = simulate(&config, ControllerKind::Ndo, hooks).unwrap();
    assert_eq!(flight.end_reason, EndReason::Interrupted);
    assert!(flight.duration < 30.0 && !flight.record.is_empty());
    let path = dir.path().join("interrupted.mcap");
    write_flight(&path, &flight).unwrap();
    assert_eq!(read_flight(&path).unwrap(), flight);

    // interrupted before the first sample: an empty, still valid log
    let stop = AtomicBool::new(true);
    let hooks = RunHooks {
        progress: None,
        cancel: Some(&stop),
    };
    let empty = simulate(&config, ControllerKind::Vdo, hooks).unwrap();
    assert!(empty.record.is_empty());
    let path = dir.path().join("empty.mcap");
    write_flight(&path, &empty).unwrap();
    assert_eq!(read_flight(&path).unwrap(), empty);

    // battery cut-off: a tiny pack
    let mut small = config.clone();
    small.battery.capacity_ah = 0.02;
    let flight = simulate(&small, ControllerKind::Vdo, RunHooks::default()).unwrap();
    assert_ne!(flight.end_reason, EndReason::Completed);
    let path = dir.path().join("cutoff.mcap");
    write_flight(&path, &flight).unwrap();
    assert_eq!(read_flight(&path).unwrap(), flight);
    assert_eq!(
        files_in(dir.path()),
        ["cutoff.mcap", "empty.mcap", "interrupted.mcap"]
    );
}

#[test]
fn failed_writes_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let flight = short_flight(ControllerKind::Vdo, 0.5);

    // target directory missing
    let missing = dir.path().join("nope").join("f.mcap");
    assert!(write_flight(&missing, &flight).is_err());
    assert!(!missing.exists() && !partial_path(&missing).exists());

    // a value JSON cannot carry: rejected, an existing file is left untouched
    let path = dir.path().join("f.mcap");
    std::fs::write(&path, b"old").unwrap();
    let mut bad = flight.clone();
    *bad.record.lift_loss.last_mut().unwrap() = f64::NAN;
    let e = write_flight(&path, &bad).unwrap_err().to_string();
    assert!(e.contains("record.lift_loss[49]"), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), b"old");

    // ragged record
    let mut ragged = flight.clone();
    ragged.record.soc.pop();
    assert!(write_flight(&path, &ragged).is_err());

    // the target is a directory: the rename fails and the partial file is removed
    let as_dir = dir.path().join("d.mcap");
    std::fs::create_dir(&as_dir).unwrap();
    std::fs::write(as_dir.join("x"), b"x").unwrap();
    assert!(write_flight(&as_dir, &flight).is_err());
    assert!(!partial_path(&as_dir).exists());
    assert_eq!(files_in(dir.path()), ["d.mcap", "f.mcap"]);

    // a file that is not MCAP is not read
    assert!(read_flight(&path).is_err());
}
