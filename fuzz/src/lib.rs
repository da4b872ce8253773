//! Fuzz targets of vdrone and the invariants they check (issue 6, docs/RELIABILITY.md).
//!
//! Every target turns a byte buffer into a call sequence through [`arbitrary::Unstructured`]:
//! parameters (mostly the defaults, sometimes fuzzed), then up to [`MAX_CALLS`] calls whose inputs
//! are drawn from special values (NaN, ±∞, ±0, subnormals, `f64::MAX`, values whose square over- or
//! underflows), raw bit patterns and plausible flight values; attitudes at and around ±90° pitch
//! and
//! inverted; `dt` of every sign and size. After every call the invariants of docs/DESIGN.md §3 are
//! checked:
//!
//! 1. no panic (a panic inside vd-core is a crash of the target);
//! 2. `Ok` output is finite in every field (no NaN, no ±∞ anywhere in its `Debug` form);
//! 3. on `Err` the callee's internal state is bit-identical to a clone taken before the call
//!    (compared through `Debug`, which prints every field, `-0.0` and `NaN` included);
//! 4. target-specific laws (thrusts within the rotor range, `R_d e3 = −F_d/‖F_d‖`, a parsed config
//!    validates and round-trips through TOML, ...).
//!
//! A violated invariant panics with a message starting `invariant violated`, so libFuzzer and the
//! stable driver (`src/main.rs`) both record it as a crash.
//!
//! The driver also uses the *features* a run reports (which call returned which outcome) to keep
//! inputs that reach a new outcome, and to minimise the corpus.

use std::collections::BTreeSet;
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::Debug;

use arbitrary::Unstructured;
use vd_core::nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use vd_core::{
    AllocationParams, Allocator, AttitudeReferenceParams, AuxiliaryMeasurements,
    BatteryCompensation, CascadeController, CascadeParams, Error, EscVoltage, Estimator,
    ForceObserver,
    ForceObserverInput, HoverThrust, LiftLossAxis, NdoParams, NonlinearDisturbanceObserver,
    SlidingModeObserver, SmoInput, SmoParams, StaleStateParams, TorqueObserver, TrajectoryPoint,
    VdoParams, VdoVariant, VehicleState, VoltageDropObserver, VoltageFeedForwardParams,
    attitude_reference,
};

/// Most calls one input drives.
pub const MAX_CALLS: usize = 48;

/// The fuzz targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// `CascadeController::translational_tick_with` (every observer and comparator).
    TranslationalTick,
    /// `CascadeController::rotational_tick_with` (SMO, rotational law, allocation).
    RotationalTick,
    /// `VoltageDropObserver::update` (both variants).
    Vdo,
    /// `NonlinearDisturbanceObserver::update`.
    Ndo,
    /// `SlidingModeObserver::update`.
    Smo,
    /// `attitude_reference` (Hopf fibration).
    AttitudeReference,
    /// `Allocator::new` and `Allocator::allocate_at_voltage`.
    Allocation,
    /// `vd_sim::SimConfig::from_toml_str`.
    Config,
}

impl Target {
    /// Every target, in report order.
    pub const ALL: [Target; 8] = [
        Target::TranslationalTick,
        Target::RotationalTick,
        Target::Vdo,
        Target::Ndo,
        Target::Smo,
        Target::AttitudeReference,
        Target::Allocation,
        Target::Config,
    ];

    /// The name (as in `fuzz_targets/` and `fuzz/corpus/`).
    pub fn name(self) -> &'static str {
        match self {
            Target::TranslationalTick => "translational_tick",
            Target::RotationalTick => "rotational_tick",
            Target::Vdo => "vdo",
            Target::Ndo => "ndo",
            Target::Smo => "smo",
            Target::AttitudeReference => "attitude_reference",
            Target::Allocation => "allocation",
            Target::Config => "config",
        }
    }

    /// The target called `name`.
    pub fn from_name(name: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// Outcomes a run reached: `(call, outcome)` keys, hashed.
#[derive(Debug, Default, Clone)]
pub struct Features {
    /// The feature hashes.
    pub set: BTreeSet<u64>,
}

impl Features {
    fn add(&mut self, call: &str, outcome: &str) {
        // FNV-1a
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in call.bytes().chain([0u8]).chain(outcome.bytes()) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        self.set.insert(h);
    }

    fn outcome<T>(&mut self, call: &str, r: &Result<T, Error>) {
        match r {
            Ok(_) => self.add(call, "ok"),
            Err(e) => self.add(call, &error_key(e)),
        }
    }
}

/// The kind of an error without its values (`NonFinite:state.position`, ...).
pub fn error_key(e: &Error) -> String {
    match e {
        Error::NonFinite { field } => format!("NonFinite:{field}"),
        Error::InvalidTimeStep { .. } => "InvalidTimeStep".into(),
        Error::MissingMeasurement { field } => format!("Missing:{field}"),
        Error::NotUnitQuaternion { .. } => "NotUnitQuaternion".into(),
        Error::SingularAttitudeReference { cause } => format!("Singular:{cause:?}"),
        Error::StaleState { .. } => "StaleState".into(),
        Error::InvalidParameter { field, .. } => format!("InvalidParameter:{field}"),
    }
}

/// Runs `target` on `data`; panics (with `invariant violated: ...`) on a broken invariant.
pub fn run_or_panic(target: Target, data: &[u8]) {
    let mut f = Features::default();
    run(target, data, &mut f);
}

/// Runs `target` on `data`, recording the outcomes in `features`.
pub fn run(target: Target, data: &[u8], features: &mut Features) {
    let mut u = Unstructured::new(data);
    let u = &mut u;
    match target {
        Target::TranslationalTick => cascade(u, features, false),
        Target::RotationalTick => cascade(u, features, true),
        Target::Vdo => vdo(u, features),
        Target::Ndo => ndo(u, features),
        Target::Smo => smo(u, features),
        Target::AttitudeReference => attitude(u, features),
        Target::Allocation => allocation(u, features),
        Target::Config => config(u, features),
    }
}

// ---------------------------------------------------------------------------------------------
// invariants
// ---------------------------------------------------------------------------------------------

/// `true` if the `Debug` text of a value contains no `NaN` and no `inf` token.
pub fn debug_is_finite(text: &str) -> bool {
    !text
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .any(|tok| tok == "NaN" || tok == "inf")
}

fn assert_finite<T: Debug>(what: &str, out: &T) {
    let text = format!("{out:?}");
    assert!(
        debug_is_finite(&text),
        "invariant violated: {what} returned Ok with a non-finite value: {text}"
    );
}

fn assert_unchanged<T: Debug>(what: &str, before: &T, after: &T, e: &Error) {
    let (b, a) = (format!("{before:?}"), format!("{after:?}"));
    assert!(
        a == b,
        "invariant violated: {what} returned {e:?} but changed its state\nbefore: {b}\nafter:  {a}"
    );
}

/// Checks invariants 2 and 3 for one call on `obj`.
fn checked<S: Clone + Debug, O: Debug>(
    what: &str,
    obj: &mut S,
    features: &mut Features,
    call: impl FnOnce(&mut S) -> Result<O, Error>,
) -> Option<O> {
    let before = obj.clone();
    let r = call(obj);
    features.outcome(what, &r);
    match r {
        Ok(out) => {
            assert_finite(what, &out);
            Some(out)
        }
        Err(e) => {
            assert_unchanged(what, &before, obj, &e);
            None
        }
    }
}

// ---------------------------------------------------------------------------------------------
// input generators
// ---------------------------------------------------------------------------------------------

/// Values that break naive floating-point code.
pub const SPECIAL: [f64; 30] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::MIN_POSITIVE,
    -f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    1.1e-308,
    f64::MAX,
    f64::MIN,
    1e300,
    -1e300,
    1e-300,
    1.5e154,
    -1.5e154,
    1e-160,
    f64::EPSILON,
    1.0 + f64::EPSILON,
    1.0 - f64::EPSILON / 2.0,
    FRAC_PI_2,
    -FRAC_PI_2,
    PI,
    -PI,
    9.81,
    27.468,
    1e9,
];

fn pick<T: Copy>(u: &mut Unstructured<'_>, xs: &[T]) -> T {
    let i = u.choose_index(xs.len()).unwrap_or(0);
    xs[i]
}

fn unit(u: &mut Unstructured<'_>) -> f64 {
    f64::from(u.arbitrary::<u32>().unwrap_or(0)) / f64::from(u32::MAX)
}

fn uniform(u: &mut Unstructured<'_>, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit(u)
}

/// A scalar: mostly plausible in `[lo, hi]`, else special or raw bits.
pub fn scalar(u: &mut Unstructured<'_>, lo: f64, hi: f64) -> f64 {
    match u.int_in_range(0..=9u8).unwrap_or(0) {
        0 => pick(u, &SPECIAL),
        1 => f64::from_bits(u.arbitrary::<u64>().unwrap_or(0)),
        2 => pick(u, &SPECIAL) * uniform(u, lo, hi),
        _ => uniform(u, lo, hi),
    }
}

fn vec3(u: &mut Unstructured<'_>, lo: f64, hi: f64) -> Vector3<f64> {
    match u.int_in_range(0..=5u8).unwrap_or(0) {
        0 => Vector3::new(scalar(u, lo, hi), scalar(u, lo, hi), scalar(u, lo, hi)),
        1 => Vector3::zeros(),
        2 => {
            let mut v = Vector3::new(uniform(u, lo, hi), uniform(u, lo, hi), uniform(u, lo, hi));
            let i = u.choose_index(3).unwrap_or(0);
            v[i] = pick(u, &SPECIAL);
            v
        }
        _ => Vector3::new(uniform(u, lo, hi), uniform(u, lo, hi), uniform(u, lo, hi)),
    }
}

/// A time step of any sign and size (mostly a nominal one).
pub fn dt(u: &mut Unstructured<'_>, nominal: f64) -> f64 {
    const DT: [f64; 22] = [
        0.0,
        -0.0,
        -0.002,
        -1.0,
        -1e300,
        5e-324,
        1e-300,
        1e-12,
        1e-9,
        1e-6,
        0.002,
        0.01,
        0.1,
        0.999_999,
        1.0,
        1.000_000_000_000_000_2,
        1.01,
        2.0,
        1e300,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    match u.int_in_range(0..=7u8).unwrap_or(0) {
        0 => pick(u, &DT),
        1 => scalar(u, 0.0, 1.0),
        2 => uniform(u, 0.0, 1.0),
        _ => nominal,
    }
}

/// An attitude: plausible, at/around ±90° pitch, (near) inverted, random, or a raw (maybe
/// non-unit, non-finite) quaternion.
pub fn attitude_q(u: &mut Unstructured<'_>) -> UnitQuaternion<f64> {
    const NEAR: [f64; 11] = [
        0.0, 1e-16, -1e-16, 1e-12, -1e-12, 1e-8, -1e-8, 1e-4, -1e-4, 0.01, -0.01,
    ];
    let euler = |r: f64, p: f64, y: f64| UnitQuaternion::from_euler_angles(r, p, y);
    match u.int_in_range(0..=9u8).unwrap_or(0) {
        0 => {
            // gimbal lock: pitch ±90° (+ a tiny offset)
            let p = pick(u, &[FRAC_PI_2, -FRAC_PI_2]) + pick(u, &NEAR);
            let (r, y) = (uniform(u, -PI, PI), uniform(u, -PI, PI));
            euler(r, p, y)
        }
        1 => {
            // inverted (roll π) or nearly
            let r = PI + pick(u, &NEAR);
            let (p, y) = (uniform(u, -0.3, 0.3), uniform(u, -PI, PI));
            euler(r, p, y)
        }
        2 => {
            let (r, p, y) = (
                uniform(u, -PI, PI),
                uniform(u, -PI, PI),
                uniform(u, -PI, PI),
            );
            euler(r, p, y)
        }
        3 => UnitQuaternion::new_unchecked(Quaternion::new(
            scalar(u, -1.0, 1.0),
            scalar(u, -1.0, 1.0),
            scalar(u, -1.0, 1.0),
            scalar(u, -1.0, 1.0),
        )),
        4 => {
            // within / just outside the unit-norm tolerance
            let (r, p, y) = (
                uniform(u, -0.5, 0.5),
                uniform(u, -0.5, 0.5),
                uniform(u, -PI, PI),
            );
            let q = euler(r, p, y);
            let s = 1.0 + pick(u, &[9e-4, -9e-4, 1.1e-3, -1.1e-3, 1e-15]);
            UnitQuaternion::new_unchecked(q.into_inner() * s)
        }
        _ => {
            let (r, p, y) = (
                uniform(u, -0.4, 0.4),
                uniform(u, -0.4, 0.4),
                uniform(u, -PI, PI),
            );
            euler(r, p, y)
        }
    }
}

fn state(u: &mut Unstructured<'_>) -> VehicleState<f64> {
    VehicleState {
        position: vec3(u, -5.0, 5.0),
        velocity: vec3(u, -5.0, 5.0),
        attitude: attitude_q(u),
        body_rate: vec3(u, -3.0, 3.0),
    }
}

fn reference(u: &mut Unstructured<'_>) -> TrajectoryPoint<f64> {
    if u.ratio(1u8, 3u8).unwrap_or(false) {
        return TrajectoryPoint::hold(Vector3::new(0.0, 0.0, -2.0), 0.0);
    }
    TrajectoryPoint {
        position: vec3(u, -5.0, 5.0),
        velocity: vec3(u, -3.0, 3.0),
        acceleration: vec3(u, -10.0, 10.0),
        jerk: vec3(u, -20.0, 20.0),
        yaw: scalar(u, -PI, PI),
        yaw_rate: scalar(u, -2.0, 2.0),
    }
}

fn maybe<T>(u: &mut Unstructured<'_>, f: impl FnOnce(&mut Unstructured<'_>) -> T) -> Option<T> {
    if u.ratio(1u8, 8u8).unwrap_or(false) {
        None
    } else {
        Some(f(u))
    }
}

fn aux(u: &mut Unstructured<'_>) -> AuxiliaryMeasurements<f64> {
    AuxiliaryMeasurements {
        bus_voltage: maybe(u, |u| scalar(u, 18.0, 25.2)),
        current: maybe(u, |u| scalar(u, 0.0, 60.0)),
        acceleration: maybe(u, |u| vec3(u, -5.0, 5.0)),
    }
}

/// A parameter: the default, or (rarely) a fuzzed value.
fn param(u: &mut Unstructured<'_>, default: f64) -> f64 {
    if u.ratio(1u8, 12u8).unwrap_or(false) {
        scalar(u, 0.0, 2.0 * default.abs().max(1.0))
    } else {
        default
    }
}

fn param3(u: &mut Unstructured<'_>, default: Vector3<f64>) -> Vector3<f64> {
    default.map(|x| param(u, x))
}

// ---------------------------------------------------------------------------------------------
// targets
// ---------------------------------------------------------------------------------------------

fn cascade_params(u: &mut Unstructured<'_>) -> CascadeParams<f64> {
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

fn cascade(u: &mut Unstructured<'_>, features: &mut Features, rotational_first: bool) {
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
            .inspect(|out| allocation_laws(c.allocator(), &out.allocation))
            .is_some()
        };
        ok_in_a_row = if ok { ok_in_a_row + 1 } else { 0 };
        features.add("ok_in_a_row", &ok_in_a_row.min(16).to_string());
    }
}

fn force_input(u: &mut Unstructured<'_>) -> ForceObserverInput<f64> {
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
fn drive<E>(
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

fn vdo(u: &mut Unstructured<'_>, features: &mut Features) {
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

fn ndo(u: &mut Unstructured<'_>, features: &mut Features) {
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

fn smo(u: &mut Unstructured<'_>, features: &mut Features) {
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

fn attitude(u: &mut Unstructured<'_>, features: &mut Features) {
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

fn allocation_laws(a: &Allocator<f64>, out: &vd_core::AllocationOutput<f64>) {
    let (t_min, t_max) = a.thrust_limits();
    let p = a.params();
    let slack = 1e-9 * t_max;
    for (i, t) in out.thrusts.iter().enumerate() {
        assert!(
            *t >= t_min - slack && *t <= t_max + slack,
            "invariant violated: rotor {i} thrust {t} outside [{t_min}, {t_max}]"
        );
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

fn allocation(u: &mut Unstructured<'_>, features: &mut Features) {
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
                allocation_laws(&a, &out);
                features.add("allocate.saturation", &format!("{:?}", out.saturation));
            }
            Err(e) => assert_unchanged("allocate_at_voltage", &before, &a, &e),
        }
    }
}

/// Values a TOML key may be set to.
const TOML_VALUES: [&str; 24] = [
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

fn config(u: &mut Unstructured<'_>, features: &mut Features) {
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
