//! `scenario.start`: the flight from rest is today's flight bit for bit (golden checksums taken
//! on `main` before the option existed); the flight on the reference starts with no position or
//! velocity error and without a launch transient in its metrics.

use vd_sim::record::{Column, FIELDS};
use vd_sim::scenario::StartMode;
use vd_sim::{ControllerKind, EndReason, Flight, SimConfig, simulate};

/// The record columns added after the golden checksums were taken (issue 22: the position loop's
/// hover throttle and the battery compensation's scale); [`checksum`] leaves them out, so the
/// checksums still prove every column that existed then bit for bit.
const ADDED_AFTER_GOLDEN: [&str; 2] = ["hover_throttle", "battery_scale"];

/// FNV-1a (64 bit) over the bits of every record column of the golden time (all but
/// [`ADDED_AFTER_GOLDEN`]), the end reason, the duration and the whole-flight z RMSE: any change
/// of any of those samples changes it.
fn checksum(f: &Flight) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for (spec, column) in FIELDS.iter().zip(f.record.columns()) {
        if ADDED_AFTER_GOLDEN.contains(&spec.name) {
            continue;
        }
        match column {
            Column::Float { flat, .. } => flat.iter().for_each(|x| eat(x.to_bits())),
            Column::Bool(b) => b.iter().for_each(|x| eat(u64::from(*x))),
        }
    }
    eat(f.end_reason as u64);
    eat(f.duration.to_bits());
    eat(f.metrics_whole().z.rmse.to_bits());
    h
}

/// The flights of the golden checksums: the paper circle, and one with sensor noise, latency
/// and a voltage-step fault.
///
/// Both fly the plant the checksums were taken on (before issue 13's ESC droop, lower-rotor
/// torque and efficiency defaults): `R_m = 0`, `c_Q = κ^1.5`, `η = 0.78`, which the new plant
/// reproduces bit for bit.
fn golden_configs() -> [SimConfig; 2] {
    let mut plain = SimConfig::paper();
    plain.scenario.duration = 3.0;
    plain.rotors.winding_resistance = 0.0;
    plain.rotors.lower_torque_factor = plain.rotors.coaxial_factor.powf(1.5);
    plain.electrical.efficiency = 0.78;
    let mut noisy = plain.clone();
    noisy.sensors.enabled = true;
    noisy.sensors.position_noise_std = 0.01;
    noisy.sensors.latency_s = 0.004;
    noisy.faults.time = 1.5;
    noisy.faults.voltage_step_fraction = 0.1;
    [plain, noisy]
}

/// The checksums of [`golden_configs`] × (vdo, ndo, px4-hover), computed with this file's
/// [`checksum`] on `main` at cbfbb7e, before `scenario.start` and the pack protector existed.
const GOLDEN: [[u64; 3]; 2] = [
    [
        0xd51c_c691_4ecf_3d23,
        0xb508_0463_77b3_10b3,
        0x4bb8_9d6f_4d52_4fdf,
    ],
    [
        0xe685_d11d_a3a4_df19,
        0xb6c4_e788_fb4e_2fe4,
        0xd3c3_3ccd_3110_083b,
    ],
];

#[test]
fn from_rest_the_flight_is_the_flight_before_the_option_bit_for_bit() {
    for (i, mut c) in golden_configs().into_iter().enumerate() {
        c.scenario.start = StartMode::Rest;
        for (j, k) in [
            ControllerKind::Vdo,
            ControllerKind::Ndo,
            ControllerKind::Px4Hover,
        ]
        .into_iter()
        .enumerate()
        {
            let f = simulate(&c, k, Default::default()).unwrap();
            assert_eq!(f.end_reason, EndReason::Completed);
            assert_eq!(checksum(&f), GOLDEN[i][j], "config {i}, {k}");
        }
    }
}

/// The paper circle at `duration` s from `start` (the other keys the `paper` preset's).
fn paper(duration: f64, start: StartMode) -> SimConfig {
    let mut c = SimConfig::paper();
    c.scenario.duration = duration;
    c.scenario.start = start;
    c
}

#[test]
fn on_the_reference_the_whole_flight_is_the_flight_after_the_transient() {
    // the acceptance test: no launch transient in the whole-flight numbers
    let c = paper(50.0, StartMode::OnReference);
    for k in [ControllerKind::Vdo, ControllerKind::Ndo] {
        let f = simulate(&c, k, Default::default()).unwrap();
        assert_eq!(f.end_reason, EndReason::Completed, "{k}");
        let (whole, after) = (f.metrics_whole().z.rmse, f.metrics_after_transient().z.rmse);
        println!("{k}: z RMSE whole {whole:.5} m, after the transient {after:.5} m");
        assert!(
            (whole / after - 1.0).abs() <= 0.2,
            "{k}: whole {whole} m vs after the transient {after} m"
        );
    }
    // from rest the same flights are dominated by the launch (what the option removes)
    let rest = simulate(
        &paper(50.0, StartMode::Rest),
        ControllerKind::Vdo,
        Default::default(),
    )
    .unwrap();
    let (whole, after) = (
        rest.metrics_whole().z.rmse,
        rest.metrics_after_transient().z.rmse,
    );
    println!("vdo from rest: z RMSE whole {whole:.5} m, after the transient {after:.5} m");
    assert!(whole > 1.2 * after, "from rest: {whole} vs {after}");
}

#[test]
fn on_the_reference_the_flight_starts_on_the_reference() {
    // closed form of the paper circle at t = 0 (r = 2, h = 2, a = 0.5 m, T = 10 s, yaw 0):
    // p_d = (0, r, −h), v_d = (r w, 0, −a w), a_d = (0, −r w², 0); thrust axis of
    // F_d = m (a_d − g e3): body z = −F_d/‖F_d‖ = (0, r w², g)/‖·‖
    let c = paper(1.0, StartMode::OnReference);
    let (r, h, a, g) = (2.0, 2.0, 0.5, 9.81);
    let w = std::f64::consts::TAU / 10.0;
    for k in [
        ControllerKind::Vdo,
        ControllerKind::Ndo,
        ControllerKind::Baseline,
        ControllerKind::Px4Hover,
    ] {
        let f = simulate(&c, k, Default::default()).unwrap();
        let rec = &f.record;
        assert_eq!(rec.t[0], 0.0);
        let close =
            |x: [f64; 3], y: [f64; 3], tol: f64| x.iter().zip(y).all(|(p, q)| (p - q).abs() <= tol);
        assert!(
            close(rec.position[0], [0.0, r, -h], 1e-12),
            "{k}: {:?}",
            rec.position[0]
        );
        assert!(close(rec.velocity[0], [r * w, 0.0, -a * w], 1e-12), "{k}");
        assert_eq!(rec.position[0], rec.position_ref[0]);
        assert_eq!(rec.velocity[0], rec.velocity_ref[0]);
        let [qw, qx, qy, qz] = rec.attitude[0];
        // third column of R(q): the body z axis in the earth frame
        let z_body = [
            2.0 * (qx * qz + qw * qy),
            2.0 * (qy * qz - qw * qx),
            1.0 - 2.0 * (qx * qx + qy * qy),
        ];
        let n = (r * r * w.powi(4) + g * g).sqrt();
        assert!(
            close(z_body, [0.0, r * w * w / n, g / n], 1e-9),
            "{k}: {z_body:?}"
        );
        assert!(rec.euler[0][2].abs() < 1e-9, "{k}: yaw {}", rec.euler[0][2]);
        // the battery as configured, its polarisation as after a take-off
        assert_eq!(rec.soc[0], c.battery.soc0);
        assert_eq!(rec.battery_temperature[0], c.battery.initial_temperature());
        // the observers are at their in-flight value: the lift-loss estimate is within 10 % of
        // the true lift loss at t = 0 (from rest it is 0 against ~9 N)
        if matches!(k, ControllerKind::Vdo | ControllerKind::Ndo) {
            let (est, truth) = (rec.lift_loss_estimate[0], rec.lift_loss[0]);
            assert!(
                (est - truth).abs() <= 0.1 * truth.abs(),
                "{k}: {est} vs {truth}"
            );
        }
    }
}

#[test]
fn a_pre_flight_that_ends_early_ends_the_flight_at_t_0() {
    let mut c = paper(5.0, StartMode::OnReference);
    c.run.abort_distance = 1e-9;
    let f = simulate(&c, ControllerKind::Vdo, Default::default()).unwrap();
    assert_eq!(f.end_reason, EndReason::Diverged);
    assert_eq!(f.duration, 0.0);
    assert!(f.record.is_empty());
}

#[test]
fn without_a_pre_flight_the_estimators_start_initial_on_the_reference() {
    let mut c = paper(1.0, StartMode::OnReference);
    c.scenario.settle_duration = 0.0;
    let f = simulate(&c, ControllerKind::Vdo, Default::default()).unwrap();
    assert_eq!(f.record.position[0], f.record.position_ref[0]);
    assert_eq!(f.record.lift_loss_estimate[0], 0.0);
}
