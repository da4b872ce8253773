//! MCAP logs of a flight, readable by Foxglove (DESIGN §6).
//!
//! Layout — one message per [`FlightRecord`] sample on every topic; log time = publish time =
//! simulation time in nanoseconds (`round(t · 1e9)`); the message sequence number is the sample
//! index. Two message encodings, chosen by [`RunConfig::log_encoding`](crate::RunConfig):
//!
//! - [`LogEncoding::Cdr`] (default): ROS 2 CDR (XCDR1, little-endian, 4-byte encapsulation header
//!   `00 01 00 00`) with `ros2msg` schemas ([`ROS2_SCHEMA_NAMES`]). Binary, a third of JSON's size
//!   before compression and several times faster to write and to read; Foxglove decodes it natively.
//! - [`LogEncoding::Json`]: JSON with `jsonschema` schemas ([`JSON_SCHEMA_NAMES`]), as DESIGN §6
//!   first specified. Human-readable (`mcap cat --json`), but the text formatting of ~30 numbers per
//!   sample costs more than the flight itself (docs/PERFORMANCE.md).
//!
//! | topic | schema (CDR / JSON) | content |
//! |---|---|---|
//! | `/tf` | `foxglove_msgs/msg/FrameTransform` / `foxglove.FrameTransform` | true pose, `ned` → `base_link` |
//! | `/pose` | `foxglove_msgs/msg/PoseInFrame` / `foxglove.PoseInFrame` | true pose in frame `ned` |
//! | `/reference/pose` | (as `/pose`) | reference position, orientation from `euler_ref` |
//! | `/state` | `vdrone_msgs/msg/State` / `vdrone.State` | `t`, `position`, `velocity`, `attitude` `[w,x,y,z]`, `euler`, `body_rate` |
//! | `/reference` | `vdrone_msgs/msg/Reference` / `vdrone.Reference` | `t`, `position`, `velocity`, `euler` |
//! | `/control` | `vdrone_msgs/msg/Control` / `vdrone.Control` | `t`, `thrust`, `torque`, `throttle[8]`, `rotor_speed[8]`, `saturated` |
//! | `/battery` | `vdrone_msgs/msg/Battery` / `vdrone.Battery` | `t`, `voltage`, `current`, `soc`, `temperature`, `ocv` |
//! | `/observers` | `vdrone_msgs/msg/Observers` / `vdrone.Observers` | `t`, `lift_loss`, `lift_loss_estimate`, `force_estimate`, `torque_disturbance`, `torque_disturbance_estimate` |
//!
//! The `vdrone_msgs` messages have fixed size (fields in the order above, `float64` and
//! `float64[N]`, `saturated` a trailing `bool`), so a reader can decode a whole topic at once
//! (the Python reader does, with one numpy structured dtype). Timestamps are ROS 2
//! `builtin_interfaces/Time` (`int32 sec`, `uint32 nanosec`) in CDR and `{sec, nsec}` in JSON.
//!
//! Units as in [`FlightRecord`]: SI (m, m/s, rad, rad/s, N, N m, V, A, rad/s), °C, SoC in 0–1.
//! Chunks are zstd-compressed (level 1: on this data both faster and smaller than the default).
//!
//! Metadata records: `vdrone` = `{version, controller, seed, end_reason, duration_s,
//! controller_faults, wall_time_s}` (numbers as Rust's shortest round-trip text) and `config` =
//! `{toml}` (the [`SimConfig`] as TOML). Every field of a [`Flight`] can be recovered from the file
//! ([`read_flight`]), bit for bit in either encoding.
//!
//! Files are written atomically: to `<name>.partial` beside the target, renamed on success, removed
//! on any error.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata, Record};
use nalgebra::UnitQuaternion;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

pub use crate::config::LogEncoding;
use crate::error::{Result, SimError};
use crate::propulsion::ROTORS;
use crate::runner::{EndReason, Flight, FlightRecord, RunHooks, simulate};
use crate::{ControllerKind, SimConfig};

/// Name of the fixed earth frame (NED) in the log.
pub const WORLD_FRAME: &str = "ned";
/// Name of the body frame (FRD) in the log.
pub const BODY_FRAME: &str = "base_link";

/// The topics of a flight log, in the order they are written per sample.
pub const TOPICS: [&str; 8] = [
    "/tf",
    "/pose",
    "/reference/pose",
    "/state",
    "/reference",
    "/control",
    "/battery",
    "/observers",
];

/// Schema name of each topic of [`TOPICS`] (same order) in a [`LogEncoding::Json`] log.
pub const JSON_SCHEMA_NAMES: [&str; 8] = [
    "foxglove.FrameTransform",
    "foxglove.PoseInFrame",
    "foxglove.PoseInFrame",
    "vdrone.State",
    "vdrone.Reference",
    "vdrone.Control",
    "vdrone.Battery",
    "vdrone.Observers",
];

/// Schema name of each topic of [`TOPICS`] (same order) in a [`LogEncoding::Cdr`] log.
pub const ROS2_SCHEMA_NAMES: [&str; 8] = [
    "foxglove_msgs/msg/FrameTransform",
    "foxglove_msgs/msg/PoseInFrame",
    "foxglove_msgs/msg/PoseInFrame",
    "vdrone_msgs/msg/State",
    "vdrone_msgs/msg/Reference",
    "vdrone_msgs/msg/Control",
    "vdrone_msgs/msg/Battery",
    "vdrone_msgs/msg/Observers",
];

/// Latest simulation time a log can carry (s): CDR's `int32 sec`.
const MAX_LOG_TIME: f64 = i32::MAX as f64;

// ---------------------------------------------------------------------------------------------
// Message types (field order = CDR order = ros2msg order)

/// Foxglove's JSON timestamp.
#[derive(Serialize, Deserialize)]
struct Time {
    sec: u32,
    nsec: u32,
}

/// ROS 2 `builtin_interfaces/Time`.
#[derive(Serialize)]
struct RosTime {
    sec: i32,
    nanosec: u32,
}

#[derive(Serialize, Clone, Copy)]
struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize, Clone, Copy)]
struct Quat {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

#[derive(Serialize)]
struct FrameTransform<'a, Ts> {
    timestamp: &'a Ts,
    parent_frame_id: &'static str,
    child_frame_id: &'static str,
    translation: Vec3,
    rotation: Quat,
}

#[derive(Serialize)]
struct Pose {
    position: Vec3,
    orientation: Quat,
}

#[derive(Serialize)]
struct PoseInFrame<'a, Ts> {
    timestamp: &'a Ts,
    frame_id: &'static str,
    pose: Pose,
}

#[derive(Serialize, Deserialize)]
struct StateMsg {
    t: f64,
    position: [f64; 3],
    velocity: [f64; 3],
    attitude: [f64; 4],
    euler: [f64; 3],
    body_rate: [f64; 3],
}

#[derive(Serialize, Deserialize)]
struct ReferenceMsg {
    t: f64,
    position: [f64; 3],
    velocity: [f64; 3],
    euler: [f64; 3],
}

#[derive(Serialize, Deserialize)]
struct ControlMsg {
    t: f64,
    thrust: f64,
    torque: [f64; 3],
    throttle: [f64; ROTORS],
    rotor_speed: [f64; ROTORS],
    saturated: bool,
}

#[derive(Serialize, Deserialize)]
struct BatteryMsg {
    t: f64,
    voltage: f64,
    current: f64,
    soc: f64,
    temperature: f64,
    ocv: f64,
}

#[derive(Serialize, Deserialize)]
struct ObserversMsg {
    t: f64,
    lift_loss: f64,
    lift_loss_estimate: f64,
    force_estimate: [f64; 3],
    torque_disturbance: [f64; 3],
    torque_disturbance_estimate: [f64; 3],
}

// ---------------------------------------------------------------------------------------------
// ros2msg schemas (the `.msg` text with its dependencies, as ROS 2 tools write it into MCAP)

const MSG_SEPARATOR: &str =
    "================================================================================\n";

const ROS2_TIME: &str = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
const ROS2_VECTOR3: &str = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
const ROS2_POINT: &str = "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n";
const ROS2_QUATERNION: &str =
    "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
const ROS2_POSE: &str =
    "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n";

/// The ros2msg text of `name` (one of [`ROS2_SCHEMA_NAMES`]).
fn ros2_schema(name: &str) -> String {
    let with = |main: &str, deps: &[&str]| {
        let mut text = main.to_string();
        for d in deps {
            text.push_str(MSG_SEPARATOR);
            text.push_str(d);
        }
        text
    };
    match name {
        "foxglove_msgs/msg/FrameTransform" => with(
            "# A transform between two reference frames in 3D space\n\
             builtin_interfaces/Time timestamp\n\
             string parent_frame_id\n\
             string child_frame_id\n\
             geometry_msgs/Vector3 translation\n\
             geometry_msgs/Quaternion rotation\n",
            &[ROS2_TIME, ROS2_VECTOR3, ROS2_QUATERNION],
        ),
        "foxglove_msgs/msg/PoseInFrame" => with(
            "# A timestamped pose for an object or reference frame in 3D space\n\
             builtin_interfaces/Time timestamp\n\
             string frame_id\n\
             geometry_msgs/Pose pose\n",
            &[ROS2_TIME, ROS2_POSE, ROS2_POINT, ROS2_QUATERNION],
        ),
        "vdrone_msgs/msg/State" => with(
            "# True vehicle state (NED earth frame, FRD body frame)\n\
             float64 t # simulation time (s)\n\
             float64[3] position # NED (m)\n\
             float64[3] velocity # NED (m/s)\n\
             float64[4] attitude # quaternion [w, x, y, z], body -> NED\n\
             float64[3] euler # [roll, pitch, yaw] (rad)\n\
             float64[3] body_rate # body angular rate (rad/s)\n",
            &[],
        ),
        "vdrone_msgs/msg/Reference" => with(
            "# Reference trajectory and desired attitude\n\
             float64 t # simulation time (s)\n\
             float64[3] position # reference position, NED (m)\n\
             float64[3] velocity # reference velocity, NED (m/s)\n\
             float64[3] euler # desired [roll, pitch, yaw] (rad)\n",
            &[],
        ),
        "vdrone_msgs/msg/Control" => with(
            "# Controller outputs and rotor state\n\
             float64 t # simulation time (s)\n\
             float64 thrust # collective thrust command f (N)\n\
             float64[3] torque # desired torque tau_d, body (N m)\n\
             float64[8] throttle # ESC commands u (dimensionless)\n\
             float64[8] rotor_speed # rotor speeds (rad/s)\n\
             bool saturated # whether the allocation saturated\n",
            &[],
        ),
        "vdrone_msgs/msg/Battery" => with(
            "# Battery pack state\n\
             float64 t # simulation time (s)\n\
             float64 voltage # bus voltage (V)\n\
             float64 current # battery current (A)\n\
             float64 soc # state of charge (0-1)\n\
             float64 temperature # pack temperature (degC)\n\
             float64 ocv # pack open-circuit voltage N*OCV(SoC) (V)\n",
            &[],
        ),
        "vdrone_msgs/msg/Observers" => with(
            "# True disturbances and their observer estimates\n\
             float64 t # simulation time (s)\n\
             float64 lift_loss # true lift loss, allocated minus produced collective thrust (N)\n\
             float64 lift_loss_estimate # estimated lift loss along the thrust axis (N)\n\
             float64[3] force_estimate # force-disturbance estimate, NED (N)\n\
             float64[3] torque_disturbance # true, produced minus allocated (N m)\n\
             float64[3] torque_disturbance_estimate # estimated (N m)\n",
            &[],
        ),
        _ => String::new(),
    }
}

// ---------------------------------------------------------------------------------------------
// JSON Schemas

fn num(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

fn array(n: usize, description: &str) -> Value {
    json!({
        "type": "array",
        "items": {"type": "number"},
        "minItems": n,
        "maxItems": n,
        "description": description,
    })
}

fn object(title: &str, description: &str, properties: Value) -> Value {
    let required: Vec<String> = properties
        .as_object()
        .map(|m| m.keys().cloned().collect())
        .unwrap_or_default();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required,
    })
}

fn time_schema() -> Value {
    json!({
        "type": "object",
        "title": "time",
        "description": "Simulation time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
        "required": ["sec", "nsec"],
    })
}

fn vector3_schema(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "foxglove.Vector3",
        "description": description,
        "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
        "required": ["x", "y", "z"],
    })
}

fn quaternion_schema(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "foxglove.Quaternion",
        "description": description,
        "properties": {
            "x": {"type": "number"}, "y": {"type": "number"},
            "z": {"type": "number"}, "w": {"type": "number"},
        },
        "required": ["x", "y", "z", "w"],
    })
}

fn pose_schema() -> Value {
    json!({
        "type": "object",
        "title": "foxglove.Pose",
        "description": "A position and orientation for an object or reference frame in 3D space",
        "properties": {
            "position": vector3_schema("Point denoting position in 3D space (m)"),
            "orientation": quaternion_schema("Quaternion denoting orientation in 3D space"),
        },
        "required": ["position", "orientation"],
    })
}

fn schema(name: &str) -> Value {
    let v3 = |d: &str| array(3, d);
    match name {
        "foxglove.FrameTransform" => object(
            name,
            "A transform between two reference frames in 3D space",
            json!({
                "timestamp": time_schema(),
                "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
                "child_frame_id": {"type": "string", "description": "Name of the child frame"},
                "translation": vector3_schema("Translation component of the transform (m)"),
                "rotation": quaternion_schema("Rotation component of the transform"),
            }),
        ),
        "foxglove.PoseInFrame" => object(
            name,
            "A timestamped pose for an object or reference frame in 3D space",
            json!({
                "timestamp": time_schema(),
                "frame_id": {"type": "string", "description": "Frame of reference for pose position and orientation"},
                "pose": pose_schema(),
            }),
        ),
        "vdrone.State" => object(
            name,
            "True vehicle state (NED earth frame, FRD body frame)",
            json!({
                "t": num("Simulation time (s)"),
                "position": v3("Position, NED (m)"),
                "velocity": v3("Velocity, NED (m/s)"),
                "attitude": array(4, "Attitude quaternion [w, x, y, z], body -> NED"),
                "euler": v3("Euler angles [roll, pitch, yaw] (rad)"),
                "body_rate": v3("Body angular rate (rad/s)"),
            }),
        ),
        "vdrone.Reference" => object(
            name,
            "Reference trajectory and desired attitude",
            json!({
                "t": num("Simulation time (s)"),
                "position": v3("Reference position, NED (m)"),
                "velocity": v3("Reference velocity, NED (m/s)"),
                "euler": v3("Desired Euler angles [roll, pitch, yaw] (rad)"),
            }),
        ),
        "vdrone.Control" => object(
            name,
            "Controller outputs and rotor state",
            json!({
                "t": num("Simulation time (s)"),
                "thrust": num("Collective thrust command f (N)"),
                "torque": v3("Desired torque tau_d, body (N m)"),
                "throttle": array(ROTORS, "ESC commands u (dimensionless)"),
                "rotor_speed": array(ROTORS, "Rotor speeds (rad/s)"),
                "saturated": {"type": "boolean", "description": "Whether the allocation saturated"},
            }),
        ),
        "vdrone.Battery" => object(
            name,
            "Battery pack state",
            json!({
                "t": num("Simulation time (s)"),
                "voltage": num("Bus voltage (V)"),
                "current": num("Battery current (A)"),
                "soc": num("State of charge (0-1)"),
                "temperature": num("Pack temperature (degC)"),
                "ocv": num("Pack open-circuit voltage N*OCV(SoC) (V)"),
            }),
        ),
        "vdrone.Observers" => object(
            name,
            "True disturbances and their observer estimates",
            json!({
                "t": num("Simulation time (s)"),
                "lift_loss": num("True lift loss, allocated minus produced collective thrust (N)"),
                "lift_loss_estimate": num("Estimated lift loss along the thrust axis (N)"),
                "force_estimate": v3("Force-disturbance estimate, NED (N)"),
                "torque_disturbance": v3("True torque disturbance, produced minus allocated (N m)"),
                "torque_disturbance_estimate": v3("Estimated torque disturbance (N m)"),
            }),
        ),
        _ => json!({}),
    }
}

// ---------------------------------------------------------------------------------------------
// Writing

fn mcap_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io(io::Error::other(format!("MCAP `{}`: {e}", path.display())))
}

/// The temporary file a log is written to before it is renamed to `path`: `<name>.partial`.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_owned()).unwrap_or_default();
    name.push(".partial");
    path.with_file_name(name)
}

/// Log time of a sample at `t` (s): nanoseconds, rounded.
fn nanos(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

fn check_finite(r: &FlightRecord) -> Result<()> {
    fn check<const N: usize>(name: &str, v: &[[f64; N]]) -> Result<()> {
        for (i, a) in v.iter().enumerate() {
            if let Some(j) = a.iter().position(|x| !x.is_finite()) {
                return Err(SimError::invalid_input(
                    format!("record.{name}[{i}][{j}]"),
                    a[j],
                    "a finite number",
                ));
            }
        }
        Ok(())
    }
    let scalar = |name: &str, v: &[f64]| match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(SimError::invalid_input(
            format!("record.{name}[{i}]"),
            v[i],
            "a finite number",
        )),
        None => Ok(()),
    };
    scalar("t", &r.t)?;
    check("position", &r.position)?;
    check("position_ref", &r.position_ref)?;
    check("velocity", &r.velocity)?;
    check("velocity_ref", &r.velocity_ref)?;
    check("attitude", &r.attitude)?;
    check("euler", &r.euler)?;
    check("euler_ref", &r.euler_ref)?;
    check("body_rate", &r.body_rate)?;
    scalar("thrust_command", &r.thrust_command)?;
    check("torque_command", &r.torque_command)?;
    check("throttle", &r.throttle)?;
    check("rotor_speed", &r.rotor_speed)?;
    scalar("battery_voltage", &r.battery_voltage)?;
    scalar("battery_current", &r.battery_current)?;
    scalar("soc", &r.soc)?;
    scalar("battery_temperature", &r.battery_temperature)?;
    scalar("battery_ocv", &r.battery_ocv)?;
    scalar("lift_loss", &r.lift_loss)?;
    scalar("lift_loss_estimate", &r.lift_loss_estimate)?;
    check("force_estimate", &r.force_estimate)?;
    check("torque_disturbance", &r.torque_disturbance)?;
    check(
        "torque_disturbance_estimate",
        &r.torque_disturbance_estimate,
    )?;
    if let Some(i) = r.t.iter().position(|t| !(0.0..MAX_LOG_TIME).contains(t)) {
        return Err(SimError::invalid_input(
            format!("record.t[{i}]"),
            r.t[i],
            "0 <= t < 2^31 s",
        ));
    }
    Ok(())
}

fn check_lengths(r: &FlightRecord) -> Result<()> {
    let n = r.len();
    let lens = [
        ("position", r.position.len()),
        ("position_ref", r.position_ref.len()),
        ("velocity", r.velocity.len()),
        ("velocity_ref", r.velocity_ref.len()),
        ("attitude", r.attitude.len()),
        ("euler", r.euler.len()),
        ("euler_ref", r.euler_ref.len()),
        ("body_rate", r.body_rate.len()),
        ("thrust_command", r.thrust_command.len()),
        ("torque_command", r.torque_command.len()),
        ("throttle", r.throttle.len()),
        ("rotor_speed", r.rotor_speed.len()),
        ("battery_voltage", r.battery_voltage.len()),
        ("battery_current", r.battery_current.len()),
        ("soc", r.soc.len()),
        ("battery_temperature", r.battery_temperature.len()),
        ("battery_ocv", r.battery_ocv.len()),
        ("lift_loss", r.lift_loss.len()),
        ("lift_loss_estimate", r.lift_loss_estimate.len()),
        ("force_estimate", r.force_estimate.len()),
        ("torque_disturbance", r.torque_disturbance.len()),
        (
            "torque_disturbance_estimate",
            r.torque_disturbance_estimate.len(),
        ),
        ("saturated", r.saturated.len()),
    ];
    for (name, len) in lens {
        if len != n {
            return Err(SimError::invalid_input(
                format!("record.{name}.len()"),
                len,
                format!("{n} (= record.t.len())"),
            ));
        }
    }
    Ok(())
}

/// Writes `flight` (its whole [`FlightRecord`], config and summary) as an MCAP file at `path`, in
/// the encoding of `flight.config.run.log_encoding`.
///
/// Atomic: the file is written to [`partial_path`]`(path)` and renamed to `path` when finished; on
/// any error the temporary file is removed and `path` is left untouched. An existing file at `path`
/// is replaced. Fails (before creating anything) if the record's fields differ in length or hold a
/// non-finite value (a broken record; JSON could not carry it).
pub fn write_flight(path: &Path, flight: &Flight) -> Result<()> {
    check_lengths(&flight.record)?;
    check_finite(&flight.record)?;
    let mut log = FlightLogWriter::create(path, &flight.config)?;
    log.write_samples(&flight.record, 0)?;
    log.finish(flight)
}

/// Flies `controller` through `config`'s scenario (as [`simulate`]) while a
/// second thread writes the flight's MCAP log to `path`: samples go to the writer once per
/// simulated second, so logging overlaps the flight instead of following it. The file is, byte for
/// byte, the one [`write_flight`] writes for the returned flight. Any error, of the flight or of
/// the log, leaves no file (and an existing one at `path` untouched).
///
/// `hooks.samples` is used for the log; one given by the caller is not called.
pub fn simulate_logged(
    config: &SimConfig,
    controller: ControllerKind,
    hooks: RunHooks<'_>,
    path: &Path,
) -> Result<Flight> {
    config.validate()?;
    let mut log = FlightLogWriter::create(path, config)?;
    let (tx, rx) = std::sync::mpsc::sync_channel::<(FlightRecord, usize)>(64);
    std::thread::scope(|scope| {
        let writer = scope.spawn(move || -> Result<FlightLogWriter> {
            for (batch, first) in rx {
                log.write_samples(&batch, first)?;
            }
            Ok(log)
        });
        let flight = {
            let send = |record: &FlightRecord, from: usize| {
                // a failed writer has dropped the receiver: its error is reported below
                let _ = tx.send((record.rows(from..record.len()), from));
            };
            let hooks = RunHooks {
                samples: Some(&send),
                ..hooks
            };
            simulate(config, controller, hooks)
        };
        drop(tx);
        let log = writer
            .join()
            .map_err(|_| mcap_err(path, "the log writer thread panicked"))??;
        let flight = flight?;
        log.finish(&flight)?;
        Ok(flight)
    })
}

/// A flight log being written while (or after) the flight is flown: [`create`](Self::create) it
/// with the flight's config, pass it the samples in order with
/// [`write_samples`](Self::write_samples), [`finish`](Self::finish) it with the flight. The bytes
/// are those [`write_flight`] writes for the same flight.
///
/// Everything goes to [`partial_path`]`(path)`, renamed to `path` by `finish` after an fsync; a
/// writer dropped unfinished (an error, a failed flight) removes its partial file, so a log is
/// either finished or absent.
pub struct FlightLogWriter {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    encoding: LogEncoding,
    channels: [u16; TOPICS.len()],
    written: usize,
    buf: Vec<u8>,
}

impl FlightLogWriter {
    /// Creates the partial file and writes the header, schemas and channels of a flight flown
    /// with `config`.
    pub fn create(path: &Path, config: &SimConfig) -> Result<Self> {
        let tmp = partial_path(path);
        let file = File::create(&tmp).map_err(|e| {
            SimError::Io(io::Error::new(
                e.kind(),
                format!("cannot create `{}`: {e}", tmp.display()),
            ))
        })?;
        let encoding = config.run.log_encoding;
        let mut log = Self {
            path: path.to_path_buf(),
            tmp,
            writer: None,
            encoding,
            channels: [0; TOPICS.len()],
            written: 0,
            buf: Vec::with_capacity(512),
        };
        // from here on, an error drops `log`, which removes the partial file
        let err = |e: mcap::McapError| mcap_err(path, e);
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            .compression_threads(0)
            .profile(match encoding {
                LogEncoding::Cdr => "ros2",
                LogEncoding::Json => "",
            });
        let w = log
            .writer
            .insert(options.create(BufWriter::new(file)).map_err(err)?);
        let mut schema_ids: BTreeMap<&str, u16> = BTreeMap::new();
        for (i, topic) in TOPICS.iter().enumerate() {
            let name = match encoding {
                LogEncoding::Cdr => ROS2_SCHEMA_NAMES[i],
                LogEncoding::Json => JSON_SCHEMA_NAMES[i],
            };
            let id = match schema_ids.get(name) {
                Some(id) => *id,
                None => {
                    let id = match encoding {
                        LogEncoding::Cdr => {
                            w.add_schema(name, "ros2msg", ros2_schema(name).as_bytes())
                        }
                        LogEncoding::Json => {
                            let text =
                                serde_json::to_vec(&schema(name)).map_err(|e| mcap_err(path, e))?;
                            w.add_schema(name, "jsonschema", &text)
                        }
                    }
                    .map_err(err)?;
                    schema_ids.insert(name, id);
                    id
                }
            };
            let message_encoding = match encoding {
                LogEncoding::Cdr => "cdr",
                LogEncoding::Json => "json",
            };
            log.channels[i] = w
                .add_channel(id, topic, message_encoding, &BTreeMap::new())
                .map_err(err)?;
        }
        Ok(log)
    }

    /// Number of samples written so far.
    pub fn samples_written(&self) -> usize {
        self.written
    }

    /// Writes every sample of `record` (all topics); its first sample is sample `first_index` of
    /// the flight, which must be the next one ([`samples_written`](Self::samples_written)).
    /// Fails, writing nothing, if the fields differ in length or hold a non-finite value.
    pub fn write_samples(&mut self, record: &FlightRecord, first_index: usize) -> Result<()> {
        if first_index != self.written {
            return Err(SimError::invalid_input(
                "first_index",
                first_index,
                format!("{} (the next sample of the log)", self.written),
            ));
        }
        check_lengths(record)?;
        check_finite(record)?;
        let path = self.path.as_path();
        let err = |e: mcap::McapError| mcap_err(path, e);
        let (encoding, channels) = (self.encoding, self.channels);
        let (Some(w), buf) = (self.writer.as_mut(), &mut self.buf) else {
            return Err(mcap_err(path, "the log is already finished"));
        };
        let r = record;
        let mut emit = |k: usize, i: usize, ns: u64, value: &dyn erased::Ser| -> Result<()> {
            buf.clear();
            match encoding {
                LogEncoding::Cdr => value.to_cdr(buf),
                LogEncoding::Json => value.to_json(buf),
            }
            .map_err(|e| mcap_err(path, e))?;
            w.write_to_known_channel(
                &MessageHeader {
                    channel_id: channels[k],
                    sequence: (first_index + i) as u32,
                    log_time: ns,
                    publish_time: ns,
                },
                buf,
            )
            .map_err(err)
        };
        for i in 0..r.len() {
            let t = r.t[i];
            let ns = nanos(t);
            // t < 2^31 s (checked), so both fit
            let (sec, nsec) = ((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32);
            match encoding {
                LogEncoding::Cdr => {
                    let stamp = RosTime {
                        sec: sec as i32,
                        nanosec: nsec,
                    };
                    emit_poses(&mut emit, r, i, ns, &stamp)?;
                }
                LogEncoding::Json => emit_poses(&mut emit, r, i, ns, &Time { sec, nsec })?,
            }
            let (p, q, pr, er) = (
                r.position[i],
                r.attitude[i],
                r.position_ref[i],
                r.euler_ref[i],
            );
            emit(
                3,
                i,
                ns,
                &StateMsg {
                    t,
                    position: p,
                    velocity: r.velocity[i],
                    attitude: q,
                    euler: r.euler[i],
                    body_rate: r.body_rate[i],
                },
            )?;
            emit(
                4,
                i,
                ns,
                &ReferenceMsg {
                    t,
                    position: pr,
                    velocity: r.velocity_ref[i],
                    euler: er,
                },
            )?;
            emit(
                5,
                i,
                ns,
                &ControlMsg {
                    t,
                    thrust: r.thrust_command[i],
                    torque: r.torque_command[i],
                    throttle: r.throttle[i],
                    rotor_speed: r.rotor_speed[i],
                    saturated: r.saturated[i],
                },
            )?;
            emit(
                6,
                i,
                ns,
                &BatteryMsg {
                    t,
                    voltage: r.battery_voltage[i],
                    current: r.battery_current[i],
                    soc: r.soc[i],
                    temperature: r.battery_temperature[i],
                    ocv: r.battery_ocv[i],
                },
            )?;
            emit(
                7,
                i,
                ns,
                &ObserversMsg {
                    t,
                    lift_loss: r.lift_loss[i],
                    lift_loss_estimate: r.lift_loss_estimate[i],
                    force_estimate: r.force_estimate[i],
                    torque_disturbance: r.torque_disturbance[i],
                    torque_disturbance_estimate: r.torque_disturbance_estimate[i],
                },
            )?;
        }

        self.written += record.len();
        Ok(())
    }

    /// Writes the summary metadata of `flight` (whose samples must all have been written), ends
    /// the file, syncs it to disk and renames it to its final path.
    pub fn finish(mut self, flight: &Flight) -> Result<()> {
        if flight.record.len() != self.written {
            return Err(SimError::invalid_input(
                "flight.record.len()",
                flight.record.len(),
                format!("{} (the samples written to the log)", self.written),
            ));
        }
        let toml = flight.config.to_toml_string()?;
        let path = self.path.clone();
        let err = |e: mcap::McapError| mcap_err(&path, e);
        let Some(mut w) = self.writer.take() else {
            return Err(mcap_err(&path, "the log is already finished"));
        };
        let metadata: BTreeMap<String, String> = [
            ("version", env!("CARGO_PKG_VERSION").to_string()),
            ("controller", flight.controller.name().to_string()),
            ("seed", flight.config.seed.to_string()),
            ("end_reason", flight.end_reason.name().to_string()),
            ("duration_s", flight.duration.to_string()),
            ("controller_faults", flight.controller_faults.to_string()),
            ("wall_time_s", flight.wall_time.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        w.write_metadata(&Metadata {
            name: "vdrone".into(),
            metadata,
        })
        .map_err(err)?;
        w.write_metadata(&Metadata {
            name: "config".into(),
            metadata: BTreeMap::from([("toml".to_string(), toml)]),
        })
        .map_err(err)?;
        w.finish().map_err(err)?;
        let file = w
            .into_inner()
            .into_inner()
            .map_err(|e| mcap_err(&path, e.into_error()))?;
        file.sync_all().map_err(|e| mcap_err(&path, e))?;
        drop(file);
        std::fs::rename(&self.tmp, &path).map_err(|e| {
            SimError::Io(io::Error::new(
                e.kind(),
                format!("cannot rename `{}`: {e}", self.tmp.display()),
            ))
        })?;
        // renamed: nothing left for `drop` to remove
        self.tmp = PathBuf::new();
        Ok(())
    }
}

impl Drop for FlightLogWriter {
    fn drop(&mut self) {
        // unfinished (or finishing failed): close and remove the partial file
        self.writer = None;
        if !self.tmp.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// The Foxglove topics of sample `i` (`/tf`, `/pose`, `/reference/pose`), with timestamp `stamp`
/// in the encoding's time type.
fn emit_poses<Ts: Serialize>(
    emit: &mut impl FnMut(usize, usize, u64, &dyn erased::Ser) -> Result<()>,
    r: &FlightRecord,
    i: usize,
    ns: u64,
    stamp: &Ts,
) -> Result<()> {
    let (p, q, pr, er) = (
        r.position[i],
        r.attitude[i],
        r.position_ref[i],
        r.euler_ref[i],
    );
    let position = Vec3 {
        x: p[0],
        y: p[1],
        z: p[2],
    };
    let orientation = Quat {
        x: q[1],
        y: q[2],
        z: q[3],
        w: q[0],
    };
    emit(
        0,
        i,
        ns,
        &FrameTransform {
            timestamp: stamp,
            parent_frame_id: WORLD_FRAME,
            child_frame_id: BODY_FRAME,
            translation: position,
            rotation: orientation,
        },
    )?;
    emit(
        1,
        i,
        ns,
        &PoseInFrame {
            timestamp: stamp,
            frame_id: WORLD_FRAME,
            pose: Pose {
                position,
                orientation,
            },
        },
    )?;
    let qr = UnitQuaternion::from_euler_angles(er[0], er[1], er[2]);
    emit(
        2,
        i,
        ns,
        &PoseInFrame {
            timestamp: stamp,
            frame_id: WORLD_FRAME,
            pose: Pose {
                position: Vec3 {
                    x: pr[0],
                    y: pr[1],
                    z: pr[2],
                },
                orientation: Quat {
                    x: qr.i,
                    y: qr.j,
                    z: qr.k,
                    w: qr.w,
                },
            },
        },
    )
}

/// Object-safe serialisation of the message structs (so `emit` takes any of them).
mod erased {
    use std::fmt::Display;

    pub trait Ser {
        fn to_json(&self, out: &mut Vec<u8>) -> Result<(), Box<dyn Display>>;
        fn to_cdr(&self, out: &mut Vec<u8>) -> Result<(), Box<dyn Display>>;
    }
    impl<T: serde::Serialize> Ser for T {
        fn to_json(&self, out: &mut Vec<u8>) -> Result<(), Box<dyn Display>> {
            serde_json::to_writer(out, self).map_err(|e| Box::new(e) as Box<dyn Display>)
        }
        fn to_cdr(&self, out: &mut Vec<u8>) -> Result<(), Box<dyn Display>> {
            cdr::serialize_into::<_, _, _, cdr::CdrLe>(out, self, cdr::Infinite)
                .map_err(|e| Box::new(e) as Box<dyn Display>)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Reading

fn bad(path: &Path, what: impl std::fmt::Display) -> SimError {
    SimError::Io(io::Error::new(
        io::ErrorKind::InvalidData,
        format!("MCAP `{}`: {what}", path.display()),
    ))
}

fn end_reason_from_name(name: &str) -> Option<EndReason> {
    [
        EndReason::Completed,
        EndReason::BatteryCutoff,
        EndReason::PowerLimit,
        EndReason::Diverged,
        EndReason::ControllerFault,
        EndReason::Interrupted,
    ]
    .into_iter()
    .find(|r| r.name() == name)
}

/// The message decoder of a channel's `message_encoding`.
#[derive(Clone, Copy)]
enum Decoder {
    Cdr,
    Json,
}

impl Decoder {
    fn decode<T: serde::de::DeserializeOwned>(self, data: &[u8]) -> std::result::Result<T, String> {
        match self {
            Decoder::Cdr => cdr::deserialize(data).map_err(|e| e.to_string()),
            Decoder::Json => serde_json::from_slice(data).map_err(|e| e.to_string()),
        }
    }
}

/// Reads a flight log written by [`write_flight`] back into a [`Flight`] (config from the `config`
/// metadata, summary from the `vdrone` metadata, the record from the `vdrone.*` topics).
///
/// The result equals the flight that was written, bit for bit (CDR stores the IEEE 754 bits; JSON's
/// shortest round-trip text parses back exactly). Either encoding is read, per channel.
pub fn read_flight(path: &Path) -> Result<Flight> {
    let bytes = std::fs::read(path).map_err(|e| {
        SimError::Io(io::Error::new(
            e.kind(),
            format!("cannot read `{}`: {e}", path.display()),
        ))
    })?;
    let mut meta: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for record in mcap::read::LinearReader::new(&bytes).map_err(|e| bad(path, e))? {
        if let Record::Metadata(m) = record.map_err(|e| bad(path, e))? {
            meta.insert(m.name, m.metadata);
        }
    }
    let get = |section: &str, key: &str| -> Result<&String> {
        meta.get(section)
            .and_then(|m| m.get(key))
            .ok_or_else(|| bad(path, format!("missing metadata `{section}.{key}`")))
    };
    let parse_num = |key: &str| -> Result<f64> {
        let v = get("vdrone", key)?;
        v.parse().map_err(|_| {
            bad(
                path,
                format!("metadata `vdrone.{key}` = {v} is not a number"),
            )
        })
    };
    let config = SimConfig::from_toml_str(get("config", "toml")?)?;
    let controller = ControllerKind::from_name(get("vdrone", "controller")?)?;
    let reason = get("vdrone", "end_reason")?;
    let end_reason = end_reason_from_name(reason)
        .ok_or_else(|| bad(path, format!("unknown end reason `{reason}`")))?;
    let faults = get("vdrone", "controller_faults")?;
    let controller_faults = faults.parse().map_err(|_| {
        bad(
            path,
            format!("metadata `vdrone.controller_faults` = {faults}"),
        )
    })?;
    let duration = parse_num("duration_s")?;
    let wall_time = parse_num("wall_time_s")?;

    let mut r = FlightRecord::default();
    let mut counts = [0usize; TOPICS.len()];
    for message in mcap::MessageStream::new(&bytes).map_err(|e| bad(path, e))? {
        let m = message.map_err(|e| bad(path, e))?;
        let Some(k) = TOPICS.iter().position(|t| *t == m.channel.topic) else {
            continue;
        };
        counts[k] += 1;
        let topic = &m.channel.topic;
        let decoder = match m.channel.message_encoding.as_str() {
            "cdr" => Decoder::Cdr,
            "json" => Decoder::Json,
            other => {
                return Err(bad(
                    path,
                    format!("{topic}: unknown message encoding `{other}`"),
                ));
            }
        };
        let data: &[u8] = &m.data;
        match k {
            3 => {
                let s: StateMsg = decoder
                    .decode(data)
                    .map_err(|e| bad(path, format!("{topic}: {e}")))?;
                r.t.push(s.t);
                r.position.push(s.position);
                r.velocity.push(s.velocity);
                r.attitude.push(s.attitude);
                r.euler.push(s.euler);
                r.body_rate.push(s.body_rate);
            }
            4 => {
                let s: ReferenceMsg = decoder
                    .decode(data)
                    .map_err(|e| bad(path, format!("{topic}: {e}")))?;
                r.position_ref.push(s.position);
                r.velocity_ref.push(s.velocity);
                r.euler_ref.push(s.euler);
            }
            5 => {
                let s: ControlMsg = decoder
                    .decode(data)
                    .map_err(|e| bad(path, format!("{topic}: {e}")))?;
                r.thrust_command.push(s.thrust);
                r.torque_command.push(s.torque);
                r.throttle.push(s.throttle);
                r.rotor_speed.push(s.rotor_speed);
                r.saturated.push(s.saturated);
            }
            6 => {
                let s: BatteryMsg = decoder
                    .decode(data)
                    .map_err(|e| bad(path, format!("{topic}: {e}")))?;
                r.battery_voltage.push(s.voltage);
                r.battery_current.push(s.current);
                r.soc.push(s.soc);
                r.battery_temperature.push(s.temperature);
                r.battery_ocv.push(s.ocv);
            }
            7 => {
                let s: ObserversMsg = decoder
                    .decode(data)
                    .map_err(|e| bad(path, format!("{topic}: {e}")))?;
                r.lift_loss.push(s.lift_loss);
                r.lift_loss_estimate.push(s.lift_loss_estimate);
                r.force_estimate.push(s.force_estimate);
                r.torque_disturbance.push(s.torque_disturbance);
                r.torque_disturbance_estimate
                    .push(s.torque_disturbance_estimate);
            }
            _ => {}
        }
    }
    if let Some(k) = counts.iter().position(|c| *c != counts[0]) {
        return Err(bad(
            path,
            format!(
                "topic {} has {} messages, {} has {}",
                TOPICS[k], counts[k], TOPICS[0], counts[0]
            ),
        ));
    }
    check_lengths(&r).map_err(|e| bad(path, e))?;
    Ok(Flight {
        controller,
        config,
        end_reason,
        duration,
        controller_faults,
        wall_time,
        record: r,
    })
}
