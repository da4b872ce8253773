//! ArduPilot's SITL "JSON" external-physics protocol, as upstream documents it
//! (`libraries/SITL/examples/JSON/readme.md`) and implements it (`libraries/SITL/SIM_JSON.cpp`,
//! `SIM_JSON.h`; ArduPilot master `90700977c5`, 2025-07-21).
//!
//! # SITL → physics: the servo packet
//! One UDP datagram per frame, little-endian (SITL sends its native struct; every platform it is
//! built for here is little-endian):
//!
//! | offset | type       | field                                                           |
//! |--------|------------|-----------------------------------------------------------------|
//! | 0      | `u16`      | magic: 18458 (16 channels) or 29569 (32, `SERVO_32_ENABLE = 1`) |
//! | 2      | `u16`      | frame rate (Hz, `SIM_RATE_HZ`): the frame's time step is `1/rate` |
//! | 4      | `u32`      | frame count (+1 per answered frame; 0 again after a SITL restart) |
//! | 8      | `u16 × N`  | PWM (µs), `N` = 16 or 32                                        |
//!
//! A datagram of another length, another magic or a frame rate of 0 is malformed
//! ([`PacketError`]): the bridge counts it and drops it.
//!
//! # Physics → SITL: the state line
//! One datagram per frame, one JSON object framed by newlines, `"\n{...}\n"` (SITL's reader turns
//! `'\n'` into NUL and parses the text between the last two). SITL's parser is `strstr`/`sscanf`
//! based: it looks for `"key":` and reads the number right after it, so **there is no space after
//! a colon** ([`StateLine::write`]). Fields (required unless marked):
//!
//! * `timestamp` (s): physics time; SITL advances its clock by the difference to the previous one
//!   (lockstep), a timestamp going backwards is a physics reset (SITL advances by 0);
//! * `imu.gyro` (rad/s, body FRD), `imu.accel_body` (specific force, m/s², body FRD: `[0,0,−g]` at
//!   rest on level ground);
//! * `position` (m, NED from home), `velocity` (m/s, NED);
//! * `quaternion` `[w, x, y, z]`, body FRD → NED;
//! * `battery.voltage` (V), `battery.current` (A): optional. Upstream ArduPilot reads them since
//!   after mid-2025; an older tree needs a small addition to `SIM_JSON.cpp/.h`
//!   (docs/ARDUPILOT_SITL.md).

use std::fmt::{self, Write as _};

/// Magic of the 16-channel servo packet.
pub const MAGIC_16: u16 = 18458;
/// Magic of the 32-channel servo packet (`SERVO_32_ENABLE = 1`).
pub const MAGIC_32: u16 = 29569;
/// Bytes of the header (magic, frame rate, frame count).
pub const HEADER_LEN: usize = 8;
/// Bytes of a 16-channel servo packet.
pub const PACKET_16_LEN: usize = HEADER_LEN + 2 * 16;
/// Bytes of a 32-channel servo packet.
pub const PACKET_32_LEN: usize = HEADER_LEN + 2 * 32;
/// Most PWM channels a packet carries.
pub const MAX_CHANNELS: usize = 32;

/// One decoded servo packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServoPacket {
    /// Frame rate (Hz, SITL's `SIM_RATE_HZ`, ≥ 1): the frame steps the physics by `1/frame_rate`.
    pub frame_rate: u16,
    /// Frame count.
    pub frame_count: u32,
    /// Channels carried: 16 or 32.
    pub channels: usize,
    /// PWM pulse widths (µs); entries `channels..` are 0.
    pub pwm: [u16; MAX_CHANNELS],
}

impl ServoPacket {
    /// The frame's time step `1/frame_rate` (s).
    pub fn dt(&self) -> f64 {
        1.0 / f64::from(self.frame_rate)
    }

    /// The PWM values carried (µs).
    pub fn pwm(&self) -> &[u16] {
        &self.pwm[..self.channels]
    }

    /// Encodes the packet as SITL sends it (used by tests and scripted clients).
    pub fn encode(&self) -> Vec<u8> {
        let magic = if self.channels == 32 {
            MAGIC_32
        } else {
            MAGIC_16
        };
        let mut out = Vec::with_capacity(PACKET_32_LEN);
        out.extend_from_slice(&magic.to_le_bytes());
        out.extend_from_slice(&self.frame_rate.to_le_bytes());
        out.extend_from_slice(&self.frame_count.to_le_bytes());
        for p in self.pwm() {
            out.extend_from_slice(&p.to_le_bytes());
        }
        out
    }
}

/// Why a datagram is not a servo packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PacketError {
    /// The datagram is shorter than a header (bytes).
    TooShort(usize),
    /// The magic is neither 18458 nor 29569.
    BadMagic(u16),
    /// The length does not match the magic's packet (bytes received, bytes expected).
    BadLength {
        /// Bytes received.
        got: usize,
        /// Bytes the magic announces.
        expected: usize,
    },
    /// A frame rate of 0 Hz (no time step).
    ZeroFrameRate,
}

impl fmt::Display for PacketError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PacketError::TooShort(n) => write!(f, "datagram of {n} bytes is shorter than a header"),
            PacketError::BadMagic(m) => {
                write!(f, "magic {m} (expected {MAGIC_16} or {MAGIC_32})")
            }
            PacketError::BadLength { got, expected } => {
                write!(
                    f,
                    "datagram of {got} bytes (the magic announces {expected})"
                )
            }
            PacketError::ZeroFrameRate => write!(f, "frame rate 0 Hz"),
        }
    }
}

fn u16_at(b: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}

/// Decodes one datagram.
pub fn parse_servo_packet(bytes: &[u8]) -> Result<ServoPacket, PacketError> {
    if bytes.len() < HEADER_LEN {
        return Err(PacketError::TooShort(bytes.len()));
    }
    let magic = u16_at(bytes, 0);
    let (channels, expected) = match magic {
        MAGIC_16 => (16, PACKET_16_LEN),
        MAGIC_32 => (32, PACKET_32_LEN),
        m => return Err(PacketError::BadMagic(m)),
    };
    if bytes.len() != expected {
        return Err(PacketError::BadLength {
            got: bytes.len(),
            expected,
        });
    }
    let frame_rate = u16_at(bytes, 2);
    if frame_rate == 0 {
        return Err(PacketError::ZeroFrameRate);
    }
    let frame_count = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
    let mut pwm = [0u16; MAX_CHANNELS];
    for (i, p) in pwm.iter_mut().take(channels).enumerate() {
        *p = u16_at(bytes, HEADER_LEN + 2 * i);
    }
    Ok(ServoPacket {
        frame_rate,
        frame_count,
        channels,
        pwm,
    })
}

/// What the frame count of a packet means, against the last frame stepped
/// (`libraries/SITL/examples/JSON/readme.md`: the count "can be used to detect lost or duplicate
/// frames" and "will be reset when SITL is re-started"; SITL resends a frame it got no answer for
/// without incrementing the count, `SIM_JSON.cpp` `recv_fdm`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sequence {
    /// The first frame of a session: step.
    First,
    /// The next frame (`last + 1`): step.
    Next,
    /// Frames were lost (`count > last + 1`): step once, `missed` frames counted.
    Gap {
        /// Frames skipped.
        missed: u32,
    },
    /// The frame last stepped, again: do not step (the bridge answers it again only if SITL is
    /// resending, [`super::session::SessionOptions::resend_after`]).
    Repeat,
    /// SITL restarted (the count went back to 0, or back by more than
    /// [`REORDER_WINDOW`]): reset the physics, then step.
    Reset,
    /// A late packet (`last − REORDER_WINDOW ≤ count < last`, not 0): dropped.
    Stale,
}

/// How far back (frames) a lower frame count is taken as a late, reordered packet rather than a
/// SITL restart.
pub const REORDER_WINDOW: u32 = 64;

/// Tracks the frame count of a session ([`Sequence`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameSequencer {
    last: Option<u32>,
}

impl FrameSequencer {
    /// Classifies `count` and, for a frame to be stepped, records it as the last one.
    pub fn classify(&mut self, count: u32) -> Sequence {
        let seq = match self.last {
            None => Sequence::First,
            Some(last) if count == last => Sequence::Repeat,
            Some(last) if count == last.wrapping_add(1) => Sequence::Next,
            Some(last) if count > last => Sequence::Gap {
                missed: count - last - 1,
            },
            Some(last) if count == 0 || last - count > REORDER_WINDOW => Sequence::Reset,
            Some(_) => Sequence::Stale,
        };
        if !matches!(seq, Sequence::Repeat | Sequence::Stale) {
            self.last = Some(count);
        }
        seq
    }

    /// The last frame count stepped.
    pub fn last(&self) -> Option<u32> {
        self.last
    }
}

/// The state sent back to SITL for one frame. Units and frames as in the module doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateLine {
    /// Physics time (s).
    pub timestamp: f64,
    /// Body rate, FRD (rad/s).
    pub gyro: [f64; 3],
    /// Specific force, FRD (m/s²).
    pub accel_body: [f64; 3],
    /// Position from home, NED (m).
    pub position: [f64; 3],
    /// Velocity, NED (m/s).
    pub velocity: [f64; 3],
    /// Attitude body FRD → NED, `[w, x, y, z]`.
    pub quaternion: [f64; 4],
    /// Battery (bus voltage V, pack current A) as the power module reads it; `None` leaves the
    /// fields out.
    pub battery: Option<(f64, f64)>,
}

/// A number as SITL's `atof`/`sscanf` reads it: the shortest round-trip decimal, in exponent
/// form when it is very small or very large (so a line stays short).
fn number(out: &mut String, x: f64) {
    let a = x.abs();
    if x == 0.0 {
        out.push('0');
    } else if (1e-6..1e9).contains(&a) {
        let _ = write!(out, "{x}");
    } else {
        let _ = write!(out, "{x:e}");
    }
}

fn array(out: &mut String, xs: &[f64]) {
    out.push('[');
    for (i, x) in xs.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        number(out, *x);
    }
    out.push(']');
}

impl StateLine {
    /// `true` if every number is finite (a line with NaN or ∞ is never sent).
    pub fn is_finite(&self) -> bool {
        let b = self
            .battery
            .is_none_or(|(v, i)| v.is_finite() && i.is_finite());
        self.timestamp.is_finite()
            && self
                .gyro
                .iter()
                .chain(&self.accel_body)
                .chain(&self.position)
                .chain(&self.velocity)
                .chain(&self.quaternion)
                .all(|x| x.is_finite())
            && b
    }

    /// Writes the framed line `"\n{...}\n"` into `out` (cleared first), no space after any colon.
    pub fn write(&self, out: &mut String) {
        out.clear();
        out.push_str("\n{\"timestamp\":");
        number(out, self.timestamp);
        out.push_str(",\"imu\":{\"gyro\":");
        array(out, &self.gyro);
        out.push_str(",\"accel_body\":");
        array(out, &self.accel_body);
        out.push_str("},\"position\":");
        array(out, &self.position);
        out.push_str(",\"velocity\":");
        array(out, &self.velocity);
        out.push_str(",\"quaternion\":");
        array(out, &self.quaternion);
        if let Some((v, i)) = self.battery {
            out.push_str(",\"battery\":{\"voltage\":");
            number(out, v);
            out.push_str(",\"current\":");
            number(out, i);
            out.push('}');
        }
        out.push_str("}\n");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_layout_by_hand() {
        // magic 18458 = 0x481A, rate 1200 = 0x04B0, count 7
        let mut b = vec![0x1A, 0x48, 0xB0, 0x04, 7, 0, 0, 0];
        for i in 0..16u16 {
            b.extend_from_slice(&(1000 + i).to_le_bytes());
        }
        let p = parse_servo_packet(&b).unwrap();
        assert_eq!(p.frame_rate, 1200);
        assert_eq!(p.frame_count, 7);
        assert_eq!(p.channels, 16);
        assert_eq!(p.pwm()[15], 1015);
        assert_eq!(p.encode(), b);
    }

    #[test]
    fn sequencer_rules() {
        let mut s = FrameSequencer::default();
        assert_eq!(s.classify(5), Sequence::First);
        assert_eq!(s.classify(6), Sequence::Next);
        assert_eq!(s.classify(6), Sequence::Repeat);
        assert_eq!(s.classify(9), Sequence::Gap { missed: 2 });
        assert_eq!(s.classify(8), Sequence::Stale);
        assert_eq!(s.last(), Some(9));
        assert_eq!(s.classify(0), Sequence::Reset);
        assert_eq!(s.classify(1), Sequence::Next);
        assert_eq!(s.classify(1000), Sequence::Gap { missed: 998 });
        assert_eq!(s.classify(1000 - REORDER_WINDOW - 1), Sequence::Reset);
    }

    #[test]
    fn numbers_round_trip() {
        for x in [0.0, 1.5, -9.80665, 1e-12, -3.2e12, 123456.789] {
            let mut s = String::new();
            number(&mut s, x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
        }
    }
}
