//! JSON Schemas of the topics of a [`LogEncoding::Json`](super::LogEncoding) log. Foxglove's
//! messages are spelled out; the `vdrone.*` ones are generated from the record schema
//! ([`crate::record::FIELDS`]).

use serde_json::{Map, Value, json};

use super::Topic;
use crate::record::{FIELDS, FieldKind, message_fields};

fn object(title: &str, description: &str, properties: Map<String, Value>) -> Value {
    let required: Vec<String> = properties.keys().cloned().collect();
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

fn properties(value: Value) -> Map<String, Value> {
    match value {
        Value::Object(m) => m,
        _ => Map::new(),
    }
}

/// The JSON Schema of `topic` ([`Topic::json_schema_name`]).
pub fn json_schema(topic: Topic) -> Value {
    let (name, description) = (topic.json_schema_name(), topic.description());
    match topic {
        Topic::Tf => object(
            name,
            description,
            properties(json!({
                "timestamp": time_schema(),
                "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
                "child_frame_id": {"type": "string", "description": "Name of the child frame"},
                "translation": vector3_schema("Translation component of the transform (m)"),
                "rotation": quaternion_schema("Rotation component of the transform"),
            })),
        ),
        Topic::Pose | Topic::ReferencePose => object(
            name,
            description,
            properties(json!({
                "timestamp": time_schema(),
                "frame_id": {"type": "string", "description": "Frame of reference for pose position and orientation"},
                "pose": pose_schema(),
            })),
        ),
        Topic::BatteryState => {
            let number = |d: &str| json!({"type": "number", "description": d});
            let integer = |d: &str| json!({"type": "integer", "minimum": 0, "maximum": 255, "description": d});
            let floats = |d: &str| json!({"type": "array", "items": {"type": ["number", "null"]}, "description": d});
            object(
                name,
                description,
                properties(json!({
                    "header": {
                        "type": "object",
                        "properties": {"stamp": time_schema(), "frame_id": {"type": "string"}},
                        "required": ["stamp", "frame_id"],
                    },
                    "voltage": number("Bus voltage (V)"),
                    "temperature": number("Pack temperature (degC)"),
                    "current": number("Current (A), negative when discharging"),
                    "charge": number("Remaining charge (Ah)"),
                    "capacity": number("Capacity (Ah)"),
                    "design_capacity": number("Design capacity (Ah)"),
                    "percentage": number("State of charge (0-1)"),
                    "power_supply_status": integer("sensor_msgs/BatteryState POWER_SUPPLY_STATUS_*"),
                    "power_supply_health": integer("sensor_msgs/BatteryState POWER_SUPPLY_HEALTH_*"),
                    "power_supply_technology": integer("sensor_msgs/BatteryState POWER_SUPPLY_TECHNOLOGY_*"),
                    "present": {"type": "boolean"},
                    "cell_voltage": floats("Cell voltages (V; null: not simulated per cell)"),
                    "cell_temperature": floats("Cell temperatures (degC; null: not simulated per cell)"),
                    "location": {"type": "string"},
                    "serial_number": {"type": "string"},
                })),
            )
        }
        _ => {
            let mut props = Map::new();
            for i in message_fields(topic) {
                let f = &FIELDS[i];
                let d = f.mcap.json_description;
                let schema = match (f.kind, f.width) {
                    (FieldKind::Bool, _) => json!({"type": "boolean", "description": d}),
                    (FieldKind::Float, 1) => json!({"type": "number", "description": d}),
                    (FieldKind::Float, n) => json!({
                        "type": "array",
                        "items": {"type": "number"},
                        "minItems": n,
                        "maxItems": n,
                        "description": d,
                    }),
                };
                props.insert(f.mcap.key.to_string(), schema);
            }
            object(name, description, props)
        }
    }
}
