//! ArduCopter's OctaQuad X outputs → vdrone's coaxial X8 rotors, and PWM → ESC command.
//!
//! # Motor layout (`FRAME_CLASS 4` OctaQuad, `FRAME_TYPE 1` X)
//! Upstream `libraries/AP_Motors/AP_MotorsMatrix.cpp` (ArduPilot master `90700977c5`),
//! `setup_octaquad_matrix`, case `MOTOR_FRAME_TYPE_X` (lines 992–1006), lists the eight motors
//! (output `SERVOn` = motor `n`) as (angle clockwise from the nose, yaw factor): 1: 45° CCW,
//! 2: −45° CW, 3: −135° CCW, 4: 135° CW, 5: −45° CCW, 6: 45° CW, 7: 135° CCW, 8: −135° CW; `add_motor`
//! (lines 536–545) turns an angle into roll factor `cos(angle + 90°)` and pitch factor
//! `cos(angle)`; `AP_MotorsMatrix.h` lines 10–11 give yaw factor +1 for CCW, −1 for CW.
//!
//! vdrone's layout (`vd_core::allocation::coaxial_x8_geometry`) has arms at β = 45° (front-right),
//! 135°, 225°, 315° measured the same way (from body x towards body y, FRD), rotors 0–3 upper, 4–7
//! lower, and `s_i` the sign of the reaction torque about `z_B` (down). A propeller turning CCW
//! seen from above pushes the airframe clockwise seen from above, a positive yaw about the FRD
//! `z` axis: ArduPilot's yaw factor +1 (CCW) is vdrone's `s = +1`. Matching arm and spin sign
//! gives one vdrone rotor per ArduCopter motor ([`OCTAQUAD_X_TO_ROTOR`]); at each arm the CCW
//! rotor is vdrone's upper one (`s = [+1, −1, +1, −1]` on arms 0–3), which is where ArduCopter
//! puts motors 1–4.
//!
//! # PWM → ESC command
//! ArduCopter writes `pwm = MOT_PWM_MIN + (MOT_PWM_MAX − MOT_PWM_MIN)·a` for actuator `a ∈ [0, 1]`
//! (`AP_MotorsMulticopter::output_to_pwm`, `AP_MotorsMulticopter.cpp` lines 406–422), and
//! `a = MOT_SPIN_MIN + (MOT_SPIN_MAX − MOT_SPIN_MIN)·throttle` after its thrust curve and voltage
//! scaling (`Thrust_Linearization::thrust_to_actuator`, `AP_Motors_Thrust_Linearization.cpp`
//! line 104). An ESC calibrated to the same `MOT_PWM_MIN/MAX` turns the pulse back into its duty
//! `u = (pwm − PWM_MIN)/(PWM_MAX − PWM_MIN)`, clamped to `[0, 1]`, which is vdrone's open-loop ESC
//! command (`ω_ss = K_v u V_bus`). `MOT_SPIN_MIN/MAX` are therefore ArduCopter's business (they
//! shape `a`, not the ESC); the bridge needs only the PWM range. A pulse of 0 (outputs disabled
//! while disarmed) is `u = 0`.

use crate::error::{Result, SimError};
use crate::plant::propulsion::{PerRotor, ROTORS};

/// `OCTAQUAD_X_TO_ROTOR[n]` is the vdrone rotor driven by ArduCopter motor `n + 1` (output
/// channel `n`, 0-based).
pub const OCTAQUAD_X_TO_ROTOR: [usize; ROTORS] = [0, 3, 2, 1, 7, 4, 5, 6];

/// ArduCopter's OctaQuad X motors (angle clockwise from the nose in degrees, yaw factor), motor 1
/// first, as `AP_MotorsMatrix.cpp` lists them (lines 992–1006).
pub const OCTAQUAD_X_MOTORS: [(f64, f64); ROTORS] = [
    (45.0, 1.0),
    (-45.0, -1.0),
    (-135.0, 1.0),
    (135.0, -1.0),
    (-45.0, 1.0),
    (45.0, -1.0),
    (135.0, 1.0),
    (-135.0, -1.0),
];

/// How the bridge turns SITL's PWM outputs into vdrone's ESC commands.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EscMapping {
    /// ArduCopter's `MOT_PWM_MIN` (µs): the pulse of a stopped motor, `u = 0`.
    pub pwm_min: u16,
    /// ArduCopter's `MOT_PWM_MAX` (µs): the pulse of full duty, `u = 1`.
    pub pwm_max: u16,
    /// The output channel (0-based) of ArduCopter motor 1 (`SERVO1` = 0); motors 1–8 are the
    /// channels from here on.
    pub first_channel: usize,
}

impl Default for EscMapping {
    /// ArduCopter's defaults: `MOT_PWM_MIN = 1000`, `MOT_PWM_MAX = 2000`
    /// (`AP_MotorsMulticopter.cpp` lines 101 and 109), motors on `SERVO1..8`.
    fn default() -> Self {
        Self {
            pwm_min: 1000,
            pwm_max: 2000,
            first_channel: 0,
        }
    }
}

impl EscMapping {
    /// `pwm_min < pwm_max ≤ 2200` and the eight motor channels fit in a 32-channel packet
    /// (errors name `sitl.esc.*`).
    pub fn validate(&self) -> Result<()> {
        if self.pwm_max > 2200 {
            return Err(SimError::invalid_config(
                "sitl.esc.pwm_max",
                self.pwm_max,
                "<= 2200 µs",
            ));
        }
        if self.pwm_min >= self.pwm_max {
            return Err(SimError::invalid_config(
                "sitl.esc.pwm_min",
                self.pwm_min,
                "< sitl.esc.pwm_max",
            ));
        }
        if self.first_channel + ROTORS > super::protocol::MAX_CHANNELS {
            return Err(SimError::invalid_config(
                "sitl.esc.first_channel",
                self.first_channel,
                "<= 24 (8 motor channels in 32)",
            ));
        }
        Ok(())
    }

    /// The ESC duty of one pulse (µs): `(pwm − pwm_min)/(pwm_max − pwm_min)` clamped to `[0, 1]`.
    pub fn duty(&self, pwm: u16) -> f64 {
        let span = f64::from(self.pwm_max) - f64::from(self.pwm_min);
        ((f64::from(pwm) - f64::from(self.pwm_min)) / span).clamp(0.0, 1.0)
    }

    /// vdrone's ESC commands (rotor order of `coaxial_x8_geometry`) from the packet's PWM values;
    /// a channel the packet does not carry reads as 0 µs (`u = 0`).
    pub fn commands(&self, pwm: &[u16]) -> PerRotor {
        let mut u = [0.0; ROTORS];
        for (motor, rotor) in OCTAQUAD_X_TO_ROTOR.iter().enumerate() {
            let p = pwm.get(self.first_channel + motor).copied().unwrap_or(0);
            u[*rotor] = self.duty(p);
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vd_core::allocation::coaxial_x8_geometry;

    /// Each ArduCopter motor lands on the vdrone rotor with its arm position and spin sign:
    /// replayed from the angles and yaw factors, independent of the table.
    #[test]
    fn mapping_matches_angles_and_spins() {
        let g = coaxial_x8_geometry(1.0_f64);
        let mut seen = [false; ROTORS];
        for (motor, (angle, yaw)) in OCTAQUAD_X_MOTORS.iter().enumerate() {
            let a = angle.to_radians();
            let r = &g[OCTAQUAD_X_TO_ROTOR[motor]];
            // unit arm direction (x forward, y right) at `angle` clockwise from the nose
            let (x, y) = (a.cos(), a.sin());
            let n = (r.x * r.x + r.y * r.y).sqrt();
            assert!(
                (r.x / n - x).abs() < 1e-12 && (r.y / n - y).abs() < 1e-12,
                "motor {motor}"
            );
            assert_eq!(r.spin, *yaw, "motor {}", motor + 1);
            // ArduPilot's roll factor cos(angle + 90°) = −sin(angle) is vdrone's −y, pitch
            // factor cos(angle) its x (per unit arm): the same torque signs (τx = −y T, τy = x T)
            assert!(((a + std::f64::consts::FRAC_PI_2).cos() + r.y / n).abs() < 1e-12);
            assert!(!seen[OCTAQUAD_X_TO_ROTOR[motor]]);
            seen[OCTAQUAD_X_TO_ROTOR[motor]] = true;
        }
        // motors 1-4 are the upper rotors
        for m in 0..4 {
            assert!(!g[OCTAQUAD_X_TO_ROTOR[m]].lower);
        }
    }

    #[test]
    fn duty_by_hand() {
        let e = EscMapping::default();
        assert_eq!(e.duty(1000), 0.0);
        assert_eq!(e.duty(1500), 0.5);
        assert_eq!(e.duty(2000), 1.0);
        assert_eq!(e.duty(0), 0.0);
        assert_eq!(e.duty(2100), 1.0);
        let e = EscMapping {
            pwm_min: 1100,
            pwm_max: 1900,
            first_channel: 2,
        };
        assert_eq!(e.duty(1300), 0.25);
        let mut pwm = [0u16; 16];
        pwm[2] = 1900; // motor 1 → rotor 0
        pwm[3] = 1500; // motor 2 → rotor 3
        let u = e.commands(&pwm);
        assert_eq!(u[0], 1.0);
        assert_eq!(u[3], 0.5);
        assert_eq!(u[1], 0.0);
        assert!(
            EscMapping {
                pwm_min: 2000,
                ..EscMapping::default()
            }
            .validate()
            .is_err()
        );
        assert!(
            EscMapping {
                first_channel: 25,
                ..EscMapping::default()
            }
            .validate()
            .is_err()
        );
    }
}
