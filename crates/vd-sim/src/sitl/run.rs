//! One `vd-sim sitl` session from a config: bind, serve, log ([`run_session`]).

use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use super::bridge::{BridgeOptions, BridgeReport, serve};
use super::log::SessionLog;
use super::session::{Session, SessionOptions};
use super::vehicle::SitlVehicle;
use crate::config::SimConfig;
use crate::error::{Result, SimError};

/// Highest accepted `log_hz` (Hz).
pub const MAX_LOG_HZ: u32 = 1000;

/// What a session runs with (every field bounded, [`SitlOptions::validate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SitlOptions {
    /// UDP address to listen on (ArduPilot's default: `127.0.0.1:9002`).
    pub bind: SocketAddr,
    /// The frame rate SITL runs at (`SIM_RATE_HZ`, Hz): the power module's latency is counted in
    /// it.
    pub frame_rate: u16,
    /// Start on the ground at home (off: at rest at home in mid-air, no ground).
    pub ground: bool,
    /// Frame handling.
    pub session: SessionOptions,
    /// Bounds of the run.
    pub bridge: BridgeOptions,
    /// MCAP log of the session.
    pub mcap: Option<PathBuf>,
    /// Frames logged per second of physics time (Hz, ≤ [`MAX_LOG_HZ`]).
    pub log_hz: u32,
}

impl Default for SitlOptions {
    fn default() -> Self {
        Self {
            bind: SocketAddr::from(([127, 0, 0, 1], 9002)),
            frame_rate: 1200,
            ground: true,
            session: SessionOptions::default(),
            bridge: BridgeOptions::default(),
            mcap: None,
            log_hz: 100,
        }
    }
}

impl SitlOptions {
    /// Checks every field (errors name `sitl.*`).
    pub fn validate(&self) -> Result<()> {
        self.session.validate()?;
        self.bridge.validate()?;
        if self.frame_rate < self.session.min_frame_rate
            || self.frame_rate > self.session.max_frame_rate
        {
            return Err(SimError::invalid_config(
                "sitl.frame_rate",
                self.frame_rate,
                format!(
                    "in [{}, {}] Hz",
                    self.session.min_frame_rate, self.session.max_frame_rate
                ),
            ));
        }
        if self.log_hz == 0 || self.log_hz > MAX_LOG_HZ {
            return Err(SimError::invalid_config(
                "sitl.log_hz",
                self.log_hz,
                format!("in [1, {MAX_LOG_HZ}] Hz"),
            ));
        }
        Ok(())
    }
}

/// Runs one session of `config` until its bounds, SITL going quiet or `cancel`; writes the log
/// (finished) and returns the bridge report. `on_bound` is called once the socket is bound.
pub fn run_session(
    config: &SimConfig,
    options: &SitlOptions,
    cancel: &AtomicBool,
    on_bound: impl FnOnce(SocketAddr),
) -> Result<BridgeReport> {
    options.validate()?;
    let vehicle = SitlVehicle::new(config, options.frame_rate, options.ground)?;
    let mut session = Session::new(vehicle, options.session)?;
    let mut log = match &options.mcap {
        Some(p) => Some(SessionLog::create(
            p,
            u64::from((u32::from(options.frame_rate) / options.log_hz).max(1)),
            &config.to_toml_string()?,
        )?),
        None => None,
    };
    let socket = UdpSocket::bind(options.bind).map_err(|e| {
        SimError::Io(std::io::Error::new(
            e.kind(),
            format!("cannot listen on {}: {e}", options.bind),
        ))
    })?;
    on_bound(socket.local_addr()?);
    let report = serve(
        &socket,
        &mut session,
        &options.bridge,
        cancel,
        &mut |s| match log.as_mut() {
            Some(l) => l.frame(s),
            None => Ok(()),
        },
        |v| v.plant().time(),
    )?;
    if let Some(l) = log {
        let summary = serde_json::to_value(report).map_err(|e| {
            SimError::Io(std::io::Error::other(format!(
                "cannot encode the summary: {e}"
            )))
        })?;
        l.finish(&summary)?;
    }
    Ok(report)
}
