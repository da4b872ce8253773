//! Unit tests of the cascade's parameters.

use super::*;
use crate::Error;

#[test]
fn authority_gain_is_the_clamped_lift_loss_ratio() {
    let p = TorqueAuthorityParams {
        compensation: TorqueAuthority::LiftLossRatio,
        max_gain: 2.5f64,
    };
    // hand-computed: 30 / (30 − 10) = 1.5; 40 / (40 − 8) = 1.25
    assert_eq!(p.gain(30.0, 10.0, 1.0), 1.5);
    assert_eq!(p.gain(40.0, 8.0, 1.0), 1.25);
    // the hover-thrust estimator's m̂/m alone, and both: 1.2 · 1.5 = 1.8
    assert_eq!(p.gain(30.0, 0.0, 1.4), 1.4);
    assert_eq!(p.gain(30.0, 10.0, 1.2), 1.8);
    // more lift than modelled never lowers the gain; no thrust, no scaling
    assert_eq!(p.gain(30.0, -5.0, 1.0), 1.0);
    assert_eq!(p.gain(30.0, 0.0, 0.8), 1.0);
    assert_eq!(p.gain(0.0, 3.0, 1.0), 1.0);
    assert_eq!(p.gain(-1.0, 3.0, 1.0), 1.0);
    // the bound: 30 / (30 − 18) = 2.5 exactly, and everything beyond it, incl. Δf̂ ≥ f
    assert_eq!(p.gain(30.0, 18.0, 1.0), 2.5);
    assert_eq!(p.gain(30.0, 25.0, 1.0), 2.5);
    assert_eq!(p.gain(30.0, 30.0, 1.0), 2.5);
    assert_eq!(p.gain(30.0, 1e300, 1.0), 2.5);
    assert_eq!(p.gain(30.0, 0.0, 1e300), 2.5);
    assert_eq!(p.gain(1e-300, 1e-301, 1.0), 1e-300 / (1e-300 - 1e-301));
    // the paper's law
    let nominal = TorqueAuthorityParams::<f64>::default();
    assert_eq!(nominal.compensation, TorqueAuthority::Nominal);
    assert_eq!(nominal.gain(30.0, 10.0, 1.4), 1.0);
}

#[test]
fn stack_gains_are_the_position_p_velocity_pi_cascade() {
    // the stack's cascade written out, against the law with the mapped gains, for arbitrary
    // errors: v_sp = K_pos e_p + v_d, a = K_vel (v_sp − v) + K_vi ∫(v_sp − v), with
    // ∫(v_sp − v) = K_pos ∫e_p + e_p (v_d = ṗ_d, integrator started at zero)
    for g in [
        PositionCascadeGains::<f64>::px4(),
        PositionCascadeGains::ardupilot(),
    ] {
        let t = g.translational(TranslationalParams::default());
        let (e_p, e_v, int_e_p) = (
            nalgebra::Vector3::new(0.3, -0.2, 0.1),
            nalgebra::Vector3::new(-0.05, 0.4, 0.2),
            nalgebra::Vector3::new(0.7, 0.1, -0.3),
        );
        for i in 0..3 {
            let k = g.time_scale[i];
            let (kpos, kvel, kvi) = (
                k * g.position_p[i],
                k * g.velocity_p[i],
                k * k * g.velocity_i[i],
            );
            let velocity_error = kpos * e_p[i] + e_v[i];
            let integral = kpos * int_e_p[i] + e_p[i];
            let stack = kvel * velocity_error + kvi * integral;
            let law = t.kp[i] * e_p[i] + t.kv[i] * e_v[i] + t.ki[i] * int_e_p[i];
            assert!((stack - law).abs() < 1e-12, "{i}: {stack} vs {law}");
        }
        // the proportional stiffness K_vel K_pos + K_vi is the paper's K_p (same natural
        // frequency), the velocity gain is the stack's own ratio
        let paper = TranslationalParams::<f64>::default();
        let stiffness =
            t.kv.component_mul(&(g.time_scale.component_mul(&g.position_p)))
                + g.time_scale
                    .component_mul(&g.time_scale)
                    .component_mul(&g.velocity_i);
        assert!((stiffness - paper.kp).norm() < 1e-9, "{stiffness}");
        assert!(g.validate().is_ok());
    }
    let bad = PositionCascadeGains {
        time_scale: nalgebra::Vector3::new(1.0, 0.0, 1.0),
        ..PositionCascadeGains::<f64>::px4()
    };
    assert!(bad.validate().is_err());
}

#[test]
fn authority_gain_bound_is_validated() {
    for bad in [0.5, 0.0, -1.0, f64::NAN, f64::INFINITY] {
        let p = TorqueAuthorityParams {
            max_gain: bad,
            ..Default::default()
        };
        let e = p.validate().unwrap_err();
        assert!(
            matches!(
                e,
                Error::InvalidParameter {
                    field: "torque_authority.max_gain",
                    ..
                }
            ),
            "{e:?}"
        );
    }
    assert!(TorqueAuthorityParams::<f64>::default().validate().is_ok());
}
