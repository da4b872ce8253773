//! The message types of a flight log and their encoding.
//!
//! The Foxglove messages (`/tf`, `/pose`, `/reference/pose`) are serde structs. The `vdrone_msgs`
//! messages are not declared as structs at all: [`RecordMessage`] serialises sample `i` of a record
//! on a topic from the record schema, and [`decode_record_message`] reads one back into the record
//! — the same field order (`t`, then the topic's fields, [`message_fields`]) for CDR and JSON.

use std::fmt;

use serde::de::{self, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::ser::{SerializeStruct, SerializeTuple, Serializer};
use serde::{Deserialize, Serialize};

use super::{LogEncoding, Topic};
use crate::record::{Column, FIELDS, FieldKind, FlightRecord, Value, message_fields};

/// Foxglove's JSON timestamp.
#[derive(Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: u32,
    /// Nanoseconds.
    pub nsec: u32,
}

/// ROS 2 `builtin_interfaces/Time`.
#[derive(Serialize)]
pub struct RosTime {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds.
    pub nanosec: u32,
}

/// `geometry_msgs/Vector3` / `foxglove.Vector3` (m).
#[derive(Serialize, Clone, Copy)]
pub struct Vec3 {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// z (m).
    pub z: f64,
}

/// `geometry_msgs/Quaternion` / `foxglove.Quaternion` (`x, y, z, w` order).
#[derive(Serialize, Clone, Copy)]
pub struct Quat {
    /// i component.
    pub x: f64,
    /// j component.
    pub y: f64,
    /// k component.
    pub z: f64,
    /// Real part.
    pub w: f64,
}

/// `foxglove_msgs/msg/FrameTransform`.
#[derive(Serialize)]
pub struct FrameTransform<'a, Ts> {
    /// Time stamp.
    pub timestamp: &'a Ts,
    /// Parent frame.
    pub parent_frame_id: &'static str,
    /// Child frame.
    pub child_frame_id: &'static str,
    /// Translation (m).
    pub translation: Vec3,
    /// Rotation.
    pub rotation: Quat,
}

/// `geometry_msgs/Pose`.
#[derive(Serialize)]
pub struct Pose {
    /// Position (m).
    pub position: Vec3,
    /// Orientation.
    pub orientation: Quat,
}

/// `foxglove_msgs/msg/PoseInFrame`.
#[derive(Serialize)]
pub struct PoseInFrame<'a, Ts> {
    /// Time stamp.
    pub timestamp: &'a Ts,
    /// Frame of the pose.
    pub frame_id: &'static str,
    /// The pose.
    pub pose: Pose,
}

/// `std_msgs/Header`.
#[derive(Serialize)]
pub struct Header<'a, Ts> {
    /// Time stamp.
    pub stamp: &'a Ts,
    /// Frame of the data.
    pub frame_id: &'static str,
}

/// `sensor_msgs/msg/BatteryState` (ROS 2): the pack as generic ROS 2 tools expect it. Figures the
/// simulator does not have are NaN, as the message definition asks.
#[derive(Serialize)]
pub struct BatteryState<'a, Ts> {
    /// Header (frame `base_link`).
    pub header: Header<'a, Ts>,
    /// Bus voltage (V).
    pub voltage: f32,
    /// Pack temperature (°C).
    pub temperature: f32,
    /// Current (A), negative when discharging (the ROS convention; the record's is positive).
    pub current: f32,
    /// Remaining charge, SoC · capacity (A h).
    pub charge: f32,
    /// Capacity (A h).
    pub capacity: f32,
    /// Design capacity (A h).
    pub design_capacity: f32,
    /// State of charge, 0–1.
    pub percentage: f32,
    /// `POWER_SUPPLY_STATUS_DISCHARGING` (2).
    pub power_supply_status: u8,
    /// `POWER_SUPPLY_HEALTH_UNKNOWN` (0).
    pub power_supply_health: u8,
    /// `POWER_SUPPLY_TECHNOLOGY_LIPO` (3).
    pub power_supply_technology: u8,
    /// Always `true`.
    pub present: bool,
    /// One NaN per cell (the cells are not simulated individually).
    pub cell_voltage: Vec<f32>,
    /// One NaN per cell.
    pub cell_temperature: Vec<f32>,
    /// Empty.
    pub location: &'static str,
    /// Empty.
    pub serial_number: &'static str,
}

/// `power_supply_status` of a discharging pack.
pub const POWER_SUPPLY_STATUS_DISCHARGING: u8 = 2;
/// `power_supply_health` when unknown.
pub const POWER_SUPPLY_HEALTH_UNKNOWN: u8 = 0;
/// `power_supply_technology` of a LiPo pack.
pub const POWER_SUPPLY_TECHNOLOGY_LIPO: u8 = 3;

/// A fixed-size float array, serialised as a tuple (CDR: no length prefix; JSON: an array).
struct Fixed<'a>(&'a [f64]);

impl Serialize for Fixed<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(self.0.len())?;
        for x in self.0 {
            t.serialize_element(x)?;
        }
        t.end()
    }
}

/// Sample `index` of a record on a `vdrone_msgs` topic, serialisable in either encoding.
pub struct RecordMessage<'a> {
    /// The topic (a record topic).
    pub topic: Topic,
    /// Its fields ([`message_fields`]).
    pub fields: &'a [usize],
    /// The record's columns ([`FlightRecord::columns`]).
    pub columns: &'a [Column<'a>],
    /// The sample.
    pub index: usize,
}

impl Serialize for RecordMessage<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_struct(self.topic.json_schema_name(), self.fields.len())?;
        let i = self.index;
        for &f in self.fields {
            let key = FIELDS[f].mcap.key;
            match self.columns.get(f) {
                Some(Column::Float { flat, width: 1 }) => m.serialize_field(key, &flat[i])?,
                Some(Column::Float { flat, width }) => {
                    m.serialize_field(key, &Fixed(&flat[i * width..(i + 1) * width]))?
                }
                Some(Column::Bool(b)) => m.serialize_field(key, &b[i])?,
                None => return Err(serde::ser::Error::custom("no such field")),
            }
        }
        m.end()
    }
}

/// One decoded field value.
enum Cell {
    Floats(Vec<f64>),
    Bool(bool),
}

/// Decodes one field of the schema.
struct CellSeed(usize);

impl<'de> DeserializeSeed<'de> for CellSeed {
    type Value = Cell;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Cell, D::Error> {
        let f = &FIELDS[self.0];
        match (f.kind, f.width) {
            (FieldKind::Bool, _) => bool::deserialize(d).map(Cell::Bool),
            (FieldKind::Float, 1) => f64::deserialize(d).map(|x| Cell::Floats(vec![x])),
            (FieldKind::Float, n) => d.deserialize_tuple(n, FloatsVisitor(n)).map(Cell::Floats),
        }
    }
}

struct FloatsVisitor(usize);

impl<'de> Visitor<'de> for FloatsVisitor {
    type Value = Vec<f64>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "an array of {} numbers", self.0)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<f64>, A::Error> {
        let mut out = Vec::with_capacity(self.0);
        for k in 0..self.0 {
            out.push(
                seq.next_element()?
                    .ok_or_else(|| de::Error::invalid_length(k, &self))?,
            );
        }
        if seq.next_element::<IgnoredAny>()?.is_some() {
            return Err(de::Error::invalid_length(self.0 + 1, &self));
        }
        Ok(out)
    }
}

/// Decodes a whole message: a sequence (CDR) or a map by key (JSON) of the topic's fields.
struct MessageSeed<'a> {
    fields: &'a [usize],
    json: bool,
}

impl<'de> DeserializeSeed<'de> for MessageSeed<'_> {
    type Value = Vec<Cell>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Vec<Cell>, D::Error> {
        if self.json {
            d.deserialize_map(self)
        } else {
            d.deserialize_tuple(self.fields.len(), self)
        }
    }
}

impl<'de> Visitor<'de> for MessageSeed<'_> {
    type Value = Vec<Cell>;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "a message of {} fields", self.fields.len())
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<Cell>, A::Error> {
        let mut out = Vec::with_capacity(self.fields.len());
        for (k, &f) in self.fields.iter().enumerate() {
            out.push(
                seq.next_element_seed(CellSeed(f))?
                    .ok_or_else(|| de::Error::invalid_length(k, &self))?,
            );
        }
        Ok(out)
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Vec<Cell>, A::Error> {
        let mut slots: Vec<Option<Cell>> = self.fields.iter().map(|_| None).collect();
        while let Some(key) = map.next_key::<String>()? {
            match self.fields.iter().position(|&f| FIELDS[f].mcap.key == key) {
                Some(p) => slots[p] = Some(map.next_value_seed(CellSeed(self.fields[p]))?),
                None => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        slots
            .into_iter()
            .zip(self.fields)
            .map(|(s, &f)| s.ok_or_else(|| de::Error::missing_field(FIELDS[f].mcap.key)))
            .collect()
    }
}

/// Decodes one message of `topic` (fields `fields` = [`message_fields`]`(topic)`) and appends its
/// values to `record`. The sample time `t` is taken from `/state` only.
pub fn decode_record_message(
    record: &mut FlightRecord,
    topic: Topic,
    fields: &[usize],
    encoding: LogEncoding,
    data: &[u8],
) -> Result<(), String> {
    let seed = MessageSeed {
        fields,
        json: encoding == LogEncoding::Json,
    };
    let cells = match encoding {
        LogEncoding::Json => {
            let mut de = serde_json::Deserializer::from_slice(data);
            let cells = seed.deserialize(&mut de).map_err(|e| e.to_string())?;
            de.end().map_err(|e| e.to_string())?;
            cells
        }
        LogEncoding::Cdr => decode_cdr(seed, data)?,
    };
    for (&f, cell) in fields.iter().zip(cells) {
        if f == crate::record::TIME_FIELD && topic != Topic::State {
            continue;
        }
        let ok = match cell {
            Cell::Floats(v) => record.push(f, Value::Floats(&v)),
            Cell::Bool(b) => record.push(f, Value::Bool(b)),
        };
        if !ok {
            return Err(format!("field `{}` has the wrong type", FIELDS[f].mcap.key));
        }
    }
    Ok(())
}

/// CDR: the 4-byte encapsulation header (plain CDR, either byte order), then the fields.
fn decode_cdr(seed: MessageSeed<'_>, data: &[u8]) -> Result<Vec<Cell>, String> {
    let (header, body) = data
        .split_at_checked(4)
        .ok_or_else(|| "a message shorter than the CDR header".to_string())?;
    let err = |e: cdr::Error| e.to_string();
    match header[1] {
        0 | 2 => {
            let mut de = cdr::Deserializer::<_, _, cdr::BigEndian>::new(body, cdr::Infinite);
            seed.deserialize(&mut de).map_err(err)
        }
        1 | 3 => {
            let mut de = cdr::Deserializer::<_, _, cdr::LittleEndian>::new(body, cdr::Infinite);
            seed.deserialize(&mut de).map_err(err)
        }
        _ => Err(cdr::Error::InvalidEncapsulation.to_string()),
    }
}

/// The fields of every topic, indexed by [`Topic::index`].
pub fn all_message_fields() -> [Vec<usize>; Topic::ALL.len()] {
    Topic::ALL.map(message_fields)
}
