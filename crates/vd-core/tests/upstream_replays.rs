//! The flight-stack comparators against independent replays of the upstream equations, written
//! here from the upstream sources (not by calling the port):
//!
//! * PX4 `ZeroOrderHoverThrustEkf` (`src/modules/mc_hover_thrust_estimator/
//!   zero_order_hover_thrust_ekf.cpp`, noise scale of `MulticopterHoverThrustEstimator.cpp`,
//!   defaults of `hover_thrust_estimator_params.c`);
//! * PX4 battery scaling (`src/lib/battery/battery.cpp` `Battery::computeScale`, and the
//!   `THR_MDL_FAC` inverse of the motor output function, `FunctionMotors::updateValues`);
//! * ArduPilot's lift compensation (`libraries/AP_Motors/AP_MotorsMulticopter.cpp`:
//!   `update_lift_max_from_batt_voltage`, `get_compensation_gain`,
//!   `apply_thrust_curve_and_volt_scaling`).

use vd_core::Estimator;
use vd_core::compensation::{
    ArduPilotLift, BatteryScalingParams, HoverThrustEstimator, HoverThrustInput, HoverThrustParams,
    LiftCompensationParams, PowerInput, Px4BatteryScaling, ResistanceParams,
};

const G: f64 = 9.81;

/// PX4's hover-thrust EKF, member by member, with PX4's defaults.
struct Px4HoverThrustEkf {
    hover_thr: f64,
    state_var: f64,
    process_var: f64,
    acc_var: f64,
    acc_var_scale: f64,
    gate_size: f64,
    dt: f64,
    residual_lpf: f64,
    signed_innov_test_ratio_lpf: f64,
    /// Variance bumps so far (not upstream: to check the flight exercised them).
    bumps: usize,
}

impl Px4HoverThrustEkf {
    fn new(hover_thr: f64) -> Self {
        let ht_noise = 0.0036; // HTE_HT_NOISE
        let ht_err_init = 0.1; // HTE_HT_ERR_INIT
        Self {
            hover_thr: hover_thr.clamp(0.1, 0.9),
            state_var: ht_err_init * ht_err_init,
            process_var: ht_noise * ht_noise,
            acc_var: 5.0, // resetAccelNoise
            acc_var_scale: 1.0,
            gate_size: 3.0, // HTE_ACC_GATE
            dt: 0.02,
            residual_lpf: 0.0,
            signed_innov_test_ratio_lpf: 0.0,
            bumps: 0,
        }
    }

    fn predict(&mut self, dt: f64) {
        self.state_var += self.process_var * dt * dt;
        self.dt = dt;
    }

    /// `setMeasurementNoiseScale` as `MulticopterHoverThrustEstimator::Run` computes it.
    fn set_speeds(&mut self, vxy: f64, vz: f64) {
        let coeff_z = (vz.abs() - 2.0 + 1.0).max(1.0); // HTE_VZ_THR
        let coeff_xy = (vxy - 10.0 + 1.0).max(1.0); // HTE_VXY_THR
        let scale = coeff_xy.max(coeff_z);
        self.acc_var_scale = scale * scale;
    }

    fn innov(&self, acc_z: f64, thrust: f64) -> f64 {
        acc_z - (G * thrust / self.hover_thr - G)
    }

    fn fuse_acc_z(&mut self, acc_z: f64, thrust: f64) -> bool {
        let h = -G * thrust / (self.hover_thr * self.hover_thr);
        let r = self.acc_var * self.acc_var_scale;
        let innov_var = (h * self.state_var * h + r).max(r);
        let innov = self.innov(acc_z, thrust);
        let k = self.state_var * h / innov_var;
        let ratio = innov * innov / (self.gate_size * self.gate_size * innov_var);
        let mut residual = innov;
        let passing = ratio < 1.0;
        if passing {
            self.hover_thr = (self.hover_thr + k * innov).clamp(0.1, 0.9);
            self.state_var = ((1.0 - k * h) * self.state_var).clamp(1e-10, 1.0);
            residual = self.innov(acc_z, thrust);
        } else if self.signed_innov_test_ratio_lpf.abs() > 0.2 {
            self.state_var += 1e3 * self.process_var * self.dt;
            self.bumps += 1;
        }
        let sign = if innov > 0.0 {
            1.0
        } else if innov < 0.0 {
            -1.0
        } else {
            0.0
        };
        // updateLpf
        let alpha = self.dt / (1.0 + self.dt);
        self.residual_lpf = (1.0 - alpha) * self.residual_lpf + alpha * residual;
        self.signed_innov_test_ratio_lpf = (1.0 - alpha) * self.signed_innov_test_ratio_lpf
            + alpha * (sign * ratio).clamp(-1.0, 1.0);
        // updateMeasurementNoise
        let alpha = self.dt / (2.0 + self.dt);
        let res_no_bias = residual - self.residual_lpf;
        self.acc_var = ((1.0 - alpha) * self.acc_var
            + alpha * (res_no_bias * res_no_bias + h * self.state_var * h))
            .clamp(1.0, 400.0);
        passing
    }
}

/// One 100 Hz sample of an open-loop experiment.
#[derive(Clone, Copy)]
struct Sample {
    thrust: f64,
    acc_up: f64,
    vxy: f64,
    vz: f64,
}

/// The port and the replay over `samples` (dt = 0.01 s): the two estimate histories, the
/// number of rejected samples (the same in both, asserted per sample) and the replay's bumps.
fn run_both(start: f64, samples: &[Sample]) -> (Vec<f64>, Vec<f64>, usize, usize) {
    let dt = 0.01;
    let mut port = HoverThrustEstimator::new(HoverThrustParams::default(), start, G).unwrap();
    let mut replay = Px4HoverThrustEkf::new(start);
    let mut a = Vec::with_capacity(samples.len());
    let mut b = Vec::with_capacity(samples.len());
    let mut rejected = 0;
    for s in samples {
        let out = port
            .update(&HoverThrustInput {
                thrust: s.thrust,
                up_acceleration: s.acc_up,
                horizontal_speed: s.vxy,
                vertical_speed: s.vz,
                dt,
            })
            .unwrap();
        replay.predict(dt);
        replay.set_speeds(s.vxy, s.vz);
        let passed = replay.fuse_acc_z(s.acc_up, s.thrust);
        assert_eq!(out.accepted, passed);
        rejected += usize::from(!passed);
        a.push(out.estimate);
        b.push(replay.hover_thr);
    }
    (a, b, rejected, replay.bumps)
}

/// Settled `settle` s at hover (true `T_h` = thrust = 0.35), then the true hover thrust rises by
/// 10 % while the thrust is held (open loop): the acceleration reads `g T/T_h − g`. Returns the
/// samples and the index of the step.
fn open_loop_step(settle: f64, after: f64) -> (Vec<Sample>, usize) {
    let (thrust, th0) = (0.35, 0.35);
    let th1 = 1.1 * th0;
    let n0 = (settle / 0.01).round() as usize;
    let n1 = (after / 0.01).round() as usize;
    let samples = (0..n0 + n1)
        .map(|k| {
            let th = if k < n0 { th0 } else { th1 };
            Sample {
                thrust,
                acc_up: G * thrust / th - G,
                vxy: 0.0,
                vz: 0.0,
            }
        })
        .collect();
    (samples, n0)
}

/// Time (s) after the step at which the estimate first covers 63 % of the 10 % step.
fn time_to_63(estimates: &[f64], step: usize) -> Option<f64> {
    let (x0, x1) = (0.35, 0.385);
    let target = x0 + 0.632 * (x1 - x0);
    estimates[step..]
        .iter()
        .position(|x| *x >= target)
        .map(|k| (k + 1) as f64 * 0.01)
}

#[test]
fn hover_thrust_step_response_matches_the_upstream_replay() {
    for settle in [20.0, 60.0] {
        let (samples, step) = open_loop_step(settle, 60.0);
        let (port, replay, _, _) = run_both(0.35, &samples);
        let t_port = time_to_63(&port, step).expect("port never reached 63 %");
        let t_replay = time_to_63(&replay, step).expect("replay never reached 63 %");
        println!("settled {settle} s: 63 % after {t_port:.2} s (port), {t_replay:.2} s (replay)");
        assert!(
            (t_port - t_replay).abs() <= 0.2 * t_replay,
            "{t_port} vs {t_replay}"
        );
        // the range for the upstream filter (10–17 s depending on the settling)
        assert!((10.0..=17.0).contains(&t_replay), "{t_replay}");
    }
}

#[test]
fn hover_thrust_follows_the_replay_through_rejections_bumps_and_fast_flight() {
    // a deterministic noisy flight: ±0.5 m/s² uniform accelerometer noise, a 130 % hover-thrust
    // jump at 20 s (rejected for a while, so the variance bump fires), climbing at 4 m/s and
    // cruising at 14 m/s from 40 s (noise scale 3 and 5)
    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let mut noise = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let samples: Vec<Sample> = (0..8000)
        .map(|k| {
            let t = k as f64 * 0.01;
            let th = if t < 20.0 { 0.35 } else { 0.8 };
            let thrust = 0.35 + 0.05 * (0.7 * t).sin();
            let fast = t >= 40.0;
            Sample {
                thrust,
                acc_up: G * thrust / th - G + noise(),
                vxy: if fast { 14.0 } else { 0.0 },
                vz: if fast { -4.0 } else { 0.0 },
            }
        })
        .collect();
    let (port, replay, rejected, bumps) = run_both(0.3, &samples);
    println!(
        "rejected {rejected} of {}, {bumps} variance bumps",
        samples.len()
    );
    assert!(rejected > 20 && bumps > 0, "{rejected} {bumps}");
    let worst = port
        .iter()
        .zip(&replay)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "{worst}");
    // the estimate moved most of the way to the new hover thrust
    let end = *replay.last().unwrap();
    assert!(end > 0.65, "{end}");
}

/// A fixed internal resistance (Ω per cell), not estimated online, so that the replays below
/// see the same `R̂` as the port.
fn fixed_resistance(r: f64) -> ResistanceParams<f64> {
    ResistanceParams {
        online: false,
        resistance: r,
        cells: 6.0,
        ..Default::default()
    }
}

/// PX4's battery scale as `Battery::computeScale` computes it from the filtered, sag-compensated
/// cell voltage (the voltage-based state of charge floors it at `BAT_V_EMPTY`).
fn px4_scale(cell_voltage_filtered: f64, v_charged: f64, v_empty: f64) -> f64 {
    let range = v_charged - v_empty;
    let soc = ((cell_voltage_filtered - v_empty) / range).clamp(0.0, 1.0);
    let bat_v = v_empty + range * soc;
    let scale = v_charged / bat_v;
    if scale > 1.3 {
        1.3
    } else if !scale.is_finite() || scale < 1.0 {
        1.0
    } else {
        scale
    }
}

/// PX4's motor output for a (scaled) relative thrust `control`: the `THR_MDL_FAC` inverse as the
/// motor output function writes it.
fn px4_thrust_model_inverse(control: f64, factor: f64) -> f64 {
    if factor <= 0.0 {
        return control;
    }
    let (a, b) = (factor, 1.0 - factor);
    let tmp1 = b / (2.0 * a);
    let tmp2 = b * b / (4.0 * a * a);
    if control > 0.0 {
        -tmp1 + (tmp2 + control / a).sqrt()
    } else {
        0.0
    }
}

#[test]
fn px4_battery_scaling_matches_the_upstream_replay_for_both_thrust_model_factors() {
    // a pack sagging under load from full to below V_empty; the port's filter (τ = 1 s,
    // 1 − e^{−dt/τ}) is replayed as the port documents it, the scale and the output path as PX4
    let (dt, tau, r, n) = (0.01, 1.0, 0.012, 6.0);
    for fac in [0.0, 1.0] {
        let params = BatteryScalingParams {
            thrust_model_factor: fac,
            ..Default::default()
        };
        let mut port = Px4BatteryScaling::new(params, fixed_resistance(r)).unwrap();
        let mut filtered: Option<f64> = None;
        let mut worst: f64 = 0.0;
        let mut largest_scale: f64 = 1.0;
        for k in 0..3000 {
            let t = k as f64 * dt;
            let current = 25.0 + 10.0 * (0.5 * t).sin();
            let resting = n * (4.2 - 0.25 * t / 10.0); // 4.2 → 3.45 V per cell over 30 s
            let bus_voltage = resting - current * r * n;
            let terms = port
                .update(&PowerInput {
                    bus_voltage,
                    current,
                    dt,
                })
                .unwrap();
            // replay
            let cell = bus_voltage / n + r * current;
            let y = match filtered {
                None => cell,
                Some(y) => y + (cell - y) * (1.0 - (-dt / tau).exp()),
            };
            filtered = Some(y);
            let scale = px4_scale(y, 4.2, 3.6);
            assert!(
                (terms.scale - scale).abs() < 1e-12,
                "{t}: {} vs {scale}",
                terms.scale
            );
            largest_scale = largest_scale.max(scale);
            for u in [0.05, 0.3, 0.49, 0.7] {
                let relative = fac * u * u + (1.0 - fac) * u;
                let expected = px4_thrust_model_inverse(scale * relative, fac);
                worst = worst.max((port.command(u) - expected).abs());
            }
        }
        assert!(worst < 1e-12, "THR_MDL_FAC {fac}: {worst}");
        // the V_empty floor caps the scale at 4.2/3.6 (< the 1.3 limit) at the end of the ramp
        assert!((largest_scale - 4.2 / 3.6).abs() < 1e-9, "{largest_scale}");
        // what the factor means for the motor command at that scale: s u (fac 0), √s u (fac 1)
        let s: f64 = 4.2 / 3.6;
        let expected = if fac == 0.0 { s * 0.3 } else { s.sqrt() * 0.3 };
        assert!((port.command(0.3) - expected).abs() < 1e-9);
    }
}

/// ArduPilot's voltage compensation, member by member (`AP_MotorsMulticopter`).
struct ArduPilotMotors {
    batt_voltage_max: f64,
    batt_voltage_min: f64,
    thrust_curve_expo: f64,
    batt_voltage_filt: Option<f64>,
    lift_max: f64,
}

impl ArduPilotMotors {
    fn update_lift_max_from_batt_voltage(&mut self, resting_estimate: f64, dt: f64) {
        self.batt_voltage_min = self.batt_voltage_min.max(self.batt_voltage_max * 0.6);
        let v = resting_estimate.clamp(self.batt_voltage_min, self.batt_voltage_max);
        // LowPassFilterFloat at 0.5 Hz: the first sample initialises it
        let rc = 1.0 / (2.0 * std::f64::consts::PI * 0.5);
        let alpha = dt / (dt + rc);
        let sample = v / self.batt_voltage_max;
        let filt = match self.batt_voltage_filt {
            None => sample,
            Some(y) => y + (sample - y) * alpha,
        };
        self.batt_voltage_filt = Some(filt);
        let e = self.thrust_curve_expo.clamp(-1.0, 1.0);
        self.lift_max = filt * (1.0 - e) + e * filt * filt;
    }

    fn get_compensation_gain(&self) -> f64 {
        if self.lift_max <= 0.0 {
            1.0
        } else {
            1.0 / self.lift_max
        }
    }

    fn apply_thrust_curve_and_volt_scaling(&self, thrust: f64) -> f64 {
        let filt = self.batt_voltage_filt.unwrap_or(1.0);
        let battery_scale = if filt > 0.0 { 1.0 / filt } else { 1.0 };
        let e = self.thrust_curve_expo.clamp(-1.0, 1.0);
        if e == 0.0 {
            return self.lift_max * thrust * battery_scale;
        }
        let ratio = ((e - 1.0)
            + ((1.0 - e) * (1.0 - e) + 4.0 * e * self.lift_max * thrust)
                .max(0.0)
                .sqrt())
            / (2.0 * e);
        (ratio * battery_scale).clamp(0.0, 1.0)
    }
}

#[test]
fn ardupilot_lift_compensation_holds_rotor_speed_across_a_resting_voltage_drop() {
    // fixed thrust; the resting voltage drops from 24.0 V to 21.0 V at 10 s. Open-loop ESC:
    // rotor speed ∝ command × voltage. With no load current the bus voltage is the resting one.
    let (dt, kv) = (0.01, 43.6);
    for expo in [0.65, 0.0, 1.0] {
        let params = LiftCompensationParams {
            thrust_expo: expo,
            ..Default::default()
        };
        let mut port = ArduPilotLift::new(params, fixed_resistance(0.0)).unwrap();
        let mut replay = ArduPilotMotors {
            batt_voltage_max: 25.2,
            batt_voltage_min: 0.0,
            thrust_curve_expo: expo,
            batt_voltage_filt: None,
            lift_max: 1.0,
        };
        let nominal = 0.45;
        let mut speed = |v: f64| {
            for _ in 0..1000 {
                port.update(&PowerInput {
                    bus_voltage: v,
                    current: 0.0,
                    dt,
                })
                .unwrap();
                replay.update_lift_max_from_batt_voltage(v, dt);
                // the motors' thrust input: the nominal rotor thrust times the compensation gain
                let e = expo;
                let thrust =
                    ((1.0 - e) * nominal + e * nominal * nominal) * replay.get_compensation_gain();
                let expected = replay.apply_thrust_curve_and_volt_scaling(thrust);
                let u = port.command(nominal);
                assert!(
                    (u - expected).abs() < 1e-12,
                    "expo {expo}: {u} vs {expected}"
                );
            }
            kv * port.command(nominal) * v
        };
        let (before, after) = (speed(24.0), speed(21.0));
        let change = after / before - 1.0;
        println!(
            "MOT_THST_EXPO {expo}: rotor speed {before:.2} → {after:.2} rad/s ({change:+.2e})"
        );
        assert!(change.abs() < 1e-3, "expo {expo}: {change}");
    }
}

#[test]
fn ardupilot_resting_voltage_adds_the_sag_back() {
    // under load the port's ratio is (V + I R n)/V_max, as ArduPilot's resting estimate
    let r = 0.01;
    let mut port =
        ArduPilotLift::new(LiftCompensationParams::default(), fixed_resistance(r)).unwrap();
    let t = port
        .update(&PowerInput {
            bus_voltage: 22.0,
            current: 30.0,
            dt: 0.01,
        })
        .unwrap();
    let v = (22.0 + 30.0 * r * 6.0) / 25.2;
    assert!((t.filtered - v).abs() < 1e-12);
    assert!((t.scale - 1.0 / (v * 0.35 + 0.65 * v * v)).abs() < 1e-12);
}
