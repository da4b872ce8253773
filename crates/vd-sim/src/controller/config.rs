//! The controller section `[controller]`: the vd-core gains of every controller.

use serde::{Deserialize, Serialize};
use vd_core::check;
use vd_core::{
    AttitudeReferenceParams, BatteryScalingParams, HoverThrustParams, LiftCompensationParams,
    NdoParams, PositionCascadeGains, ResistanceParams, RotationalParams, SmoParams,
    StaleStateParams, TranslationalParams, VdoParams, VoltageFeedForwardParams,
    cascade::ArduCopterGains, compensation::ThrottleHoverParams,
};

use crate::error::{Result, SimError};
use crate::toml_io::Key;

/// The gains of the vd-core cascade, for every controller (section `[controller]`): each
/// controller ([`ControllerKind`](super::ControllerKind)) uses the sub-sections it needs, and every
/// sub-section is validated, whichever controller flies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Translational loop gains.
    pub translational: TranslationalParams<f64>,
    /// VDO bandwidth and initial estimate.
    pub vdo: VdoParams<f64>,
    /// Axis along which the VDO's `Δf̂` enters `F_d` (`vdo-literal` always uses the paper's
    /// current thrust axis).
    pub lift_loss_axis: vd_core::LiftLossAxis,
    /// NDO gains and initial estimate.
    pub ndo: NdoParams<f64>,
    /// Attitude-reference singularity limits.
    pub attitude_reference: AttitudeReferenceParams<f64>,
    /// Rotational loop gains.
    pub rotational: RotationalParams<f64>,
    /// SMO gains.
    pub smo: SmoParams<f64>,
    /// Torque-authority compensation of the rotational law (`compensation` is forced to
    /// `lift-loss-ratio` by the `vdo-torque` controller; the paper's is `nominal`).
    pub torque_authority: vd_core::TorqueAuthorityParams<f64>,
    /// Bus voltage the ESC map was calibrated at, `V_ref` (V).
    pub reference_voltage: f64,
    /// Integral gain `K_i` of the PID comparators (s⁻³); default `K_p K_v / 10` (see
    /// `TranslationalParams::with_integral`).
    pub integral_gain: nalgebra::Vector3<f64>,
    /// Position cascade of the `px4` stack (PX4's default gains, time-scaled).
    pub px4_gains: PositionCascadeGains<f64>,
    /// Position controller of the `ardupilot` stack (ArduCopter's default gains, time-scaled):
    /// horizontal cascade and the vertical acceleration PID (`accel_z`).
    pub ardupilot_gains: ArduCopterGains<f64>,
    /// PX4-style battery scaling.
    pub px4_scaling: BatteryScalingParams<f64>,
    /// ArduPilot-style lift compensation.
    pub ardupilot_lift: LiftCompensationParams<f64>,
    /// Resistance estimation of the battery compensations (`cells` is taken from `battery.cells`).
    pub resistance: ResistanceParams<f64>,
    /// PX4-style hover-thrust estimator.
    pub hover_thrust_estimator: HoverThrustParams<f64>,
    /// ArduCopter's `MOT_THST_HOVER` learning (used by `ardupilot`).
    pub throttle_hover: ThrottleHoverParams<f64>,
    /// Voltage feed-forward filter (used by `vdo-vff`).
    pub voltage_feed_forward: VoltageFeedForwardConfig,
    /// Frozen-sample detection of the translational tick (rejects a bit-identical state estimate).
    pub stale_state: StaleStateParams,
    /// The VDO of the recommended `vdrone` controller (bandwidth λ = 2 s⁻¹ (1/s), chosen on the
    /// study's design set, docs/RECOMMENDED_CONTROLLER.md; initial estimate as `vdo`'s).
    pub recommended_vdo: VdoParams<f64>,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            translational: TranslationalParams::default(),
            vdo: VdoParams::default(),
            lift_loss_axis: vd_core::LiftLossAxis::Current,
            ndo: NdoParams::default(),
            attitude_reference: AttitudeReferenceParams::default(),
            rotational: RotationalParams::default(),
            smo: SmoParams::default(),
            torque_authority: vd_core::TorqueAuthorityParams::default(),
            reference_voltage: 25.2,
            integral_gain: TranslationalParams::<f64>::default().with_integral().ki,
            px4_gains: PositionCascadeGains::px4(),
            ardupilot_gains: ArduCopterGains::default(),
            px4_scaling: BatteryScalingParams::default(),
            ardupilot_lift: LiftCompensationParams::default(),
            resistance: ResistanceParams::default(),
            hover_thrust_estimator: HoverThrustParams::default(),
            throttle_hover: ThrottleHoverParams::default(),
            voltage_feed_forward: VoltageFeedForwardConfig::default(),
            stale_state: StaleStateParams::default(),
            recommended_vdo: VdoParams {
                gain: 2.0,
                ..VdoParams::default()
            },
        }
    }
}

impl ControllerConfig {
    /// Checks every sub-section once; errors name the key path (`controller.smo.l1`).
    pub fn validate(&self) -> Result<()> {
        section("translational", self.translational.validate())?;
        check::each(&self.integral_gain, check::non_negative).key("controller.integral_gain")?;
        section("vdo", self.vdo.validate())?;
        section("recommended_vdo", self.recommended_vdo.validate())?;
        section("ndo", self.ndo.validate())?;
        section("attitude_reference", self.attitude_reference.validate())?;
        section("rotational", self.rotational.validate())?;
        section("smo", self.smo.validate())?;
        section("torque_authority", self.torque_authority.validate())?;
        check::positive(self.reference_voltage).key("controller.reference_voltage")?;
        section("px4_gains", self.px4_gains.validate())?;
        section("ardupilot_gains", self.ardupilot_gains.validate())?;
        section("px4_scaling", self.px4_scaling.validate())?;
        section("ardupilot_lift", self.ardupilot_lift.validate())?;
        // `cells` is replaced by `battery.cells` when flown, but a NaN written here must not pass
        section("resistance", self.resistance.validate())?;
        section(
            "hover_thrust_estimator",
            self.hover_thrust_estimator.validate(),
        )?;
        section("throttle_hover", self.throttle_hover.validate())?;
        section(
            "voltage_feed_forward",
            self.voltage_feed_forward.params().validate(),
        )
    }
}

/// The voltage feed-forward sub-section `[controller.voltage_feed_forward]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VoltageFeedForwardConfig {
    /// Ignored: the controller decides (`vdo-vff` uses the feed-forward). Kept so that configs and
    /// logs written with it still parse; always written as `false`.
    pub enabled: bool,
    /// Low-pass time constant `τ` of the measured bus voltage (s).
    pub time_constant: f64,
    /// Lowest voltage used, as a fraction of `V_ref` (dimensionless, in (0, 1]).
    pub min_fraction: f64,
}

impl Default for VoltageFeedForwardConfig {
    fn default() -> Self {
        let p = VoltageFeedForwardParams::<f64>::default();
        Self {
            enabled: false,
            time_constant: p.time_constant,
            min_fraction: p.min_fraction,
        }
    }
}

impl VoltageFeedForwardConfig {
    /// The vd-core parameters.
    pub fn params(&self) -> VoltageFeedForwardParams<f64> {
        VoltageFeedForwardParams {
            time_constant: self.time_constant,
            min_fraction: self.min_fraction,
        }
    }
}

/// Maps a vd-core parameter error of the sub-section `name` to its key path
/// (`smo.l1` → `controller.smo.l1`, `hover_thrust.gate` →
/// `controller.hover_thrust_estimator.gate`).
fn section(name: &str, r: vd_core::Result<()>) -> Result<()> {
    r.map_err(|e| match e {
        vd_core::Error::InvalidParameter {
            field,
            value,
            expected,
        } => {
            let path = match field.split_once('.') {
                Some((_, key)) => format!("controller.{name}.{key}"),
                None => format!("controller.{name}"),
            };
            SimError::invalid_config(path, value, expected.to_string())
        }
        other => SimError::Core(other),
    })
}

#[cfg(test)]
mod tests {
    use crate::config::SimConfig;

    fn err(text: &str) -> String {
        SimConfig::from_toml_str(text).unwrap_err().to_string()
    }

    #[test]
    fn every_sub_section_is_validated_with_its_key_path() {
        for (toml, key) in [
            ("[controller.smo]\nl1 = -5.0\n", "`controller.smo.l1` = -5"),
            (
                "[controller.vdo]\ngain = 0.0\n",
                "`controller.vdo.gain` = 0",
            ),
            (
                "[controller.ndo]\ngain = [1.0, nan, 1.0]\n",
                "`controller.ndo.gain` = NaN",
            ),
            (
                "[controller.px4_scaling]\nmax_scale = 0.5\n",
                "`controller.px4_scaling.max_scale` = 0.5 (expected >= 1)",
            ),
            (
                "[controller.ardupilot_lift]\nthrust_expo = 1.5\n",
                "`controller.ardupilot_lift.thrust_expo` = 1.5 (expected in [0, 1])",
            ),
            (
                "[controller.px4_gains]\nposition_p = [1.0, 1.0, 1.0]\nvelocity_p = [1.8, 1.8, 4.0]\nvelocity_i = [0.4, 0.4, 2.0]\ntime_scale = [1.0, 0.0, 1.0]\n",
                "`controller.px4_gains.time_scale` = 0",
            ),
            (
                "[controller.ardupilot_lift]\nmin_voltage = 30.0\n",
                "`controller.ardupilot_lift.min_voltage` = 30",
            ),
            (
                "[controller.px4_scaling]\nthrust_model_factor = 1.5\n",
                "`controller.px4_scaling.thrust_model_factor` = 1.5 (expected in [0, 1])",
            ),
            (
                "[controller.ardupilot_gains.accel_z]\np = 0.0\n",
                "`controller.ardupilot_gains.accel_z.p` = 0",
            ),
            (
                "[controller.ardupilot_gains]\nvelocity_p = [2.0, 2.0, -5.0]\n",
                "`controller.ardupilot_gains.velocity_p` = -5",
            ),
            (
                "[controller.throttle_hover]\nmax = 0.1\n",
                "`controller.throttle_hover.max` = 0.1",
            ),
            (
                "[controller.throttle_hover]\ninitial = { value = -0.2 }\n",
                "`controller.throttle_hover.initial` = -0.2",
            ),
            (
                "[controller.hover_thrust_estimator]\ngate = -1.0\n",
                "`controller.hover_thrust_estimator.gate` = -1",
            ),
            (
                "[controller.voltage_feed_forward]\nmin_fraction = 2.0\n",
                "`controller.voltage_feed_forward.min_fraction` = 2",
            ),
            (
                "[controller.resistance]\nforgetting = 0.0\n",
                "`controller.resistance.forgetting` = 0",
            ),
            (
                "[controller.torque_authority]\nmax_gain = 0.5\n",
                "`controller.torque_authority.max_gain` = 0.5",
            ),
            (
                "[controller]\nintegral_gain = [1.0, -1.0, 1.0]\n",
                "`controller.integral_gain` = -1",
            ),
            (
                "[controller]\nreference_voltage = 0.0\n",
                "`controller.reference_voltage` = 0",
            ),
        ] {
            let e = err(toml);
            assert!(e.contains(key), "{toml:?}: {e}");
        }
    }

    #[test]
    fn the_arducopter_sections_parse_round_trip_and_keep_their_shapes() {
        let text = "[controller.throttle_hover]\ntime_constant = 5.0\nmin = 0.2\nmax = 0.6\n\
                    initial = { value = 0.35 }\nclimb_rate_threshold = 0.5\n\
                    tilt_threshold = 0.1\nlearn = \"learn\"\n\
                    [controller.ardupilot_gains]\ntime_scale = [3.0, 3.0, 1.2]\n\
                    [controller.ardupilot_gains.accel_z]\np = 0.06\nthrottle_cutoff = 0.0\n";
        let c = SimConfig::from_toml_str(text).unwrap();
        let h = &c.controller.throttle_hover;
        assert_eq!((h.time_constant, h.min, h.max), (5.0, 0.2, 0.6));
        assert_eq!(
            h.initial,
            vd_core::compensation::ThrottleHoverStart::Value(0.35)
        );
        assert_eq!(h.learn, vd_core::compensation::HoverLearn::Learn);
        let g = &c.controller.ardupilot_gains;
        assert_eq!(g.time_scale.z, 1.2);
        assert_eq!(
            (g.accel_z.p, g.accel_z.throttle_cutoff, g.accel_z.i),
            (0.06, 0.0, 0.1)
        );
        // the defaults kept where the document is silent
        assert_eq!(g.velocity_p.z, 5.0);
        let back = SimConfig::from_toml_str(&c.to_toml_string().unwrap()).unwrap();
        assert_eq!(back.controller, c.controller);
        // and the paper document, with `initial = "nominal"`
        let paper = SimConfig::paper().to_toml_string().unwrap();
        assert!(paper.contains("initial = \"nominal\""), "{paper}");
        assert_eq!(
            SimConfig::from_toml_str(&paper).unwrap().controller,
            SimConfig::paper().controller
        );
        // shapes are exact
        let e = err("[controller.ardupilot_gains]\ntime_scale = [1.0, 1.0]\n");
        assert!(e.contains("controller.ardupilot_gains.time_scale"), "{e}");
        let e = err("[controller]\nthrottle_hover = [1.0, 2.0]\n");
        assert!(e.contains("controller.throttle_hover"), "{e}");
    }

    #[test]
    fn the_ignored_enabled_flag_still_parses_and_round_trips() {
        let c = SimConfig::from_toml_str("[controller.voltage_feed_forward]\nenabled = true\n")
            .unwrap();
        assert!(c.controller.voltage_feed_forward.enabled);
        let text = SimConfig::paper().to_toml_string().unwrap();
        assert!(
            text.contains("[controller.voltage_feed_forward]\nenabled = false\n"),
            "{text}"
        );
    }
}
