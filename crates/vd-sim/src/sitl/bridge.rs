//! The UDP loop of `vd-sim sitl`: receive SITL's servo packet, step, answer to the sender
//! ([`serve`]). Plain `std::net::UdpSocket`, one thread, blocking reads with a short timeout so
//! cancellation and the bounds are checked.
//!
//! Timing ([`BridgeReport`]): per answered frame, the bridge's share is the wall time from the
//! datagram's arrival (the read returning) to the answer sent; the peer's share (ArduCopter, plus
//! the two trips through the loopback) is the time from an answer sent to the next datagram's
//! arrival.

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::session::{Handled, Session, SessionStats, SitlPlant};
use crate::error::{Result, SimError};

/// Longest accepted `idle_timeout` / `connect_timeout`.
pub const MAX_TIMEOUT: Duration = Duration::from_secs(3600);
/// Most frames a session may be asked to run (`max_frames`): 10⁹ (9.6 days of sim time at
/// 1200 Hz).
pub const MAX_FRAMES: u64 = 1_000_000_000;
/// Receive buffer (bytes): larger than any servo packet, so an oversized datagram is seen (and
/// dropped as malformed) rather than truncated into a valid-looking one.
const RECV_BUFFER: usize = 1024;
/// How often a blocked read wakes to check cancellation and timeouts.
const POLL: Duration = Duration::from_millis(100);

/// Bounds of one bridge run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BridgeOptions {
    /// Stop after this many stepped frames.
    pub max_frames: u64,
    /// Stop once the physics time reaches this (s).
    pub max_sim_time: f64,
    /// Wait at most this long (wall clock) for the first datagram.
    pub connect_timeout: Duration,
    /// After the first datagram, stop when none came for this long (SITL exited).
    pub idle_timeout: Duration,
}

impl Default for BridgeOptions {
    fn default() -> Self {
        Self {
            max_frames: MAX_FRAMES,
            max_sim_time: 3600.0,
            connect_timeout: Duration::from_secs(600),
            idle_timeout: Duration::from_secs(5),
        }
    }
}

impl BridgeOptions {
    /// Checks every bound (errors name `sitl.*`).
    pub fn validate(&self) -> Result<()> {
        if self.max_frames == 0 || self.max_frames > MAX_FRAMES {
            return Err(SimError::invalid_config(
                "sitl.max_frames",
                self.max_frames,
                format!("in [1, {MAX_FRAMES}]"),
            ));
        }
        if !(self.max_sim_time.is_finite()
            && self.max_sim_time > 0.0
            && self.max_sim_time <= crate::config::MAX_DURATION)
        {
            return Err(SimError::invalid_config(
                "sitl.max_sim_time",
                self.max_sim_time,
                format!("in (0, {}] s", crate::config::MAX_DURATION),
            ));
        }
        for (name, t) in [
            ("sitl.connect_timeout", self.connect_timeout),
            ("sitl.idle_timeout", self.idle_timeout),
        ] {
            if t.is_zero() || t > MAX_TIMEOUT {
                return Err(SimError::invalid_config(
                    name,
                    format!("{} s", t.as_secs_f64()),
                    "in (0, 3600] s",
                ));
            }
        }
        Ok(())
    }
}

/// Why a bridge run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BridgeEnd {
    /// `max_frames` frames stepped.
    MaxFrames,
    /// The physics time reached `max_sim_time`.
    MaxSimTime,
    /// No first datagram within `connect_timeout`.
    NoConnection,
    /// No datagram for `idle_timeout` (SITL stopped).
    Idle,
    /// Cancelled (Ctrl-C, SIGTERM).
    Cancelled,
}

/// What a bridge run did, with its timing.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BridgeReport {
    /// Why it ended.
    pub end: BridgeEnd,
    /// The session's counters.
    pub stats: SessionStats,
    /// Physics time at the end (s).
    pub sim_time: f64,
    /// Wall time from the first datagram to the last answer (s).
    pub wall_time: f64,
    /// Wall time in the bridge (decode, step, encode, send) summed over answered frames (s).
    pub bridge_time: f64,
    /// Wall time from an answer to the next datagram, summed over those gaps (s): the peer's
    /// share (ArduCopter and the loopback).
    pub peer_time: f64,
    /// Gaps summed in `peer_time`.
    pub peer_gaps: u64,
}

impl BridgeReport {
    /// Stepped frames per wall-clock second.
    pub fn frames_per_second(&self) -> f64 {
        self.stats.frames as f64 / self.wall_time
    }

    /// Physics seconds per wall-clock second.
    pub fn real_time_factor(&self) -> f64 {
        self.sim_time / self.wall_time
    }

    /// Mean bridge time per answered frame (µs).
    pub fn bridge_us_per_frame(&self) -> f64 {
        1e6 * self.bridge_time / (self.stats.frames + self.stats.resends) as f64
    }

    /// Mean peer time per frame (µs).
    pub fn peer_us_per_frame(&self) -> f64 {
        1e6 * self.peer_time / self.peer_gaps as f64
    }
}

/// A hook called after each stepped frame (e.g. to log it); an error ends the run.
pub type FrameHook<'a, P> = dyn FnMut(&Session<P>) -> Result<()> + 'a;

/// Serves `session` on `socket` until a bound, a timeout or `cancel` ends it. Answers go to the
/// address each datagram came from. `Err` on a socket error or a physics failure.
pub fn serve<P: SitlPlant>(
    socket: &UdpSocket,
    session: &mut Session<P>,
    options: &BridgeOptions,
    cancel: &AtomicBool,
    hook: &mut FrameHook<'_, P>,
    sim_time: impl Fn(&P) -> f64,
) -> Result<BridgeReport> {
    options.validate()?;
    socket.set_read_timeout(Some(POLL))?;
    let mut buf = [0u8; RECV_BUFFER];
    let started = Instant::now();
    let mut first: Option<Instant> = None;
    let mut last_rx = started;
    let mut last_tx: Option<Instant> = None;
    let mut report = BridgeReport {
        end: BridgeEnd::Cancelled,
        stats: SessionStats::default(),
        sim_time: 0.0,
        wall_time: 0.0,
        bridge_time: 0.0,
        peer_time: 0.0,
        peer_gaps: 0,
    };
    let end = loop {
        if cancel.load(Ordering::Relaxed) {
            break BridgeEnd::Cancelled;
        }
        let (n, from): (usize, SocketAddr) = match socket.recv_from(&mut buf) {
            Ok(x) => x,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                let now = Instant::now();
                match first {
                    None if now - started >= options.connect_timeout => {
                        break BridgeEnd::NoConnection;
                    }
                    Some(_) if now - last_rx >= options.idle_timeout => break BridgeEnd::Idle,
                    _ => continue,
                }
            }
            // a previous answer's port was closed (ICMP "port unreachable" surfaces here on
            // Linux): not this datagram's problem
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => continue,
            // a signal (Ctrl-C / SIGTERM sets `cancel`) interrupted the wait: check and go on
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e.into()),
        };
        let rx = Instant::now();
        first.get_or_insert(rx);
        last_rx = rx;
        let handled = session.handle(&buf[..n], rx)?;
        match handled {
            Handled::Stepped { .. } | Handled::Resend => {
                send_to(socket, session.reply().as_bytes(), from)?;
                let tx = Instant::now();
                report.bridge_time += (tx - rx).as_secs_f64();
                if let Some(prev) = last_tx {
                    report.peer_time += (rx - prev).as_secs_f64();
                    report.peer_gaps += 1;
                }
                last_tx = Some(tx);
                if matches!(handled, Handled::Stepped { .. }) {
                    hook(session)?;
                }
            }
            Handled::Dropped(_) => {}
        }
        if session.stats().frames >= options.max_frames {
            break BridgeEnd::MaxFrames;
        }
        if sim_time(session.plant()) >= options.max_sim_time {
            break BridgeEnd::MaxSimTime;
        }
    };
    report.end = end;
    report.stats = *session.stats();
    report.sim_time = sim_time(session.plant());
    // from the first datagram to the last answer: the time SITL and the bridge were in lockstep
    // (the idle wait that ends a session is not part of it)
    report.wall_time = match (first, last_tx) {
        (Some(f), Some(t)) => (t - f).as_secs_f64(),
        _ => 0.0,
    };
    Ok(report)
}

/// `socket.send_to`, retried when a signal interrupts it (the answer must not be lost to a
/// Ctrl-C that only asks the session to end after this frame).
fn send_to(socket: &UdpSocket, bytes: &[u8], to: SocketAddr) -> std::io::Result<usize> {
    loop {
        match socket.send_to(bytes, to) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            r => return r,
        }
    }
}
