//! Shared fixtures of the vdrone benchmarks: controllers and plants warmed up into a
//! representative state (mid-flight on the paper circle), so a benchmark measures a steady tick,
//! not the first-call initialisation.

use nalgebra::Vector3;
use vd_core::{
    CascadeController, CascadeParams, ForceObserver, ForceObserverInput, Real, TrajectoryPoint,
    VdoVariant, VehicleState,
};
use vd_sim::scenario::ScenarioConfig;

/// A representative mid-flight state (m, m/s, rad, rad/s), tilted and turning.
pub fn flight_state<T: Real>() -> VehicleState<T> {
    let c = |x: f64| nalgebra::convert::<f64, T>(x);
    VehicleState {
        position: Vector3::new(c(1.2), c(1.5), c(-2.3)),
        velocity: Vector3::new(c(0.9), c(-0.8), c(0.1)),
        attitude: vd_core::frames::quaternion_from_euler(&Vector3::new(c(0.12), c(-0.08), c(0.05))),
        body_rate: Vector3::new(c(0.3), c(-0.2), c(0.1)),
    }
}

/// The paper circle's reference at `t` (s), in scalar `T`.
pub fn reference<T: Real>(t: f64) -> TrajectoryPoint<T> {
    ScenarioConfig::default().reference(t).cast()
}

/// `s` with its position moved by `k` millimetres along north (a live estimate for tick `k`).
pub fn nudged<T: Real>(s: &VehicleState<T>, k: usize) -> VehicleState<T> {
    let mut s = *s;
    s.position.x += nalgebra::convert::<f64, T>(1e-3 * k as f64);
    s
}

/// A VDO + SMO cascade after one second of ticks on (nudged copies of) `flight_state`.
pub fn warm_cascade<T: Real>() -> CascadeController<T> {
    let mut c = CascadeController::new(CascadeParams::<T> {
        force_observer: ForceObserver::vdo(VdoVariant::Corrected),
        ..Default::default()
    })
    .expect("default parameters are valid");
    let s = flight_state::<T>();
    let (dt_t, dt_r) = (nalgebra::convert(0.01), nalgebra::convert(0.002));
    for k in 0..100 {
        // the estimate changes from tick to tick (a bit-identical one is rejected as frozen), and
        // the last warm-up state differs from `flight_state`, so the benchmarked tick is accepted
        c.translational_tick(&reference(k as f64 * 0.01), &nudged(&s, k + 1), dt_t)
            .expect("valid tick");
        for _ in 0..5 {
            c.rotational_tick(&s.attitude, &s.body_rate, dt_r)
                .expect("valid tick");
        }
    }
    c
}

/// A force-observer input at the representative state.
pub fn observer_input<T: Real>() -> ForceObserverInput<T> {
    let s = flight_state::<T>();
    ForceObserverInput {
        velocity: s.velocity,
        attitude: s.attitude,
        body_rate: s.body_rate,
        applied_thrust: nalgebra::convert(30.0),
        dt: nalgebra::convert(0.01),
    }
}
