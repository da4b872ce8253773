//! One SITL session without the socket: servo packet in, state line out ([`Session::handle`]).
//!
//! Per datagram:
//! 1. decode it ([`super::protocol::parse_servo_packet`]); malformed → counted, dropped;
//! 2. classify its frame count ([`super::protocol::FrameSequencer`]):
//!    * first / next / after a gap → step the physics by the frame's `1/frame_rate` with the ESC
//!      commands of its PWM ([`super::frame::EscMapping`]) and answer with the new state;
//!    * reset (SITL restarted) → put the physics back at its start ([`SitlPlant::reset`]), step,
//!      answer (SITL sees the timestamp go back and takes it as a physics reset);
//!    * repeat of the frame last stepped → never stepped again; answered with the same line again
//!      only when it comes [`SessionOptions::resend_after`] or more after the last answer (SITL
//!      resends a frame it got no answer for after about 1 s, `SIM_JSON.cpp` `recv_fdm`; repeats
//!      queued before the bridge started, which upstream's example skips, come sooner and are
//!      dropped, so SITL does not receive two answers to one frame);
//!    * stale (a late packet) → dropped.
//!
//! Lockstep: the physics time is the sum of the stepped frames' `1/frame_rate`, and the
//! timestamp sent is that time, so SITL's clock advances exactly by the physics' steps.

use std::time::{Duration, Instant};

use super::frame::EscMapping;
use super::protocol::{FrameSequencer, PacketError, Sequence, StateLine, parse_servo_packet};
use crate::error::{Result, SimError};
use crate::plant::propulsion::PerRotor;

/// The physics a SITL session steps: vdrone's plant behind the bridge, or a test double.
pub trait SitlPlant {
    /// Puts the vehicle back at its start, time 0.
    fn reset(&mut self) -> Result<()>;
    /// Advances by `dt` (s) with ESC commands `commands` (dimensionless, rotor order of
    /// `vd_core::allocation::coaxial_x8_geometry`) held.
    fn step(&mut self, commands: &PerRotor, dt: f64) -> Result<()>;
    /// What to send SITL now (time, IMU, state, battery).
    fn state_line(&self) -> StateLine;
}

/// Options of a session (bounded, [`SessionOptions::validate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SessionOptions {
    /// PWM → ESC command mapping.
    pub esc: EscMapping,
    /// A repeat of the last frame this long (wall clock) after its answer is answered again.
    pub resend_after: Duration,
    /// Lowest accepted frame rate (Hz); a packet below it is dropped as malformed.
    pub min_frame_rate: u16,
    /// Highest accepted frame rate (Hz); a packet above it is dropped as malformed.
    pub max_frame_rate: u16,
}

impl Default for SessionOptions {
    fn default() -> Self {
        Self {
            esc: EscMapping::default(),
            resend_after: Duration::from_millis(500),
            min_frame_rate: 50,
            max_frame_rate: 10_000,
        }
    }
}

impl SessionOptions {
    /// Checks every field (errors name `sitl.*`).
    pub fn validate(&self) -> Result<()> {
        self.esc.validate()?;
        if self.resend_after > Duration::from_secs(10) {
            return Err(SimError::invalid_config(
                "sitl.resend_after",
                format!("{:?}", self.resend_after),
                "<= 10 s",
            ));
        }
        if self.min_frame_rate == 0 || self.min_frame_rate > self.max_frame_rate {
            return Err(SimError::invalid_config(
                "sitl.min_frame_rate",
                self.min_frame_rate,
                "in [1, sitl.max_frame_rate]",
            ));
        }
        Ok(())
    }
}

/// Why a datagram got no answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dropped {
    /// Not a servo packet.
    Malformed(PacketError),
    /// A frame rate outside `[min_frame_rate, max_frame_rate]` (Hz).
    FrameRate(u16),
    /// A repeat of the last frame, answered already.
    Repeat,
    /// A late packet.
    Stale,
}

/// What the session did with a datagram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Handled {
    /// Stepped (after a reset if `reset`), answer with [`Session::reply`].
    Stepped {
        /// The frame count.
        frame_count: u32,
        /// Whether the physics was reset first.
        reset: bool,
    },
    /// A repeat SITL is resending: answer again with [`Session::reply`] (not stepped).
    Resend,
    /// No answer.
    Dropped(Dropped),
}

/// Counters of a session.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SessionStats {
    /// Frames stepped.
    pub frames: u64,
    /// Repeats answered again.
    pub resends: u64,
    /// Repeats dropped.
    pub repeats_dropped: u64,
    /// Physics resets (SITL restarts).
    pub resets: u64,
    /// Frames lost (sum of the gaps in the frame count).
    pub missed: u64,
    /// Late packets dropped.
    pub stale: u64,
    /// Malformed datagrams dropped (bad length, magic or frame rate).
    pub malformed: u64,
}

/// A SITL session on `P`.
#[derive(Debug)]
pub struct Session<P> {
    plant: P,
    options: SessionOptions,
    sequencer: FrameSequencer,
    stats: SessionStats,
    reply: String,
    answered_at: Option<Instant>,
    last_commands: PerRotor,
    last_pwm: [u16; 8],
}

impl<P: SitlPlant> Session<P> {
    /// A session on `plant` (already at its start).
    pub fn new(plant: P, options: SessionOptions) -> Result<Self> {
        options.validate()?;
        Ok(Self {
            plant,
            options,
            sequencer: FrameSequencer::default(),
            stats: SessionStats::default(),
            reply: String::with_capacity(512),
            answered_at: None,
            last_commands: [0.0; 8],
            last_pwm: [0; 8],
        })
    }

    /// Handles one datagram received at `now`. `Err` only if the physics fails (a non-finite
    /// state, a rejected step): the session cannot go on.
    pub fn handle(&mut self, datagram: &[u8], now: Instant) -> Result<Handled> {
        let packet = match parse_servo_packet(datagram) {
            Ok(p) => p,
            Err(e) => {
                self.stats.malformed += 1;
                return Ok(Handled::Dropped(Dropped::Malformed(e)));
            }
        };
        if packet.frame_rate < self.options.min_frame_rate
            || packet.frame_rate > self.options.max_frame_rate
        {
            self.stats.malformed += 1;
            return Ok(Handled::Dropped(Dropped::FrameRate(packet.frame_rate)));
        }
        let seq = self.sequencer.classify(packet.frame_count);
        let reset = match seq {
            Sequence::Repeat => {
                let resend = self
                    .answered_at
                    .is_some_and(|t| now.saturating_duration_since(t) >= self.options.resend_after);
                if resend {
                    self.stats.resends += 1;
                    self.answered_at = Some(now);
                    return Ok(Handled::Resend);
                }
                self.stats.repeats_dropped += 1;
                return Ok(Handled::Dropped(Dropped::Repeat));
            }
            Sequence::Stale => {
                self.stats.stale += 1;
                return Ok(Handled::Dropped(Dropped::Stale));
            }
            Sequence::Gap { missed } => {
                self.stats.missed += u64::from(missed);
                false
            }
            Sequence::Reset => {
                self.plant.reset()?;
                self.stats.resets += 1;
                true
            }
            Sequence::First | Sequence::Next => false,
        };
        let pwm = packet.pwm();
        self.last_commands = self.options.esc.commands(pwm);
        for (i, p) in self.last_pwm.iter_mut().enumerate() {
            *p = pwm
                .get(self.options.esc.first_channel + i)
                .copied()
                .unwrap_or(0);
        }
        self.plant.step(&self.last_commands, packet.dt())?;
        let line = self.plant.state_line();
        if !line.is_finite() {
            return Err(SimError::invalid_input(
                "sitl state",
                format!("{line:?}"),
                "finite numbers",
            ));
        }
        line.write(&mut self.reply);
        self.stats.frames += 1;
        self.answered_at = Some(now);
        Ok(Handled::Stepped {
            frame_count: packet.frame_count,
            reset,
        })
    }

    /// The framed state line of the last answer (`"\n{...}\n"`; empty before the first frame).
    pub fn reply(&self) -> &str {
        &self.reply
    }

    /// The counters so far.
    pub fn stats(&self) -> &SessionStats {
        &self.stats
    }

    /// The physics.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The physics, mutable (e.g. to inject a fault between frames).
    pub fn plant_mut(&mut self) -> &mut P {
        &mut self.plant
    }

    /// The ESC commands of the last stepped frame (rotor order).
    pub fn last_commands(&self) -> &PerRotor {
        &self.last_commands
    }

    /// The PWM of ArduCopter motors 1–8 in the last stepped frame (µs).
    pub fn last_pwm(&self) -> &[u16; 8] {
        &self.last_pwm
    }

    /// The session's options.
    pub fn options(&self) -> &SessionOptions {
        &self.options
    }

    /// Ends the session, returning the physics.
    pub fn into_plant(self) -> P {
        self.plant
    }
}
