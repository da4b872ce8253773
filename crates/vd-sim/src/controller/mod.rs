//! Which controller flies: the paper's schemes and the study's comparators, and the vd-core
//! choices each one makes (observers, integral action, battery compensation, hover thrust, ESC
//! voltage, torque authority).

use serde::{Deserialize, Serialize};
use strum::{EnumCount, EnumIter, EnumString, IntoStaticStr, VariantArray, VariantNames};
use vd_core::{
    BatteryCompensation, EscVoltage, ForceObserver, HoverThrust, LiftLossAxis, TorqueAuthority,
    TorqueObserver, VdoVariant, cascade::VerticalLaw,
};

mod config;

use crate::error::Result;
use crate::names;
pub use config::{ControllerConfig, VoltageFeedForwardConfig};

/// Which controller flies (the names of `vd-sim --controllers`).
///
/// The paper's schemes (`baseline`, `ndo`, `vdo`) and the paper-literal VDO, plus the comparators
/// of
/// the study: what PX4 and ArduPilot ship against battery sag, the PID fix every engineer tries
/// first, and vdrone's VDO + bus-voltage feed-forward hybrid. The comparators without an observer
/// keep the paper's PD gains, so each row changes one thing.
///
/// Names: serde and strum kebab-case ([`crate::names`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[derive(EnumString, IntoStaticStr, VariantNames, VariantArray, EnumIter, EnumCount)]
#[strum(serialize_all = "kebab-case")]
pub enum ControllerKind {
    /// The paper's baseline: PD + feed-forward, no observers.
    Baseline,
    /// NDO in the translational loop, SMO in the rotational loop.
    Ndo,
    /// Corrected VDO + SMO (the proposed scheme).
    Vdo,
    /// The paper-literal VDO (no `ζ̇ m v` term) + SMO.
    VdoLiteral,
    /// Baseline + integral action on the position error (`controller.integral_gain`, anti-windup).
    Pid,
    /// Baseline + PX4-style battery scaling of thrust and torque set-points.
    Px4Battery,
    /// Baseline + PX4-style hover-thrust estimator.
    Px4Hover,
    /// The PX4 stack as users fly it: position P → velocity PI (PX4's default gains, time-scaled;
    /// [`vd_core::PositionCascadeGains::px4`]), hover-thrust estimator and battery scaling.
    Px4,
    /// Baseline + ArduPilot-style lift compensation.
    ArdupilotBattery,
    /// The ArduCopter stack: position P → velocity PI horizontally, position P → velocity P →
    /// acceleration PID vertically (ArduCopter's default `PSC_*` gains, time-scaled;
    /// [`vd_core::cascade::ArduCopterGains`]), `MOT_THST_HOVER` learning and ArduPilot's lift
    /// compensation.
    Ardupilot,
    /// Corrected VDO + SMO + measured-bus-voltage feed-forward in the ESC map.
    VdoVff,
    /// Corrected VDO + SMO + torque-authority compensation `ĝ = f/(f − Δf̂)` of the rate loop
    /// (docs/VDO_AXIS_COUPLING.md).
    VdoTorque,
    /// The controller vdrone recommends (docs/RECOMMENDED_CONTROLLER.md): `vdo-vff` with the
    /// torque-authority gain and the VDO at `controller.recommended_vdo` (λ = 2 s⁻¹), chosen on
    /// the study's design set.
    Vdrone,
}

impl ControllerKind {
    /// Every controller, in declaration (table) order.
    pub const ALL: [ControllerKind; <Self as strum::EnumCount>::COUNT] = {
        let variants = <Self as strum::VariantArray>::VARIANTS;
        let mut all = [Self::Baseline; <Self as strum::EnumCount>::COUNT];
        let mut i = 0;
        while i < all.len() {
            all[i] = variants[i];
            i += 1;
        }
        all
    };

    /// The paper's three schemes (the default of `vd-sim compare`).
    pub const PAPER: [ControllerKind; 3] = [Self::Baseline, Self::Ndo, Self::Vdo];

    /// The command-line name (kebab-case, as in TOML and the logs).
    pub fn name(self) -> &'static str {
        names::name(self)
    }

    /// Parses a command-line name; the error lists the valid ones.
    pub fn from_name(name: &str) -> Result<Self> {
        names::parse("controller", name)
    }

    /// What the controller is, in one line (the study's tables).
    pub fn description(self) -> &'static str {
        match self {
            Self::Baseline => "paper baseline (PD + feed-forward, no observer)",
            Self::Ndo => "NDO + SMO (paper comparator)",
            Self::Vdo => "VDO + SMO (paper, corrected ζ̇ term)",
            Self::VdoLiteral => "VDO as printed (no ζ̇ m v term) + SMO",
            Self::Pid => "baseline + position integral (K_i = K_p K_v / 10, anti-windup)",
            Self::Px4Battery => "baseline + PX4-style battery scaling",
            Self::Px4Hover => "baseline + PX4-style hover-thrust estimator",
            Self::Px4 => "PX4 stack: pos P → vel PI, hover-thrust estimator, battery scaling",
            Self::ArdupilotBattery => "baseline + ArduPilot-style lift compensation",
            Self::Ardupilot => {
                "ArduCopter stack: pos P → vel P → accel PID, MOT_THST_HOVER learning, lift compensation"
            }
            Self::VdoVff => "VDO + SMO + measured bus-voltage feed-forward (vdrone hybrid)",
            Self::VdoTorque => "VDO + SMO + torque-authority gain f/(f − Δf̂) on α_d (vdrone)",
            Self::Vdrone => {
                "vdrone's recommended controller: VDO (λ = 2 s⁻¹) + SMO + bus-voltage feed-forward + torque-authority gain"
            }
        }
    }

    /// The force observer this controller runs, with its parameters from `[controller]`
    /// (`vdo-literal` always along the paper's current thrust axis).
    pub fn force_observer(self, c: &ControllerConfig) -> ForceObserver<f64> {
        let vdo = |variant, lift_loss_axis| ForceObserver::Vdo {
            params: c.vdo,
            variant,
            lift_loss_axis,
        };
        match self {
            Self::Ndo => ForceObserver::Ndo(c.ndo),
            Self::Vdo | Self::VdoVff | Self::VdoTorque => {
                vdo(VdoVariant::Corrected, c.lift_loss_axis)
            }
            Self::VdoLiteral => vdo(VdoVariant::PaperLiteral, LiftLossAxis::Current),
            Self::Vdrone => ForceObserver::Vdo {
                params: c.recommended_vdo,
                variant: VdoVariant::Corrected,
                lift_loss_axis: c.lift_loss_axis,
            },
            Self::Baseline
            | Self::Pid
            | Self::Px4Battery
            | Self::Px4Hover
            | Self::Px4
            | Self::ArdupilotBattery
            | Self::Ardupilot => ForceObserver::None,
        }
    }

    /// The torque observer this controller runs: the SMO with every observer, none without.
    pub fn torque_observer(self, c: &ControllerConfig) -> TorqueObserver<f64> {
        match self.force_observer(c) {
            ForceObserver::None => TorqueObserver::None,
            _ => TorqueObserver::Smo(c.smo),
        }
    }

    /// Whether the position loop integrates its error.
    pub fn integral(self) -> bool {
        matches!(self, Self::Pid | Self::Px4 | Self::Ardupilot)
    }

    /// The translational gains this controller flies: `[controller.translational]`, with
    /// `controller.integral_gain` for `pid`, and the stack's position cascade for `px4`
    /// (`controller.px4_gains`) and `ardupilot` (`controller.ardupilot_gains`).
    pub fn translational(self, c: &ControllerConfig) -> vd_core::TranslationalParams<f64> {
        match self {
            Self::Px4 => c.px4_gains.translational(c.translational),
            Self::Ardupilot => c.ardupilot_gains.translational(c.translational),
            Self::Pid => vd_core::TranslationalParams {
                ki: c.integral_gain,
                ..c.translational
            },
            Self::Baseline
            | Self::Ndo
            | Self::Vdo
            | Self::VdoLiteral
            | Self::Px4Battery
            | Self::Px4Hover
            | Self::ArdupilotBattery
            | Self::VdoVff
            | Self::VdoTorque
            | Self::Vdrone => c.translational,
        }
    }

    /// The battery compensation of the set-points, with its parameters from `[controller]`
    /// (`resistance.cells` = `cells`, the pack's).
    pub fn battery_compensation(
        self,
        c: &ControllerConfig,
        cells: u32,
    ) -> BatteryCompensation<f64> {
        let resistance = vd_core::ResistanceParams {
            cells: f64::from(cells),
            ..c.resistance
        };
        match self {
            Self::Px4Battery | Self::Px4 => BatteryCompensation::Px4Scaling {
                scaling: c.px4_scaling,
                resistance,
            },
            Self::ArdupilotBattery | Self::Ardupilot => BatteryCompensation::ArduPilotLift {
                lift: c.ardupilot_lift,
                resistance,
            },
            Self::Baseline
            | Self::Ndo
            | Self::Vdo
            | Self::VdoLiteral
            | Self::Pid
            | Self::Px4Hover
            | Self::VdoVff
            | Self::VdoTorque
            | Self::Vdrone => BatteryCompensation::None,
        }
    }

    /// The hover thrust of the position loop, with the estimator's parameters from `[controller]`
    /// (`controller.hover_thrust_estimator` for PX4, `controller.throttle_hover` for ArduCopter).
    pub fn hover_thrust(self, c: &ControllerConfig) -> HoverThrust<f64> {
        match self {
            Self::Px4Hover | Self::Px4 => HoverThrust::Estimator(c.hover_thrust_estimator),
            Self::Ardupilot => HoverThrust::ArduPilotLearning(c.throttle_hover),
            Self::Baseline
            | Self::Ndo
            | Self::Vdo
            | Self::VdoLiteral
            | Self::Pid
            | Self::Px4Battery
            | Self::ArdupilotBattery
            | Self::VdoVff
            | Self::VdoTorque
            | Self::Vdrone => HoverThrust::Nominal,
        }
    }

    /// The vertical law: ArduCopter's acceleration PID for `ardupilot`
    /// (`controller.ardupilot_gains`), the paper's `z` row for every other controller.
    pub fn vertical(self, c: &ControllerConfig) -> VerticalLaw<f64> {
        match self {
            Self::Ardupilot => c.ardupilot_gains.vertical(),
            _ => VerticalLaw::Paper,
        }
    }

    /// The voltage of the ESC map, with the feed-forward's parameters from `[controller]`.
    pub fn esc_voltage(self, c: &ControllerConfig) -> EscVoltage<f64> {
        match self {
            Self::VdoVff | Self::Vdrone => EscVoltage::FeedForward(c.voltage_feed_forward.params()),
            Self::Baseline
            | Self::Ndo
            | Self::Vdo
            | Self::VdoLiteral
            | Self::Pid
            | Self::Px4Battery
            | Self::Px4Hover
            | Self::Px4
            | Self::ArdupilotBattery
            | Self::Ardupilot
            | Self::VdoTorque => EscVoltage::Reference,
        }
    }

    /// The torque-authority compensation: `lift-loss-ratio` for `vdo-torque` and `vdrone`, else
    /// `configured`.
    pub fn torque_authority(self, configured: TorqueAuthority) -> TorqueAuthority {
        match self {
            Self::VdoTorque | Self::Vdrone => TorqueAuthority::LiftLossRatio,
            _ => configured,
        }
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_all_is_in_declaration_order() {
        for k in ControllerKind::ALL {
            assert_eq!(ControllerKind::from_name(k.name()).unwrap(), k);
        }
        assert_eq!(ControllerKind::ALL.len(), 13);
        assert_eq!(ControllerKind::ALL[0], ControllerKind::Baseline);
        assert_eq!(ControllerKind::ALL[11], ControllerKind::VdoTorque);
        // the names as the CLI, the wheel and the logs know them
        let names: Vec<_> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(
            names,
            [
                "baseline",
                "ndo",
                "vdo",
                "vdo-literal",
                "pid",
                "px4-battery",
                "px4-hover",
                "px4",
                "ardupilot-battery",
                "ardupilot",
                "vdo-vff",
                "vdo-torque",
                "vdrone"
            ]
        );
        let e = ControllerKind::from_name("pid-tuned")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`controller` = pid-tuned") && e.contains("vdo-torque"),
            "{e}"
        );
    }

    #[test]
    fn vdrone_is_the_composition_the_study_flies() {
        // vdrone.study.catalogue.COMPOSITIONS: `vdo-vff` with the torque-authority gain and the
        // VDO gain λ = 2 (the study flies it that way in a build without the kind)
        let c = crate::SimConfig::paper();
        assert_eq!(c.controller.recommended_vdo.gain, 2.0);
        let mut composed = c.clone();
        composed.controller.torque_authority.compensation = TorqueAuthority::LiftLossRatio;
        composed.controller.vdo.gain = 2.0;
        assert_eq!(
            c.cascade_params(ControllerKind::Vdrone),
            composed.cascade_params(ControllerKind::VdoVff)
        );
        assert_ne!(
            c.cascade_params(ControllerKind::Vdrone),
            c.cascade_params(ControllerKind::VdoVff)
        );
    }

    #[test]
    fn every_controller_has_a_description() {
        let mut seen = std::collections::HashSet::new();
        for k in ControllerKind::ALL {
            assert!(!k.description().is_empty());
            assert!(seen.insert(k.description()), "{k}");
        }
    }

    #[test]
    fn cascade_params_of_every_controller_round_trip_through_serde() {
        // the choice enums carry their parameters: what a binding or a log would (de)serialise
        let c = crate::config::SimConfig::paper();
        for k in ControllerKind::ALL {
            let p = c.cascade_params(k);
            let json = serde_json::to_string(&p).unwrap();
            let back: vd_core::CascadeParams<f64> = serde_json::from_str(&json).unwrap();
            assert_eq!(back, p, "{k}: {json}");
        }
        let p = c.cascade_params(ControllerKind::Px4);
        let v = serde_json::to_value(p).unwrap();
        assert!(
            v["battery_compensation"]["px4-scaling"]["scaling"].is_object(),
            "{v}"
        );
        assert!(v["hover_thrust"]["estimator"].is_object(), "{v}");
        assert_eq!(v["force_observer"], "none");
    }

    #[test]
    fn the_stacks_fly_their_position_cascades() {
        let c = crate::config::SimConfig::paper();
        let px4 = c.cascade_params(ControllerKind::Px4).translational;
        let ap = c.cascade_params(ControllerKind::Ardupilot).translational;
        // hand values: PX4 horizontal k = 5.6/√2.11, K_p = k² 2.11 = 31.36, K_v = 1.8 k,
        // K_i = k³ 0.4·0.95
        let k: f64 = 5.6 / 2.11f64.sqrt();
        assert!((px4.kp.x - 31.36).abs() < 1e-9);
        assert!((px4.kv.x - 1.8 * k).abs() < 1e-9);
        assert!((px4.ki.x - k.powi(3) * 0.4 * 0.95).abs() < 1e-9);
        // ArduCopter horizontal as before: k = 5.6/√3, K_p = 31.36, K_i = k³ · 1 · 1; vertically
        // no position integral, and the acceleration PID with k = 2.8/√5: K_pz = k, K_vz = 5 k,
        // K_ia = 0.1 k, K_pa = 0.05, cut-offs 20 k, 5 k, 2 k Hz
        let k: f64 = 5.6 / 3f64.sqrt();
        assert!((ap.kp.x - 31.36).abs() < 1e-9);
        assert!((ap.ki.x - k.powi(3)).abs() < 1e-9);
        assert_eq!(ap.ki.z, 0.0);
        let p = c.cascade_params(ControllerKind::Ardupilot);
        let VerticalLaw::ArduCopterAccelPid(v) = p.vertical else {
            panic!("{:?}", p.vertical)
        };
        let k: f64 = 2.8 / 5f64.sqrt();
        assert!((v.position_p - k).abs() < 1e-12);
        assert!((v.velocity_p - 5.0 * k).abs() < 1e-12);
        assert!((v.accel.i - 0.1 * k).abs() < 1e-12);
        assert_eq!((v.accel.p, v.accel.imax), (0.05, 0.8));
        assert!((v.accel.error_cutoff - 20.0 * k).abs() < 1e-12);
        assert!((v.accel.velocity_error_cutoff - 5.0 * k).abs() < 1e-12);
        assert!((v.accel.throttle_cutoff - 2.0 * k).abs() < 1e-12);
        assert!(matches!(
            p.battery_compensation,
            BatteryCompensation::ArduPilotLift { .. }
        ));
        assert!(matches!(p.hover_thrust, HoverThrust::ArduPilotLearning(_)));
        // every other controller keeps the paper's vertical law
        for k in ControllerKind::ALL {
            if k != ControllerKind::Ardupilot {
                assert_eq!(c.cascade_params(k).vertical, VerticalLaw::Paper, "{k}");
            }
        }
        // the baseline keeps the paper's gains and no integral
        let base = c.cascade_params(ControllerKind::Baseline).translational;
        assert_eq!(base, c.controller.translational);
    }
}
