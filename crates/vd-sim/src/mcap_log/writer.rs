//! Writing flight logs: [`write_flight`] (a finished flight), [`FlightLogWriter`] (incrementally)
//! and [`simulate_logged`] (fly and log at once).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use nalgebra::UnitQuaternion;
use serde::Serialize;

use super::json_schema::json_schema;
use super::messages::{
    BatteryState, FrameTransform, Header, POWER_SUPPLY_HEALTH_UNKNOWN,
    POWER_SUPPLY_STATUS_DISCHARGING, POWER_SUPPLY_TECHNOLOGY_LIPO, Pose, PoseInFrame, Quat,
    RecordMessage, RosTime, Time, Vec3, all_message_fields,
};
use super::ros2_schema::ros2_schema;
use super::{BODY_FRAME, LogEncoding, MAX_LOG_TIME, Topic, WORLD_FRAME, mcap_err, partial_path};
use crate::error::{Result, SimError};
use crate::record::FlightRecord;
use crate::runner::{Flight, RunHooks, simulate};
use crate::{ControllerKind, SimConfig};

/// Log time of a sample at `t` (s): nanoseconds, rounded.
fn nanos(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

/// The record's checks before anything is written: equal lengths, finite values, `t` in range.
fn check_record(r: &FlightRecord) -> Result<()> {
    r.check_lengths()?;
    r.check_finite()?;
    if let Some(i) = r.t.iter().position(|t| !(0.0..MAX_LOG_TIME).contains(t)) {
        return Err(SimError::invalid_input(
            format!("record.t[{i}]"),
            r.t[i],
            "0 <= t < 2^31 s",
        ));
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
    check_record(&flight.record)?;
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
    channels: [u16; Topic::ALL.len()],
    fields: [Vec<usize>; Topic::ALL.len()],
    written: usize,
    buf: Vec<u8>,
    /// `battery.capacity_ah` and `battery.cells` (for `/battery_state`).
    pack: (f64, u32),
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
            channels: [0; Topic::ALL.len()],
            fields: all_message_fields(),
            written: 0,
            buf: Vec::with_capacity(512),
            pack: (config.battery.capacity_ah, config.battery.cells),
        };
        // from here on, an error drops `log`, which removes the partial file
        let err = |e: mcap::McapError| mcap_err(path, e);
        let (profile, schema_encoding, message_encoding) = match encoding {
            LogEncoding::Cdr => ("ros2", "ros2msg", "cdr"),
            LogEncoding::Json => ("", "jsonschema", "json"),
        };
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            .compression_threads(0)
            .profile(profile);
        let w = log
            .writer
            .insert(options.create(BufWriter::new(file)).map_err(err)?);
        let mut schema_ids: BTreeMap<&str, u16> = BTreeMap::new();
        for topic in Topic::ALL {
            let name = match encoding {
                LogEncoding::Cdr => topic.ros2_schema_name(),
                LogEncoding::Json => topic.json_schema_name(),
            };
            let id = match schema_ids.get(name) {
                Some(id) => *id,
                None => {
                    let text = match encoding {
                        LogEncoding::Cdr => ros2_schema(topic).into_bytes(),
                        LogEncoding::Json => serde_json::to_vec(&json_schema(topic))
                            .map_err(|e| mcap_err(path, e))?,
                    };
                    let id = w.add_schema(name, schema_encoding, &text).map_err(err)?;
                    schema_ids.insert(name, id);
                    id
                }
            };
            log.channels[topic.index()] = w
                .add_channel(id, topic.name(), message_encoding, &BTreeMap::new())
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
        check_record(record)?;
        let path = self.path.as_path();
        let err = |e: mcap::McapError| mcap_err(path, e);
        let (encoding, channels, fields, pack) =
            (self.encoding, self.channels, &self.fields, self.pack);
        let (Some(w), buf) = (self.writer.as_mut(), &mut self.buf) else {
            return Err(mcap_err(path, "the log is already finished"));
        };
        let mut emit = |topic: Topic, i: usize, ns: u64, value: &dyn erased::Ser| -> Result<()> {
            buf.clear();
            match encoding {
                LogEncoding::Cdr => value.to_cdr(buf),
                LogEncoding::Json => value.to_json(buf),
            }
            .map_err(|e| mcap_err(path, e))?;
            w.write_to_known_channel(
                &MessageHeader {
                    channel_id: channels[topic.index()],
                    sequence: (first_index + i) as u32,
                    log_time: ns,
                    publish_time: ns,
                },
                buf,
            )
            .map_err(err)
        };
        let columns = record.columns();
        for i in 0..record.len() {
            let ns = nanos(record.t[i]);
            // t < 2^31 s (checked), so both fit
            let (sec, nsec) = ((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32);
            match encoding {
                LogEncoding::Cdr => {
                    let stamp = RosTime {
                        sec: sec as i32,
                        nanosec: nsec,
                    };
                    emit_poses(&mut emit, record, i, ns, &stamp)?;
                    emit_battery_state(&mut emit, record, i, ns, &stamp, pack)?;
                }
                LogEncoding::Json => {
                    let stamp = Time { sec, nsec };
                    emit_poses(&mut emit, record, i, ns, &stamp)?;
                    emit_battery_state(&mut emit, record, i, ns, &stamp, pack)?;
                }
            }
            for topic in Topic::ALL.into_iter().filter(|t| t.is_record()) {
                let message = RecordMessage {
                    topic,
                    fields: &fields[topic.index()],
                    columns: &columns,
                    index: i,
                };
                emit(topic, i, ns, &message)?;
            }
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
    emit: &mut impl FnMut(Topic, usize, u64, &dyn erased::Ser) -> Result<()>,
    r: &FlightRecord,
    i: usize,
    ns: u64,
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
    emit(
        Topic::Tf,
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
        Topic::Pose,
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
        Topic::ReferencePose,
        i,
        ns,
        &PoseInFrame {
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
        },
    )
}

/// `/battery_state` of sample `i`: `sensor_msgs/msg/BatteryState` from the record's battery
/// fields and the pack's (capacity A h, cells).
fn emit_battery_state<Ts: Serialize>(
    emit: &mut impl FnMut(Topic, usize, u64, &dyn erased::Ser) -> Result<()>,
    r: &FlightRecord,
    i: usize,
    ns: u64,
    stamp: &Ts,
    (capacity, cells): (f64, u32),
) -> Result<()> {
    let soc = r.soc[i];
    emit(
        Topic::BatteryState,
        i,
        ns,
        &BatteryState {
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
        },
    )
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
