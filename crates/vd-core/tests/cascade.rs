//! Closed-loop checks of the cascade on a rigid-body model written here, independent of vd-sim.
//!
//! The model: `m v̇ = −(f_alloc − Δf) Θ + m g e3`, `J ω̇ = −ω×Jω + τ_alloc + τ_dis`, quaternion
//! kinematics,
//! integrated with RK4 at 1 kHz; rotors are ideal (they produce the allocated thrusts at once), and
//! the
//! lift loss `Δf` is imposed along the thrust axis. Controller at 500 Hz / 100 Hz.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use vd_core::{
    CascadeController, CascadeParams, Error, ForceObserver, Real, TorqueObserver, TrajectoryPoint,
    VdoVariant, VehicleState,
};

struct Body {
    p: Vector3<f64>,
    v: Vector3<f64>,
    q: UnitQuaternion<f64>,
    w: Vector3<f64>,
}

const M: f64 = 2.8;
const G: f64 = 9.81;

fn j() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(0.045, 0.045, 0.08))
}

impl Body {
    /// Level and at rest at `p` (m, NED).
    fn at_rest(p: Vector3<f64>) -> Self {
        Body {
            p,
            v: Vector3::zeros(),
            q: UnitQuaternion::identity(),
            w: Vector3::zeros(),
        }
    }

    fn step(&mut self, thrust: f64, torque: &Vector3<f64>, dt: f64) {
        type S = (Vector3<f64>, Vector3<f64>, Quaternion<f64>, Vector3<f64>);
        let jm = j();
        let ji = jm.try_inverse().unwrap();
        let f = |s: &S| -> S {
            let q = UnitQuaternion::new_normalize(s.2);
            let axis = q.transform_vector(&Vector3::z());
            let a = -axis * (thrust / M) + Vector3::new(0.0, 0.0, G);
            let qd = s.2 * Quaternion::from_imag(s.3) * 0.5;
            let wd = ji * (torque - s.3.cross(&(jm * s.3)));
            (s.1, a, qd, wd)
        };
        let add = |s: &S, k: &S, h: f64| -> S {
            (s.0 + k.0 * h, s.1 + k.1 * h, s.2 + k.2 * h, s.3 + k.3 * h)
        };
        let s0: S = (self.p, self.v, *self.q.quaternion(), self.w);
        let k1 = f(&s0);
        let k2 = f(&add(&s0, &k1, dt / 2.0));
        let k3 = f(&add(&s0, &k2, dt / 2.0));
        let k4 = f(&add(&s0, &k3, dt));
        let s = (
            s0.0 + (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * dt / 6.0,
            s0.1 + (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * dt / 6.0,
            s0.2 + (k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2) * dt / 6.0,
            s0.3 + (k1.3 + k2.3 * 2.0 + k3.3 * 2.0 + k4.3) * dt / 6.0,
        );
        self.p = s.0;
        self.v = s.1;
        self.q = UnitQuaternion::new_normalize(s.2);
        self.w = s.3;
    }
    fn state<T: Real>(&self) -> VehicleState<T> {
        VehicleState {
            position: self.p.cast(),
            velocity: self.v.cast(),
            attitude: self.q.cast(),
            body_rate: self.w.cast(),
        }
    }
}

struct Log {
    t: Vec<f64>,
    err: Vec<Vector3<f64>>,
    lift_loss_estimate: Vec<f64>,
}

fn circle(t: f64, period: f64) -> TrajectoryPoint<f64> {
    let w = 2.0 * std::f64::consts::PI / period;
    let (s, c) = (w * t).sin_cos();
    TrajectoryPoint {
        position: Vector3::new(2.0 * s, 2.0 * c, -2.0 - 0.5 * s),
        velocity: Vector3::new(2.0 * w * c, -2.0 * w * s, -0.5 * w * c),
        acceleration: Vector3::new(-2.0 * w * w * s, -2.0 * w * w * c, 0.5 * w * w * s),
        jerk: Vector3::new(
            -2.0 * w.powi(3) * c,
            2.0 * w.powi(3) * s,
            0.5 * w.powi(3) * c,
        ),
        yaw: 0.0,
        yaw_rate: 0.0,
    }
}

fn fly<T: Real>(
    params: CascadeParams<T>,
    reference: impl Fn(f64) -> TrajectoryPoint<f64>,
    start: Vector3<f64>,
    lift_loss: impl Fn(f64) -> f64,
    tau_dis: Vector3<f64>,
    duration: f64,
) -> Log {
    let mut ctrl = CascadeController::new(params).unwrap();
    let mut body = Body::at_rest(start);
    let mut log = Log {
        t: vec![],
        err: vec![],
        lift_loss_estimate: vec![],
    };
    let (mut thrust, mut torque) = (M * G, Vector3::zeros());
    let steps = (duration * 1000.0).round() as usize;
    let dt_r: T = nalgebra::convert(0.002);
    let dt_t: T = nalgebra::convert(0.01);
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        if k % 10 == 0 {
            let r = reference(t);
            let out = ctrl
                .translational_tick(&r.cast(), &body.state(), dt_t)
                .unwrap();
            log.t.push(t);
            log.err.push(r.position - body.p);
            log.lift_loss_estimate
                .push(nalgebra::try_convert(out.lift_loss).unwrap());
        }
        if k % 2 == 0 {
            let s = body.state::<T>();
            let out = ctrl
                .rotational_tick(&s.attitude, &s.body_rate, dt_r)
                .unwrap();
            thrust = nalgebra::try_convert(out.allocation.collective).unwrap();
            torque = out
                .allocation
                .torque
                .map(|x| nalgebra::try_convert(x).unwrap());
        }
        body.step(thrust - lift_loss(t), &(torque + tau_dis), 1e-3);
    }
    log
}

fn params(force: ForceObserver<f64>) -> CascadeParams<f64> {
    CascadeParams {
        force_observer: force,
        ..Default::default()
    }
}

/// One rate-loop tick of `ctrl` on the body's state: the allocated collective thrust (N) and
/// torque (N m).
fn rotational_tick(ctrl: &mut CascadeController<f64>, body: &Body) -> (f64, Vector3<f64>) {
    let s = body.state::<f64>();
    let out = ctrl
        .rotational_tick(&s.attitude, &s.body_rate, 0.002)
        .unwrap();
    (out.allocation.collective, out.allocation.torque)
}

fn settled_max(log: &Log, after: f64, axis: usize) -> f64 {
    log.t
        .iter()
        .zip(&log.err)
        .filter(|(t, _)| **t > after)
        .map(|(_, e)| e[axis].abs())
        .fold(0.0, f64::max)
}

#[test]
fn vdo_hover_converges_and_estimates_the_lift_loss() {
    let hold = |_| TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let log = fly(
        params(ForceObserver::vdo(VdoVariant::Corrected)),
        hold,
        Vector3::new(0.3, -0.2, -1.5),
        |_| 3.0,
        Vector3::new(0.01, -0.005, 0.002),
        20.0,
    );
    assert!(
        settled_max(&log, 15.0, 2) < 2e-3,
        "z error {}",
        settled_max(&log, 15.0, 2)
    );
    assert!(settled_max(&log, 15.0, 0) < 2e-3 && settled_max(&log, 15.0, 1) < 2e-3);
    let est = *log.lift_loss_estimate.last().unwrap();
    assert!((est - 3.0).abs() < 0.03, "Δf̂ = {est}");
}

#[test]
fn baseline_hover_sags_by_the_closed_form_offset() {
    // steady state: f − Δf = m g with f = −m(K_p,z e_z − g) ⇒ e_z = −Δf / (m K_p,z)
    let hold = |_| TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let log = fly(
        params(ForceObserver::None),
        hold,
        Vector3::new(0.0, 0.0, -2.0),
        |_| 3.0,
        Vector3::zeros(),
        20.0,
    );
    let expected = -3.0 / (M * 7.84);
    let last = log.err.last().unwrap().z;
    assert!(
        (last - expected).abs() < 1e-3 * expected.abs() + 1e-4,
        "e_z = {last}, closed form {expected}"
    );
}

#[test]
fn ndo_and_vdo_track_the_paper_circle_under_a_sagging_lift() {
    let sag = |t: f64| 3.0 + 0.02 * t; // lift loss growing as the battery drains
    for kind in [
        ForceObserver::ndo(),
        ForceObserver::vdo(VdoVariant::Corrected),
    ] {
        let log = fly(
            params(kind),
            |t| circle(t, 10.0),
            Vector3::new(0.0, 2.0, -2.0),
            sag,
            Vector3::zeros(),
            30.0,
        );
        let ez = settled_max(&log, 10.0, 2);
        assert!(ez < 0.02, "{kind:?}: max |e_z| after 10 s = {ez}");
    }
    let base = fly(
        params(ForceObserver::None),
        |t| circle(t, 10.0),
        Vector3::new(0.0, 2.0, -2.0),
        sag,
        Vector3::zeros(),
        30.0,
    );
    assert!(settled_max(&base, 10.0, 2) > 0.1);
}

#[test]
fn f32_controller_flies_like_f64() {
    let hold = |_| TrajectoryPoint::hold(Vector3::new(0.5, 0.0, -2.0), 0.3);
    let a = fly(
        params(ForceObserver::vdo(VdoVariant::Corrected)),
        hold,
        Vector3::new(0.0, 0.0, -1.5),
        |_| 2.0,
        Vector3::zeros(),
        8.0,
    );
    let b = fly(
        CascadeParams::<f32> {
            force_observer: ForceObserver::vdo(VdoVariant::Corrected),
            ..Default::default()
        },
        hold,
        Vector3::new(0.0, 0.0, -1.5),
        |_| 2.0,
        Vector3::zeros(),
        8.0,
    );
    for (x, y) in a.err.iter().zip(&b.err) {
        assert!((x - y).norm() < 2e-3, "f64 {x:?} f32 {y:?}");
    }
}

#[test]
fn without_smo_the_torque_disturbance_is_left_to_the_integrator() {
    let hold = |_| TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let p = CascadeParams {
        torque_observer: TorqueObserver::None,
        ..params(ForceObserver::vdo(VdoVariant::Corrected))
    };
    let log = fly(
        p,
        hold,
        Vector3::new(0.0, 0.0, -2.0),
        |_| 0.0,
        Vector3::new(0.05, 0.0, 0.0),
        30.0,
    );
    assert!(settled_max(&log, 25.0, 1) < 0.05);
}

#[test]
fn a_failed_tick_changes_nothing() {
    let mut c = CascadeController::new(params(ForceObserver::vdo(VdoVariant::Corrected))).unwrap();
    let r = TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let s = VehicleState::at_rest(Vector3::new(0.0, 0.0, -1.9));
    for k in 0..10 {
        // a live estimate changes from tick to tick (a frozen one is rejected, see below)
        let s_k = VehicleState::at_rest(Vector3::new(0.0, 0.0, -1.8 - 1e-3 * f64::from(k)));
        c.translational_tick(&r, &s_k, 0.01).unwrap();
        for _ in 0..5 {
            c.rotational_tick(&s.attitude, &s.body_rate, 0.002).unwrap();
        }
    }
    let before = c.clone();
    let mut bad = s;
    bad.velocity.y = f64::NAN;
    assert_eq!(
        c.translational_tick(&r, &bad, 0.01).unwrap_err(),
        Error::NonFinite {
            field: "state.velocity"
        }
    );
    assert!(matches!(
        c.translational_tick(&r, &s, -1.0),
        Err(Error::InvalidTimeStep { .. })
    ));
    let mut bad_r = r;
    bad_r.jerk.x = f64::INFINITY;
    assert!(c.translational_tick(&bad_r, &s, 0.01).is_err());
    // a reference that asks for free fall: singular attitude reference, typed error, state kept
    let mut base = CascadeController::new(params(ForceObserver::None)).unwrap();
    let mut fall = r;
    fall.acceleration.z = G;
    fall.position = s.position;
    let base_before = base.clone();
    assert!(matches!(
        base.translational_tick(&fall, &s, 0.01),
        Err(Error::SingularAttitudeReference { .. })
    ));
    assert_eq!(base, base_before);
    assert!(
        c.rotational_tick(&s.attitude, &Vector3::new(0.0, f64::NAN, 0.0), 0.002)
            .is_err()
    );
    assert!(c.rotational_tick(&s.attitude, &s.body_rate, 0.0).is_err());
    assert_eq!(c, before);
}

#[test]
fn invalid_parameters_name_the_field() {
    let p = params(ForceObserver::Vdo {
        params: vd_core::VdoParams {
            gain: 0.0,
            initial_estimate: 0.0,
        },
        variant: VdoVariant::Corrected,
        lift_loss_axis: vd_core::LiftLossAxis::Current,
    });
    assert!(p.validate().is_err());
    assert!(matches!(
        CascadeController::new(p),
        Err(Error::InvalidParameter {
            field: "vdo.gain",
            ..
        })
    ));
    let mut p = params(ForceObserver::vdo(VdoVariant::Corrected));
    p.rotational.kpp.y = f64::NAN;
    let e = CascadeController::new(p).unwrap_err();
    assert!(matches!(
        e,
        Error::InvalidParameter {
            field: "rotational.kpp",
            ..
        }
    ));
    assert!(e.to_string().contains("rotational.kpp"));
}

#[test]
fn pid_removes_the_constant_lift_loss_offset_the_baseline_keeps() {
    let hold = |_| TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let mut p = params(ForceObserver::None);
    p.translational = p.translational.with_integral();
    let log = fly(
        p,
        hold,
        Vector3::new(0.0, 0.0, -2.0),
        |_| 3.0,
        Vector3::zeros(),
        30.0,
    );
    let last = log.err.last().unwrap().z;
    // the baseline settles at −Δf/(m K_p,z) = −0.137 m; the integrator drives it to zero
    assert!(last.abs() < 2e-3, "PID e_z = {last}");
}

#[test]
fn comparators_demand_their_measurements_and_fail_atomically() {
    use vd_core::{AuxiliaryMeasurements, BatteryCompensation, EscVoltage, HoverThrust};
    let r = TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let s = VehicleState::at_rest(Vector3::new(0.0, 0.0, -2.0));
    let mut p = params(ForceObserver::None);
    p.battery_compensation = BatteryCompensation::Px4Scaling {
        scaling: Default::default(),
        resistance: Default::default(),
    };
    p.hover_thrust = HoverThrust::Estimator(Default::default());
    p.esc_voltage = EscVoltage::FeedForward(Default::default());
    let mut c = CascadeController::new(p).unwrap();
    let before = c.clone();
    assert_eq!(
        c.translational_tick(&r, &s, 0.01).unwrap_err(),
        Error::MissingMeasurement {
            field: "bus_voltage"
        }
    );
    let aux = AuxiliaryMeasurements {
        bus_voltage: Some(22.0),
        current: Some(18.0),
        acceleration: None,
    };
    assert_eq!(
        c.translational_tick_with(&r, &s, &aux, 0.01).unwrap_err(),
        Error::MissingMeasurement {
            field: "acceleration"
        }
    );
    assert!(c.rotational_tick(&s.attitude, &s.body_rate, 0.002).is_err());
    assert_eq!(c, before);
    let aux = AuxiliaryMeasurements {
        acceleration: Some(Vector3::zeros()),
        ..aux
    };
    let t = c.translational_tick_with(&r, &s, &aux, 0.01).unwrap();
    let scale = t.compensation.unwrap().scale;
    assert!(
        scale > 1.0 && scale <= 1.3,
        "PX4 scale at a sagged pack: {scale}"
    );
    let out = c
        .rotational_tick_with(&s.attitude, &s.body_rate, &aux, 0.002)
        .unwrap();
    assert_eq!(out.esc_voltage, 22.0);
    assert_eq!(out.thrust_command, t.terms.thrust);
    assert_eq!(out.thrust_scale, scale);
    // PX4's default THR_MDL_FAC = 0: the scale multiplies each rotor's command (clamped to
    // [u_min, u_max]); the nominal commands are those of the unscaled wrench at V_ref = 22 V here
    let nominal = c
        .allocator()
        .allocate_at_voltage(out.thrust_command, &out.control.torque, 22.0)
        .unwrap();
    for (u, u0) in out.allocation.commands.iter().zip(nominal.commands.iter()) {
        assert!(
            (u - (scale * u0).clamp(0.05, 1.0)).abs() < 1e-12,
            "{u} {u0}"
        );
    }
}

#[test]
fn a_frozen_state_estimate_is_rejected_atomically() {
    use vd_core::StaleStateParams;
    let r = TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    let s = VehicleState::at_rest(Vector3::new(0.1, 0.0, -1.9));
    let mut c = CascadeController::new(params(ForceObserver::vdo(VdoVariant::Corrected))).unwrap();
    c.translational_tick(&r, &s, 0.01).unwrap();
    let before = c.clone();
    // default: the first bit-identical repeat is rejected, and every further one
    for repeats in [1, 1, 1] {
        assert_eq!(
            c.translational_tick(&r, &s, 0.01).unwrap_err(),
            Error::StaleState { repeats }
        );
        assert_eq!(c, before);
    }
    let e = Error::StaleState { repeats: 1 }.to_string();
    assert!(!e.contains('\n') && e.contains("bit-identical"), "{e}");
    // one bit of change is a new sample; -0.0 differs from 0.0 in its bits
    let mut moved = s;
    moved.velocity.x = -0.0;
    c.translational_tick(&r, &moved, 0.01).unwrap();
    moved.position.x = f64::from_bits(moved.position.x.to_bits() + 1);
    c.translational_tick(&r, &moved, 0.01).unwrap();
    // the rotational ticks keep flying on the last good set-point meanwhile
    assert!(c.rotational_tick(&s.attitude, &s.body_rate, 0.002).is_ok());

    // tolerated_repeats = 2: two repeats pass, the third is rejected
    let mut p = params(ForceObserver::ndo());
    p.stale_state = StaleStateParams {
        enabled: true,
        tolerated_repeats: 2,
    };
    let mut c = CascadeController::new(p).unwrap();
    for _ in 0..3 {
        c.translational_tick(&r, &s, 0.01).unwrap();
    }
    let before = c.clone();
    assert_eq!(
        c.translational_tick(&r, &s, 0.01).unwrap_err(),
        Error::StaleState { repeats: 3 }
    );
    assert_eq!(c, before);
    // disabled: identical estimates are accepted
    p.stale_state.enabled = false;
    let mut c = CascadeController::new(p).unwrap();
    for _ in 0..5 {
        c.translational_tick(&r, &s, 0.01).unwrap();
    }
}

/// Flies the circle of period `period` with rotors that produce only the fraction `efficiency` of
/// every allocated thrust — collective *and* differential, as a sagging battery does — and returns
/// (the largest horizontal error after 10 s (m), the last translational tick's `ĝ`).
fn fly_with_rotor_efficiency(
    params: CascadeParams<f64>,
    efficiency: f64,
    period: f64,
    duration: f64,
) -> (f64, f64) {
    let mut ctrl = CascadeController::new(params).unwrap();
    let start = circle(0.0, period).position;
    let mut body = Body::at_rest(start);
    let (mut thrust, mut torque) = (M * G, Vector3::zeros());
    let (mut worst, mut gain) = (0.0f64, 1.0);
    for k in 0..(duration * 1000.0).round() as usize {
        let t = k as f64 * 1e-3;
        if k % 10 == 0 {
            let r = circle(t, period);
            let out = ctrl.translational_tick(&r, &body.state(), 0.01).unwrap();
            gain = out.authority_gain;
            if t > 10.0 {
                let e = r.position - body.p;
                worst = worst.max(e.x.hypot(e.y));
            }
        }
        if k % 2 == 0 {
            (thrust, torque) = rotational_tick(&mut ctrl, &body);
        }
        body.step(thrust * efficiency, &(torque * efficiency), 1e-3);
        if !body.p.iter().all(|x| x.is_finite()) || (body.p - start).norm() > 50.0 {
            return (f64::INFINITY, gain);
        }
    }
    (worst, gain)
}

#[test]
fn torque_authority_compensation_restores_the_rate_loop_under_a_multiplicative_loss() {
    use vd_core::{TorqueAuthority, TorqueAuthorityParams};
    let vdo = params(ForceObserver::vdo(VdoVariant::Corrected));
    let compensated = CascadeParams {
        torque_authority: TorqueAuthorityParams {
            compensation: TorqueAuthority::LiftLossRatio,
            ..Default::default()
        },
        ..vdo
    };
    // No loss: ĝ stays at 1 up to the VDO's transient error, and the flights agree.
    let (plain, g_plain) = fly_with_rotor_efficiency(vdo, 1.0, 5.0, 15.0);
    let (same, g_same) = fly_with_rotor_efficiency(compensated, 1.0, 5.0, 15.0);
    eprintln!("no loss: worst {plain} / {same} m, ĝ {g_plain} / {g_same}");
    assert_eq!(g_plain, 1.0);
    assert!((g_same - 1.0).abs() < 0.01, "ĝ = {g_same}");
    assert!((plain - same).abs() < 1e-3, "{plain} vs {same}");
    // Efficiency 0.55: ρ = Δf/(f − Δf) = 0.82. The linear model of docs/VDO_AXIS_COUPLING.md §2
    // (closed form, no rotor lag) puts the VDO's onset at ρ = 0.71 and, with the rate loop's gain
    // restored (η = 1), at ρ = 1.79: the plain VDO must lose the circle, the compensated one hold it.
    let (lost, _) = fly_with_rotor_efficiency(vdo, 0.55, 5.0, 30.0);
    let (held, gain) = fly_with_rotor_efficiency(compensated, 0.55, 5.0, 30.0);
    eprintln!("efficiency 0.55: worst {lost} / {held} m, ĝ {gain}");
    assert!(lost > 0.05, "plain VDO: worst horizontal error {lost} m");
    assert!(
        held < 0.02 && lost > 5.0 * held,
        "compensated VDO: {held} m (plain {lost} m)"
    );
    // ĝ follows 1/efficiency (the VDO's Δf̂/f = 0.45), up to the observer's lag on the circle
    // (Δf̃ ≈ Δḟ/λ: a few per cent of f here)
    assert!((gain * 0.55 - 1.0).abs() < 0.05, "ĝ = {gain}");
    // Below the onset (efficiency 0.7, ρ = 0.43) both hold the circle.
    let (plain, _) = fly_with_rotor_efficiency(vdo, 0.7, 5.0, 30.0);
    let (comp, _) = fly_with_rotor_efficiency(compensated, 0.7, 5.0, 30.0);
    eprintln!("efficiency 0.7: worst {plain} / {comp} m");
    assert!(plain < 0.02 && comp < 0.02, "{plain} / {comp} m");
}

#[test]
fn hover_thrust_estimate_is_unbiased_on_a_tilted_circle() {
    // PX4 fuses the vertical component of its thrust set-point; fusing the allocated magnitude
    // instead reads m g / cos(tilt) as the hover thrust. On a 4 s circle of radius 2 m the tilt is
    // atan(2 ω² / g) = 26.7°, a 12 % bias; the estimate must come out at m g / f_max.
    use vd_core::{HoverThrust, ROTOR_COUNT};
    let mut p = params(ForceObserver::None);
    p.hover_thrust = HoverThrust::Estimator(Default::default());
    let mut ctrl = CascadeController::new(p).unwrap();
    let f_max = ctrl.allocator().thrust_limits().1 * ROTOR_COUNT as f64;
    let period = 4.0;
    let start = circle(0.0, period).position;
    let mut body = Body::at_rest(start);
    let mut estimates = vec![];
    fly_with_acceleration(
        &mut ctrl,
        &mut body,
        40_000,
        1.0,
        |t| circle(t, period),
        |t, out, _| {
            if t > 20.0 {
                estimates.push(out.hover_thrust.unwrap().estimate);
            }
        },
    );
    let mean = estimates.iter().sum::<f64>() / estimates.len() as f64;
    let truth = M * G / f_max;
    assert!(
        (mean / truth - 1.0).abs() < 0.01,
        "T̂_h = {mean}, true {truth} (ratio {})",
        mean / truth
    );
}

/// Hover at `hold` with ArduCopter's vertical law and hover learning, the rotors producing
/// `efficiency` of what is allocated: (altitude errors after 40 s (m), learnt `T_h` at the end,
/// the nominal hover fraction `m g / f_max`).
fn arducopter_hover(efficiency: f64, duration: f64) -> (Vec<f64>, f64, f64) {
    use vd_core::cascade::ArduCopterGains;
    use vd_core::{HoverThrust, ROTOR_COUNT};
    let gains = ArduCopterGains::<f64>::default();
    let mut p = params(ForceObserver::None);
    p.translational = gains.translational(p.translational);
    p.vertical = gains.vertical();
    p.hover_thrust = HoverThrust::ArduPilotLearning(Default::default());
    let mut ctrl = CascadeController::new(p).unwrap();
    let f_max = ctrl.allocator().thrust_limits().1 * ROTOR_COUNT as f64;
    let hold = Vector3::new(0.0, 0.0, -2.0);
    let mut body = Body::at_rest(hold);
    let (mut errors, mut learnt) = (vec![], 0.0);
    fly_with_acceleration(
        &mut ctrl,
        &mut body,
        (duration * 1000.0) as usize,
        efficiency,
        |_| TrajectoryPoint::hold(hold, 0.0),
        |t, out, body| {
            learnt = out.throttle_hover.unwrap().estimate;
            assert!(out.vertical.is_some());
            if t > 40.0 {
                errors.push((hold - body.p).z);
            }
        },
    );
    (errors, learnt, M * G / f_max)
}

/// Flies `body` for `steps` steps of 1 ms under `ctrl`, starting from hover thrust: a
/// translational tick every 10 ms towards `reference(t)` with the measured acceleration (the
/// velocity change of the last step), a rotational tick every 2 ms, the rotors producing
/// `efficiency` of the allocated thrust. `each(t, out, body)` sees every translational output
/// (with the body before that step).
fn fly_with_acceleration(
    ctrl: &mut CascadeController<f64>,
    body: &mut Body,
    steps: usize,
    efficiency: f64,
    reference: impl Fn(f64) -> TrajectoryPoint<f64>,
    mut each: impl FnMut(f64, &vd_core::TranslationalTickOutput<f64>, &Body),
) {
    use vd_core::AuxiliaryMeasurements;
    let (mut thrust, mut torque) = (M * G, Vector3::zeros());
    let mut v_prev = body.v;
    for k in 0..steps {
        let t = k as f64 * 1e-3;
        if k % 10 == 0 {
            let aux = AuxiliaryMeasurements {
                acceleration: Some((body.v - v_prev) / 1e-3),
                ..Default::default()
            };
            let out = ctrl
                .translational_tick_with(&reference(t), &body.state(), &aux, 0.01)
                .unwrap();
            each(t, &out, body);
        }
        if k % 2 == 0 {
            (thrust, torque) = rotational_tick(ctrl, body);
        }
        v_prev = body.v;
        // `thrust * 1.0` is `thrust` exactly
        body.step(thrust * efficiency, &torque, 1e-3);
    }
}

#[test]
fn arducopter_vertical_loop_holds_altitude_and_learns_the_hover_throttle() {
    // a 15 % lift loss: the steady throttle is the nominal hover fraction / 0.85 (closed form of
    // the hover balance), which the acceleration integrator finds at once and MOT_THST_HOVER
    // learns with its 10 s time constant (after 80 s: within e^-4 ≈ 2 % of the step)
    let (errors, learnt, nominal) = arducopter_hover(0.85, 80.0);
    let worst = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(worst < 0.01, "altitude error {worst} m");
    let truth = nominal / 0.85;
    assert!(
        ((learnt - nominal) / (truth - nominal) - 1.0).abs() < 0.03,
        "learnt {learnt}, nominal {nominal}, true {truth}"
    );
    // without a lift loss it stays at the nominal value
    let (errors, learnt, nominal) = arducopter_hover(1.0, 50.0);
    assert!(errors.iter().all(|e| e.abs() < 1e-3), "{errors:?}");
    assert!(
        (learnt / nominal - 1.0).abs() < 1e-3,
        "{learnt} vs {nominal}"
    );
}

/// Flies the circle of period `period` (s) for `duration` (s) from on the reference with `p`,
/// feeding the measured acceleration, rotors at `efficiency`: the vertical errors after 10 s (m).
fn fly_stack(p: CascadeParams<f64>, period: f64, duration: f64, efficiency: f64) -> Vec<f64> {
    use vd_core::AuxiliaryMeasurements;
    let mut ctrl = CascadeController::new(p).unwrap();
    let mut body = Body::at_rest(circle(0.0, period).position);
    body.v = circle(0.0, period).velocity;
    let (mut thrust, mut torque) = (M * G, Vector3::zeros());
    let mut v_prev = body.v;
    let mut errors = vec![];
    for k in 0..(duration * 1000.0) as usize {
        let t = k as f64 * 1e-3;
        if k % 10 == 0 {
            let aux = AuxiliaryMeasurements {
                acceleration: Some((body.v - v_prev) / 1e-3),
                ..Default::default()
            };
            let r = circle(t, period);
            ctrl.translational_tick_with(&r, &body.state(), &aux, 0.01)
                .unwrap();
            if t > 10.0 {
                errors.push((r.position - body.p).z);
            }
        }
        if k % 2 == 0 {
            (thrust, torque) = rotational_tick(&mut ctrl, &body);
        }
        v_prev = body.v;
        body.step(thrust * efficiency, &torque, 1e-3);
    }
    errors
}

#[test]
fn arducopter_stack_flies_the_circle_with_a_lift_loss() {
    // the whole ArduCopter position controller (horizontal cascade, vertical acceleration PID,
    // hover learning) on a 10 s circle under a 15 % lift loss: bounded, and the vertical
    // integrators take the loss out (no lasting offset: the mean error is far below the
    // baseline's closed-form sag m g (1/0.85 − 1)/(m K_p,z) = 0.22 m)
    use vd_core::HoverThrust;
    use vd_core::cascade::ArduCopterGains;
    let gains = ArduCopterGains::<f64>::default();
    let mut p = params(ForceObserver::None);
    p.translational = gains.translational(p.translational);
    p.vertical = gains.vertical();
    p.hover_thrust = HoverThrust::ArduPilotLearning(Default::default());
    let errors = fly_stack(p, 10.0, 60.0, 0.85);
    let n = errors.len() as f64;
    let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    let mean = errors.iter().sum::<f64>() / n;
    let worst = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    eprintln!("arducopter circle: z rmse {rmse:.4} m, mean {mean:.4} m, max {worst:.4} m");
    assert!(
        worst < 0.2 && mean.abs() < 0.02,
        "rmse {rmse}, mean {mean}, max {worst}"
    );
}
