//! Sensor faults in the loop (issue 6): NaN and frozen state estimates injected by the sensor model
//! are rejected by the ticks (typed errors), the runner flies on the last good command, counts the
//! rejected ticks, and the flight completes with finite observer estimates — or, when the fault
//! outlasts `run.fault_hold_time`, ends `controller-fault` with finite records.

use vd_sim::config::SensorFaultKind;
use vd_sim::flight::RunHooks;
use vd_sim::plant::sensors::Sensors;
use vd_sim::{ControllerKind, EndReason, Flight, SimConfig, simulate};

fn faulty(duration: f64, kind: SensorFaultKind, rate: f64, windows: Vec<[f64; 2]>) -> SimConfig {
    let mut c = SimConfig::paper();
    c.scenario.duration = duration;
    c.sensors.fault_kind = kind;
    c.sensors.fault_rate = rate;
    c.sensors.fault_windows = windows;
    c
}

fn assert_estimates_finite(f: &Flight) {
    let r = &f.record;
    assert!(!r.is_empty());
    assert!(r.lift_loss_estimate.iter().all(|x| x.is_finite()));
    assert!(r.force_estimate.iter().flatten().all(|x| x.is_finite()));
    assert!(
        r.torque_disturbance_estimate
            .iter()
            .flatten()
            .all(|x| x.is_finite())
    );
    assert!(r.throttle.iter().flatten().all(|x| x.is_finite()));
    assert!(r.position.iter().flatten().all(|x| x.is_finite()));
}

fn max_error(f: &Flight, from: f64) -> f64 {
    f.record
        .t
        .iter()
        .zip(f.record.position.iter().zip(&f.record.position_ref))
        .filter(|(t, _)| **t >= from)
        .map(|(_, (p, r))| (0..3).map(|i| (p[i] - r[i]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max)
}

#[test]
fn random_nan_samples_are_rejected_and_the_flight_completes() {
    for controller in [ControllerKind::Vdo, ControllerKind::Ndo] {
        let clean = simulate(
            &faulty(12.0, SensorFaultKind::Nan, 0.0, vec![]),
            controller,
            RunHooks::default(),
        )
        .unwrap();
        let c = faulty(12.0, SensorFaultKind::Nan, 0.02, vec![]);
        let f = simulate(&c, controller, RunHooks::default()).unwrap();
        assert_eq!(f.end_reason, EndReason::Completed, "{controller}");
        assert_eq!(clean.controller_faults, 0);
        // ~2 % of 6000 tick steps (translational and rotational ticks counted separately)
        assert!(
            (60..400).contains(&f.controller_faults),
            "{controller}: {} rejected ticks",
            f.controller_faults
        );
        assert_estimates_finite(&f);
        // flying on the last good command for a tick now and then costs centimetres at most
        let (e_clean, e_faulty) = (max_error(&clean, 5.0), max_error(&f, 5.0));
        assert!(
            e_faulty < e_clean + 0.05,
            "{controller}: max error {e_faulty} m with faults, {e_clean} m without"
        );
    }
}

#[test]
fn a_frozen_estimate_is_rejected_as_stale_and_flown_through() {
    // frozen for 0.3 s (< fault_hold_time = 0.5 s): the translational ticks reject it as stale
    let c = faulty(10.0, SensorFaultKind::Frozen, 0.0, vec![[5.0, 5.3]]);
    let f = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    assert_eq!(f.end_reason, EndReason::Completed);
    // 30 translational ticks in the window, the first of them still sees a new sample
    assert!(
        (25..=31).contains(&f.controller_faults),
        "{} rejected ticks",
        f.controller_faults
    );
    assert_estimates_finite(&f);
    // the same window of NaNs: every tick in it is rejected
    let c = faulty(10.0, SensorFaultKind::Nan, 0.0, vec![[5.0, 5.3]]);
    let f = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    assert_eq!(f.end_reason, EndReason::Completed);
    assert!(f.controller_faults >= 150, "{}", f.controller_faults);
    assert_estimates_finite(&f);
}

#[test]
fn a_fault_longer_than_the_hold_time_ends_the_flight_cleanly() {
    for kind in [SensorFaultKind::Frozen, SensorFaultKind::Nan] {
        let c = faulty(10.0, kind, 0.0, vec![[4.0, 9.0]]);
        let f = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
        assert_eq!(f.end_reason, EndReason::ControllerFault, "{kind:?}");
        // ends after fault_hold_time (0.5 s), counted from the first rejected tick
        assert!(
            f.duration > 4.5 && f.duration < 4.6,
            "{kind:?}: {}",
            f.duration
        );
        assert_estimates_finite(&f);
    }
}

#[test]
fn fault_injection_is_seeded_and_leaves_the_noise_alone() {
    let c = faulty(3.0, SensorFaultKind::Nan, 0.05, vec![]);
    let a = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    let b = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    assert_eq!(a.record, b.record);
    assert_eq!(a.controller_faults, b.controller_faults);
    // the sensor model: faults drawn from their own stream
    let mut cfg = SimConfig::paper().sensors;
    cfg.enabled = true;
    cfg.position_noise_std = 0.01;
    let truth = vd_sim::plant::rigid_body::RigidBodyState::default();
    let mut clean = Sensors::new(&cfg, 9).unwrap();
    cfg.fault_rate = 0.3;
    let mut with_faults = Sensors::new(&cfg, 9).unwrap();
    for k in 0..200 {
        let t = k as f64 * 1e-3;
        let m = with_faults.measure(&truth, t).unwrap();
        let n = clean.measure(&truth, t).unwrap();
        assert!(
            m.position.x.is_nan() || m.position == n.position,
            "sample {k}"
        );
    }
    assert!((30..90).contains(&with_faults.injected_faults()));
    // invalid settings name their key
    for (rate, windows, key) in [
        (1.5, vec![], "sensors.fault_rate"),
        (f64::NAN, vec![], "sensors.fault_rate"),
        (0.0, vec![[2.0, 1.0]], "sensors.fault_windows[0][1]"),
        (0.0, vec![[-1.0, 1.0]], "sensors.fault_windows[0][0]"),
    ] {
        let mut s = SimConfig::paper();
        s.sensors.fault_rate = rate;
        s.sensors.fault_windows = windows;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
    }
    let parsed = SimConfig::from_toml_str(
        "[sensors]\nfault_rate = 0.01\nfault_kind = \"frozen\"\nfault_windows = [[1.0, 2.0]]\n",
    )
    .unwrap();
    assert_eq!(parsed.sensors.fault_kind, SensorFaultKind::Frozen);
    assert_eq!(parsed.sensors.fault_windows, vec![[1.0, 2.0]]);
}
