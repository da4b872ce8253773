//! `ros2msg` schemas: the `.msg` text of each topic with its dependencies, as ROS 2 tools write it
//! into MCAP. Foxglove's messages are spelled out; the `vdrone_msgs` ones are generated from the
//! record schema ([`crate::record::FIELDS`]).

use super::Topic;
use crate::record::{FIELDS, FieldKind, message_fields};

const MSG_SEPARATOR: &str =
    "================================================================================\n";

const ROS2_TIME: &str = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
const ROS2_VECTOR3: &str = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";
const ROS2_POINT: &str = "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n";
const ROS2_QUATERNION: &str =
    "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
const ROS2_POSE: &str =
    "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n";

const ROS2_HEADER: &str = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";

/// `sensor_msgs/msg/BatteryState` as ROS 2 defines it (constants, then the fields).
const ROS2_BATTERY_STATE: &str = "\
uint8 POWER_SUPPLY_STATUS_UNKNOWN = 0
uint8 POWER_SUPPLY_STATUS_CHARGING = 1
uint8 POWER_SUPPLY_STATUS_DISCHARGING = 2
uint8 POWER_SUPPLY_STATUS_NOT_CHARGING = 3
uint8 POWER_SUPPLY_STATUS_FULL = 4
uint8 POWER_SUPPLY_HEALTH_UNKNOWN = 0
uint8 POWER_SUPPLY_HEALTH_GOOD = 1
uint8 POWER_SUPPLY_HEALTH_OVERHEAT = 2
uint8 POWER_SUPPLY_HEALTH_DEAD = 3
uint8 POWER_SUPPLY_HEALTH_OVERVOLTAGE = 4
uint8 POWER_SUPPLY_HEALTH_UNSPEC_FAILURE = 5
uint8 POWER_SUPPLY_HEALTH_COLD = 6
uint8 POWER_SUPPLY_HEALTH_WATCHDOG_TIMER_EXPIRE = 7
uint8 POWER_SUPPLY_HEALTH_SAFETY_TIMER_EXPIRE = 8
uint8 POWER_SUPPLY_TECHNOLOGY_UNKNOWN = 0
uint8 POWER_SUPPLY_TECHNOLOGY_NIMH = 1
uint8 POWER_SUPPLY_TECHNOLOGY_LION = 2
uint8 POWER_SUPPLY_TECHNOLOGY_LIPO = 3
uint8 POWER_SUPPLY_TECHNOLOGY_LIFE = 4
uint8 POWER_SUPPLY_TECHNOLOGY_NICD = 5
uint8 POWER_SUPPLY_TECHNOLOGY_LIMN = 6
std_msgs/Header header
float32 voltage # V
float32 temperature # degC
float32 current # A, negative when discharging
float32 charge # Ah
float32 capacity # Ah
float32 design_capacity # Ah
float32 percentage # 0 to 1
uint8 power_supply_status
uint8 power_supply_health
uint8 power_supply_technology
bool present
float32[] cell_voltage
float32[] cell_temperature
string location
string serial_number
";

/// The ros2msg text of `topic`'s schema ([`Topic::ros2_schema_name`]).
pub fn ros2_schema(topic: Topic) -> String {
    let with = |main: String, deps: &[&str]| {
        let mut text = main;
        for d in deps {
            text.push_str(MSG_SEPARATOR);
            text.push_str(d);
        }
        text
    };
    let header = format!("# {}\n", topic.description());
    match topic {
        Topic::Tf => with(
            header
                + "builtin_interfaces/Time timestamp\n\
                   string parent_frame_id\n\
                   string child_frame_id\n\
                   geometry_msgs/Vector3 translation\n\
                   geometry_msgs/Quaternion rotation\n",
            &[ROS2_TIME, ROS2_VECTOR3, ROS2_QUATERNION],
        ),
        Topic::Pose | Topic::ReferencePose => with(
            header
                + "builtin_interfaces/Time timestamp\n\
                   string frame_id\n\
                   geometry_msgs/Pose pose\n",
            &[ROS2_TIME, ROS2_POSE, ROS2_POINT, ROS2_QUATERNION],
        ),
        Topic::BatteryState => with(header + ROS2_BATTERY_STATE, &[ROS2_HEADER, ROS2_TIME]),
        _ => {
            let mut text = header;
            for i in message_fields(topic) {
                let f = &FIELDS[i];
                let ty = match (f.kind, f.width) {
                    (FieldKind::Bool, _) => "bool".to_string(),
                    (FieldKind::Float, 1) => "float64".to_string(),
                    (FieldKind::Float, n) => format!("float64[{n}]"),
                };
                text.push_str(&format!("{ty} {} # {}\n", f.mcap.key, f.mcap.ros2_comment));
            }
            text
        }
    }
}
