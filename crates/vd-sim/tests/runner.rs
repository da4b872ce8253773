//! Closed-loop flights through the runner: determinism, end reasons, scheduling, and the shape of
//! the paper's claims on a short, faster-draining flight.

use std::sync::atomic::AtomicBool;

use vd_sim::flight::RunHooks;
use vd_sim::{ControllerKind, EndReason, SimConfig, simulate};

fn short(duration: f64) -> SimConfig {
    let mut c = SimConfig::paper();
    c.scenario.duration = duration;
    c
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n as f64
}

#[test]
fn same_seed_same_flight_other_seed_other_flight() {
    let c = short(6.0);
    let a = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    let b = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    assert_eq!(a.record, b.record);
    let mut c2 = c.clone();
    c2.seed = 2;
    let d = simulate(&c2, ControllerKind::Vdo, RunHooks::default()).unwrap();
    assert_ne!(a.record.rotor_speed, d.record.rotor_speed);
}

#[test]
fn samples_are_on_an_exact_grid() {
    let mut c = short(4.0);
    c.run.log_hz = 50;
    let f = simulate(&c, ControllerKind::Baseline, RunHooks::default()).unwrap();
    assert_eq!(f.end_reason, EndReason::Completed);
    assert_eq!(f.record.len(), 200);
    for (i, t) in f.record.t.iter().enumerate() {
        assert_eq!(*t, (i * 20) as f64 / 1000.0, "sample {i}");
    }
    assert!((f.duration - 4.0).abs() < 1e-12);
}

#[test]
fn baseline_sinks_more_as_the_battery_drains_and_the_observers_hold_height() {
    // a small pack drains in ~2 minutes: the same physics as the paper flight, compressed
    let mut c = short(100.0);
    c.battery.capacity_ah = 1.2;
    let base = simulate(&c, ControllerKind::Baseline, RunHooks::default()).unwrap();
    assert_eq!(base.end_reason, EndReason::Completed);
    let r = &base.record;
    // NED: e_z = z_d − z < 0 means the vehicle is below the reference
    let ez = |from: f64, to: f64| {
        mean(
            (0..r.len())
                .filter(|&i| r.t[i] >= from && r.t[i] < to)
                .map(|i| r.position_ref[i][2] - r.position[i][2]),
        )
    };
    let (early, late) = (ez(10.0, 30.0), ez(80.0, 100.0));
    assert!(
        early < -0.1,
        "baseline starts low because of the coaxial loss: {early}"
    );
    assert!(
        late < early - 0.05,
        "baseline sinks further as V drops: early {early}, late {late}"
    );
    let v = &r.battery_voltage;
    assert!(v.last().unwrap() < &(v[0] - 1.0), "voltage sags");

    for kind in [ControllerKind::Ndo, ControllerKind::Vdo] {
        let f = simulate(&c, kind, RunHooks::default()).unwrap();
        let m = f.metrics_after_transient();
        assert!(m.z.rmse < 0.02, "{kind}: z RMSE {}", m.z.rmse);
        assert!(
            m.lift_loss.rmse < 0.5,
            "{kind}: Δf̂ error RMSE {} N",
            m.lift_loss.rmse
        );
        assert!(m.z.rmse < 0.1 * base.metrics_after_transient().z.rmse);
    }
}

#[test]
fn soc_follows_coulomb_counting_of_the_recorded_current() {
    let f = simulate(&short(20.0), ControllerKind::Vdo, RunHooks::default()).unwrap();
    let r = &f.record;
    let dt = r.t[1] - r.t[0];
    let charge: f64 = r.battery_current.iter().skip(1).map(|i| i * dt).sum();
    let expected = r.soc[0] - charge / (3600.0 * f.config.battery.capacity_ah);
    let last = *r.soc.last().unwrap();
    assert!(
        (last - expected).abs() < 1e-3 * (r.soc[0] - last),
        "soc {last} vs {expected}"
    );
}

#[test]
fn a_small_pack_cuts_off_cleanly() {
    let mut c = short(300.0);
    c.battery.capacity_ah = 0.25;
    let f = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    assert_eq!(f.end_reason, EndReason::BatteryCutoff);
    assert!(f.duration < 300.0);
    let r = &f.record;
    assert!(r.position.iter().flatten().all(|x| x.is_finite()));
    assert!(r.battery_voltage.iter().all(|x| x.is_finite()));
}

#[test]
fn divergence_and_interruption_end_the_flight() {
    let mut c = short(10.0);
    c.run.abort_distance = 1e-4;
    let f = simulate(&c, ControllerKind::Baseline, RunHooks::default()).unwrap();
    assert_eq!(f.end_reason, EndReason::Diverged);
    let cancel = AtomicBool::new(true);
    let f = simulate(
        &short(10.0),
        ControllerKind::Vdo,
        RunHooks {
            cancel: Some(&cancel),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(f.end_reason, EndReason::Interrupted);
    assert_eq!(f.duration, 0.0);
}

#[test]
fn invalid_configs_are_rejected_before_flying() {
    let mut c = short(10.0);
    c.run.rotational_hz = 333;
    assert!(
        simulate(&c, ControllerKind::Vdo, RunHooks::default())
            .unwrap_err()
            .to_string()
            .contains("run.rotational_hz")
    );
    let mut c = short(10.0);
    c.scenario.duration = f64::NAN;
    assert!(
        simulate(&c, ControllerKind::Vdo, RunHooks::default())
            .unwrap_err()
            .to_string()
            .contains("scenario.duration")
    );
    let mut c = short(10.0);
    c.controller.vdo.gain = -1.0;
    assert!(
        simulate(&c, ControllerKind::Vdo, RunHooks::default())
            .unwrap_err()
            .to_string()
            .contains("controller.vdo.gain")
    );
}

#[test]
fn injected_faults_act_at_their_time() {
    let mut c = short(8.0);
    c.faults.time = 4.0;
    c.faults.voltage_step_fraction = 0.1;
    let f = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    let r = &f.record;
    let at = |t: f64| r.t.iter().position(|x| *x >= t).unwrap();
    let (before, after) = (r.battery_voltage[at(3.9)], r.battery_voltage[at(4.05)]);
    assert!(
        (after / before - 0.9).abs() < 0.02,
        "bus voltage {before} -> {after}"
    );
    assert_eq!(f.end_reason, EndReason::Completed);

    let mut c = short(8.0);
    c.faults.time = 4.0;
    c.faults.motor_efficiency[0] = 0.7;
    let f = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    let r = &f.record;
    let (before, after) = (r.lift_loss[at(3.9)], r.lift_loss[at(4.05)]);
    // rotor 0 (upper, ~3.7 N nominal at hover) loses 30 % of its thrust
    assert!(after - before > 0.5, "lift loss {before} -> {after}");
    let bad = SimConfig::from_toml_str("[faults]\nmotor_efficiency = [1.5, 1, 1, 1, 1, 1, 1, 1]\n");
    assert!(
        bad.unwrap_err()
            .to_string()
            .contains("faults.motor_efficiency[0]")
    );
}

#[test]
fn torque_authority_compensation_removes_the_vdo_limit_cycle_at_a_large_lift_loss() {
    // A half-empty pack on the fast circle: ρ = Δf/(f − Δf) ≈ 0.7, past the VDO's onset at ≈ 0.6
    // (docs/VDO_AXIS_COUPLING.md); with the rate loop's gain restored the onset moves to ≈ 1.6.
    let mut c = short(40.0);
    c.battery.soc0 = 0.5;
    c.scenario.period = 5.0;
    let z = |k: ControllerKind| {
        let f = simulate(&c, k, RunHooks::default()).unwrap();
        assert_eq!(f.end_reason, EndReason::Completed, "{k}");
        f.metrics_after_transient().z.rmse
    };
    let (vdo, ndo, torque) = (
        z(ControllerKind::Vdo),
        z(ControllerKind::Ndo),
        z(ControllerKind::VdoTorque),
    );
    assert!(vdo > 0.12, "vdo z RMSE* {vdo} m: no limit cycle?");
    assert!(
        torque < 0.07 && torque < 1.1 * ndo,
        "vdo-torque {torque} m, ndo {ndo} m"
    );
    // the paper's circle on a full pack: the compensation changes nothing that matters
    let mut nominal = short(60.0);
    nominal.scenario.period = 10.0;
    let e = |k: ControllerKind| {
        let f = simulate(&nominal, k, RunHooks::default()).unwrap();
        f.metrics_after_transient().norm.rmse
    };
    let (plain, comp) = (e(ControllerKind::Vdo), e(ControllerKind::VdoTorque));
    assert!(
        (comp - plain).abs() < 0.05 * plain,
        "3-D RMSE* {plain} vs {comp} m"
    );
}

#[test]
fn torque_authority_compensation_with_the_px4_hover_thrust_estimator() {
    // The hover-thrust estimator restores the position loop's gain (m̂ = m/η) the way the VDO does,
    // so it meets the same weakened rate loop (docs/PX4_HOVER_THRUST.md); ĝ = m̂/m mends it. With
    // the old port (10× faster than PX4's filter) `px4-hover` diverged on this 4 s circle; PX4's
    // filter takes ≈ 11 s for 63 % of a hover-thrust change (vd-core/tests/upstream_replays.rs),
    // restores the gain that much later, and completes it alone. ĝ must still not make it worse.
    let mut c = SimConfig::paper();
    c.scenario.period = 4.0;
    // the plant before issue 13 §3 (ideal ESC, lower-rotor torque κ^1.5, η = 0.78), on which the
    // figures below were measured: with the ESC droop or the momentum-theory lower-rotor torque
    // `px4-hover` alone diverges on this circle (docs/DESIGN.md §5.2)
    c.rotors.winding_resistance = 0.0;
    c.rotors.lower_torque_factor = c.rotors.coaxial_factor.powf(1.5);
    c.electrical.efficiency = 0.78;
    let plain = simulate(&c, ControllerKind::Px4Hover, RunHooks::default()).unwrap();
    c.controller.torque_authority.compensation = vd_core::TorqueAuthority::LiftLossRatio;
    let fixed = simulate(&c, ControllerKind::Px4Hover, RunHooks::default()).unwrap();
    assert_eq!(fixed.end_reason, EndReason::Completed);
    assert_eq!(plain.end_reason, EndReason::Completed);
    let z = fixed.metrics_after_transient().z.rmse;
    let z_plain = plain.metrics_after_transient().z.rmse;
    // measured: 15.4 mm with ĝ, 18.3 mm without
    assert!(
        z <= z_plain && z < 0.03,
        "z RMSE* {z} m with ĝ, {z_plain} m without"
    );
}

#[test]
fn stepping_by_hand_equals_run() {
    use vd_sim::{Simulation, StepOutcome};
    let mut c = short(3.0);
    c.faults.time = 1.0;
    c.faults.voltage_step_fraction = 0.1;
    let ran = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    let mut sim = Simulation::new(&c, ControllerKind::Vdo).unwrap();
    let mut steps = 0u64;
    let reason = loop {
        match sim.step().unwrap() {
            StepOutcome::Running => steps += 1,
            StepOutcome::Ended(r) => break r,
        }
    };
    assert_eq!(reason, EndReason::Completed);
    assert_eq!(steps, 3000);
    // a finished simulation stays finished
    assert_eq!(
        sim.step().unwrap(),
        StepOutcome::Ended(EndReason::Completed)
    );
    let stepped = sim.finish();
    assert_eq!(stepped.record, ran.record);
    assert_eq!(stepped.duration, ran.duration);
    assert_eq!(stepped.end_reason, ran.end_reason);
    assert_eq!(stepped.controller_faults, ran.controller_faults);

    // half by hand, the rest by run: the same flight again
    let mut sim = Simulation::new(&c, ControllerKind::Vdo).unwrap();
    for _ in 0..1234 {
        assert_eq!(sim.step().unwrap(), StepOutcome::Running);
    }
    assert_eq!(sim.time(), 1.234);
    assert_eq!(sim.controller(), ControllerKind::Vdo);
    assert_eq!(sim.controller_faults(), 0);
    assert!(sim.translational_output().is_some() && sim.rotational_output().is_some());
    assert_eq!(sim.record().len(), 124);
    assert_eq!(sim.end_reason(), None);
    let resumed = sim.run(RunHooks::default()).unwrap();
    assert_eq!(resumed.record, ran.record);

    // stopped early by hand: interrupted, with what was flown
    let mut sim = Simulation::new(&c, ControllerKind::Vdo).unwrap();
    for _ in 0..500 {
        sim.step().unwrap();
    }
    let early = sim.finish();
    assert_eq!(early.end_reason, EndReason::Interrupted);
    assert_eq!(early.duration, 0.5);
    assert_eq!(early.record, ran.record.rows(0..50));
}

#[test]
fn cancellation_is_polled_by_simulated_time_at_any_plant_rate() {
    // the cancel flag is raised by the progress hook at t = 1 s, just after that step's poll;
    // the flight must stop within the documented 10 ms of simulated time, at either plant rate
    for plant_hz in [1000, 4000] {
        let mut c = short(5.0);
        c.run.plant_hz = plant_hz;
        let cancel = AtomicBool::new(false);
        let progress = |t: f64| {
            if t >= 1.0 {
                cancel.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        };
        let f = simulate(
            &c,
            ControllerKind::Vdo,
            RunHooks {
                progress: Some(&progress),
                cancel: Some(&cancel),
                samples: None,
            },
        )
        .unwrap();
        assert_eq!(f.end_reason, EndReason::Interrupted, "{plant_hz} Hz");
        let late = f.duration - 1.0;
        assert!(
            late > 0.0 && late <= vd_sim::flight::CANCEL_POLL_PERIOD + 1e-12,
            "{plant_hz} Hz: stopped at {} s",
            f.duration
        );
    }
}
