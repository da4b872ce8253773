//! Input generators of the fuzz targets: special values, raw bit patterns and plausible flight
//! values, drawn from the fuzzer's bytes through [`arbitrary::Unstructured`].

use super::*;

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

pub(crate) fn pick<T: Copy>(u: &mut Unstructured<'_>, xs: &[T]) -> T {
    let i = u.choose_index(xs.len()).unwrap_or(0);
    xs[i]
}

pub(crate) fn unit(u: &mut Unstructured<'_>) -> f64 {
    f64::from(u.arbitrary::<u32>().unwrap_or(0)) / f64::from(u32::MAX)
}

pub(crate) fn uniform(u: &mut Unstructured<'_>, lo: f64, hi: f64) -> f64 {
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

pub(crate) fn vec3(u: &mut Unstructured<'_>, lo: f64, hi: f64) -> Vector3<f64> {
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

pub(crate) fn state(u: &mut Unstructured<'_>) -> VehicleState<f64> {
    VehicleState {
        position: vec3(u, -5.0, 5.0),
        velocity: vec3(u, -5.0, 5.0),
        attitude: attitude_q(u),
        body_rate: vec3(u, -3.0, 3.0),
    }
}

pub(crate) fn reference(u: &mut Unstructured<'_>) -> TrajectoryPoint<f64> {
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

pub(crate) fn maybe<T>(
    u: &mut Unstructured<'_>,
    f: impl FnOnce(&mut Unstructured<'_>) -> T,
) -> Option<T> {
    if u.ratio(1u8, 8u8).unwrap_or(false) {
        None
    } else {
        Some(f(u))
    }
}

pub(crate) fn aux(u: &mut Unstructured<'_>) -> AuxiliaryMeasurements<f64> {
    AuxiliaryMeasurements {
        bus_voltage: maybe(u, |u| scalar(u, 18.0, 25.2)),
        current: maybe(u, |u| scalar(u, 0.0, 60.0)),
        acceleration: maybe(u, |u| vec3(u, -5.0, 5.0)),
    }
}

/// A parameter: the default, or (rarely) a fuzzed value.
pub(crate) fn param(u: &mut Unstructured<'_>, default: f64) -> f64 {
    if u.ratio(1u8, 12u8).unwrap_or(false) {
        scalar(u, 0.0, 2.0 * default.abs().max(1.0))
    } else {
        default
    }
}

pub(crate) fn param3(u: &mut Unstructured<'_>, default: Vector3<f64>) -> Vector3<f64> {
    default.map(|x| param(u, x))
}
