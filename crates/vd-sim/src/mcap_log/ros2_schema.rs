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
