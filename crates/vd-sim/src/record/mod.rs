//! The flight record and its one schema.
//!
//! [`FlightRecord`] holds the samples of one flight, one `Vec` per field. The fields are declared
//! once, in the `flight_record!` invocation below, together with everything the rest of the code
//! needs to know about them: unit, MCAP topic and message field, and the descriptions the MCAP
//! schemas carry. From that one declaration come the struct, the table [`FIELDS`] (one
//! [`FieldSpec`] per field, in record order) and the type-erased accessors
//! ([`FlightRecord::columns`], [`FlightRecord::into_columns`], [`FlightRecord::set_column`]) that
//! the finiteness and length checks, [`FlightRecord::rows`], the MCAP encoder and decoder
//! (`crate::mcap_log`) and the Python bindings (`vdrone._vdrone.FLIGHT_ARRAYS`, the flight dict)
//! are written against. A new field is one new line here; nothing else lists the fields.
//!
//! Every MCAP message of a record topic starts with the sample time `t` (the field `t`, whose topic
//! is `/state`), followed by the fields of that topic in record order ([`message_fields`]).

use serde::Serialize;

use crate::error::{Result, SimError};
use crate::plant::ROTORS;

pub mod metrics;
mod topic;

pub use topic::Topic;

/// What a field holds per sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldKind {
    /// `width` float64 values.
    Float,
    /// One boolean.
    Bool,
}

/// Where a field goes in an MCAP log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct McapField {
    /// The topic whose message carries the field.
    pub topic: Topic,
    /// The field's name in that message.
    pub key: &'static str,
    /// The field's comment in the `ros2msg` schema.
    pub ros2_comment: &'static str,
    /// The field's `description` in the JSON schema.
    pub json_description: &'static str,
}

/// One field of a [`FlightRecord`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldSpec {
    /// Field name (as in the struct, the Python flight dict and `vdrone.Flight`).
    pub name: &'static str,
    /// Values per sample: 1 for a scalar (shape `(N,)`), else the row width (shape `(N, width)`).
    pub width: usize,
    /// What the values are.
    pub kind: FieldKind,
    /// Unit and meaning, as shown to users (e.g. `"m, NED"`).
    pub unit: &'static str,
    /// Its place in an MCAP log.
    pub mcap: McapField,
}

/// One field's samples, type-erased: floats flattened row by row, or booleans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Column<'a> {
    /// `width` floats per sample, row-major.
    Float {
        /// The values, `len() = samples · width`.
        flat: &'a [f64],
        /// Values per sample.
        width: usize,
    },
    /// One boolean per sample.
    Bool(&'a [bool]),
}

impl Column<'_> {
    /// Number of samples.
    pub fn len(&self) -> usize {
        match self {
            Column::Float { flat, width } => flat.len() / width.max(&1),
            Column::Bool(b) => b.len(),
        }
    }

    /// `true` if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One field's samples, owned (the buffers of a record taken over without copying floats).
#[derive(Debug, Clone, PartialEq)]
pub enum OwnedColumn {
    /// `width` floats per sample, row-major.
    Float {
        /// The values, `len() = samples · width`.
        flat: Vec<f64>,
        /// Values per sample.
        width: usize,
    },
    /// One boolean per sample.
    Bool(Vec<bool>),
}

/// A per-sample value type of a record field: `f64`, `[f64; N]` or `bool`.
pub trait Sample: Copy + Default + PartialEq + std::fmt::Debug + Serialize + 'static {
    /// Values per sample.
    const WIDTH: usize;
    /// Float or boolean.
    const KIND: FieldKind;
    /// The samples as a [`Column`].
    fn column(v: &[Self]) -> Column<'_>;
    /// The samples as an [`OwnedColumn`].
    fn into_column(v: Vec<Self>) -> OwnedColumn;
    /// Samples from a column of this type (`None` for another kind or width, or a ragged one).
    fn from_column(c: OwnedColumn) -> Option<Vec<Self>>;
    /// One sample from a value of this type (`None` for another kind or width).
    fn from_value(v: Value<'_>) -> Option<Self>;
}

impl Sample for f64 {
    const WIDTH: usize = 1;
    const KIND: FieldKind = FieldKind::Float;
    fn column(v: &[Self]) -> Column<'_> {
        Column::Float { flat: v, width: 1 }
    }
    fn into_column(v: Vec<Self>) -> OwnedColumn {
        OwnedColumn::Float { flat: v, width: 1 }
    }
    fn from_column(c: OwnedColumn) -> Option<Vec<Self>> {
        match c {
            OwnedColumn::Float { flat, width: 1 } => Some(flat),
            _ => None,
        }
    }
    fn from_value(v: Value<'_>) -> Option<Self> {
        match v {
            Value::Floats(&[x]) => Some(x),
            _ => None,
        }
    }
}

impl<const N: usize> Sample for [f64; N]
where
    [f64; N]: Default + Serialize,
{
    const WIDTH: usize = N;
    const KIND: FieldKind = FieldKind::Float;
    fn column(v: &[Self]) -> Column<'_> {
        Column::Float {
            flat: v.as_flattened(),
            width: N,
        }
    }
    fn into_column(v: Vec<Self>) -> OwnedColumn {
        OwnedColumn::Float {
            flat: v.into_flattened(),
            width: N,
        }
    }
    fn from_column(c: OwnedColumn) -> Option<Vec<Self>> {
        match c {
            OwnedColumn::Float { flat, width } if width == N && flat.len() % N == 0 => Some(
                flat.chunks_exact(N)
                    .map(|row| {
                        let mut a = [0.0; N];
                        a.copy_from_slice(row);
                        a
                    })
                    .collect(),
            ),
            _ => None,
        }
    }
    fn from_value(v: Value<'_>) -> Option<Self> {
        match v {
            Value::Floats(row) => row.try_into().ok(),
            Value::Bool(_) => None,
        }
    }
}

impl Sample for bool {
    const WIDTH: usize = 1;
    const KIND: FieldKind = FieldKind::Bool;
    fn column(v: &[Self]) -> Column<'_> {
        Column::Bool(v)
    }
    fn into_column(v: Vec<Self>) -> OwnedColumn {
        OwnedColumn::Bool(v)
    }
    fn from_column(c: OwnedColumn) -> Option<Vec<Self>> {
        match c {
            OwnedColumn::Bool(b) => Some(b),
            _ => None,
        }
    }
    fn from_value(v: Value<'_>) -> Option<Self> {
        match v {
            Value::Bool(b) => Some(b),
            Value::Floats(_) => None,
        }
    }
}

/// One sample of one field, type-erased.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value<'a> {
    /// The field's floats (exactly `width` of them).
    Floats(&'a [f64]),
    /// A boolean.
    Bool(bool),
}

/// A `Vec<T: Sample>` behind a trait object (how the schema-driven code writes a field).
trait ErasedVec {
    fn set(&mut self, column: OwnedColumn) -> bool;
    fn push(&mut self, value: Value<'_>) -> bool;
}

impl<T: Sample> ErasedVec for Vec<T> {
    fn set(&mut self, column: OwnedColumn) -> bool {
        match T::from_column(column) {
            Some(v) => {
                *self = v;
                true
            }
            None => false,
        }
    }
    fn push(&mut self, value: Value<'_>) -> bool {
        match T::from_value(value) {
            Some(x) => {
                self.push(x);
                true
            }
            None => false,
        }
    }
}

/// Declares [`FlightRecord`], [`FIELDS`] and the per-field accessors from one list of fields.
macro_rules! flight_record {
    ($(
        $(#[doc = $doc:literal])*
        $name:ident: $ty:ty, $unit:literal,
            $topic:ident . $key:literal, $ros2:literal, $json:literal;
    )*) => {
        /// Samples of one flight at `run.log_hz`, one entry per sample in every field (the fields
        /// and their units: [`FIELDS`]).
        #[derive(Debug, Clone, Default, PartialEq, Serialize)]
        pub struct FlightRecord {
            $( $(#[doc = $doc])* pub $name: Vec<$ty>, )*
        }

        /// Number of fields of a [`FlightRecord`].
        pub const FIELD_COUNT: usize = [$(stringify!($name)),*].len();

        /// The schema of a [`FlightRecord`]: one entry per field, in declaration (record) order.
        pub const FIELDS: [FieldSpec; FIELD_COUNT] = [$(
            FieldSpec {
                name: stringify!($name),
                width: <$ty as Sample>::WIDTH,
                kind: <$ty as Sample>::KIND,
                unit: $unit,
                mcap: McapField {
                    topic: Topic::$topic,
                    key: $key,
                    ros2_comment: $ros2,
                    json_description: $json,
                },
            },
        )*];

        impl FlightRecord {
            /// An empty record with room for `samples` samples in every field: filling it up to
            /// that many reallocates nothing (a flight knows its sample count in advance).
            pub fn with_capacity(samples: usize) -> FlightRecord {
                FlightRecord { $( $name: Vec::with_capacity(samples), )* }
            }

            /// Every field's samples, in [`FIELDS`] order.
            pub fn columns(&self) -> [Column<'_>; FIELD_COUNT] {
                [$( Sample::column(&self.$name[..]), )*]
            }

            /// Every field's samples taken over, in [`FIELDS`] order (no float is copied).
            pub fn into_columns(self) -> [OwnedColumn; FIELD_COUNT] {
                [$( Sample::into_column(self.$name), )*]
            }

            /// Field `index` (of [`FIELDS`]) as a type-erased vector.
            fn field_mut(&mut self, index: usize) -> Option<&mut dyn ErasedVec> {
                let mut i = 0usize;
                $(
                    if i == index {
                        return Some(&mut self.$name);
                    }
                    i += 1;
                )*
                let _ = i;
                None
            }

            /// A copy of the samples in `range` (clamped to the samples each field has).
            pub fn rows(&self, range: std::ops::Range<usize>) -> FlightRecord {
                FlightRecord { $( $name: take(&self.$name, &range), )* }
            }
        }
    };
}

fn take<T: Clone>(v: &[T], range: &std::ops::Range<usize>) -> Vec<T> {
    let end = range.end.min(v.len());
    v.get(range.start.min(end)..end)
        .unwrap_or_default()
        .to_vec()
}

flight_record! {
    /// Time (s).
    t: f64, "s",
        State."t", "simulation time (s)", "Simulation time (s)";
    /// True position, NED (m).
    position: [f64; 3], "m, NED",
        State."position", "NED (m)", "Position, NED (m)";
    /// Reference position (m).
    position_ref: [f64; 3], "m, NED",
        Reference."position", "reference position, NED (m)", "Reference position, NED (m)";
    /// True velocity (m/s).
    velocity: [f64; 3], "m/s, NED",
        State."velocity", "NED (m/s)", "Velocity, NED (m/s)";
    /// Reference velocity (m/s).
    velocity_ref: [f64; 3], "m/s, NED",
        Reference."velocity", "reference velocity, NED (m/s)", "Reference velocity, NED (m/s)";
    /// True attitude quaternion `[w, x, y, z]` (body → NED).
    attitude: [f64; 4], "quaternion [w, x, y, z], body FRD → NED",
        State."attitude", "quaternion [w, x, y, z], body -> NED",
        "Attitude quaternion [w, x, y, z], body -> NED";
    /// True Euler angles `[φ, θ, ψ]` (rad).
    euler: [f64; 3], "rad, [roll, pitch, yaw] ZYX",
        State."euler", "[roll, pitch, yaw] (rad)", "Euler angles [roll, pitch, yaw] (rad)";
    /// Desired Euler angles `η_d` (rad).
    euler_ref: [f64; 3], "rad, desired [roll, pitch, yaw]",
        Reference."euler", "desired [roll, pitch, yaw] (rad)",
        "Desired Euler angles [roll, pitch, yaw] (rad)";
    /// True body rate (rad/s).
    body_rate: [f64; 3], "rad/s, FRD",
        State."body_rate", "body angular rate (rad/s)", "Body angular rate (rad/s)";
    /// Collective thrust command `f` (N).
    thrust_command: f64, "N, collective thrust command",
        Control."thrust", "collective thrust command f (N)", "Collective thrust command f (N)";
    /// Desired torque `τ_d` (N m).
    torque_command: [f64; 3], "N m, desired torque",
        Control."torque", "desired torque tau_d, body (N m)", "Desired torque tau_d, body (N m)";
    /// ESC commands `u` (dimensionless).
    throttle: [f64; ROTORS], "dimensionless ESC commands",
        Control."throttle", "ESC commands u (dimensionless)", "ESC commands u (dimensionless)";
    /// Rotor speeds (rad/s).
    rotor_speed: [f64; ROTORS], "rad/s",
        Control."rotor_speed", "rotor speeds (rad/s)", "Rotor speeds (rad/s)";
    /// Bus voltage (V).
    battery_voltage: f64, "V, bus",
        Battery."voltage", "bus voltage (V)", "Bus voltage (V)";
    /// Battery current (A).
    battery_current: f64, "A",
        Battery."current", "battery current (A)", "Battery current (A)";
    /// State of charge (0–1).
    soc: f64, "state of charge, 0–1",
        Battery."soc", "state of charge (0-1)", "State of charge (0-1)";
    /// Pack temperature (°C).
    battery_temperature: f64, "°C",
        Battery."temperature", "pack temperature (degC)", "Pack temperature (degC)";
    /// Pack open-circuit voltage `N·OCV(SoC)` (V).
    battery_ocv: f64, "V, pack open-circuit voltage",
        Battery."ocv", "pack open-circuit voltage N*OCV(SoC) (V)",
        "Pack open-circuit voltage N*OCV(SoC) (V)";
    /// True lift loss `Δf = f_alloc − f_produced` (N).
    lift_loss: f64, "N, true Δf = allocated − produced thrust",
        Observers."lift_loss", "true lift loss, allocated minus produced collective thrust (N)",
        "True lift loss, allocated minus produced collective thrust (N)";
    /// Estimated lift loss along the thrust axis (N): `Δf̂`, `Θᵀ ΔF̂` or 0.
    lift_loss_estimate: f64, "N, Δf̂ (VDO), Θᵀ ΔF̂ (NDO) or 0",
        Observers."lift_loss_estimate", "estimated lift loss along the thrust axis (N)",
        "Estimated lift loss along the thrust axis (N)";
    /// Force-disturbance estimate `ΔF̂` (N, NED).
    force_estimate: [f64; 3], "N, ΔF̂ (NED)",
        Observers."force_estimate", "force-disturbance estimate, NED (N)",
        "Force-disturbance estimate, NED (N)";
    /// True torque disturbance `τ_produced − τ_alloc` (N m).
    torque_disturbance: [f64; 3], "N m, true τ_dis",
        Observers."torque_disturbance", "true, produced minus allocated (N m)",
        "True torque disturbance, produced minus allocated (N m)";
    /// Estimated torque disturbance `τ̂_dis` (N m).
    torque_disturbance_estimate: [f64; 3], "N m, τ̂_dis",
        Observers."torque_disturbance_estimate", "estimated (N m)",
        "Estimated torque disturbance (N m)";
    /// Hover throttle the position loop assumes, `T̂_h = m̂ g / f_max` (dimensionless, fraction of
    /// the full collective thrust `f_max` at `V_ref`): ArduCopter's learnt `MOT_THST_HOVER`, PX4's
    /// hover-thrust estimate, else the nominal `m g / f_max`.
    hover_throttle: f64, "dimensionless, T̂_h = m̂ g / f_max",
        Control."hover_throttle", "hover throttle the position loop assumes, m_hat g / f_max",
        "Hover throttle the position loop assumes, m_hat g / f_max (dimensionless)";
    /// The battery compensation's scale of the normalised thrust and torque (dimensionless; 1
    /// without): PX4's `s`, ArduPilot's `1 / lift_max`.
    battery_scale: f64, "dimensionless, 1 without battery compensation",
        Control."battery_scale", "battery compensation scale, PX4 s or ArduPilot 1/lift_max",
        "Battery compensation scale: PX4 s, ArduPilot 1/lift_max, 1 without (dimensionless)";
    /// Whether the allocation saturated.
    saturated: bool, "bool, allocation saturated",
        Control."saturated", "whether the allocation saturated",
        "Whether the allocation saturated";
}

/// Index in [`FIELDS`] of the sample time `t`.
pub const TIME_FIELD: usize = 0;

/// The fields of a message on `topic`, as indices into [`FIELDS`] in message order: `t` first,
/// then the fields whose topic it is, in record order (empty for the Foxglove topics).
pub fn message_fields(topic: Topic) -> Vec<usize> {
    if !topic.is_record() {
        return Vec::new();
    }
    std::iter::once(TIME_FIELD)
        .chain((0..FIELD_COUNT).filter(|&i| i != TIME_FIELD && FIELDS[i].mcap.topic == topic))
        .collect()
}

/// The index in [`FIELDS`] of the field `name`.
pub fn field_index(name: &str) -> Option<usize> {
    FIELDS.iter().position(|f| f.name == name)
}

impl FlightRecord {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// `true` if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Replaces the samples of field `index` (of [`FIELDS`]); `false` (nothing changed) if there
    /// is no such field or `column` has another kind or width.
    pub fn set_column(&mut self, index: usize, column: OwnedColumn) -> bool {
        self.field_mut(index).is_some_and(|f| f.set(column))
    }

    /// Appends one sample to field `index` (of [`FIELDS`]); `false` (nothing changed) if there is
    /// no such field or `value` has another kind or width.
    pub fn push(&mut self, index: usize, value: Value<'_>) -> bool {
        self.field_mut(index).is_some_and(|f| f.push(value))
    }

    /// Checks that every field has as many samples as `t` (an error names the first that has not).
    pub fn check_lengths(&self) -> Result<()> {
        let n = self.len();
        for (spec, column) in FIELDS.iter().zip(self.columns()) {
            let len = column.len();
            if len != n {
                return Err(SimError::invalid_input(
                    format!("record.{}.len()", spec.name),
                    len,
                    format!("{n} (= record.t.len())"),
                ));
            }
        }
        Ok(())
    }

    /// Checks that every float of every field is finite (an error names field, sample and
    /// component: `record.position[12][2]`).
    pub fn check_finite(&self) -> Result<()> {
        for (spec, column) in FIELDS.iter().zip(self.columns()) {
            let Column::Float { flat, width } = column else {
                continue;
            };
            if let Some(k) = flat.iter().position(|x| !x.is_finite()) {
                let at = if width == 1 {
                    format!("record.{}[{k}]", spec.name)
                } else {
                    format!("record.{}[{}][{}]", spec.name, k / width, k % width)
                };
                return Err(SimError::invalid_input(at, flat[k], "a finite number"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
