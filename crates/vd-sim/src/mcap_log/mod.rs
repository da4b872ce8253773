//! MCAP logs of a flight, readable by Foxglove (docs/DESIGN.md §6).
//!
//! Layout — one message per [`FlightRecord`] sample on every topic; log time = publish time =
//! simulation time in nanoseconds (`round(t · 1e9)`); the message sequence number is the sample
//! index. Two message encodings, chosen by [`RunConfig::log_encoding`](crate::config::RunConfig):
//!
//! - [`LogEncoding::Cdr`] (default): ROS 2 CDR (XCDR1, little-endian, 4-byte encapsulation header
//!   `00 01 00 00`) with `ros2msg` schemas ([`Topic::ros2_schema_name`]). Binary, a third of JSON's
//!   size before compression and several times faster to write and to read; Foxglove decodes it
//!   natively.
//! - [`LogEncoding::Json`]: JSON with `jsonschema` schemas ([`Topic::json_schema_name`]).
//!   Human-readable (`mcap cat --json`), but the text formatting of ~30 numbers per sample costs
//!   more than the flight itself (docs/PERFORMANCE.md).
//!
//! | topic | schema (CDR / JSON) | content |
//! |---|---|---|
//! | `/tf` | `foxglove_msgs/msg/FrameTransform` / `foxglove.FrameTransform` | true pose, `ned` →
//! `base_link` |
//! | `/pose` | `foxglove_msgs/msg/PoseInFrame` / `foxglove.PoseInFrame` | true pose in frame
//! `ned` |
//! | `/reference/pose` | (as `/pose`) | reference position, orientation from `euler_ref` |
//! | `/state` | `vdrone_msgs/msg/State` / `vdrone.State` | `t`, `position`, `velocity`, `attitude`
//! `[w,x,y,z]`, `euler`, `body_rate` |
//! | `/reference` | `vdrone_msgs/msg/Reference` / `vdrone.Reference` | `t`, `position`, `velocity`,
//! `euler` |
//! | `/control` | `vdrone_msgs/msg/Control` / `vdrone.Control` | `t`, `thrust`, `torque`,
//! `throttle[8]`, `rotor_speed[8]`, `hover_throttle`, `battery_scale`, `saturated` |
//! | `/battery` | `vdrone_msgs/msg/Battery` / `vdrone.Battery` | `t`, `voltage`, `current`, `soc`,
//! `temperature`, `ocv` |
//! | `/observers` | `vdrone_msgs/msg/Observers` / `vdrone.Observers` | `t`, `lift_loss`,
//! `lift_loss_estimate`, `force_estimate`, `torque_disturbance`, `torque_disturbance_estimate` |
//! | `/battery_state` | `sensor_msgs/msg/BatteryState` / `vdrone.BatteryState` | the pack on the
//! standard ROS 2 message (so generic ROS 2 tools show it): `voltage`, `current` (negative when
//! discharging, as ROS defines it), `temperature`, `charge` = SoC · capacity, `percentage` = SoC |
//!
//! The `vdrone_msgs` messages, their schemas and their decoding all come from the record schema
//! [`crate::record::FIELDS`] (each field names its topic and message field; a message is `t`
//! followed by its topic's fields in record order, [`crate::record::message_fields`]). They have
//! fixed size (`float64` and `float64[N]`, `saturated` a trailing `bool`), so a reader can decode a
//! whole topic at once (the Python reader does, with one numpy structured dtype built from
//! `vdrone._vdrone.FLIGHT_ARRAYS`). Timestamps are ROS 2 `builtin_interfaces/Time` (`int32 sec`,
//! `uint32 nanosec`) in CDR and `{sec, nsec}` in JSON.
//!
//! Units as in [`FlightRecord`]: SI (m, m/s, rad, rad/s, N, N m, V, A, rad/s), °C, SoC in 0–1.
//! Chunks are zstd-compressed (level 2: on this data both faster and smaller than the default).
//!
//! Metadata records: `vdrone` = `{version, controller, seed, end_reason, duration_s,
//! controller_faults, wall_time_s}` (numbers as Rust's shortest round-trip text) and `config` =
//! `{toml}` (the [`SimConfig`](crate::config::SimConfig) as TOML). Every field of a
//! [`Flight`](crate::flight::Flight) can be recovered from the file ([`read_flight`]), bit for bit in
//! either encoding.
//!
//! Files are written atomically and never replace anything: to an exclusively created
//! `.<name>.<random>.partial` beside the target, moved to the target on success only if nothing
//! exists there, removed on any error ([`FlightLogWriter`]).
//!
//! Modules: [`messages`] (the message types and the schema-driven encoder/decoder), `encode`
//! (a batch of samples into message payloads: CDR written directly, JSON through serde),
//! [`ros2_schema`] and [`json_schema`] (the schema texts), [`writer`], [`reader`].

use std::io;
use std::path::Path;

use crate::error::SimError;
#[cfg(doc)]
use crate::record::FlightRecord;

mod encode;
pub mod json_schema;
pub mod messages;
pub mod reader;
pub mod ros2_schema;
pub mod writer;

pub use crate::config::LogEncoding;
pub use crate::record::Topic;
pub use reader::read_flight;
pub use writer::{
    FlightLogWriter, check_log_target, simulate_and_log, simulate_logged, write_flight,
};

/// Name of the fixed earth frame (NED) in the log.
pub const WORLD_FRAME: &str = "ned";
/// Name of the body frame (FRD) in the log.
pub const BODY_FRAME: &str = "base_link";

/// Latest simulation time a log can carry (s): CDR's `int32 sec`.
pub const MAX_LOG_TIME: f64 = i32::MAX as f64;

/// An I/O error of the log at `path`.
fn mcap_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io(io::Error::other(format!("MCAP `{}`: {e}", path.display())))
}
