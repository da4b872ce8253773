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

// ---------------------------------------------------------------------------------------------
// ArduCopter: `MOT_THST_HOVER` learning and the vertical acceleration PID
// ---------------------------------------------------------------------------------------------
//
// Replayed from ArduPilot `libraries/AP_Motors/AP_MotorsMulticopter.cpp`
// (`update_throttle_hover`, the `AP_MOTORS_THST_HOVER_*` defines of `AP_MotorsMulticopter.h`),
// `ArduCopter/Attitude.cpp` (`Copter::update_throttle_hover`), `libraries/AC_AttitudeControl/
// AC_PosControl.cpp` (`update_z_controller`, the Copter `POSCONTROL_*` defaults),
// `libraries/AC_PID/AC_PID.cpp` (`update_all`, `update_i`, `get_filt_alpha`),
// `AC_AttitudeControl_Multi.cpp` (`get_throttle_boosted`) and `AP_MotorsMulticopter.cpp`
// (`update_throttle_filter`), in ArduPilot's own units (cm, cm/s, cm/s², throttle × 1000).

use vd_core::cascade::{
    AccelPidParams, ArduCopterGains, ArduCopterVertical, VerticalInput, VerticalLaw,
};
use vd_core::compensation::{
    HoverGate, ThrottleHover, ThrottleHoverInput, ThrottleHoverParams, ThrottleHoverStart,
};

/// `AP_MotorsMulticopter`'s hover-throttle member and `Copter::update_throttle_hover`'s gate.
struct ApThrottleHover {
    throttle_hover: f64,
}

impl ApThrottleHover {
    const TC: f64 = 10.0; // AP_MOTORS_THST_HOVER_TC
    const MIN: f64 = 0.125; // AP_MOTORS_THST_HOVER_MIN
    const MAX: f64 = 0.6875; // AP_MOTORS_THST_HOVER_MAX

    /// `AP_MotorsMulticopter::update_throttle_hover(dt)` with `MOT_HOVER_LEARN` = 2.
    fn motors_update(&mut self, throttle: f64, dt: f64) {
        self.throttle_hover = (self.throttle_hover
            + (dt / (dt + Self::TC)) * (throttle - self.throttle_hover))
            .clamp(Self::MIN, Self::MAX);
    }

    /// `Copter::update_throttle_hover()` (armed, flying, automatic mode), in upstream units:
    /// climb rate in cm/s, roll and pitch in centidegrees; `true` if it learnt.
    fn copter_update(
        &mut self,
        desired_climb_cms: f64,
        throttle: f64,
        climb_cms: f64,
        roll_cd: f64,
        pitch_cd: f64,
    ) -> bool {
        if desired_climb_cms != 0.0 {
            return false;
        }
        if throttle > 0.0
            && climb_cms.abs() < 60.0
            && roll_cd.abs() < 500.0
            && pitch_cd.abs() < 500.0
        {
            self.motors_update(throttle, 0.01);
            return true;
        }
        false
    }
}

fn learning_input(throttle: f64) -> ThrottleHoverInput<f64> {
    ThrottleHoverInput {
        throttle,
        climb_rate: 0.05,
        desired_climb_rate: 0.0,
        roll: 0.01,
        pitch: -0.02,
        dt: 0.01,
    }
}

#[test]
fn throttle_hover_step_matches_the_upstream_replay_and_its_closed_form() {
    // open loop: learnt at 0.35 (the upstream default), the throttle steps to 0.45 and holds
    let params = ThrottleHoverParams {
        initial: ThrottleHoverStart::Value(0.35),
        ..Default::default()
    };
    let mut port = ThrottleHover::new(params, 0.5).unwrap();
    let mut replay = ApThrottleHover {
        throttle_hover: 0.35,
    };
    let (start, step) = (0.35, 0.1);
    let mut reached = None;
    for n in 1..=3000 {
        let out = port.update(&learning_input(start + step)).unwrap();
        assert!(replay.copter_update(0.0, start + step, 5.0, 57.3, -114.6));
        assert!(
            (out.estimate - replay.throttle_hover).abs() < 1e-12,
            "{n}: {} vs {}",
            out.estimate,
            replay.throttle_hover
        );
        if reached.is_none() && out.estimate - start >= (1.0 - (-1.0f64).exp()) * step {
            reached = Some(n as f64 * 0.01);
        }
    }
    // closed form of the discrete filter (module docs): ⌈1/ln(1 + dt/τ)⌉ updates of dt
    let closed_form = (1.0 / (1.0 + 0.01 / 10.0f64).ln()).ceil() * 0.01;
    let reached = reached.unwrap();
    assert!(
        (reached - closed_form).abs() < 1e-9,
        "{reached} vs {closed_form}"
    );
    assert!((closed_form - 10.01).abs() < 1e-9, "{closed_form}");
}

#[test]
fn throttle_hover_gating_matches_the_upstream_replay() {
    // a scripted flight: climbing set-points, fast vertical speed, tilt in roll and pitch, each
    // on both sides of the thresholds (60 cm/s, 5°), with a varying throttle
    let mut port = ThrottleHover::new(ThrottleHoverParams::default(), 0.42).unwrap();
    let mut replay = ApThrottleHover {
        throttle_hover: 0.42,
    };
    let (mut learnt, mut port_learnt) = (0, 0);
    for k in 0..4000 {
        let t = k as f64 * 0.01;
        let desired = if (k / 500) % 4 == 1 {
            0.3 * t.sin()
        } else {
            0.0
        };
        let climb = 0.7 * (0.37 * t).sin();
        let roll = 0.1 * (0.23 * t).cos();
        let pitch = 0.09 * (0.41 * t).sin();
        let throttle = 0.45 + 0.08 * (1.3 * t).sin();
        let input = ThrottleHoverInput {
            throttle,
            climb_rate: climb,
            desired_climb_rate: desired,
            roll,
            pitch,
            dt: 0.01,
        };
        let out = port.update(&input).unwrap();
        if replay.copter_update(
            desired * 100.0,
            throttle,
            climb * 100.0,
            roll.to_degrees() * 100.0,
            pitch.to_degrees() * 100.0,
        ) {
            learnt += 1;
        }
        if out.gate == HoverGate::Learned {
            port_learnt += 1;
        }
        assert!(
            (out.estimate - replay.throttle_hover).abs() < 1e-12,
            "{k}: {} vs {}",
            out.estimate,
            replay.throttle_hover
        );
    }
    assert_eq!(learnt, port_learnt);
    // the script exercised both sides of the gate
    assert!(learnt > 400 && learnt < 3600, "{learnt}");
}

/// `AC_PosControl::update_z_controller` with `_pid_vel_z` (`AC_PID_Basic`) and `_pid_accel_z`
/// (`AC_PID`), the angle boost and the motors' throttle filter, in ArduPilot units.
struct ApZController {
    // gains in upstream units
    pos_z_p: f64,
    vel_z_p: f64,
    vel_z_i: f64,
    vel_z_imax: f64, // cm/s²
    vel_z_filt_e: f64,
    acc_z_p: f64,
    acc_z_i: f64,
    acc_z_d: f64,
    acc_z_imax: f64, // throttle × 1000
    acc_z_filt_e: f64,
    acc_z_filt_d: f64,
    throttle_cutoff: f64,
    // state
    reset: bool,
    vel_error: f64,
    vel_integrator: f64,
    acc_error: f64,
    acc_derivative: f64,
    acc_integrator: f64,
    throttle_filter: f64,
}

fn ap_alpha(filt_hz: f64, dt: f64) -> f64 {
    // AC_PID::get_filt_alpha / LowPassFilter: rc = 1/(2π f), α = dt/(dt + rc); 0 Hz → 1
    if filt_hz == 0.0 {
        1.0
    } else {
        dt / (dt + 1.0 / (std::f64::consts::TAU * filt_hz))
    }
}

/// `AC_PID::update_i`: only shrinks while limited, constrained to ±imax.
fn ap_update_i(integrator: f64, error: f64, ki: f64, imax: f64, limit: bool, dt: f64) -> f64 {
    if ki != 0.0 && dt > 0.0 {
        if !limit || (integrator > 0.0 && error < 0.0) || (integrator < 0.0 && error > 0.0) {
            (integrator + error * ki * dt).clamp(-imax, imax)
        } else {
            integrator
        }
    } else {
        0.0
    }
}

impl ApZController {
    /// The Copter defaults time-scaled by `k` (every rate × k, as `ArduCopterGains` does).
    fn copter_defaults(k: f64) -> Self {
        Self {
            pos_z_p: 1.0 * k,         // POSCONTROL_POS_Z_P
            vel_z_p: 5.0 * k,         // POSCONTROL_VEL_Z_P
            vel_z_i: 0.0,             // _pid_vel_z(…, 0.0f, …)
            vel_z_imax: 1000.0,       // POSCONTROL_VEL_Z_IMAX
            vel_z_filt_e: 5.0 * k,    // POSCONTROL_VEL_Z_FILT_HZ
            acc_z_p: 0.5,             // POSCONTROL_ACC_Z_P
            acc_z_i: 1.0 * k,         // POSCONTROL_ACC_Z_I
            acc_z_d: 0.0,             // POSCONTROL_ACC_Z_D
            acc_z_imax: 800.0,        // POSCONTROL_ACC_Z_IMAX
            acc_z_filt_e: 20.0 * k,   // POSCONTROL_ACC_Z_FILT_HZ
            acc_z_filt_d: 0.0,        // _pid_accel_z(…, filt_D 0.0f, …)
            throttle_cutoff: 2.0 * k, // POSCONTROL_THROTTLE_CUTOFF_FREQ_HZ
            reset: true,
            vel_error: 0.0,
            vel_integrator: 0.0,
            acc_error: 0.0,
            acc_derivative: 0.0,
            acc_integrator: 0.0,
            throttle_filter: 0.0,
        }
    }

    /// One `update_z_controller` + `set_throttle_out` + `update_throttle_filter`; everything in
    /// cm, cm/s, cm/s²; returns `get_throttle()`.
    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        pos_target_cm: f64,
        alt_cm: f64,
        vel_desired_cms: f64,
        vel_cms: f64,
        accel_desired_cmss: f64,
        accel_meas_cmss: f64,
        throttle_hover: f64,
        cos_tilt: f64,
        limit: bool,
        dt: f64,
    ) -> f64 {
        // position: _p_pos_z (linear), velocity feed-forward
        let vel_target = self.pos_z_p * (pos_target_cm - alt_cm) + vel_desired_cms;
        // _pid_vel_z.update_all (AC_PID_Basic: error filter, I with limits)
        if self.reset {
            self.vel_error = vel_target - vel_cms;
        } else {
            self.vel_error +=
                ap_alpha(self.vel_z_filt_e, dt) * ((vel_target - vel_cms) - self.vel_error);
        }
        self.vel_integrator = ap_update_i(
            self.vel_integrator,
            self.vel_error,
            self.vel_z_i,
            self.vel_z_imax,
            limit,
            dt,
        );
        let accel_target = self.vel_z_p * self.vel_error + self.vel_integrator + accel_desired_cmss;
        // imax at least the hover throttle
        let imax = self.acc_z_imax.max(throttle_hover * 1000.0);
        // _pid_accel_z.update_all(accel_target, z_accel_meas, limit)
        if self.reset {
            self.acc_error = accel_target - accel_meas_cmss;
            self.acc_derivative = 0.0;
        } else {
            let error_last = self.acc_error;
            self.acc_error += ap_alpha(self.acc_z_filt_e, dt)
                * ((accel_target - accel_meas_cmss) - self.acc_error);
            let derivative = (self.acc_error - error_last) / dt;
            self.acc_derivative +=
                ap_alpha(self.acc_z_filt_d, dt) * (derivative - self.acc_derivative);
        }
        self.acc_integrator = ap_update_i(
            self.acc_integrator,
            self.acc_error,
            self.acc_z_i,
            imax,
            limit,
            dt,
        );
        let pid = self.acc_error * self.acc_z_p
            + self.acc_integrator
            + self.acc_derivative * self.acc_z_d;
        let thr_out = pid * 0.001 + throttle_hover;
        // get_throttle_boosted
        let inverted_factor = (10.0 * cos_tilt).clamp(0.0, 1.0);
        let boost_factor = 1.0 / cos_tilt.clamp(0.1, 1.0);
        let throttle_in = thr_out * inverted_factor * boost_factor;
        // update_throttle_filter (LowPassFilterFloat, constrained to [0, 1])
        if self.reset {
            self.throttle_filter = throttle_in;
        } else {
            self.throttle_filter +=
                ap_alpha(self.throttle_cutoff, dt) * (throttle_in - self.throttle_filter);
        }
        self.throttle_filter = self.throttle_filter.clamp(0.0, 1.0);
        self.reset = false;
        self.throttle_filter
    }
}

#[test]
fn arducopter_z_controller_matches_the_upstream_replay() {
    let gains = ArduCopterGains::<f64>::default();
    let k = gains.time_scale.z;
    assert!((k - 2.8 / 5f64.sqrt()).abs() < 1e-15);
    let VerticalLaw::ArduCopterAccelPid(v) = gains.vertical() else {
        panic!("not the accel PID")
    };
    // an accel D term and D filter too, so that every path of AC_PID is exercised
    let accel = AccelPidParams {
        d: 0.1 * 0.02 / k,
        derivative_cutoff: 10.0 * k,
        ..v.accel
    };
    let mut port = ArduCopterVertical::new(vd_core::cascade::VerticalGains { accel, ..v }).unwrap();
    let mut replay = ApZController::copter_defaults(k);
    replay.acc_z_d = 0.02 / k;
    replay.acc_z_filt_d = 10.0 * k;
    let dt = 0.01;
    let (mut limited_steps, mut max_diff) = (0, 0.0f64);
    for n in 0..3000 {
        let t = n as f64 * dt;
        let pos_target = -10.0 - 0.5 * (0.3 * t).sin(); // NED, m
        let alt = pos_target + 0.2 * (1.1 * t).cos();
        let v_d = -0.15 * (0.3 * t).cos();
        let vel = v_d + 0.1 * (0.7 * t).sin();
        let a_d = 0.045 * (0.3 * t).sin();
        let a_meas = 0.8 * (2.3 * t).sin() + if n % 97 == 0 { 3.0 } else { 0.0 };
        let hover = 0.42 + 0.03 * (0.05 * t).sin();
        let cos_tilt = (0.2 * (0.9 * t).sin()).cos() * (0.15 * (0.6 * t).cos()).cos();
        let limit = (n / 150) % 5 == 3;
        if limit {
            limited_steps += 1;
        }
        // the port takes NED-derived up quantities in SI; the replay NEU in cm
        let (out, next) = port
            .evaluate(&VerticalInput {
                position_error: alt - pos_target,
                desired_velocity: -v_d,
                velocity: -vel,
                desired_acceleration: -a_d,
                measured_acceleration: -a_meas,
                throttle_hover: hover,
                cos_tilt,
                limited: limit,
                dt,
            })
            .unwrap();
        port.commit(next);
        let expected = replay.update(
            -pos_target * 100.0,
            -alt * 100.0,
            -v_d * 100.0,
            -vel * 100.0,
            -a_d * 100.0,
            -a_meas * 100.0,
            hover,
            cos_tilt,
            limit,
            dt,
        );
        max_diff = max_diff.max((out.throttle - expected).abs());
        assert!(
            (out.throttle - expected).abs() < 1e-12,
            "{n}: {} vs {expected}",
            out.throttle
        );
    }
    assert!(limited_steps > 300, "{limited_steps}");
    assert!(max_diff < 1e-12, "{max_diff}");
}
