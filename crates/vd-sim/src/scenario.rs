//! Reference trajectories (NED, m) with analytic derivatives up to jerk.
//!
//! * `paper`: the paper's circle, `p_d = [r sin(wt), r cos(wt), −h − a sin(wt)]`, `w = 2π/T`
//!   (defaults r = 2 m, h = 2 m, a = 0.5 m, T = 10 s);
//! * `hover`: hold `[0, 0, −h]`;
//! * `step`: hover at `[0, 0, −h]`, then at `step_time` jump by `step` (m); the reference
//!   derivatives
//!   are zero (a true step, as a waypoint change);
//! * `figure8`: a lemniscate of Gerono in the horizontal plane, `[r sin(2wt)/2, r sin(wt), −h]`.
//!
//! How a flight starts is `scenario.start` ([`StartMode`]): on the reference (the default, after
//! a pre-flight of `scenario.settle_duration` seconds that is not recorded) or at rest
//! (docs/DESIGN.md §5.6).

use crate::toml_io::Key;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use strum::{EnumIter, EnumString, IntoStaticStr, VariantNames};
use vd_core::TrajectoryPoint;
use vd_core::check;

use crate::error::Result;
use crate::names;

/// Which reference is flown.
///
/// Names: serde and strum kebab-case ([`crate::names`]); `figure-8` is accepted for `figure8`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
#[derive(EnumString, IntoStaticStr, VariantNames, EnumIter)]
#[strum(serialize_all = "kebab-case")]
pub enum ScenarioKind {
    /// The paper's circle with vertical oscillation.
    #[default]
    Paper,
    /// Hold a point.
    Hover,
    /// Hover, then a position step.
    Step,
    /// Horizontal figure-8.
    #[strum(to_string = "figure8", serialize = "figure-8")]
    Figure8,
}

impl ScenarioKind {
    /// The names accepted on the command line (without the `figure-8` alias).
    pub const NAMES: &'static [&'static str] = <Self as strum::VariantNames>::VARIANTS;

    /// The name (`paper`, `hover`, `step`, `figure8`).
    pub fn name(self) -> &'static str {
        names::name(self)
    }

    /// Parses a scenario name; the error lists the valid ones.
    pub fn from_name(name: &str) -> Result<Self> {
        names::parse("scenario", name)
    }
}

/// How a flight starts (`scenario.start`; docs/DESIGN.md §5.6).
///
/// Names: serde and strum kebab-case ([`crate::names`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
#[derive(EnumString, IntoStaticStr, VariantNames, EnumIter)]
#[strum(serialize_all = "kebab-case")]
pub enum StartMode {
    /// On the reference, settled: before `t = 0` the closed loop flies the scenario's own
    /// reference for `scenario.settle_duration` seconds (from rest at `p_d(−settle_duration)`,
    /// not recorded, no fault, no sensor fault), so every controller's estimators reach their
    /// in-flight value by their own algorithm; at `t = 0` the rigid body is put on the reference
    /// (position, velocity, the Hopf attitude of `m (a_d − g e3)` with yaw `ψ_d`, its body rate),
    /// the rotor speeds and every controller state are kept, and the battery's state of charge
    /// and temperature are restored to `battery.soc0` and the initial temperature (its
    /// polarisation is kept: the pack is as after a take-off).
    #[default]
    OnReference,
    /// At rest, level, at `p_d(0)`, rotors at hover speed, every estimator at its initial value,
    /// while the reference may already move (the simulator before `scenario.start` existed).
    Rest,
}

impl StartMode {
    /// The names accepted in TOML (`on-reference`, `rest`).
    pub const NAMES: &'static [&'static str] = <Self as strum::VariantNames>::VARIANTS;

    /// The name (`on-reference`, `rest`).
    pub fn name(self) -> &'static str {
        names::name(self)
    }

    /// Parses a start name; the error lists the valid ones.
    pub fn from_name(name: &str) -> Result<Self> {
        names::parse("scenario.start", name)
    }
}

/// Longest accepted `scenario.settle_duration` (s).
pub const MAX_SETTLE_DURATION: f64 = 600.0;

/// The scenario section of the config.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioConfig {
    /// Which reference.
    pub kind: ScenarioKind,
    /// Flight duration (s).
    pub duration: f64,
    /// Period `T` of the circle / figure-8 (s).
    pub period: f64,
    /// Radius `r` (m).
    pub radius: f64,
    /// Mean height `h` above the origin (m; the reference z is `−h` in NED).
    pub height: f64,
    /// Vertical amplitude `a` of the paper circle (m).
    pub vertical_amplitude: f64,
    /// Step of the `step` scenario (m, NED).
    pub step: [f64; 3],
    /// Time of the step (s).
    pub step_time: f64,
    /// Desired yaw (rad).
    pub yaw: f64,
    /// Start of the "after the transient" metrics window (s).
    pub transient: f64,
    /// How the flight starts ([`StartMode`]): `"on-reference"` (default) or `"rest"`.
    pub start: StartMode,
    /// Length of the pre-flight of `start = "on-reference"` (s, in `[0, 600]`; 0 = put on the
    /// reference without a pre-flight, every estimator at its initial value). Default 30 s: the
    /// time PX4's hover-thrust estimator needs to settle (docs/DESIGN.md §5.6).
    pub settle_duration: f64,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        Self {
            kind: ScenarioKind::Paper,
            duration: 300.0,
            period: 10.0,
            radius: 2.0,
            height: 2.0,
            vertical_amplitude: 0.5,
            step: [1.0, 0.0, -0.5],
            step_time: 5.0,
            yaw: 0.0,
            transient: 10.0,
            start: StartMode::OnReference,
            settle_duration: 30.0,
        }
    }
}

impl ScenarioConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check::positive(self.duration).key("scenario.duration")?;
        check::positive(self.period).key("scenario.period")?;
        check::finite(self.radius).key("scenario.radius")?;
        check::finite(self.height).key("scenario.height")?;
        check::finite(self.vertical_amplitude).key("scenario.vertical_amplitude")?;
        for (i, s) in self.step.iter().enumerate() {
            check::finite(*s).key(&format!("scenario.step[{i}]"))?;
        }
        check::finite(self.step_time).key("scenario.step_time")?;
        check::finite(self.yaw).key("scenario.yaw")?;
        check::non_negative(self.transient).key("scenario.transient")?;
        check::in_range(
            self.settle_duration,
            vd_core::check::Interval::closed(0.0, MAX_SETTLE_DURATION),
        )
        .key("scenario.settle_duration")?;
        Ok(())
    }

    /// The reference at time `t` (s).
    pub fn reference(&self, t: f64) -> TrajectoryPoint<f64> {
        let h = self.height;
        let w = std::f64::consts::TAU / self.period;
        let r = self.radius;
        let mut point = TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -h), self.yaw);
        match self.kind {
            ScenarioKind::Hover => {}
            ScenarioKind::Step => {
                if t >= self.step_time {
                    point.position += Vector3::from(self.step);
                }
            }
            ScenarioKind::Paper => {
                let a = self.vertical_amplitude;
                let (s, c) = (w * t).sin_cos();
                let (w2, w3) = (w * w, w * w * w);
                point.position = Vector3::new(r * s, r * c, -h - a * s);
                point.velocity = Vector3::new(r * w * c, -r * w * s, -a * w * c);
                point.acceleration = Vector3::new(-r * w2 * s, -r * w2 * c, a * w2 * s);
                point.jerk = Vector3::new(-r * w3 * c, r * w3 * s, a * w3 * c);
            }
            ScenarioKind::Figure8 => {
                let (s1, c1) = (w * t).sin_cos();
                let (s2, c2) = (2.0 * w * t).sin_cos();
                let (w2, w3) = (w * w, w * w * w);
                point.position = Vector3::new(0.5 * r * s2, r * s1, -h);
                point.velocity = Vector3::new(r * w * c2, r * w * c1, 0.0);
                point.acceleration = Vector3::new(-2.0 * r * w2 * s2, -r * w2 * s1, 0.0);
                point.jerk = Vector3::new(-4.0 * r * w3 * c2, -r * w3 * c1, 0.0);
            }
        }
        point
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic derivatives agree with central differences of the next lower one.
    #[test]
    fn derivatives_match_finite_differences() {
        for kind in [
            ScenarioKind::Paper,
            ScenarioKind::Figure8,
            ScenarioKind::Hover,
        ] {
            let sc = ScenarioConfig {
                kind,
                period: 7.0,
                ..Default::default()
            };
            for &t in &[0.0, 1.3, 4.9, 11.0] {
                let h = 1e-5;
                let (a, b) = (sc.reference(t - h), sc.reference(t + h));
                let p = sc.reference(t);
                let close =
                    |x: Vector3<f64>, y: Vector3<f64>| (x - y).norm() < 1e-6 * (1.0 + y.norm());
                assert!(close((b.position - a.position) / (2.0 * h), p.velocity));
                assert!(close((b.velocity - a.velocity) / (2.0 * h), p.acceleration));
                assert!(close((b.acceleration - a.acceleration) / (2.0 * h), p.jerk));
            }
        }
    }

    #[test]
    fn paper_circle_matches_the_paper() {
        let sc = ScenarioConfig::default();
        let p = sc.reference(2.5).position; // quarter period
        assert!((p - Vector3::new(2.0, 0.0, -2.5)).norm() < 1e-12);
    }

    #[test]
    fn start_keys_parse_round_trip_and_name_their_key() {
        assert_eq!(StartMode::NAMES, ["on-reference", "rest"]);
        for m in [StartMode::OnReference, StartMode::Rest] {
            assert_eq!(serde_json::to_value(m).unwrap(), m.name());
            assert_eq!(StartMode::from_name(m.name()).unwrap(), m);
        }
        let e = StartMode::from_name("moving").unwrap_err().to_string();
        assert!(
            e.contains("scenario.start") && e.contains("on-reference, rest"),
            "{e}"
        );
        let c = crate::config::SimConfig::from_toml_str(
            "[scenario]\nstart = \"rest\"\nsettle_duration = 5.0\n[battery]\ncutoff_filter_s = 0.5\n",
        )
        .unwrap();
        assert_eq!(c.scenario.start, StartMode::Rest);
        assert_eq!(c.scenario.settle_duration, 5.0);
        assert_eq!(c.battery.cutoff_filter_s, 0.5);
        let text = c.to_toml_string().unwrap();
        assert_eq!(crate::config::SimConfig::from_toml_str(&text).unwrap(), c);
        for (toml, key) in [
            ("[scenario]\nstart = \"moving\"\n", "scenario.start"),
            (
                "[scenario]\nsettle_duration = -1.0\n",
                "scenario.settle_duration",
            ),
            (
                "[scenario]\nsettle_duration = 1e9\n",
                "scenario.settle_duration",
            ),
            (
                "[battery]\ncutoff_filter_s = -0.1\n",
                "battery.cutoff_filter_s",
            ),
        ] {
            let e = crate::config::SimConfig::from_toml_str(toml)
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "{toml}: {e}");
        }
        let d = ScenarioConfig::default();
        assert_eq!((d.start, d.settle_duration), (StartMode::OnReference, 30.0));
    }

    #[test]
    fn bad_values_name_the_key() {
        let sc = ScenarioConfig {
            period: 0.0,
            ..Default::default()
        };
        assert!(
            sc.validate()
                .unwrap_err()
                .to_string()
                .contains("scenario.period")
        );
        assert!(ScenarioKind::from_name("loop").is_err());
        assert_eq!(
            ScenarioKind::from_name("figure-8").unwrap(),
            ScenarioKind::Figure8
        );
        assert_eq!(ScenarioKind::NAMES, ["paper", "hover", "step", "figure8"]);
    }
}
