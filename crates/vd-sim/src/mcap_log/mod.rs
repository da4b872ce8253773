//! MCAP logs of a flight, readable by Foxglove (docs/DESIGN.md §6).
//!
//! Layout — one message per [`FlightRecord`] sample on every topic; log time = publish time =
//! simulation time in nanoseconds (`round(t · 1e9)`); the message sequence number is the sample
//! index. Two message encodings, chosen by [`RunConfig::log_encoding`](crate::RunConfig):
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
//! `throttle[8]`, `rotor_speed[8]`, `saturated` |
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
//! `{toml}` (the [`SimConfig`](crate::SimConfig) as TOML). Every field of a
//! [`Flight`](crate::Flight) can be recovered from the file ([`read_flight`]), bit for bit in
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

pub use crate::LogEncoding;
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

/// A topic of a flight log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// `/tf`: the true pose as a Foxglove transform `ned` → `base_link`.
    Tf,
    /// `/pose`: the true pose in frame `ned`.
    Pose,
    /// `/reference/pose`: the reference position, orientation from `euler_ref`.
    ReferencePose,
    /// `/state`: the true state.
    State,
    /// `/reference`: the reference trajectory and desired attitude.
    Reference,
    /// `/control`: controller outputs and rotor state.
    Control,
    /// `/battery`: the battery pack state.
    Battery,
    /// `/observers`: true disturbances and their estimates.
    Observers,
    /// `/battery_state`: the pack as a standard ROS 2 `sensor_msgs/msg/BatteryState` (derived from
    /// the `/battery` fields; not read back).
    BatteryState,
}

impl Topic {
    /// Every topic, in the order they are written per sample.
    pub const ALL: [Topic; 9] = [
        Topic::Tf,
        Topic::Pose,
        Topic::ReferencePose,
        Topic::State,
        Topic::Reference,
        Topic::Control,
        Topic::Battery,
        Topic::Observers,
        Topic::BatteryState,
    ];

    /// (topic name, ros2msg schema name, JSON schema name, schema description).
    const fn names(self) -> (&'static str, &'static str, &'static str, &'static str) {
        match self {
            Topic::Tf => (
                "/tf",
                "foxglove_msgs/msg/FrameTransform",
                "foxglove.FrameTransform",
                "A transform between two reference frames in 3D space",
            ),
            Topic::Pose => (
                "/pose",
                "foxglove_msgs/msg/PoseInFrame",
                "foxglove.PoseInFrame",
                "A timestamped pose for an object or reference frame in 3D space",
            ),
            Topic::ReferencePose => (
                "/reference/pose",
                "foxglove_msgs/msg/PoseInFrame",
                "foxglove.PoseInFrame",
                "A timestamped pose for an object or reference frame in 3D space",
            ),
            Topic::State => (
                "/state",
                "vdrone_msgs/msg/State",
                "vdrone.State",
                "True vehicle state (NED earth frame, FRD body frame)",
            ),
            Topic::Reference => (
                "/reference",
                "vdrone_msgs/msg/Reference",
                "vdrone.Reference",
                "Reference trajectory and desired attitude",
            ),
            Topic::Control => (
                "/control",
                "vdrone_msgs/msg/Control",
                "vdrone.Control",
                "Controller outputs and rotor state",
            ),
            Topic::Battery => (
                "/battery",
                "vdrone_msgs/msg/Battery",
                "vdrone.Battery",
                "Battery pack state",
            ),
            Topic::Observers => (
                "/observers",
                "vdrone_msgs/msg/Observers",
                "vdrone.Observers",
                "True disturbances and their observer estimates",
            ),
            Topic::BatteryState => (
                "/battery_state",
                "sensor_msgs/msg/BatteryState",
                "vdrone.BatteryState",
                "Battery pack state as a ROS 2 sensor_msgs/BatteryState",
            ),
        }
    }

    /// The topic name (`/state`).
    pub const fn name(self) -> &'static str {
        self.names().0
    }

    /// The schema name in a [`LogEncoding::Cdr`] log (`vdrone_msgs/msg/State`).
    pub const fn ros2_schema_name(self) -> &'static str {
        self.names().1
    }

    /// The schema name in a [`LogEncoding::Json`] log (`vdrone.State`).
    pub const fn json_schema_name(self) -> &'static str {
        self.names().2
    }

    /// The one-line description of its message (the first line of its schemas).
    pub const fn description(self) -> &'static str {
        self.names().3
    }

    /// `true` for the topics that carry record fields (`vdrone_msgs`), `false` for Foxglove's and
    /// the standard `/battery_state`.
    pub const fn is_record(self) -> bool {
        !matches!(
            self,
            Topic::Tf | Topic::Pose | Topic::ReferencePose | Topic::BatteryState
        )
    }

    /// The topic called `name`.
    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }

    /// Its position in [`Topic::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// An I/O error of the log at `path`.
fn mcap_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io(io::Error::other(format!("MCAP `{}`: {e}", path.display())))
}
