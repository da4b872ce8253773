//! The topics of a flight log: each record field belongs to one (its `flight_record!` entry), and
//! the MCAP logs (`crate::mcap_log`) write one message per topic and sample.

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

    /// The schema name in a CDR (`run.log_encoding = "cdr"`) log (`vdrone_msgs/msg/State`).
    pub const fn ros2_schema_name(self) -> &'static str {
        self.names().1
    }

    /// The schema name in a JSON (`"json"`) log (`vdrone.State`).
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
