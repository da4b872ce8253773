//! Writing flight logs: [`write_flight`] (a finished flight), [`FlightLogWriter`] (incrementally)
//! and [`simulate_logged`] (fly and log at once).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use mcap::records::{MessageHeader, Metadata};

use super::encode::{EncodedBatch, MessageEncoder, SAMPLE_ORDER, check_rows};
use super::json_schema::json_schema;
use super::ros2_schema::ros2_schema;
use super::{LogEncoding, Topic, mcap_err};
use crate::config::SimConfig;
use crate::controller::ControllerKind;
use crate::error::{Result, SimError};
use crate::flight::{Flight, RunHooks, simulate};
use crate::record::FlightRecord;

/// The record's checks before anything is written: equal lengths, finite values, `t` in range.
fn check_record(r: &FlightRecord) -> Result<()> {
    check_rows(r, &(0..r.len()))
}

/// Writes `flight` (its whole [`FlightRecord`], config and summary) as an MCAP file at `path`, in
/// the encoding of `flight.config.run.log_encoding`.
///
/// Atomic and never clobbering: the file is written to a new, exclusively created temporary file
/// beside `path` (`.<name>.<random>.partial`, see [`FlightLogWriter`]) and moved to `path` when
/// finished, only if nothing exists there; on any error the temporary file is removed and `path` is
/// left untouched. Fails (before creating anything) if something already exists at `path` (a file,
/// a symlink, a directory, a FIFO, ...), or if the record's fields differ in length or hold a
/// non-finite value (a broken record; JSON could not carry it).
pub fn write_flight(path: &Path, flight: &Flight) -> Result<()> {
    check_record(&flight.record)?;
    let mut log = FlightLogWriter::create(path, &flight.config)?;
    log.write_samples(&flight.record, 0)?;
    log.finish(flight)
}

/// Flies `controller` through `config`'s scenario (as [`simulate`]) while a
/// second thread writes the flight's MCAP log to `path`: once per simulated second the flight's
/// thread encodes the new samples' messages and queues them for the writer, which frames and
/// compresses them, so logging overlaps the flight instead of following it (and the flight does not
/// wait for the writer unless the queue holds ≈ 256 MiB). The file is, byte for
/// byte, the one [`write_flight`] writes for the returned flight. Any error, of the flight or of
/// the log, leaves no file (and anything existing at `path` untouched).
///
/// `hooks.samples` is used for the log; one given by the caller is not called.
pub fn simulate_logged(
    config: &SimConfig,
    controller: ControllerKind,
    hooks: RunHooks<'_>,
    path: &Path,
) -> Result<Flight> {
    let (flight, logged) = simulate_and_log(config, controller, hooks, path)?;
    logged.map(|()| flight)
}

/// About how many bytes of encoded messages the flight may queue ahead of its log writer
/// ([`simulate_logged`]) before it waits for it: 256 MiB, more than the whole log of a 300 s flight
/// at 100 Hz (≈ 36 MB in CDR, ≈ 94 MB in JSON).
const LOG_QUEUE_BYTES: f64 = (256u64 << 20) as f64;

/// The capacity, in batches of one simulated second, of the queue to the log writer: the whole
/// flight if its messages fit in [`LOG_QUEUE_BYTES`] (and at most 4096 batches), but at least 64.
fn queue_batches(config: &SimConfig) -> usize {
    let duration = config.scenario.duration.max(1.0);
    // bytes of a sample's messages, over-estimated from the record's (≈ 1.2× in CDR, 3.8× in JSON)
    let factor = match config.run.log_encoding {
        LogEncoding::Cdr => 1.5,
        LogEncoding::Json => 4.5,
    };
    let per_batch = config.record_bytes_estimate() / 2.0 / duration * factor;
    let fit = (LOG_QUEUE_BYTES / per_batch.max(1.0)).floor();
    // + 2: the last, partial second and the samples flown before the first call
    fit.min(duration.ceil() + 2.0).clamp(64.0, 4096.0) as usize
}

/// [`simulate_logged`], keeping the flight when only its log failed: `Err` if the config is
/// invalid, the log cannot be created or the flight fails; else the flight and the result of its
/// log (on a log error the flight was still flown to its end, and no file is left).
pub fn simulate_and_log(
    config: &SimConfig,
    controller: ControllerKind,
    hooks: RunHooks<'_>,
    path: &Path,
) -> Result<(Flight, Result<()>)> {
    config.validate()?;
    let mut log = FlightLogWriter::create(path, config)?;
    let encoder = log.encoder.clone();
    let (tx, rx) = std::sync::mpsc::sync_channel::<Result<EncodedBatch>>(queue_batches(config));
    std::thread::scope(|scope| {
        let writer = scope.spawn(move || -> Result<FlightLogWriter> {
            for batch in rx {
                log.write_encoded(&batch?)?;
            }
            Ok(log)
        });
        let flight = {
            // set once the log has failed (an encoding error, or the writer is gone): nothing more
            // is encoded
            let failed = AtomicBool::new(false);
            let send = |record: &FlightRecord, from: usize| {
                if failed.load(Ordering::Relaxed) {
                    return;
                }
                let batch = encoder.encode(record, from..record.len(), from);
                let bad = batch.is_err();
                // a failed writer has dropped the receiver: its error is reported below
                if tx.send(batch).is_err() || bad {
                    failed.store(true, Ordering::Relaxed);
                }
            };
            let hooks = RunHooks {
                samples: Some(&send),
                ..hooks
            };
            simulate(config, controller, hooks)
        };
        drop(tx);
        let written = writer
            .join()
            .map_err(|_| mcap_err(path, "the log writer thread panicked"))?;
        let flight = flight?;
        let logged = written.and_then(|log| log.finish(&flight));
        Ok((flight, logged))
    })
}

/// A flight log being written while (or after) the flight is flown: [`create`](Self::create) it
/// with the flight's config, pass it the samples in order with
/// [`write_samples`](Self::write_samples), [`finish`](Self::finish) it with the flight. The bytes
/// are those [`write_flight`] writes for the same flight.
///
/// Everything goes to a temporary file created exclusively (`O_EXCL`, a random name
/// `.<name>.<random>.partial` in `path`'s directory, so concurrent writers never share one and a
/// planted file or symlink of that name is never followed), moved to `path` by `finish` after an
/// fsync *without replacing anything* (`renameat2(RENAME_NOREPLACE)` or link + unlink): if another
/// writer created `path` meanwhile, `finish` fails naming it. A writer dropped unfinished (an
/// error, a failed flight) removes its temporary file, so a log is either finished or absent.
pub struct FlightLogWriter {
    path: PathBuf,
    tmp: Option<tempfile::TempPath>,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: [u16; Topic::ALL.len()],
    written: usize,
    /// The encoder of the messages.
    encoder: MessageEncoder,
}

impl FlightLogWriter {
    /// Creates the temporary file and writes the header, schemas and channels of a flight flown
    /// with `config`. Fails, creating nothing, if `path` has no file name or something already
    /// exists at `path` ([`check_log_target`]).
    pub fn create(path: &Path, config: &SimConfig) -> Result<Self> {
        check_log_target(path)?;
        let (file, tmp) = create_temporary(path)?;
        let encoding = config.run.log_encoding;
        let mut log = Self {
            path: path.to_path_buf(),
            tmp: Some(tmp),
            writer: None,
            channels: [0; Topic::ALL.len()],
            written: 0,
            encoder: MessageEncoder::new(path, config),
        };
        // from here on, an error drops `log`, which removes the partial file
        let err = |e: mcap::McapError| mcap_err(path, e);
        let (profile, schema_encoding, message_encoding) = match encoding {
            LogEncoding::Cdr => ("ros2", "ros2msg", "cdr"),
            LogEncoding::Json => ("", "jsonschema", "json"),
        };
        // zstd level 2, not 1: on this data both cheaper and smaller (docs/PERFORMANCE.md, round 3
        // continued: a 60 s CDR log 4.30 → 4.23 MB, the logged flight −3.9 % instructions); the
        // likely reason is the window, 1 MiB at level 2 (the chunk size) but 512 KiB at level 1,
        // whose wrap-around sends level 1 through zstd's slower external-dictionary path
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(2)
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
        self.check_next(first_index)?;
        let batch = self.encoder.encode(record, 0..record.len(), first_index)?;
        self.write_encoded(&batch)
    }

    /// Fails unless `first_index` is the next sample of the log.
    fn check_next(&self, first_index: usize) -> Result<()> {
        if first_index != self.written {
            return Err(SimError::invalid_input(
                "first_index",
                first_index,
                format!("{} (the next sample of the log)", self.written),
            ));
        }
        Ok(())
    }

    /// Writes the messages of `batch` (encoded by [`MessageEncoder::encode`] with this log's
    /// config), whose first sample must be the next one.
    pub(crate) fn write_encoded(&mut self, batch: &EncodedBatch) -> Result<()> {
        self.check_next(batch.first)?;
        let path = self.path.as_path();
        let err = |e: mcap::McapError| mcap_err(path, e);
        let Some(w) = self.writer.as_mut() else {
            return Err(mcap_err(path, "the log is already finished"));
        };
        let channels = SAMPLE_ORDER.map(|t| self.channels[t.index()]);
        for (i, &ns) in batch.log_times.iter().enumerate() {
            let sequence = (batch.first + i) as u32;
            for (&channel_id, data) in channels.iter().zip(batch.sample(i)) {
                w.write_to_known_channel(
                    &MessageHeader {
                        channel_id,
                        sequence,
                        log_time: ns,
                        publish_time: ns,
                    },
                    data,
                )
                .map_err(err)?;
            }
        }
        self.written += batch.len();
        Ok(())
    }

    /// Writes the summary metadata of `flight` (whose samples must all have been written), ends
    /// the file, syncs it to disk and moves it to its final path, failing (and removing the
    /// temporary file) if something has appeared there meanwhile.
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
        let tmp = finish_synced(&path, w, self.tmp.take(), |p, e| mcap_err(p, e))?;
        // on failure the error holds the temporary path, whose drop removes the file
        tmp.persist_noclobber(&path).map_err(|e| {
            let reason = if e.error.kind() == io::ErrorKind::AlreadyExists {
                "it appeared while the log was written (another run writing the same file?); \
                 vdrone never replaces a file"
                    .to_string()
            } else {
                e.error.to_string()
            };
            SimError::Io(io::Error::new(
                e.error.kind(),
                format!(
                    "cannot move the finished log to `{}`: {reason}",
                    path.display()
                ),
            ))
        })?;
        Ok(())
    }
}

/// Ends the MCAP file `w` of the log at `path`, syncs it to disk and closes it; returns its
/// temporary path `tmp` (still to be persisted), an error if the log was already finished.
/// `err` makes the caller's error of a failure at `path`.
pub(crate) fn finish_synced(
    path: &Path,
    mut w: mcap::Writer<BufWriter<File>>,
    tmp: Option<tempfile::TempPath>,
    err: impl Fn(&Path, &dyn std::fmt::Display) -> SimError,
) -> Result<tempfile::TempPath> {
    w.finish().map_err(|e| err(path, &e))?;
    let file = w
        .into_inner()
        .into_inner()
        .map_err(|e| err(path, &e.into_error()))?;
    file.sync_all().map_err(|e| err(path, &e))?;
    drop(file);
    tmp.ok_or_else(|| err(path, &"the log is already finished"))
}

impl Drop for FlightLogWriter {
    fn drop(&mut self) {
        // unfinished (or finishing failed): close, then remove the temporary file (`TempPath`'s
        // drop)
        self.writer = None;
        self.tmp = None;
    }
}

/// The longest file name (bytes) of the file systems vdrone writes to (`NAME_MAX` of Linux's ext4,
/// xfs, btrfs, tmpfs): a longer log name is refused before flying, and the temporary name is cut
/// to fit it.
const NAME_MAX: usize = 255;

/// Checks that a log can be created at `path` without destroying anything: `path` has a file name
/// and nothing exists there — no file (vdrone never replaces one), no symlink (dangling or not),
/// directory, FIFO, socket or device. The check does not follow symlinks.
///
/// Errors are [`SimError::InvalidInput`] naming `mcap` and the path, and saying what is there.
pub fn check_log_target(path: &Path) -> Result<()> {
    let bad = |what: String| SimError::invalid_input("mcap", path.display(), what);
    if path.file_name().is_none() || path.as_os_str().as_encoded_bytes().ends_with(b"/") {
        return Err(bad("a file path (it has no file name)".into()));
    }
    if path
        .file_name()
        .is_some_and(|n| n.as_encoded_bytes().len() > NAME_MAX)
    {
        return Err(bad(format!(
            "a file name of at most {NAME_MAX} bytes (the file system's limit)"
        )));
    }
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(bad(format!("a path that can be inspected ({e})"))),
        Ok(m) => {
            let t = m.file_type();
            let found = if t.is_file() {
                "a regular file is there; vdrone never replaces a file"
            } else if t.is_symlink() {
                "a symlink is there; vdrone never writes through or replaces one"
            } else if t.is_dir() {
                "a directory is there"
            } else {
                "a special file (FIFO, socket or device) is there"
            };
            Err(bad(format!("a path where nothing exists yet ({found})")))
        }
    }
}

/// The directory of `path` (`.` for a bare name) and its file name (lossy UTF-8, empty if none):
/// where a log's temporary file is made and what it is named after.
pub(crate) fn dir_and_name(path: &Path) -> (&Path, String) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    (dir, name)
}

/// Creates the temporary file of the log at `path`: exclusively (`O_EXCL`, so nothing existing is
/// opened or followed), with a random name `.<name>.<random>.partial` in `path`'s directory.
fn create_temporary(path: &Path) -> Result<(File, tempfile::TempPath)> {
    let (dir, name) = dir_and_name(path);
    // `.<name>.<6 random>.partial` must fit the file system's name limit: the name is cut
    let room = NAME_MAX.saturating_sub(".".len() + ".".len() + 6 + ".partial".len());
    let mut end = name.len().min(room);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    let prefix = format!(".{}.", name.get(..end).unwrap_or_default());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".partial");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        // as `File::create`: 0o666 less the umask (tempfile's default is 0o600)
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let named = builder.tempfile_in(dir).map_err(|e| {
        SimError::Io(io::Error::new(
            e.kind(),
            format!(
                "cannot create a temporary file for `{}` in `{}`: {e}",
                path.display(),
                dir.display()
            ),
        ))
    })?;
    Ok(named.into_parts())
}
