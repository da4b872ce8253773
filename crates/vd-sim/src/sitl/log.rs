//! The MCAP log of a SITL session: one JSON-encoded channel `/sitl` (JSON schema `vdrone.Sitl`),
//! one message per logged frame (every `k`-th frame, `k = frame_rate / log_hz`), so a session
//! opens in Foxglove (plots of any field; the pose as `position`/`quaternion`).
//!
//! Each message: `t` (s, physics time), `position`, `velocity` (true, NED, m, m/s), `quaternion`
//! (true, `[w,x,y,z]` body FRD → NED), `body_rate` (true, FRD, rad/s), `accel_body` (specific
//! force sent to SITL, FRD, m/s²), `measured_position` (what SITL was told, NED, m), `pwm` (µs,
//! ArduCopter motors 1–8), `commands` (ESC duty, vdrone rotor order), `bus_voltage` (V),
//! `current` (A), `power_reading` (`[V, A]` the power module reported), `soc` (0–1),
//! `on_ground` (bool), `frame_count`.
//!
//! The log is written to a temporary file beside the target and moved into place, never
//! replacing anything, only when the session ends ([`SessionLog::finish`]); dropped unfinished,
//! the temporary file is removed: a log is finished or absent.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};

use serde_json::json;

use super::session::Session;
use super::vehicle::SitlVehicle;
use crate::error::{Result, SimError};
use crate::mcap_log::check_log_target;
use crate::mcap_log::writer::{dir_and_name, finish_synced};

fn mcap_err(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io(io::Error::other(format!(
        "cannot write the log `{}`: {e}",
        path.display()
    )))
}

/// A session log being written.
pub struct SessionLog {
    path: PathBuf,
    tmp: Option<tempfile::TempPath>,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channel: u16,
    every: u64,
    seen: u64,
    written: u32,
}

impl SessionLog {
    /// Creates the temporary file beside `path` (which must not exist: nothing is replaced),
    /// logging one frame in `every` (≥ 1).
    pub fn create(path: &Path, every: u64, config_toml: &str) -> Result<Self> {
        check_log_target(path)?;
        let (dir, name) = dir_and_name(path);
        let named = tempfile::Builder::new()
            .prefix(&format!(".{name}."))
            .suffix(".partial")
            .tempfile_in(dir)
            .map_err(|e| mcap_err(path, e))?;
        let (file, tmp) = named.into_parts();
        let err = |e: mcap::McapError| mcap_err(path, e);
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .create(BufWriter::new(file))
            .map_err(err)?;
        let schema = json!({
            "type": "object",
            "title": "vdrone.Sitl",
            "description": "one frame of a vd-sim sitl session (crates/vd-sim/src/sitl/log.rs)",
        });
        let text = serde_json::to_vec(&schema).map_err(|e| mcap_err(path, e))?;
        let id = writer
            .add_schema("vdrone.Sitl", "jsonschema", &text)
            .map_err(err)?;
        let channel = writer
            .add_channel(id, "/sitl", "json", &BTreeMap::new())
            .map_err(err)?;
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "config".into(),
                metadata: BTreeMap::from([("toml".to_string(), config_toml.to_string())]),
            })
            .map_err(err)?;
        Ok(Self {
            path: path.to_path_buf(),
            tmp: Some(tmp),
            writer: Some(writer),
            channel,
            every: every.max(1),
            seen: 0,
            written: 0,
        })
    }

    /// Logs the session's last frame (if it is one of the logged ones).
    pub fn frame(&mut self, session: &Session<SitlVehicle>) -> Result<()> {
        self.seen += 1;
        if !(self.seen - 1).is_multiple_of(self.every) {
            return Ok(());
        }
        let v = session.plant();
        let s = v.plant().true_state();
        let q = s.attitude.quaternion();
        let line = session.reply();
        let measured: serde_json::Value =
            serde_json::from_str(line.trim()).map_err(|e| mcap_err(&self.path, e))?;
        let step = v.last_step();
        let t = v.plant().time();
        let msg = json!({
            "t": t,
            "frame_count": session.stats().frames,
            "position": [s.position.x, s.position.y, s.position.z],
            "velocity": [s.velocity.x, s.velocity.y, s.velocity.z],
            "quaternion": [q.w, q.i, q.j, q.k],
            "body_rate": [s.body_rate.x, s.body_rate.y, s.body_rate.z],
            "accel_body": measured["imu"]["accel_body"],
            "measured_position": measured["position"],
            "pwm": session.last_pwm(),
            "commands": session.last_commands(),
            "bus_voltage": step.map(|p| p.bus_voltage),
            "current": step.map(|p| p.current),
            "power_reading": [v.power_reading().0, v.power_reading().1],
            "soc": v.plant().battery().soc(),
            "on_ground": v.on_ground(),
        });
        let data = serde_json::to_vec(&msg).map_err(|e| mcap_err(&self.path, e))?;
        let ns = (t * 1e9).round() as u64;
        let path = self.path.clone();
        let Some(w) = self.writer.as_mut() else {
            return Err(mcap_err(&path, "the log is already finished"));
        };
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: self.channel,
                sequence: self.written,
                log_time: ns,
                publish_time: ns,
            },
            &data,
        )
        .map_err(|e| mcap_err(&path, e))?;
        self.written = self.written.wrapping_add(1);
        Ok(())
    }

    /// Writes the session summary as metadata, closes the file and moves it into place (failing,
    /// and removing it, if something appeared at the target meanwhile).
    pub fn finish(mut self, summary: &serde_json::Value) -> Result<()> {
        let path = self.path.clone();
        let err = |e: mcap::McapError| mcap_err(&path, e);
        let Some(mut w) = self.writer.take() else {
            return Err(mcap_err(&path, "the log is already finished"));
        };
        w.write_metadata(&mcap::records::Metadata {
            name: "vdrone-sitl".into(),
            metadata: BTreeMap::from([
                ("version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
                ("summary".to_string(), summary.to_string()),
            ]),
        })
        .map_err(err)?;
        let tmp = finish_synced(&path, w, self.tmp.take(), |p, e| mcap_err(p, e))?;
        tmp.persist_noclobber(&path)
            .map_err(|e| mcap_err(&path, format!("cannot move it into place: {}", e.error)))?;
        Ok(())
    }
}

impl Drop for SessionLog {
    fn drop(&mut self) {
        self.writer = None;
        self.tmp = None;
    }
}
