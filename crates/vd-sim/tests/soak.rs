//! Long-run soak (issue 6): a hover with the battery capacity scaled ×100 so it never cuts off.
//!
//! * through the runner: the sample times are exact (`t = k / plant_hz`, no accumulated time
//!   error),
//!   the true attitude quaternion keeps unit norm, and the tracking and observer errors do not
//!   drift;
//! * through a loop written here (the runner's integer schedule, the plant, the cascade): the SMO
//!   state and the rotational integrator stay within their bounds and do not grow.
//!
//! `soak_ten_minutes` runs in the test command; the 3-hour soak is ignored by default:
//!
//! ```text
//! cargo test --release -p vd-sim --test integration soak:: -- --ignored --nocapture
//! ```
//!
//! Both print their drift figures (docs/RELIABILITY.md quotes the 3-hour ones).

use vd_core::{CascadeController, VehicleState};
use vd_sim::flight::RunHooks;
use vd_sim::plant::{Plant, RigidBodyInput};
use vd_sim::scenario::ScenarioKind;
use vd_sim::{ControllerKind, EndReason, SimConfig, simulate};

fn soak_config(duration: f64) -> SimConfig {
    let mut c = SimConfig::paper();
    c.scenario.kind = ScenarioKind::Hover;
    c.scenario.duration = duration;
    c.battery.capacity_ah *= 100.0;
    c.run.log_hz = 1;
    c
}

/// Max of `f` over the samples with `from <= t < to`.
fn max_in(t: &[f64], v: impl Iterator<Item = f64>, from: f64, to: f64) -> f64 {
    t.iter()
        .zip(v)
        .filter(|(t, _)| **t >= from && **t < to)
        .map(|(_, x)| x)
        .fold(0.0, f64::max)
}

struct Figures {
    quaternion_norm_runner: f64,
    quaternion_norm_loop: f64,
    time_error_runner: f64,
    time_error_naive: f64,
    position_error: (f64, f64),
    lift_loss_error: (f64, f64),
    torque_estimate_error: (f64, f64),
    smo_sliding: (f64, f64),
    smo_xi2: (f64, f64),
    rate_integral: (f64, f64),
    soc_end: f64,
}

fn soak(duration: f64) -> Figures {
    let c = soak_config(duration);
    let settle = 30.0;
    let window = (duration / 10.0).min(600.0);
    let (first, last) = ((settle, settle + window), (duration - window, duration));

    // --- through the runner --------------------------------------------------------------------
    let f = simulate(&c, ControllerKind::Vdo, RunHooks::default()).unwrap();
    assert_eq!(f.end_reason, EndReason::Completed);
    assert_eq!(f.controller_faults, 0);
    let r = &f.record;
    let hz = f64::from(c.run.plant_hz);
    let every = u64::from(c.run.plant_hz / c.run.log_hz);
    assert_eq!(f.duration, (duration * hz).round() / hz);
    assert_eq!(r.len() as f64, duration * f64::from(c.run.log_hz));
    let mut time_error_runner = 0.0f64;
    for (i, t) in r.t.iter().enumerate() {
        let exact = (i as u64 * every) as f64 / hz;
        time_error_runner = time_error_runner.max((t - exact).abs());
    }
    // what a scheduler that accumulates `t += dt` would have drifted by
    let (mut naive, dt) = (0.0f64, 1.0 / hz);
    for _ in 0..(duration * hz) as u64 {
        naive += dt;
    }
    let time_error_naive = (naive - duration).abs();
    let quaternion_norm_runner = r
        .attitude
        .iter()
        .map(|q| ((q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt() - 1.0).abs())
        .fold(0.0, f64::max);
    let pos_err: Vec<f64> = r
        .position
        .iter()
        .zip(&r.position_ref)
        .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>().sqrt())
        .collect();
    let lift_err: Vec<f64> = r
        .lift_loss
        .iter()
        .zip(&r.lift_loss_estimate)
        .map(|(a, b)| (a - b).abs())
        .collect();
    let tau_err: Vec<f64> = r
        .torque_disturbance
        .iter()
        .zip(&r.torque_disturbance_estimate)
        .map(|(a, b)| (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max))
        .collect();
    let pair = |v: &[f64]| {
        (
            max_in(&r.t, v.iter().copied(), first.0, first.1),
            max_in(&r.t, v.iter().copied(), last.0, last.1),
        )
    };
    let position_error = pair(&pos_err);
    let lift_loss_error = pair(&lift_err);
    let torque_estimate_error = pair(&tau_err);
    let soc_end = *r.soc.last().unwrap();

    // --- the same schedule, written here, with the controller's internal terms ------------------
    let mut plant = Plant::new(&c.plant(), f64::from(c.run.plant_hz), c.seed).unwrap();
    let start = c.scenario.reference(0.0);
    let mut commands = plant.set_hover(start.position).unwrap();
    let mut ctrl = CascadeController::new(c.cascade_params(ControllerKind::Vdo)).unwrap();
    let (rot_every, trans_every) = (
        u64::from(c.run.plant_hz / c.run.rotational_hz),
        u64::from(c.run.plant_hz / c.run.translational_hz),
    );
    let (rot_dt, trans_dt) = (
        1.0 / f64::from(c.run.rotational_hz),
        1.0 / f64::from(c.run.translational_hz),
    );
    let steps = (duration * hz).round() as u64;
    let mut sliding = (0.0f64, 0.0f64);
    let mut xi2 = (0.0f64, 0.0f64);
    let mut integral = (0.0f64, 0.0f64);
    let mut quaternion_norm_loop = 0.0f64;
    let limit = c.controller.rotational.integral_limit;
    for k in 0..steps {
        let t = k as f64 / hz;
        let s = plant.true_state();
        let state = VehicleState {
            position: s.position,
            velocity: s.velocity,
            attitude: s.attitude,
            body_rate: s.body_rate,
        };
        if k % trans_every == 0 {
            ctrl.translational_tick(&c.scenario.reference(t), &state, trans_dt)
                .unwrap();
        }
        if k % rot_every == 0 {
            let out = ctrl
                .rotational_tick(&state.attitude, &state.body_rate, rot_dt)
                .unwrap();
            commands = out.allocation.commands.into();
            let smo = out.observer.unwrap();
            let slot = |acc: &mut (f64, f64), x: f64| {
                if t >= first.0 && t < first.1 {
                    acc.0 = acc.0.max(x);
                } else if t >= last.0 {
                    acc.1 = acc.1.max(x);
                }
            };
            slot(&mut sliding, smo.error.amax());
            slot(&mut xi2, smo.xi2.amax());
            let i = out.control.integral;
            assert!(
                (0..3).all(|a| i[a].abs() <= limit[a]),
                "∫e_q = {i:?} beyond ±{limit:?} at t = {t}"
            );
            slot(&mut integral, i.amax());
        }
        if k % 1000 == 0 {
            let n = plant.true_state().attitude.as_ref().coords.norm();
            quaternion_norm_loop = quaternion_norm_loop.max((n - 1.0).abs());
        }
        plant
            .step(&commands, &RigidBodyInput::default(), 1.0 / hz)
            .unwrap();
    }
    Figures {
        quaternion_norm_runner,
        quaternion_norm_loop,
        time_error_runner,
        time_error_naive,
        position_error,
        lift_loss_error,
        torque_estimate_error,
        smo_sliding: sliding,
        smo_xi2: xi2,
        rate_integral: integral,
        soc_end,
    }
}

fn check_and_print(duration: f64, f: &Figures) {
    println!("soak: {duration} s hover (capacity ×100), first window vs last window (max):");
    println!(
        "  |‖q‖ − 1|: runner {:.2e}, loop {:.2e}",
        f.quaternion_norm_runner, f.quaternion_norm_loop
    );
    println!(
        "  sample-time error: runner {:.2e} s, naive t += dt {:.2e} s",
        f.time_error_runner, f.time_error_naive
    );
    let rows = [
        ("position error (m)", f.position_error),
        ("|Δf̂ − Δf| (N)", f.lift_loss_error),
        ("|τ̂ − τ_dis| (N m)", f.torque_estimate_error),
        ("SMO |e1| (rad/s)", f.smo_sliding),
        ("SMO |ξ2| (rad/s²)", f.smo_xi2),
        ("|∫e_q| (rad)", f.rate_integral),
    ];
    for (name, (a, b)) in rows {
        println!("  {name:<22} {a:.3e} -> {b:.3e}");
    }
    println!("  SoC at the end {:.3}", f.soc_end);

    assert!(f.quaternion_norm_runner < 1e-12 && f.quaternion_norm_loop < 1e-12);
    assert_eq!(f.time_error_runner, 0.0);
    assert!(f.soc_end > 0.3, "the soak must not approach cut-off");
    // no drift: the last window is no worse than the first (with slack for the slow battery sag)
    for (name, (a, b), abs) in [
        ("position error", f.position_error, 0.02),
        ("lift-loss error", f.lift_loss_error, 0.2),
        ("torque-estimate error", f.torque_estimate_error, 0.02),
        ("SMO sliding variable", f.smo_sliding, 0.05),
        ("SMO ξ2", f.smo_xi2, 3.0), // ≈ τ_dis/J of the airframe, ~1.3
        ("rate integral", f.rate_integral, 0.05),
    ] {
        assert!(b <= abs, "{name}: {b} in the last window (bound {abs})");
        assert!(b <= 2.0 * a + 0.1 * abs, "{name} grew: {a} -> {b}");
    }
}

#[test]
fn soak_ten_minutes() {
    let f = soak(600.0);
    check_and_print(600.0, &f);
}

#[test]
#[ignore = "3 simulated hours (~10 s in release, ~1 min in the dev profile): cargo test --release -p vd-sim --test integration soak:: -- --ignored --nocapture"]
fn soak_three_hours() {
    let f = soak(3.0 * 3600.0);
    check_and_print(3.0 * 3600.0, &f);
}
