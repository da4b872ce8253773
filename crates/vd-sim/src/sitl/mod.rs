//! `vd-sim sitl`: vdrone's plant as the external physics of ArduPilot's SITL (its "JSON" backend,
//! `--model JSON`), in lockstep over UDP (docs/ARDUPILOT_SITL.md).
//!
//! * [`protocol`]: the servo packet SITL sends and the state line it reads back;
//! * [`frame`]: ArduCopter's OctaQuad X motors → vdrone's rotors, PWM → ESC command;
//! * [`session`]: one session without the socket (frame sequencing, lockstep time, counters);
//! * [`vehicle`]: the plant with a ground, sensors, power module and faults behind a session;
//! * [`bridge`]: the UDP loop ([`bridge::serve`]) with its bounds and timing;
//! * [`log`]: the session's MCAP log; [`run`]: a whole session from a config ([`run::run_session`]).
//!
//! Frames: earth NED from home, body FRD; SI units.

pub mod bridge;
pub mod frame;
pub mod log;
pub mod protocol;
pub mod run;
pub mod session;
pub mod vehicle;

pub use bridge::{BridgeOptions, BridgeReport, serve};
pub use frame::{EscMapping, OCTAQUAD_X_TO_ROTOR};
pub use protocol::{ServoPacket, StateLine, parse_servo_packet};
pub use run::{SitlOptions, run_session};
pub use session::{Session, SessionOptions, SessionStats, SitlPlant};
pub use vehicle::{Ground, SitlVehicle};
