//! Encoding samples into the payloads of their log messages ([`MessageEncoder`]), apart from
//! writing them ([`FlightLogWriter`](super::FlightLogWriter)): [`simulate_and_log`] encodes on the
//! flight's thread, so the writer thread only frames, indexes and compresses.
//!
//! CDR is written directly ([`Cdr`]: XCDR1 little-endian, alignment relative to the end of the
//! 4-byte encapsulation header), byte for byte what the `cdr` crate's serde serializer writes for
//! the message types of [`super::messages`] (a test compares the two on every topic); JSON goes
//! through serde (`serde_json`).
//!
//! [`simulate_and_log`]: super::simulate_and_log

use std::ops::Range;
use std::path::{Path, PathBuf};

use nalgebra::UnitQuaternion;
use serde::Serialize;

use super::messages::{
    BatteryState, FrameTransform, Header, POWER_SUPPLY_HEALTH_UNKNOWN,
    POWER_SUPPLY_STATUS_DISCHARGING, POWER_SUPPLY_TECHNOLOGY_LIPO, Pose, PoseInFrame, Quat,
    RecordMessage, RosTime, Time, Vec3, all_message_fields,
};
use super::{BODY_FRAME, LogEncoding, MAX_LOG_TIME, Topic, WORLD_FRAME, mcap_err};
use crate::config::SimConfig;
use crate::error::{Result, SimError};
use crate::record::{Column, FIELDS, FlightRecord};

/// Log time of a sample at `t` (s): nanoseconds, rounded.
fn nanos(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

/// The record's checks before anything of `rows` is written: equal lengths, finite values, `t` in
/// range (errors name the sample by its index in `r`).
pub(super) fn check_rows(r: &FlightRecord, rows: &Range<usize>) -> Result<()> {
    r.check_lengths()?;
    let n = r.len();
    if rows.start > rows.end || rows.end > n {
        return Err(SimError::invalid_input(
            "rows",
            format!("{rows:?}"),
            format!("a range within the record's {n} samples"),
        ));
    }
    for (spec, column) in FIELDS.iter().zip(r.columns()) {
        let Column::Float { flat, width } = column else {
            continue;
        };
        let from = rows.start * width;
        if let Some(k) = flat[from..rows.end * width]
            .iter()
            .position(|x| !x.is_finite())
        {
            let k = from + k;
            let at = if width == 1 {
                format!("record.{}[{k}]", spec.name)
            } else {
                format!("record.{}[{}][{}]", spec.name, k / width, k % width)
            };
            return Err(SimError::invalid_input(at, flat[k], "a finite number"));
        }
    }
    if let Some(i) = r.t[rows.clone()]
        .iter()
        .position(|t| !(0.0..MAX_LOG_TIME).contains(t))
    {
        let i = rows.start + i;
        return Err(SimError::invalid_input(
            format!("record.t[{i}]"),
            r.t[i],
            "0 <= t < 2^31 s",
        ));
    }
    Ok(())
}

/// The order of a sample's messages in the log: the Foxglove poses, `/battery_state`, then the
/// record topics.
pub(crate) const SAMPLE_ORDER: [Topic; 9] = [
    Topic::Tf,
    Topic::Pose,
    Topic::ReferencePose,
    Topic::BatteryState,
    Topic::State,
    Topic::Reference,
    Topic::Control,
    Topic::Battery,
    Topic::Observers,
];

/// The messages of consecutive samples, encoded: per sample one payload per topic, in
/// [`SAMPLE_ORDER`].
#[derive(Debug, Default)]
pub(crate) struct EncodedBatch {
    /// The flight's index of the first sample (its message sequence number).
    pub first: usize,
    /// Log (and publish) time of each sample (ns).
    pub log_times: Vec<u64>,
    /// The payloads, back to back.
    pub data: Vec<u8>,
    /// The end of each payload in `data`: `SAMPLE_ORDER.len()` per sample.
    pub ends: Vec<usize>,
}

impl EncodedBatch {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.log_times.len()
    }

    /// The payloads of sample `i`, in [`SAMPLE_ORDER`].
    pub fn sample(&self, i: usize) -> impl Iterator<Item = &[u8]> {
        let n = SAMPLE_ORDER.len();
        let start = if i == 0 { 0 } else { self.ends[i * n - 1] };
        self.ends[i * n..(i + 1) * n].iter().scan(start, |s, &e| {
            let p = &self.data[*s..e];
            *s = e;
            Some(p)
        })
    }
}

/// Encodes samples of a flight flown with a given config into the payloads of its log.
#[derive(Debug, Clone)]
pub(crate) struct MessageEncoder {
    /// The log's path (for error messages).
    path: PathBuf,
    encoding: LogEncoding,
    fields: [Vec<usize>; Topic::ALL.len()],
    /// `battery.capacity_ah` and `battery.cells` (for `/battery_state`).
    pack: (f64, u32),
}

impl MessageEncoder {
    /// The encoder of the log at `path` of a flight flown with `config`.
    pub fn new(path: &Path, config: &SimConfig) -> Self {
        Self {
            path: path.to_path_buf(),
            encoding: config.run.log_encoding,
            fields: all_message_fields(),
            pack: (config.battery.capacity_ah, config.battery.cells),
        }
    }

    /// The messages of samples `rows` of `record`, the first of which is sample `first` of the
    /// flight. Fails if the record's fields differ in length, or hold a non-finite value or a `t`
    /// out of range in `rows`.
    pub fn encode(
        &self,
        record: &FlightRecord,
        rows: Range<usize>,
        first: usize,
    ) -> Result<EncodedBatch> {
        check_rows(record, &rows)?;
        let n = rows.len();
        let mut batch = EncodedBatch {
            first,
            log_times: Vec::with_capacity(n),
            // a CDR sample is ≈ 930 bytes, a JSON one ≈ 3.1 KB
            data: Vec::with_capacity(
                n * match self.encoding {
                    LogEncoding::Cdr => 1024,
                    LogEncoding::Json => 3200,
                },
            ),
            ends: Vec::with_capacity(n * SAMPLE_ORDER.len()),
        };
        for i in rows.clone() {
            batch.log_times.push(nanos(record.t[i]));
        }
        match self.encoding {
            LogEncoding::Cdr => self.encode_cdr(record, rows, &mut batch),
            LogEncoding::Json => self.encode_serde(record, rows, false, &mut batch)?,
        }
        Ok(batch)
    }

    /// CDR, written directly.
    fn encode_cdr(&self, r: &FlightRecord, rows: Range<usize>, batch: &mut EncodedBatch) {
        let columns = r.columns();
        let (capacity, cells) = self.pack;
        let out = &mut batch.data;
        for (k, i) in rows.enumerate() {
            let ns = batch.log_times[k];
            // t < 2^31 s (checked), so both fit
            let (sec, nsec) = ((ns / 1_000_000_000) as i32, (ns % 1_000_000_000) as u32);
            let (q, er) = (r.attitude[i], r.euler_ref[i]);
            let orientation = [q[1], q[2], q[3], q[0]];
            // /tf
            let mut c = Cdr::begin(out);
            c.stamp(sec, nsec);
            c.str(WORLD_FRAME);
            c.str(BODY_FRAME);
            c.f64s(&r.position[i]);
            c.f64s(&orientation);
            batch.ends.push(out.len());
            // /pose
            let mut c = Cdr::begin(out);
            c.stamp(sec, nsec);
            c.str(WORLD_FRAME);
            c.f64s(&r.position[i]);
            c.f64s(&orientation);
            batch.ends.push(out.len());
            // /reference/pose
            let qr = UnitQuaternion::from_euler_angles(er[0], er[1], er[2]);
            let mut c = Cdr::begin(out);
            c.stamp(sec, nsec);
            c.str(WORLD_FRAME);
            c.f64s(&r.position_ref[i]);
            c.f64s(&[qr.i, qr.j, qr.k, qr.w]);
            batch.ends.push(out.len());
            // /battery_state (as `emit_battery_state`)
            let soc = r.soc[i];
            let mut c = Cdr::begin(out);
            c.stamp(sec, nsec);
            c.str(BODY_FRAME);
            for v in [
                r.battery_voltage[i] as f32,
                r.battery_temperature[i] as f32,
                -r.battery_current[i] as f32,
                (soc * capacity) as f32,
                capacity as f32,
                capacity as f32,
                soc as f32,
            ] {
                c.f32(v);
            }
            c.u8(POWER_SUPPLY_STATUS_DISCHARGING);
            c.u8(POWER_SUPPLY_HEALTH_UNKNOWN);
            c.u8(POWER_SUPPLY_TECHNOLOGY_LIPO);
            c.bool(true);
            for _ in 0..2 {
                // cell_voltage, cell_temperature
                c.u32(cells);
                for _ in 0..cells {
                    c.f32(f32::NAN);
                }
            }
            c.str(""); // location
            c.str(""); // serial_number
            batch.ends.push(out.len());
            // the record topics
            for topic in Topic::ALL.into_iter().filter(|t| t.is_record()) {
                let mut c = Cdr::begin(out);
                for &f in &self.fields[topic.index()] {
                    match columns[f] {
                        Column::Float { flat, width } => {
                            c.f64s(&flat[i * width..(i + 1) * width]);
                        }
                        Column::Bool(b) => c.bool(b[i]),
                    }
                }
                batch.ends.push(out.len());
            }
        }
    }

    /// Through serde: the message structs of [`super::messages`], as JSON or (`cdr`, the
    /// reference of [`Self::encode_cdr`]'s test) as CDR.
    fn encode_serde(
        &self,
        record: &FlightRecord,
        rows: Range<usize>,
        cdr: bool,
        batch: &mut EncodedBatch,
    ) -> Result<()> {
        let path = self.path.as_path();
        let (data, ends) = (&mut batch.data, &mut batch.ends);
        let mut emit = |value: &dyn erased::Ser| -> Result<()> {
            if cdr {
                value.to_cdr(data)
            } else {
                value.to_json(data)
            }
            .map_err(|e| mcap_err(path, e))?;
            ends.push(data.len());
            Ok(())
        };
        let columns = record.columns();
        for (k, i) in rows.enumerate() {
            let ns = batch.log_times[k];
            // t < 2^31 s (checked), so both fit
            let (sec, nsec) = ((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32);
            if cdr {
                let stamp = RosTime {
                    sec: sec as i32,
                    nanosec: nsec,
                };
                emit_poses(&mut emit, record, i, &stamp)?;
                emit_battery_state(&mut emit, record, i, &stamp, self.pack)?;
            } else {
                let stamp = Time { sec, nsec };
                emit_poses(&mut emit, record, i, &stamp)?;
                emit_battery_state(&mut emit, record, i, &stamp, self.pack)?;
            }
            for topic in Topic::ALL.into_iter().filter(|t| t.is_record()) {
                let message = RecordMessage {
                    topic,
                    fields: &self.fields[topic.index()],
                    columns: &columns,
                    index: i,
                };
                emit(&message)?;
            }
        }
        Ok(())
    }
}

/// One CDR message being written (XCDR1, little-endian): the encapsulation header `00 01 00 00`,
/// then each value aligned to its size relative to the end of the header, as the `cdr` crate.
struct Cdr<'a> {
    out: &'a mut Vec<u8>,
    /// Where the body starts in `out`.
    body: usize,
}

impl<'a> Cdr<'a> {
    fn begin(out: &'a mut Vec<u8>) -> Self {
        out.extend_from_slice(&[0, 1, 0, 0]);
        let body = out.len();
        Self { out, body }
    }

    fn align(&mut self, n: usize) {
        let pad = (self.body.wrapping_sub(self.out.len())) & (n - 1);
        self.out.resize(self.out.len() + pad, 0);
    }

    fn f64s(&mut self, v: &[f64]) {
        self.align(8);
        for x in v {
            self.out.extend_from_slice(&x.to_le_bytes());
        }
    }

    fn f32(&mut self, v: f32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    fn u32(&mut self, v: u32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    fn u8(&mut self, v: u8) {
        self.out.push(v);
    }

    fn bool(&mut self, v: bool) {
        self.out.push(u8::from(v));
    }

    /// `builtin_interfaces/Time`: `int32 sec`, `uint32 nanosec`.
    fn stamp(&mut self, sec: i32, nanosec: u32) {
        self.align(4);
        self.out.extend_from_slice(&sec.to_le_bytes());
        self.out.extend_from_slice(&nanosec.to_le_bytes());
    }

    /// A string: its length with the terminating NUL (`uint32`), the bytes, the NUL.
    fn str(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.out.extend_from_slice(s.as_bytes());
        self.out.push(0);
    }
}

fn vec3(p: [f64; 3]) -> Vec3 {
    Vec3 {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

/// The Foxglove topics of sample `i` (`/tf`, `/pose`, `/reference/pose`), with timestamp `stamp`
/// in the encoding's time type.
fn emit_poses<Ts: Serialize>(
    emit: &mut impl FnMut(&dyn erased::Ser) -> Result<()>,
    r: &FlightRecord,
    i: usize,
    stamp: &Ts,
) -> Result<()> {
    let (q, er) = (r.attitude[i], r.euler_ref[i]);
    let position = vec3(r.position[i]);
    let orientation = Quat {
        x: q[1],
        y: q[2],
        z: q[3],
        w: q[0],
    };
    emit(&FrameTransform {
        timestamp: stamp,
        parent_frame_id: WORLD_FRAME,
        child_frame_id: BODY_FRAME,
        translation: position,
        rotation: orientation,
    })?;
    emit(&PoseInFrame {
        timestamp: stamp,
        frame_id: WORLD_FRAME,
        pose: Pose {
            position,
            orientation,
        },
    })?;
    let qr = UnitQuaternion::from_euler_angles(er[0], er[1], er[2]);
    emit(&PoseInFrame {
        timestamp: stamp,
        frame_id: WORLD_FRAME,
        pose: Pose {
            position: vec3(r.position_ref[i]),
            orientation: Quat {
                x: qr.i,
                y: qr.j,
                z: qr.k,
                w: qr.w,
            },
        },
    })
}

/// `/battery_state` of sample `i`: `sensor_msgs/msg/BatteryState` from the record's battery
/// fields and the pack's (capacity A h, cells).
fn emit_battery_state<Ts: Serialize>(
    emit: &mut impl FnMut(&dyn erased::Ser) -> Result<()>,
    r: &FlightRecord,
    i: usize,
    stamp: &Ts,
    (capacity, cells): (f64, u32),
) -> Result<()> {
    let soc = r.soc[i];
    emit(&BatteryState {
        header: Header {
            stamp,
            frame_id: BODY_FRAME,
        },
        voltage: r.battery_voltage[i] as f32,
        temperature: r.battery_temperature[i] as f32,
        current: -r.battery_current[i] as f32,
        charge: (soc * capacity) as f32,
        capacity: capacity as f32,
        design_capacity: capacity as f32,
        percentage: soc as f32,
        power_supply_status: POWER_SUPPLY_STATUS_DISCHARGING,
        power_supply_health: POWER_SUPPLY_HEALTH_UNKNOWN,
        power_supply_technology: POWER_SUPPLY_TECHNOLOGY_LIPO,
        present: true,
        cell_voltage: vec![f32::NAN; cells as usize],
        cell_temperature: vec![f32::NAN; cells as usize],
        location: "",
        serial_number: "",
    })
}

/// Object-safe serialisation of the message types (so `emit` takes any of them).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::ControllerKind;
    use crate::flight::{RunHooks, simulate};

    /// The direct CDR writer gives the `cdr` crate's bytes on every topic, for packs of an odd
    /// and an even number of cells (the alignment after the cell arrays differs).
    #[test]
    fn direct_cdr_is_the_serde_encoding() {
        let mut config = SimConfig::paper();
        config.scenario.duration = 1.5;
        let flight = simulate(&config, ControllerKind::Vdo, RunHooks::default()).unwrap();
        let r = &flight.record;
        assert!(r.len() > 100);
        for cells in [6, 7, 0] {
            config.battery.cells = cells;
            let enc = MessageEncoder::new(Path::new("x.mcap"), &config);
            for rows in [0..r.len(), 17..60] {
                let direct = enc.encode(r, rows.clone(), 5).unwrap();
                let mut serde = EncodedBatch {
                    log_times: direct.log_times.clone(),
                    ..Default::default()
                };
                enc.encode_serde(r, rows.clone(), true, &mut serde).unwrap();
                assert_eq!(direct.ends, serde.ends, "cells {cells}");
                assert_eq!(direct.data, serde.data, "cells {cells}");
                assert_eq!(direct.len(), rows.len());
                assert_eq!(direct.first, 5);
                let s: Vec<&[u8]> = direct.sample(3).collect();
                assert_eq!(s.len(), SAMPLE_ORDER.len());
                assert_eq!(
                    s.concat().len(),
                    direct.ends[4 * 9 - 1] - direct.ends[3 * 9 - 1]
                );
            }
        }
    }

    #[test]
    fn checks_name_the_sample_of_the_flight() {
        let mut config = SimConfig::paper();
        config.scenario.duration = 0.5;
        let mut flight = simulate(&config, ControllerKind::Vdo, RunHooks::default()).unwrap();
        let enc = MessageEncoder::new(Path::new("x.mcap"), &config);
        flight.record.position[20][1] = f64::INFINITY;
        assert!(enc.encode(&flight.record, 0..10, 0).is_ok());
        let e = enc
            .encode(&flight.record, 10..30, 10)
            .unwrap_err()
            .to_string();
        assert!(e.contains("record.position[20][1]"), "{e}");
        assert!(enc.encode(&flight.record, 10..1000, 10).is_err());
    }
}
