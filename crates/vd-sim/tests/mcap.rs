//! MCAP logs: layout read back with the mcap crate's reader, exact round trip, atomic writes.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

use mcap::records::Record;
use vd_sim::mcap_log::{Topic, read_flight, write_flight};
use vd_sim::{ControllerKind, EndReason, Flight, LogEncoding, RunHooks, SimConfig, simulate};

fn short_flight(controller: ControllerKind, duration: f64) -> Flight {
    let mut config = SimConfig::paper();
    config.scenario.duration = duration;
    simulate(&config, controller, RunHooks::default()).unwrap()
}

fn with_encoding(mut flight: Flight, encoding: LogEncoding) -> Flight {
    flight.config.run.log_encoding = encoding;
    flight
}

/// Summary checks common to both encodings; returns topic → schema name.
fn check_summary(
    bytes: &[u8],
    flight: &Flight,
    encoding: (&str, &str),
) -> BTreeMap<String, String> {
    let n = flight.record.len();
    let summary = mcap::Summary::read(bytes).unwrap().expect("summary");
    let stats = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.message_count, (n * TOPICS.len()) as u64);
    assert_eq!(stats.metadata_count, 2);
    let mut topics = BTreeMap::new();
    for (id, ch) in &summary.channels {
        let schema = ch.schema.as_ref().expect("schema");
        assert_eq!(ch.message_encoding, encoding.0);
        assert_eq!(schema.encoding, encoding.1);
        assert_eq!(stats.channel_message_counts[id], n as u64, "{}", ch.topic);
        topics.insert(ch.topic.clone(), schema.name.clone());
    }
    assert_eq!(stats.message_start_time, 0);
    let t_last = *flight.record.t.last().unwrap();
    assert_eq!(stats.message_end_time, (t_last * 1e9).round() as u64);
    topics
}

/// The topics of a log, written out independently of the crate's tables.
const TOPICS: [&str; 9] = [
    "/tf",
    "/pose",
    "/reference/pose",
    "/state",
    "/reference",
    "/control",
    "/battery",
    "/observers",
    "/battery_state",
];

const ROS2_SCHEMA_NAMES: [&str; 9] = [
    "foxglove_msgs/msg/FrameTransform",
    "foxglove_msgs/msg/PoseInFrame",
    "foxglove_msgs/msg/PoseInFrame",
    "vdrone_msgs/msg/State",
    "vdrone_msgs/msg/Reference",
    "vdrone_msgs/msg/Control",
    "vdrone_msgs/msg/Battery",
    "vdrone_msgs/msg/Observers",
    "sensor_msgs/msg/BatteryState",
];

const JSON_SCHEMA_NAMES: [&str; 9] = [
    "foxglove.FrameTransform",
    "foxglove.PoseInFrame",
    "foxglove.PoseInFrame",
    "vdrone.State",
    "vdrone.Reference",
    "vdrone.Control",
    "vdrone.Battery",
    "vdrone.Observers",
    "vdrone.BatteryState",
];

#[test]
fn topics_by_name() {
    assert_eq!(Topic::ALL.map(Topic::name), TOPICS);
    assert_eq!(Topic::ALL.map(Topic::ros2_schema_name), ROS2_SCHEMA_NAMES);
    assert_eq!(Topic::ALL.map(Topic::json_schema_name), JSON_SCHEMA_NAMES);
    for t in Topic::ALL {
        assert_eq!(Topic::from_name(t.name()), Some(t));
    }
    assert_eq!(Topic::from_name("/nope"), None);
}

fn expected_topics(names: [&str; 9]) -> BTreeMap<String, String> {
    TOPICS
        .iter()
        .zip(names)
        .map(|(t, s)| (t.to_string(), s.to_string()))
        .collect()
}

fn f64_at(b: &[u8], offset: usize) -> f64 {
    f64::from_le_bytes(b[offset..offset + 8].try_into().unwrap())
}

fn u32_at(b: &[u8], offset: usize) -> u32 {
    u32::from_le_bytes(b[offset..offset + 4].try_into().unwrap())
}

#[test]
fn cdr_layout_matches_the_hand_derived_xcdr1_bytes() {
    let flight = short_flight(ControllerKind::Vdo, 2.0);
    assert_eq!(
        flight.config.run.log_encoding,
        LogEncoding::Cdr,
        "the default"
    );
    let n = flight.record.len();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    write_flight(&path, &flight).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let topics = check_summary(&bytes, &flight, ("cdr", "ros2msg"));
    assert_eq!(topics, expected_topics(ROS2_SCHEMA_NAMES));
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    for ch in summary.channels.values() {
        let text = std::str::from_utf8(&ch.schema.as_ref().unwrap().data).unwrap();
        // every field line of the main message is `<type> <name>`, or a constant
        // `<type> <NAME> = <value>` (sensor_msgs/BatteryState)
        let main = text.split("\n=").next().unwrap();
        for line in main.lines().filter(|l| !l.starts_with('#')) {
            let words: Vec<&str> = line.split('#').next().unwrap().split_whitespace().collect();
            assert!(
                words.len() == 2 || (words.len() == 4 && words[2] == "="),
                "{line}"
            );
        }
    }

    let mut per_topic: BTreeMap<String, Vec<Vec<u8>>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let i = m.sequence as usize;
        assert_eq!(m.log_time, (flight.record.t[i] * 1e9).round() as u64);
        assert_eq!(&m.data[..4], &[0, 1, 0, 0], "CDR_LE encapsulation header");
        per_topic
            .entry(m.channel.topic.clone())
            .or_default()
            .push(m.data.into_owned());
    }
    let (i, r) = (150, &flight.record);
    // /tf: sec@4 nanosec@8 | len 4 @12, "ned\0" @16 | len 10 @20, "base_link\0" @24..34 |
    // pad to 8 (relative to the payload at 4) -> translation @36, rotation @60; 92 bytes
    let tf = &per_topic["/tf"][i];
    assert_eq!(tf.len(), 92);
    assert_eq!((u32_at(tf, 4), u32_at(tf, 8)), (1, 500_000_000));
    assert_eq!(u32_at(tf, 12), 4);
    assert_eq!(&tf[16..20], b"ned\0");
    assert_eq!(u32_at(tf, 20), 10);
    assert_eq!(&tf[24..34], b"base_link\0");
    for k in 0..3 {
        assert_eq!(f64_at(tf, 36 + 8 * k), r.position[i][k]);
    }
    let q = r.attitude[i];
    for (k, v) in [q[1], q[2], q[3], q[0]].into_iter().enumerate() {
        assert_eq!(f64_at(tf, 60 + 8 * k), v);
    }
    // /pose: stamp | len 4 "ned\0" @12..20 | pad -> position @20, orientation @44; 76 bytes
    let pose = &per_topic["/pose"][i];
    assert_eq!(pose.len(), 76);
    assert_eq!(f64_at(pose, 20), r.position[i][0]);
    assert_eq!(f64_at(pose, 44 + 24), q[0]);
    // fixed-size vdrone messages: header + f64 fields (+ a trailing bool on /control)
    let expect_len = [
        ("/state", 4 + 8 * 17),
        ("/reference", 4 + 8 * 10),
        // t, thrust, torque[3], throttle[8], rotor_speed[8], hover_throttle, battery_scale
        ("/control", 4 + 8 * 23 + 1),
        ("/battery", 4 + 8 * 6),
        ("/observers", 4 + 8 * 12),
    ];
    for (topic, len) in expect_len {
        assert_eq!(per_topic[topic].len(), n, "{topic}");
        assert!(per_topic[topic].iter().all(|m| m.len() == len), "{topic}");
    }
    let state = &per_topic["/state"][i];
    assert_eq!(f64_at(state, 4), r.t[i]);
    assert_eq!(f64_at(state, 4 + 8 * 3), r.position[i][2]);
    assert_eq!(f64_at(state, 4 + 8 * 16), r.body_rate[i][2]);
    let control = &per_topic["/control"][i];
    assert_eq!(f64_at(control, 12), r.thrust_command[i]);
    assert_eq!(f64_at(control, 4 + 8 * 5), r.throttle[i][0]);
    assert_eq!(f64_at(control, 4 + 8 * 13), r.rotor_speed[i][0]);
    assert_eq!(f64_at(control, 4 + 8 * 21), r.hover_throttle[i]);
    assert_eq!(f64_at(control, 4 + 8 * 22), r.battery_scale[i]);
    assert_eq!(control[4 + 8 * 23], u8::from(r.saturated[i]));
    let obs = &per_topic["/observers"][i];
    assert_eq!(f64_at(obs, 12), r.lift_loss[i]);
    assert_eq!(f64_at(obs, 20), r.lift_loss_estimate[i]);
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
fn json_layout_topics_schemas_counts_and_metadata() {
    let flight = with_encoding(short_flight(ControllerKind::Vdo, 2.0), LogEncoding::Json);
    let n = flight.record.len();
    assert_eq!(n, 200);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.mcap");
    write_flight(&path, &flight).unwrap();
    assert_eq!(files_in(dir.path()), ["f.mcap"]);
    let bytes = std::fs::read(&path).unwrap();

    // summary: channels, schemas, statistics
    let topics = check_summary(&bytes, &flight, ("json", "jsonschema"));
    assert_eq!(topics, expected_topics(JSON_SCHEMA_NAMES));
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    for ch in summary.channels.values() {
        let schema = ch.schema.as_ref().unwrap();
        let js: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(js["type"], "object", "{}", schema.name);
        assert_eq!(js["title"], schema.name.as_str());
        assert!(js["properties"].as_object().unwrap().len() >= 3);
    }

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
    assert_eq!(control["hover_throttle"], r.hover_throttle[i]);
    assert_eq!(control["battery_scale"], r.battery_scale[i]);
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
fn round_trip_is_exact_in_both_encodings() {
    let dir = tempfile::tempdir().unwrap();
    for encoding in [LogEncoding::Cdr, LogEncoding::Json] {
        for controller in [ControllerKind::Baseline, ControllerKind::VdoLiteral] {
            let flight = with_encoding(short_flight(controller, 1.5), encoding);
            let path = dir.path().join(format!("{controller}-{encoding:?}.mcap"));
            write_flight(&path, &flight).unwrap();
            let back = read_flight(&path).unwrap();
            assert_eq!(back, flight);
        }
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
        samples: None,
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
        samples: None,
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
    assert!(!missing.exists());
    assert!(files_in(dir.path()).is_empty());

    // a non-finite value (a broken record; JSON could not carry it): rejected, an existing file
    // is left untouched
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

    // the target is a directory: refused before anything is created
    let as_dir = dir.path().join("d.mcap");
    std::fs::create_dir(&as_dir).unwrap();
    std::fs::write(as_dir.join("x"), b"x").unwrap();
    assert!(write_flight(&as_dir, &flight).is_err());
    assert_eq!(files_in(dir.path()), ["d.mcap", "f.mcap"]);
    assert_eq!(files_in(&as_dir), ["x"]);

    // a file that is not MCAP is not read
    assert!(read_flight(&path).is_err());
}

#[test]
fn samples_hook_passes_every_sample_once_in_order() {
    let mut config = SimConfig::paper();
    config.scenario.duration = 3.25;
    let seen = std::sync::Mutex::new(Vec::new());
    let hook = |r: &vd_sim::FlightRecord, from: usize| {
        seen.lock().unwrap().extend_from_slice(&r.t[from..]);
    };
    let hooks = RunHooks {
        samples: Some(&hook),
        ..Default::default()
    };
    let flight = simulate(&config, ControllerKind::Vdo, hooks).unwrap();
    assert_eq!(*seen.lock().unwrap(), flight.record.t);
    assert_eq!(flight.record.len(), 325);
    // rows() is a faithful slice
    let part = flight.record.rows(100..250);
    assert_eq!(part.len(), 150);
    assert_eq!(part.t[0], flight.record.t[100]);
    assert_eq!(part.saturated[149], flight.record.saturated[249]);
    assert_eq!(flight.record.rows(300..400).len(), 25);
}

#[test]
fn logging_while_flying_writes_the_same_bytes_as_logging_after() {
    let dir = tempfile::tempdir().unwrap();
    for encoding in [LogEncoding::Cdr, LogEncoding::Json] {
        let mut config = SimConfig::paper();
        config.scenario.duration = 4.0;
        config.run.log_encoding = encoding;
        let live = dir.path().join(format!("live-{encoding:?}.mcap"));
        let flight =
            vd_sim::simulate_logged(&config, ControllerKind::Vdo, RunHooks::default(), &live)
                .unwrap();
        let after = dir.path().join(format!("after-{encoding:?}.mcap"));
        write_flight(&after, &flight).unwrap();
        assert_eq!(
            std::fs::read(&live).unwrap(),
            std::fs::read(&after).unwrap()
        );
        assert_eq!(read_flight(&live).unwrap(), flight);
    }

    // interrupted part-way: a finished log of what was flown
    let mut config = SimConfig::paper();
    config.scenario.duration = 30.0;
    let cancel = AtomicBool::new(false);
    let progress = |t: f64| {
        if t >= 2.0 {
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let hooks = RunHooks {
        progress: Some(&progress),
        cancel: Some(&cancel),
        samples: None,
    };
    let path = dir.path().join("interrupted.mcap");
    let flight = vd_sim::simulate_logged(&config, ControllerKind::Ndo, hooks, &path).unwrap();
    assert_eq!(flight.end_reason, EndReason::Interrupted);
    assert_eq!(read_flight(&path).unwrap(), flight);

    // errors leave nothing: a bad config (before anything is created), a missing directory
    let mut bad = SimConfig::paper();
    bad.run.log_hz = 7;
    let path = dir.path().join("bad.mcap");
    assert!(
        vd_sim::simulate_logged(&bad, ControllerKind::Vdo, RunHooks::default(), &path).is_err()
    );
    let missing = dir.path().join("nope").join("f.mcap");
    let e = vd_sim::simulate_logged(&config, ControllerKind::Vdo, RunHooks::default(), &missing)
        .unwrap_err()
        .to_string();
    assert!(e.contains("cannot create"), "{e}");
    let mut names = files_in(dir.path());
    names.retain(|n| n.ends_with(".partial") || n == "bad.mcap");
    assert!(names.is_empty(), "{names:?}");
}

/// Every field of the record takes values no other field has (and the booleans alternate), so a
/// field written to or read from the wrong place cannot go unnoticed.
#[test]
fn every_schema_field_round_trips_bit_exactly_in_both_encodings() {
    use vd_sim::record::{FIELDS, FieldKind, OwnedColumn};
    let mut flight = short_flight(ControllerKind::Vdo, 0.3);
    let n = flight.record.len();
    for (i, spec) in FIELDS.iter().enumerate() {
        if spec.name == "t" {
            continue;
        }
        let column = match spec.kind {
            FieldKind::Float => OwnedColumn::Float {
                // distinct, not round in decimal, and of either sign
                flat: (0..n * spec.width)
                    .map(|k| (i as f64 + k as f64 / 7.0) * if k % 3 == 0 { -1.0 } else { 1e-3 })
                    .collect(),
                width: spec.width,
            },
            FieldKind::Bool => OwnedColumn::Bool((0..n).map(|k| k % 2 == 0).collect()),
        };
        assert!(flight.record.set_column(i, column), "{}", spec.name);
    }
    // the metrics of the made-up record (a log's flight has the metrics of its samples)
    flight.metrics = vd_sim::record::metrics::FlightMetrics::of_record(
        &flight.record,
        flight.config.scenario.transient,
        flight.duration,
    );
    let dir = tempfile::tempdir().unwrap();
    for encoding in [LogEncoding::Cdr, LogEncoding::Json] {
        let f = with_encoding(flight.clone(), encoding);
        let path = dir.path().join(format!("{encoding:?}.mcap"));
        write_flight(&path, &f).unwrap();
        let back = read_flight(&path).unwrap();
        let (a, b) = (f.record.columns(), back.record.columns());
        for (spec, (x, y)) in FIELDS.iter().zip(a.iter().zip(b.iter())) {
            match (x, y) {
                (
                    vd_sim::record::Column::Float { flat: x, .. },
                    vd_sim::record::Column::Float { flat: y, .. },
                ) => {
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(x), bits(y), "{encoding:?} {}", spec.name);
                }
                _ => assert_eq!(x, y, "{encoding:?} {}", spec.name),
            }
        }
        assert_eq!(back, f);
    }
}
