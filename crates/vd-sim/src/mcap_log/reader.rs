//! Reading flight logs back: [`read_flight`].

use std::collections::BTreeMap;
use std::io;
use std::path::Path;

use mcap::records::Record;

use super::messages::{all_message_fields, decode_record_message};
use super::{LogEncoding, Topic};
use crate::config::SimConfig;
use crate::controller::ControllerKind;
use crate::error::{Result, SimError};
use crate::flight::{EndReason, Flight};
use crate::record::FlightRecord;

fn bad(path: &Path, what: impl std::fmt::Display) -> SimError {
    SimError::Io(io::Error::new(
        io::ErrorKind::InvalidData,
        format!("MCAP `{}`: {what}", path.display()),
    ))
}

/// Reads a flight log written by [`write_flight`](super::write_flight) back into a [`Flight`]
/// (config from the `config` metadata, summary from the `vdrone` metadata, the record from the
/// `vdrone_msgs` topics, decoded by the record schema).
///
/// The result equals the flight that was written, bit for bit (CDR stores the IEEE 754 bits; JSON's
/// shortest round-trip text parses back exactly). Either encoding is read, per channel.
pub fn read_flight(path: &Path) -> Result<Flight> {
    let bytes = std::fs::read(path).map_err(|e| {
        SimError::Io(io::Error::new(
            e.kind(),
            format!("cannot read `{}`: {e}", path.display()),
        ))
    })?;
    let mut meta: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for record in mcap::read::LinearReader::new(&bytes).map_err(|e| bad(path, e))? {
        if let Record::Metadata(m) = record.map_err(|e| bad(path, e))? {
            meta.insert(m.name, m.metadata);
        }
    }
    let get = |section: &str, key: &str| -> Result<&String> {
        meta.get(section)
            .and_then(|m| m.get(key))
            .ok_or_else(|| bad(path, format!("missing metadata `{section}.{key}`")))
    };
    let parse_num = |key: &str| -> Result<f64> {
        let v = get("vdrone", key)?;
        v.parse().map_err(|_| {
            bad(
                path,
                format!("metadata `vdrone.{key}` = {v} is not a number"),
            )
        })
    };
    let config = SimConfig::from_toml_str(get("config", "toml")?)?;
    let controller = ControllerKind::from_name(get("vdrone", "controller")?)?;
    let reason = get("vdrone", "end_reason")?;
    let end_reason = EndReason::from_name(reason).map_err(|e| bad(path, e))?;
    let faults = get("vdrone", "controller_faults")?;
    let controller_faults = faults.parse().map_err(|_| {
        bad(
            path,
            format!("metadata `vdrone.controller_faults` = {faults}"),
        )
    })?;
    let duration = parse_num("duration_s")?;
    let wall_time = parse_num("wall_time_s")?;

    let fields = all_message_fields();
    let mut r = FlightRecord::default();
    let mut counts = [0usize; Topic::ALL.len()];
    for message in mcap::MessageStream::new(&bytes).map_err(|e| bad(path, e))? {
        let m = message.map_err(|e| bad(path, e))?;
        let Some(topic) = Topic::from_name(&m.channel.topic) else {
            continue;
        };
        counts[topic.index()] += 1;
        if !topic.is_record() {
            continue;
        }
        let name = topic.name();
        let encoding = match m.channel.message_encoding.as_str() {
            "cdr" => LogEncoding::Cdr,
            "json" => LogEncoding::Json,
            other => {
                return Err(bad(
                    path,
                    format!("{name}: unknown message encoding `{other}`"),
                ));
            }
        };
        decode_record_message(&mut r, topic, &fields[topic.index()], encoding, &m.data)
            .map_err(|e| bad(path, format!("{name}: {e}")))?;
    }
    if let Some(k) = counts.iter().position(|c| *c != counts[0]) {
        return Err(bad(
            path,
            format!(
                "topic {} has {} messages, {} has {}",
                Topic::ALL[k].name(),
                counts[k],
                Topic::ALL[0].name(),
                counts[0]
            ),
        ));
    }
    r.check_lengths().map_err(|e| bad(path, e))?;
    Ok(Flight::from_record(
        controller,
        config,
        end_reason,
        duration,
        controller_faults,
        wall_time,
        r,
    ))
}
