//! The fuzz targets: one function per component of the core (cascade, observers, attitude
//! reference, allocation) and the simulator's config parser, each checking the invariants of
//! the crate docs after every call.

use super::*;
use crate::generators::*;

pub(crate) fn cascade_params(u: &mut Unstructured<'_>) -> CascadeParams<f64> {
    // which force observer: the corrected VDO, the NDO, the literal VDO, none
    let force = pick(u, &[0u8, 1, 2, 3]);
    let smo = pick(u, &[true, false]);
    let mut p = CascadeParams::<f64> {
        battery_compensation: pick(
            u,
            &[
                BatteryCompensation::None,
                BatteryCompensation::Px4Scaling {
                    scaling: Default::default(),
                    resistance: Default::default(),
                },
                BatteryCompensation::ArduPilotLift {
                    lift: Default::default(),
                    resistance: Default::default(),
                },
            ],
        ),
        hover_thrust: pick(
            u,
            &[
                HoverThrust::Nominal,
                HoverThrust::Estimator(Default::default()),
                HoverThrust::ArduPilotLearning(Default::default()),
            ],
        ),
        vertical: pick(
            u,
            &[
                vd_core::cascade::VerticalLaw::Paper,
                vd_core::cascade::ArduCopterGains::default().vertical(),
            ],
        ),
        stale_state: StaleStateParams {
            enabled: !u.ratio(1u8, 4u8).unwrap_or(false),
            tolerated_repeats: pick(u, &[0, 0, 1, 3, u32::MAX]),
        },
        ..Default::default()
    };
    let feed_forward = u.ratio(1u8, 3u8).unwrap_or(false);
    if u.ratio(1u8, 3u8).unwrap_or(false) {
        p.translational = p.translational.with_integral();
    }
    p.vehicle.mass = param(u, p.vehicle.mass);
    p.vehicle.gravity = param(u, p.vehicle.gravity);
    p.translational.kp = param3(u, p.translational.kp);
    p.translational.kv = param3(u, p.translational.kv);
    let d = VdoParams::<f64>::default();
    let vdo = VdoParams {
        gain: param(u, d.gain),
        initial_estimate: param(u, d.initial_estimate),
    };
    let ndo = NdoParams {
        gain: param3(u, NdoParams::<f64>::default().gain),
        ..Default::default()
    };
    p.rotational.kpp = param3(u, p.rotational.kpp);
    p.rotational.integrator_delay = param(u, p.rotational.integrator_delay);
    let d = SmoParams::<f64>::default();
    let smo_params = SmoParams {
        l1: param(u, d.l1),
        l3: param(u, d.l3),
        ..d
    };
    let vdo_of = |variant| ForceObserver::Vdo {
        params: vdo,
        variant,
        lift_loss_axis: LiftLossAxis::Current,
    };
    p.force_observer = match force {
        0 => vdo_of(VdoVariant::Corrected),
        1 => ForceObserver::Ndo(ndo),
        2 => vdo_of(VdoVariant::PaperLiteral),
        _ => ForceObserver::None,
    };
    p.torque_observer = if smo {
        TorqueObserver::Smo(smo_params)
    } else {
        TorqueObserver::None
    };
    p.attitude_reference.min_force = param(u, p.attitude_reference.min_force);
    p.allocation.reference_voltage = param(u, p.allocation.reference_voltage);
    p.allocation.command_min = param(u, p.allocation.command_min);
    let d = VoltageFeedForwardParams::default();
    let min_fraction = param(u, d.min_fraction);
    if feed_forward {
        p.esc_voltage = EscVoltage::FeedForward(VoltageFeedForwardParams { min_fraction, ..d });
    }
    p
}

pub(crate) fn cascade(u: &mut Unstructured<'_>, features: &mut Features, rotational_first: bool) {
    let r = CascadeController::new(cascade_params(u));
    features.outcome("new", &r);
    let Ok(mut c) = r else { return };
    let mut s = VehicleState::<f64>::at_rest(Vector3::new(0.0, 0.0, -2.0));
    let mut ok_in_a_row = 0u32;
    for _ in 0..MAX_CALLS {
        if u.is_empty() {
            break;
        }
        let op = u.int_in_range(0..=9u8).unwrap_or(0);
        let translational = if rotational_first { op < 2 } else { op >= 2 };
        let a = aux(u);
        let ok = if translational {
            let r = reference(u);
            // a new estimate, the previous one again (frozen sensor), or a nudged one
            match u.int_in_range(0..=7u8).unwrap_or(0) {
                0 => {}
                1 => s.position.x = f64::from_bits(s.position.x.to_bits() ^ 1),
                _ => s = state(u),
            }
            let h = dt(u, 0.01);
            checked("translational_tick", &mut c, features, |c| {
                c.translational_tick_with(&r, &s, &a, h)
            })
            .inspect(|_| assert_finite("setpoint after translational_tick", c.setpoint()))
            .is_some()
        } else {
            let q = attitude_q(u);
            let w = vec3(u, -6.0, 6.0);
            let h = dt(u, 0.002);
            checked("rotational_tick", &mut c, features, |c| {
                c.rotational_tick_with(&q, &w, &a, h)
            })
            .inspect(|out| {
                // a flight stack's battery compensation remaps the allocated commands: the thrusts
                // are then the nominal model's at the ESC voltage, not bounded by the V_ref limits
                let remapped = !matches!(
                    c.params().battery_compensation,
                    vd_core::BatteryCompensation::None
                );
                allocation_laws(c.allocator(), &out.allocation, remapped)
            })
            .is_some()
        };
        ok_in_a_row = if ok { ok_in_a_row + 1 } else { 0 };
        features.add("ok_in_a_row", &ok_in_a_row.min(16).to_string());
    }
}

pub(crate) fn force_input(u: &mut Unstructured<'_>) -> ForceObserverInput<f64> {
    ForceObserverInput {
        velocity: vec3(u, -10.0, 10.0),
        attitude: attitude_q(u),
        body_rate: vec3(u, -6.0, 6.0),
        applied_thrust: scalar(u, 0.0, 80.0),
        dt: dt(u, 0.01),
    }
}

/// Up to [`MAX_CALLS`] updates of the estimator `o` (while bytes remain), each input drawn by
/// `input` and run through [`checked`] as `what`; `after` then checks the invariants on the
/// estimator and the update's output (`None` after a typed error).
pub(crate) fn drive<E>(
    u: &mut Unstructured<'_>,
    features: &mut Features,
    what: &str,
    o: &mut E,
    mut input: impl FnMut(&mut Unstructured<'_>) -> E::Input,
    mut after: impl FnMut(&E, Option<E::Output>),
) where
    E: Estimator + Clone + Debug,
    E::Output: Debug,
{
    for _ in 0..MAX_CALLS {
        if u.is_empty() {
            break;
        }
        let x = input(u);
        let out = checked(what, o, features, |o| o.update(&x));
        after(o, out);
    }
}

pub(crate) fn vdo(u: &mut Unstructured<'_>, features: &mut Features) {
    let params = VdoParams {
        gain: param(u, 1.0),
        initial_estimate: param(u, 0.0),
    };
    let variant = pick(u, &[VdoVariant::Corrected, VdoVariant::PaperLiteral]);
    let r = VoltageDropObserver::new(params, variant, param(u, 2.8), param(u, 9.81));
    features.outcome("new", &r);
    let Ok(mut o) = r else { return };
    drive(u, features, "vdo.update", &mut o, force_input, |o, out| {
        if let Some(out) = out {
            assert!(
                out.lift_loss.to_bits() == o.lift_loss().to_bits(),
                "invariant violated: vdo.lift_loss() differs from the update's output"
            );
        }
        assert!(
            o.lift_loss().is_finite(),
            "invariant violated: vdo estimate not finite"
        );
    });
}

pub(crate) fn ndo(u: &mut Unstructured<'_>, features: &mut Features) {
    let params = NdoParams {
        gain: param3(u, Vector3::repeat(1.0)),
        initial_estimate: param3(u, Vector3::zeros()),
    };
    let r = NonlinearDisturbanceObserver::new(params, param(u, 2.8), param(u, 9.81));
    features.outcome("new", &r);
    let Ok(mut o) = r else { return };
    drive(u, features, "ndo.update", &mut o, force_input, |o, _| {
        assert_finite("ndo.force()", &o.force());
    });
}

pub(crate) fn smo(u: &mut Unstructured<'_>, features: &mut Features) {
    let params = SmoParams {
        l1: param(u, 5.0),
        l2: param(u, 10.0),
        l3: param(u, 5.0),
    };
    let inertia = if u.ratio(1u8, 6u8).unwrap_or(false) {
        Matrix3::from_fn(|_, _| scalar(u, -0.1, 0.1))
    } else {
        Matrix3::from_diagonal(&param3(u, Vector3::new(0.045, 0.045, 0.08)))
    };
    let r = SlidingModeObserver::new(params, inertia);
    features.outcome("new", &r);
    let Ok(mut o) = r else { return };
    let input = |u: &mut Unstructured<'_>| SmoInput {
        body_rate: vec3(u, -6.0, 6.0),
        applied_torque: vec3(u, -2.0, 2.0),
        dt: dt(u, 0.002),
    };
    drive(u, features, "smo.update", &mut o, input, |o, _| {
        assert_finite("smo.torque()", &o.torque());
    });
}

pub(crate) fn attitude(u: &mut Unstructured<'_>, features: &mut Features) {
    let params = AttitudeReferenceParams {
        min_force: param(u, 0.1),
        inverted_margin: param(u, 1e-3),
        yaw_margin: param(u, 1e-6),
    };
    for _ in 0..MAX_CALLS {
        if u.is_empty() {
            break;
        }
        let force = match u.int_in_range(0..=3u8).unwrap_or(0) {
            // horizontal, along or across the heading (pitch ±90°, yaw undefined)
            0 => Vector3::new(
                scalar(u, -30.0, 30.0),
                scalar(u, -30.0, 30.0),
                pick(u, &SPECIAL),
            ),
            // pointing down (inverted) or nearly
            1 => Vector3::new(
                scalar(u, -0.1, 0.1),
                scalar(u, -0.1, 0.1),
                uniform(u, 0.0, 30.0),
            ),
            _ => vec3(u, -30.0, 30.0) + Vector3::new(0.0, 0.0, -27.0),
        };
        let rate = vec3(u, -50.0, 50.0);
        let (yaw, yaw_rate) = (scalar(u, -PI, PI), scalar(u, -2.0, 2.0));
        let r = attitude_reference(&params, &force, &rate, yaw, yaw_rate);
        features.outcome("attitude_reference", &r);
        let Ok(out) = r else { continue };
        assert_finite("attitude_reference", &out);
        let norm = out.attitude.as_ref().coords.norm();
        assert!(
            (norm - 1.0).abs() < 1e-9,
            "invariant violated: attitude_reference returned a quaternion of norm {norm}"
        );
        // R_d e3 = −F_d/‖F_d‖ (the direction computed without overflow)
        let scale = force.amax();
        let direction = -(force / scale).normalize();
        let axis = vd_core::frames::thrust_axis(&out.attitude);
        assert!(
            (axis - direction).norm() < 1e-6,
            "invariant violated: thrust axis {axis:?} of R_d is not −F_d/‖F_d‖ = {direction:?} \
             for F_d = {force:?}"
        );
        features.add(
            "attitude_reference.pitch",
            &format!("{:.0}", out.euler.y * 4.0),
        );
    }
}

/// The allocation's laws: commands within `[u_min, u_max]`, `Σ T_i = f`, and each thrust within
/// the `V_ref` thrust limits — or, for commands `remapped` by a battery compensation, each thrust
/// the nominal model's `T_i = k_T ω_i²` of its rotor speed.
pub(crate) fn allocation_laws(
    a: &Allocator<f64>,
    out: &vd_core::AllocationOutput<f64>,
    remapped: bool,
) {
    let (t_min, t_max) = a.thrust_limits();
    let p = a.params();
    let slack = 1e-9 * t_max;
    for (i, (t, w)) in out.thrusts.iter().zip(&out.rotor_speeds).enumerate() {
        if remapped {
            let model = p.thrust_coefficient * w * w;
            assert!(
                (t - model).abs() <= 1e-9 * (1.0 + model.abs()),
                "invariant violated: rotor {i} thrust {t} is not k_T ω² = {model}"
            );
        } else {
            assert!(
                *t >= t_min - slack && *t <= t_max + slack,
                "invariant violated: rotor {i} thrust {t} outside [{t_min}, {t_max}]"
            );
        }
    }
    for (i, c) in out.commands.iter().enumerate() {
        assert!(
            *c >= p.command_min && *c <= p.command_max,
            "invariant violated: rotor {i} command {c} outside [{}, {}]",
            p.command_min,
            p.command_max
        );
    }
    let sum: f64 = out.thrusts.iter().sum();
    assert!(
        (sum - out.collective).abs() <= 1e-9 * (1.0 + sum.abs()),
        "invariant violated: allocated collective {} differs from Σ T_i = {sum}",
        out.collective
    );
}

pub(crate) fn allocation(u: &mut Unstructured<'_>, features: &mut Features) {
    let d = AllocationParams::<f64>::default();
    let params = AllocationParams {
        arm_length: param(u, d.arm_length),
        thrust_coefficient: param(u, d.thrust_coefficient),
        torque_coefficient: param(u, d.torque_coefficient),
        speed_constant: param(u, d.speed_constant),
        reference_voltage: param(u, d.reference_voltage),
        command_min: param(u, d.command_min),
        command_max: param(u, d.command_max),
    };
    let r = Allocator::new(params);
    features.outcome("new", &r);
    let Ok(a) = r else { return };
    assert_finite("Allocator::new", &a);
    for _ in 0..MAX_CALLS {
        if u.is_empty() {
            break;
        }
        let collective = scalar(u, -10.0, 150.0);
        let torque = vec3(u, -3.0, 3.0);
        let voltage = scalar(u, 15.0, 26.0);
        let before = a.clone();
        let r = a.allocate_at_voltage(collective, &torque, voltage);
        features.outcome("allocate", &r);
        match r {
            Ok(out) => {
                assert_finite(
                    &format!(
                        "allocate_at_voltage({collective:?}, {torque:?}, {voltage:?}) with {:?}",
                        a.params()
                    ),
                    &out,
                );
                allocation_laws(&a, &out, false);
                features.add("allocate.saturation", &format!("{:?}", out.saturation));
            }
            Err(e) => assert_unchanged("allocate_at_voltage", &before, &a, &e),
        }
    }
}

/// Values a TOML key may be set to.
pub(crate) const TOML_VALUES: [&str; 24] = [
    "nan",
    "+inf",
    "-inf",
    "0",
    "-0.0",
    "1e309",
    "-1e309",
    "5e-324",
    "1.7976931348623157e308",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "-1",
    "0.5",
    "1",
    "1000000",
    "\"\"",
    "\"vdo\"",
    "true",
    "[]",
    "[1.0, 2.0]",
    "[nan, 0.0, 0.0]",
    "{}",
    "1979-05-27",
];

pub(crate) fn config(u: &mut Unstructured<'_>, features: &mut Features) {
    let text = if u.ratio(1u8, 3u8).unwrap_or(false) {
        // raw text
        {
            let n = u.len();
            String::from_utf8_lossy(u.bytes(n).unwrap_or(&[])).into_owned()
        }
    } else {
        // the preset with some values replaced
        let base = vd_sim::SimConfig::paper()
            .to_toml_string()
            .expect("the preset serialises");
        let mut lines: Vec<String> = base.lines().map(str::to_owned).collect();
        let edits = u.int_in_range(1..=4u8).unwrap_or(1);
        for _ in 0..edits {
            let i = u.choose_index(lines.len()).unwrap_or(0);
            let Some((key, _)) = lines[i].split_once(" = ") else {
                continue;
            };
            let value = if u.ratio(1u8, 4u8).unwrap_or(false) {
                format!("{:e}", scalar(u, -1e3, 1e3)).replace("NaN", "nan")
            } else {
                pick(u, &TOML_VALUES).to_owned()
            };
            lines[i] = format!("{key} = {value}");
        }
        if u.ratio(1u8, 8u8).unwrap_or(false) {
            lines.push("unknown_key = 1".into());
        }
        lines.join("\n")
    };
    let r = vd_sim::SimConfig::from_toml_str(&text);
    match &r {
        Ok(_) => features.add("config", "ok"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                !msg.is_empty() && !msg.contains("panicked"),
                "invariant violated: empty or panic error message for {text:?}"
            );
            // the key path the error names, without its value
            let key = msg.split('`').nth(1).unwrap_or("?").to_owned();
            features.add("config", &key);
        }
    }
    if let Ok(c) = r {
        assert!(
            c.validate().is_ok(),
            "invariant violated: a parsed config does not validate"
        );
        let again = c
            .to_toml_string()
            .ok()
            .and_then(|t| vd_sim::SimConfig::from_toml_str(&t).ok());
        assert!(
            again.as_ref() == Some(&c),
            "invariant violated: config does not round-trip through TOML: {text:?}"
        );
    }
}
