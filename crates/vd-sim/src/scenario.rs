//! Reference trajectories (NED, m) with analytic derivatives up to jerk.
//!
//! * `paper`: the paper's circle, `p_d = [r sin(wt), r cos(wt), −h − a sin(wt)]`, `w = 2π/T`
//!   (defaults r = 2 m, h = 2 m, a = 0.5 m, T = 10 s);
//! * `hover`: hold `[0, 0, −h]`;
//! * `step`: hover at `[0, 0, −h]`, then at `step_time` jump by `step` (m); the reference
//!   derivatives
//!   are zero (a true step, as a waypoint change);
//! * `figure8`: a lemniscate of Gerono in the horizontal plane, `[r sin(2wt)/2, r sin(wt), −h]`.

use crate::config::Key;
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
