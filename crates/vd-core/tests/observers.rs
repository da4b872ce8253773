//! Observers against closed-form error dynamics on synthetic flights.
//!
//! The "truth" is a point mass `m v̇ = −f Θ(t) + m g e3 + Δf(t) Θ(t)` with a prescribed attitude
//! trajectory `η(t)` (so `Θ(t)` and `ω(t) = C⁻¹(η) η̇` are known exactly), integrated with RK4 on a
//! grid 20× finer than the observer's. The thrust `f` is held over each observer interval, as a
//! flight stack holds its command.

use approx::assert_relative_eq;
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;
use vd_core::frames::{euler_rate_matrix_inverse, quaternion_from_euler, thrust_axis_from_euler};
use vd_core::{
    Error, ForceObserverInput, NdoParams, NonlinearDisturbanceObserver, SlidingModeObserver,
    SmoInput, SmoParams, VdoParams, VdoVariant, VoltageDropObserver,
};

const M: f64 = 2.8;
const G: f64 = 9.81;

/// Prescribed attitude motion: η(t) and η̇(t).
#[derive(Clone, Copy)]
struct Motion {
    amp: [f64; 3],
    freq: [f64; 3],
    phase: [f64; 3],
    yaw_rate: f64,
}

impl Motion {
    fn still() -> Self {
        Motion {
            amp: [0.2, -0.1, 0.0],
            freq: [0.0; 3],
            phase: [1.0, 1.0, 0.0],
            yaw_rate: 0.0,
        }
    }
    fn lively() -> Self {
        Motion {
            amp: [0.35, 0.3, 0.0],
            freq: [1.3, 0.9, 0.0],
            phase: [0.0, 1.0, 0.0],
            yaw_rate: 0.5,
        }
    }
    fn eta(&self, t: f64) -> Vector3<f64> {
        let a = |i: usize| self.amp[i] * (self.freq[i] * t + self.phase[i]).sin();
        Vector3::new(a(0), a(1), a(2) + self.yaw_rate * t)
    }
    fn eta_dot(&self, t: f64) -> Vector3<f64> {
        let a = |i: usize| self.amp[i] * self.freq[i] * (self.freq[i] * t + self.phase[i]).cos();
        Vector3::new(a(0), a(1), a(2) + self.yaw_rate)
    }
    fn body_rate(&self, t: f64) -> Vector3<f64> {
        euler_rate_matrix_inverse(&self.eta(t)) * self.eta_dot(t)
    }
    fn attitude(&self, t: f64) -> UnitQuaternion<f64> {
        quaternion_from_euler(&self.eta(t))
    }
}

struct Sample {
    t: f64,
    velocity: Vector3<f64>,
    attitude: UnitQuaternion<f64>,
    body_rate: Vector3<f64>,
    applied_thrust: f64,
}

/// Integrates the truth and returns the observer-rate samples.
fn fly(
    motion: Motion,
    lift_loss: impl Fn(f64) -> f64,
    thrust: impl Fn(f64) -> f64,
    v0: Vector3<f64>,
    dt: f64,
    duration: f64,
) -> Vec<Sample> {
    let sub = 20;
    let h = dt / sub as f64;
    let mut v = v0;
    let mut out = Vec::new();
    let mut f_held = thrust(0.0);
    let steps = (duration / dt).round() as usize;
    for k in 0..=steps {
        let t = k as f64 * dt;
        out.push(Sample {
            t,
            velocity: v,
            attitude: motion.attitude(t),
            body_rate: motion.body_rate(t),
            applied_thrust: f_held,
        });
        f_held = thrust(t);
        let acc = |s: f64, _v: &Vector3<f64>| {
            let axis = thrust_axis_from_euler(&motion.eta(s));
            (axis * (lift_loss(s) - f_held)) / M + Vector3::new(0.0, 0.0, G)
        };
        for j in 0..sub {
            let s = t + j as f64 * h;
            let k1 = acc(s, &v);
            let k2 = acc(s + h / 2.0, &(v + k1 * h / 2.0));
            let k3 = acc(s + h / 2.0, &(v + k2 * h / 2.0));
            let k4 = acc(s + h, &(v + k3 * h));
            v += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * h / 6.0;
        }
    }
    out
}

fn input(s: &Sample, dt: f64) -> ForceObserverInput<f64> {
    ForceObserverInput {
        velocity: s.velocity,
        attitude: s.attitude,
        body_rate: s.body_rate,
        applied_thrust: s.applied_thrust,
        dt,
    }
}

/// Runs a VDO over the samples; returns (t, Δf̂) pairs.
fn run_vdo(samples: &[Sample], variant: VdoVariant, gain: f64, dt: f64) -> Vec<(f64, f64)> {
    let mut obs = VoltageDropObserver::new(
        VdoParams {
            gain,
            initial_estimate: 0.0,
        },
        variant,
        M,
        G,
    )
    .unwrap();
    samples
        .iter()
        .map(|s| (s.t, obs.update(&input(s, dt)).unwrap().lift_loss))
        .collect()
}

fn hover_thrust(t: f64) -> f64 {
    M * G + 2.0 * (0.7 * t).sin()
}

#[test]
fn vdo_step_follows_closed_form_under_attitude_motion() {
    // Δf = D for t ≥ 0, Δf̂₀ = 0 ⇒ Δf̃(t) = −D e^{−λt}
    let (d, lambda, dt) = (3.0, 1.0, 0.01);
    let samples = fly(
        Motion::lively(),
        |_| d,
        hover_thrust,
        Vector3::new(2.0, -1.0, 0.5),
        dt,
        10.0,
    );
    let est = run_vdo(&samples, VdoVariant::Corrected, lambda, dt);
    let mut worst = 0.0f64;
    for (t, e) in &est {
        let closed = -d * (-lambda * t).exp();
        worst = worst.max(((e - d) - closed).abs());
    }
    // trapezoidal discretisation: O((λ dt)²) of D
    assert!(worst < 1e-3 * d, "worst deviation from closed form {worst}");
}

#[test]
fn vdo_ramp_error_stays_within_bound() {
    // Δf = r t ⇒ Δf̃(t) = −(r/λ)(1 − e^{−λt}), |Δf̃| ≤ sup|Δḟ|/λ = r/λ
    for lambda in [0.5, 1.0, 2.0, 5.0] {
        let (r, dt) = (0.4, 0.01);
        let samples = fly(
            Motion::lively(),
            |t| r * t,
            hover_thrust,
            Vector3::new(1.0, 2.0, 0.0),
            dt,
            12.0,
        );
        let est = run_vdo(&samples, VdoVariant::Corrected, lambda, dt);
        for (t, e) in &est {
            let err = e - r * t;
            let closed = -(r / lambda) * (1.0 - (-lambda * t).exp());
            assert!(
                (err - closed).abs() < 1e-3,
                "λ={lambda} t={t}: {err} vs {closed}"
            );
            assert!(err.abs() <= r / lambda + 1e-3);
        }
    }
}

#[test]
fn literal_vdo_violates_the_bound_when_the_axis_rotates_while_moving() {
    let (d, lambda, dt) = (3.0, 1.0, 0.01);
    let samples = fly(
        Motion::lively(),
        |_| d,
        hover_thrust,
        Vector3::new(4.0, -3.0, 0.5),
        dt,
        10.0,
    );
    let corrected = run_vdo(&samples, VdoVariant::Corrected, lambda, dt);
    let literal = run_vdo(&samples, VdoVariant::PaperLiteral, lambda, dt);
    let dev = |est: &[(f64, f64)]| {
        est.iter()
            .map(|(t, e)| ((e - d) + d * (-lambda * t).exp()).abs())
            .fold(0.0f64, f64::max)
    };
    let (c, l) = (dev(&corrected), dev(&literal));
    assert!(l > 10.0 * c, "literal {l} vs corrected {c}");
    assert!(l > 0.3 * d, "literal deviation {l} is not material");
    // and with a still attitude the two forms are identical
    let still = fly(
        Motion::still(),
        |_| d,
        hover_thrust,
        Vector3::new(4.0, -3.0, 0.5),
        dt,
        5.0,
    );
    let a = run_vdo(&still, VdoVariant::Corrected, lambda, dt);
    let b = run_vdo(&still, VdoVariant::PaperLiteral, lambda, dt);
    for ((_, x), (_, y)) in a.iter().zip(b.iter()) {
        assert_relative_eq!(x, y, epsilon = 1e-9);
    }
}

#[test]
fn vdo_normalises_an_attitude_within_the_unit_norm_tolerance() {
    // the same flight fed once with unit quaternions and once with each scaled to norm 1 + 0.9e-3
    // (accepted: inside the 1e-3 tolerance). Unnormalised, Θ = R e3 has ‖Θ‖² = (1 + 0.9e-3)⁴ ≈
    // 1.0036 where the law takes ΘᵀΘ = 1, which moves Δf̂ by ≈ 0.0036 f ≈ 0.1 N at hover.
    let dt = 0.01;
    let samples = fly(
        Motion::lively(),
        |_| 5.0,
        hover_thrust,
        Vector3::zeros(),
        dt,
        6.0,
    );
    let new =
        || VoltageDropObserver::new(VdoParams::default(), VdoVariant::Corrected, M, G).unwrap();
    let (mut unit, mut scaled) = (new(), new());
    let mut worst: f64 = 0.0;
    for s in &samples {
        let a = unit.update(&input(s, dt)).unwrap();
        let q = UnitQuaternion::new_unchecked(s.attitude.into_inner() * (1.0 + 0.9e-3));
        let b = scaled
            .update(&ForceObserverInput {
                attitude: q,
                ..input(s, dt)
            })
            .unwrap();
        assert_relative_eq!(b.thrust_axis.norm(), 1.0, epsilon = 1e-12);
        worst = worst.max((a.lift_loss - b.lift_loss).abs());
    }
    assert!(worst < 1e-9, "{worst}");
}

#[test]
fn ndo_and_vdo_agree_at_constant_attitude() {
    let (d, lambda, dt) = (2.5, 1.5, 0.01);
    let samples = fly(
        Motion::still(),
        |t| d + 0.2 * t,
        hover_thrust,
        Vector3::new(1.0, 0.0, -0.5),
        dt,
        8.0,
    );
    let mut vdo = VoltageDropObserver::new(
        VdoParams {
            gain: lambda,
            initial_estimate: 0.0,
        },
        VdoVariant::Corrected,
        M,
        G,
    )
    .unwrap();
    let mut ndo = NonlinearDisturbanceObserver::new(
        NdoParams {
            gain: Vector3::repeat(lambda),
            initial_estimate: Vector3::zeros(),
        },
        M,
        G,
    )
    .unwrap();
    for s in &samples {
        let v = vdo.update(&input(s, dt)).unwrap();
        let n = ndo.update(&input(s, dt)).unwrap();
        assert_relative_eq!(n.lift_loss, v.lift_loss, epsilon = 1e-9);
        assert_relative_eq!(n.force, v.force, epsilon = 1e-9);
    }
}

#[test]
fn ndo_follows_its_closed_form_per_axis() {
    // ΔF = Δf Θ(t) with Δf = D: ΔF̃̇ = −λ ΔF̃ − ΔḞ, ΔḞ = D Θ̇; integrate that ODE finely as the truth
    let (d, lambda, dt) = (3.0, 2.0, 0.01);
    let motion = Motion::lively();
    let samples = fly(
        motion,
        |_| d,
        hover_thrust,
        Vector3::new(2.0, -1.0, 0.5),
        dt,
        10.0,
    );
    let mut ndo = NonlinearDisturbanceObserver::new(
        NdoParams {
            gain: Vector3::repeat(lambda),
            initial_estimate: Vector3::zeros(),
        },
        M,
        G,
    )
    .unwrap();
    let axis_rate = |t: f64| {
        let h = 1e-6;
        (thrust_axis_from_euler(&motion.eta(t + h)) - thrust_axis_from_euler(&motion.eta(t - h)))
            / (2.0 * h)
    };
    let mut err = -thrust_axis_from_euler(&motion.eta(0.0)) * d; // ΔF̂₀ − ΔF(0)
    let n = 200;
    let mut worst = 0.0f64;
    for (k, s) in samples.iter().enumerate() {
        let est = ndo.update(&input(s, dt)).unwrap().force;
        let truth = thrust_axis_from_euler(&motion.eta(s.t)) * d;
        worst = worst.max(((est - truth) - err).norm());
        if k + 1 < samples.len() {
            let h = dt / n as f64;
            for j in 0..n {
                let t = s.t + j as f64 * h;
                err += (-err * lambda - axis_rate(t + h / 2.0) * d) * h;
            }
        }
    }
    assert!(worst < 2e-3 * d, "worst {worst}");
}

#[test]
fn errors_leave_observers_unchanged() {
    let samples = fly(
        Motion::lively(),
        |_| 1.0,
        hover_thrust,
        Vector3::new(1.0, 0.0, 0.0),
        0.01,
        1.0,
    );
    let mut vdo =
        VoltageDropObserver::new(VdoParams::default(), VdoVariant::Corrected, M, G).unwrap();
    let mut ndo = NonlinearDisturbanceObserver::new(NdoParams::default(), M, G).unwrap();
    for s in &samples {
        vdo.update(&input(s, 0.01)).unwrap();
        ndo.update(&input(s, 0.01)).unwrap();
    }
    let (v0, n0) = (vdo, ndo);
    let good = input(samples.last().unwrap(), 0.01);
    let bads = [
        ForceObserverInput { dt: 0.0, ..good },
        ForceObserverInput { dt: -0.01, ..good },
        ForceObserverInput {
            dt: f64::NAN,
            ..good
        },
        ForceObserverInput { dt: 5.0, ..good },
        ForceObserverInput {
            velocity: Vector3::new(f64::NAN, 0.0, 0.0),
            ..good
        },
        ForceObserverInput {
            body_rate: Vector3::new(0.0, f64::INFINITY, 0.0),
            ..good
        },
        ForceObserverInput {
            applied_thrust: f64::NEG_INFINITY,
            ..good
        },
        ForceObserverInput {
            attitude: UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(2.0, 0.0, 0.0, 0.0)),
            ..good
        },
    ];
    for bad in &bads {
        assert!(vdo.update(bad).is_err());
        assert!(ndo.update(bad).is_err());
        assert_eq!(vdo, v0);
        assert_eq!(ndo, n0);
    }
    assert!(matches!(
        vdo.update(&bads[0]),
        Err(Error::InvalidTimeStep { .. })
    ));
    assert!(matches!(
        vdo.update(&bads[4]),
        Err(Error::NonFinite { field: "velocity" })
    ));
    assert!(matches!(
        vdo.update(&bads[7]),
        Err(Error::NotUnitQuaternion { .. })
    ));
}

#[test]
fn vdo_f32_tracks_f64() {
    let samples = fly(
        Motion::lively(),
        |_| 2.0,
        hover_thrust,
        Vector3::new(1.0, 1.0, 0.0),
        0.01,
        10.0,
    );
    let mut a =
        VoltageDropObserver::new(VdoParams::default(), VdoVariant::Corrected, M, G).unwrap();
    let mut b = VoltageDropObserver::<f32>::new(
        VdoParams::default(),
        VdoVariant::Corrected,
        M as f32,
        G as f32,
    )
    .unwrap();
    for s in &samples {
        let x = a.update(&input(s, 0.01)).unwrap().lift_loss;
        let y = b
            .update(&ForceObserverInput {
                velocity: s.velocity.cast(),
                attitude: s.attitude.cast(),
                body_rate: s.body_rate.cast(),
                applied_thrust: s.applied_thrust as f32,
                dt: 0.01,
            })
            .unwrap()
            .lift_loss;
        assert!((x - y as f64).abs() < 2e-3, "f64 {x} f32 {y}");
    }
}

// ---------------------------------------------------------------- SMO

const J: [f64; 3] = [0.045, 0.045, 0.08];

/// Rigid-body rotation with a constant disturbance; returns per-tick (t, ω, applied τ).
fn spin(tau_dis: Vector3<f64>, dt: f64, duration: f64) -> Vec<(f64, Vector3<f64>, Vector3<f64>)> {
    let j = Vector3::from(J);
    let sub = 20;
    let h = dt / sub as f64;
    let mut w = Vector3::new(0.2, -0.1, 0.3);
    let torque = |t: f64| {
        Vector3::new(
            0.02 * (2.0 * t).sin(),
            0.015 * (1.3 * t).cos(),
            0.01 * (0.7 * t).sin(),
        )
    };
    let mut out = Vec::new();
    let mut tau_held = torque(0.0);
    let steps = (duration / dt).round() as usize;
    for k in 0..=steps {
        let t = k as f64 * dt;
        out.push((t, w, tau_held));
        tau_held = torque(t);
        let f = |w: &Vector3<f64>| {
            (tau_held + tau_dis - w.cross(&j.component_mul(w))).component_div(&j)
        };
        for _ in 0..sub {
            let k1 = f(&w);
            let k2 = f(&(w + k1 * h / 2.0));
            let k3 = f(&(w + k2 * h / 2.0));
            let k4 = f(&(w + k3 * h));
            w += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * h / 6.0;
        }
    }
    out
}

#[test]
fn smo_converges_to_a_constant_torque_and_chatters_by_l3_dt() {
    let tau_dis = Vector3::new(0.03, -0.02, 0.015);
    let dt = 0.002;
    let data = spin(tau_dis, dt, 6.0);
    let params = SmoParams::<f64>::default();
    let inertia = nalgebra::Matrix3::from_diagonal(&Vector3::from(J));
    let mut smo = SlidingModeObserver::new(params, inertia).unwrap();
    let mut converged_at = None;
    let mut max_step = 0.0f64;
    let mut prev_xi2: Option<Vector3<f64>> = None;
    let band = 3.0 * J[2] * params.l3 * dt; // a few chattering quanta of J l3 dt
    for (t, w, tau) in &data {
        let out = smo
            .update(&SmoInput {
                body_rate: *w,
                applied_torque: *tau,
                dt,
            })
            .unwrap();
        let err = (out.torque - tau_dis).abs().max();
        if err < band && converged_at.is_none() {
            converged_at = Some(*t);
        }
        if *t > 4.0 {
            assert!(err < band, "t={t}: error {err} above {band}");
            if let Some(p) = prev_xi2 {
                max_step = max_step.max((out.xi2 - p).norm());
            }
        }
        prev_xi2 = Some(out.xi2);
    }
    let t_conv = converged_at.expect("SMO never converged");
    assert!(t_conv < 4.0, "converged only at {t_conv} s");
    // ξ2 moves by exactly l3 dt per tick in the direction of e1/‖e1‖ (unit vector): the zig-zag is visible
    assert_relative_eq!(max_step, params.l3 * dt, max_relative = 1e-6);
}

#[test]
fn smo_rejects_bad_input_without_state_change() {
    let inertia = nalgebra::Matrix3::from_diagonal(&Vector3::from(J));
    let mut smo = SlidingModeObserver::new(SmoParams::default(), inertia).unwrap();
    for (_, w, tau) in spin(Vector3::zeros(), 0.002, 0.2) {
        smo.update(&SmoInput {
            body_rate: w,
            applied_torque: tau,
            dt: 0.002,
        })
        .unwrap();
    }
    let before = smo;
    let bad = SmoInput {
        body_rate: Vector3::new(f64::NAN, 0.0, 0.0),
        applied_torque: Vector3::zeros(),
        dt: 0.002,
    };
    assert_eq!(
        smo.update(&bad),
        Err(Error::NonFinite { field: "body_rate" })
    );
    assert!(smo.update(&SmoInput { dt: 0.0, ..bad }).is_err());
    assert_eq!(smo, before);
    let p = SmoParams {
        l1: -1.0,
        ..Default::default()
    };
    assert!(matches!(
        SlidingModeObserver::new(p, inertia),
        Err(Error::InvalidParameter {
            field: "smo.l1",
            ..
        })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// VDO law: for random bounded-derivative Δf and random attitude motion, after the transient
    /// |Δf̃| ≤ sup|Δḟ|/λ (plus the O(λ dt) discretisation margin).
    #[test]
    fn vdo_error_bound_holds(a0 in 0.0f64..5.0, a1 in 0.0f64..1.0, w1 in 0.1f64..2.0,
                             amp in 0.0f64..0.4, fr in 0.2f64..1.5, lambda in 0.5f64..5.0,
                             vx in -3.0f64..3.0, vy in -3.0f64..3.0) {
        let dt = 0.01;
        let motion = Motion { amp: [amp, amp * 0.8, 0.0], freq: [fr, fr * 0.7, 0.0], phase: [0.3, 1.1, 0.0], yaw_rate: 0.3 };
        let lift = move |t: f64| a0 + a1 * (w1 * t).sin();
        let sup_rate = a1 * w1;
        let samples = fly(motion, lift, hover_thrust, Vector3::new(vx, vy, 0.0), dt, 15.0);
        let est = run_vdo(&samples, VdoVariant::Corrected, lambda, dt);
        let transient = 8.0 / lambda;
        for (t, e) in est {
            if t > transient {
                let err = (e - lift(t)).abs();
                prop_assert!(err <= 1.01 * sup_rate / lambda + 2e-3 + (a0 + a1) * (-lambda * t).exp(),
                    "t={} err={} bound={}", t, err, sup_rate / lambda);
            }
        }
    }
}

/// A random attitude trajectory: roll, pitch and yaw oscillations of their own amplitude, frequency
/// and phase, plus a yaw drift.
fn random_motion(amp: [f64; 3], freq: [f64; 3], phase: [f64; 3], yaw_rate: f64) -> Motion {
    Motion {
        amp,
        freq,
        phase,
        yaw_rate,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    /// VDO law for a two-harmonic Δf (random amplitudes, frequencies, phases) under a random
    /// three-axis attitude trajectory and a random initial velocity: after the transient,
    /// |Δf̃| ≤ sup|Δḟ|/λ (+ the discretisation margin).
    #[test]
    fn vdo_error_bound_holds_for_two_harmonics_and_any_attitude(
        a0 in -3.0f64..5.0, a in proptest::array::uniform2(0.0f64..1.0),
        w in proptest::array::uniform2(0.1f64..2.0), ph in proptest::array::uniform2(0.0f64..6.3),
        amp in proptest::array::uniform3(0.0f64..0.35), fr in proptest::array::uniform3(0.2f64..1.5),
        phase in proptest::array::uniform3(0.0f64..6.3), yaw_rate in -0.5f64..0.5,
        lambda in 0.5f64..4.0, v0 in proptest::array::uniform3(-2.0f64..2.0),
    ) {
        let dt = 0.01;
        let motion = random_motion(amp, fr, phase, yaw_rate);
        let lift = move |t: f64| a0 + a[0] * (w[0] * t + ph[0]).sin() + a[1] * (w[1] * t + ph[1]).sin();
        let sup_rate = a[0] * w[0] + a[1] * w[1];
        let samples = fly(motion, lift, hover_thrust, Vector3::from(v0), dt, 14.0);
        let est = run_vdo(&samples, VdoVariant::Corrected, lambda, dt);
        let initial = a0.abs() + a[0] + a[1];
        for (t, e) in est {
            if t > 8.0 / lambda {
                let err = (e - lift(t)).abs();
                let bound = 1.01 * sup_rate / lambda + 3e-3 + 2.0 * initial * (-lambda * t).exp();
                prop_assert!(err <= bound, "t={} err={} bound={}", t, err, bound);
            }
        }
    }

    /// NDO law per axis: ΔF = Δf Θ(t), so |ΔF̃_i| ≤ sup|ΔḞ_i|/l after the transient, with ΔḞ_i
    /// taken from the trajectory on a fine grid.
    #[test]
    fn ndo_error_bound_holds_per_axis(
        a0 in 0.0f64..5.0, a1 in 0.0f64..1.0, w1 in 0.1f64..2.0,
        amp in proptest::array::uniform3(0.0f64..0.35), fr in proptest::array::uniform3(0.2f64..1.5),
        phase in proptest::array::uniform3(0.0f64..6.3), yaw_rate in -0.5f64..0.5,
        l in 0.5f64..4.0, v0 in proptest::array::uniform3(-2.0f64..2.0),
    ) {
        let dt = 0.01;
        let motion = random_motion(amp, fr, phase, yaw_rate);
        let lift = move |t: f64| a0 + a1 * (w1 * t).sin();
        let truth = |t: f64| thrust_axis_from_euler(&motion.eta(t)) * lift(t);
        let duration = 14.0;
        // sup |ΔḞ_i| by central differences on a grid 10× finer than the observer's
        let h = dt / 10.0;
        let mut sup = Vector3::<f64>::zeros();
        for k in 1..(duration / h) as usize {
            let t = k as f64 * h;
            let d = (truth(t + h) - truth(t - h)) / (2.0 * h);
            sup = sup.zip_map(&d, |s, x| s.max(x.abs()));
        }
        let samples = fly(motion, lift, hover_thrust, Vector3::from(v0), dt, duration);
        let mut obs = NonlinearDisturbanceObserver::new(
            NdoParams { gain: Vector3::repeat(l), initial_estimate: Vector3::zeros() }, M, G,
        ).unwrap();
        for s in &samples {
            let est = obs.update(&input(s, dt)).unwrap().force;
            if s.t > 8.0 / l {
                let err = est - truth(s.t);
                for i in 0..3 {
                    let bound = 1.01 * sup[i] / l + 3e-3 + 2.0 * (a0 + a1) * (-l * s.t).exp();
                    prop_assert!(err[i].abs() <= bound, "axis {} t={} err={} bound={}", i, s.t, err[i], bound);
                }
            }
        }
    }
}
