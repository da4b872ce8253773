//! Shared fixtures of the vdrone benchmarks: controllers and plants warmed up into a
//! representative state (mid-flight on the paper circle), so a benchmark measures a steady tick,
//! not the first-call initialisation.

use nalgebra::Vector3;
use vd_core::{
    AuxiliaryMeasurements, CascadeController, CascadeParams, ForceObserver, ForceObserverInput,
    Real, TrajectoryPoint, VdoVariant, VehicleState,
};
use vd_sim::{SimConfig, controller::ControllerKind, scenario::ScenarioConfig};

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

/// `c` after one second of ticks on (nudged copies of) `flight_state`, with the measurements
/// `aux(k)` at tick `k`.
fn warm<T: Real>(
    mut c: CascadeController<T>,
    aux: impl Fn(usize) -> AuxiliaryMeasurements<T>,
) -> CascadeController<T> {
    let s = flight_state::<T>();
    let (dt_t, dt_r) = (nalgebra::convert(0.01), nalgebra::convert(0.002));
    for k in 0..100 {
        let aux = aux(k);
        // the estimate changes from tick to tick (a bit-identical one is rejected as frozen), and
        // the last warm-up state differs from `flight_state`, so the benchmarked tick is accepted
        c.translational_tick_with(&reference(k as f64 * 0.01), &nudged(&s, k + 1), &aux, dt_t)
            .expect("valid tick");
        for _ in 0..5 {
            c.rotational_tick_with(&s.attitude, &s.body_rate, &aux, dt_r)
                .expect("valid tick");
        }
    }
    c
}

/// A VDO + SMO cascade after one second of ticks on (nudged copies of) `flight_state`.
pub fn warm_cascade<T: Real>() -> CascadeController<T> {
    let c = CascadeController::new(CascadeParams::<T> {
        force_observer: ForceObserver::vdo(VdoVariant::Corrected),
        ..Default::default()
    })
    .expect("default parameters are valid");
    warm(c, |_| AuxiliaryMeasurements::default())
}

/// The parameters of vdrone's recommended controller, `vdrone` (VDO with λ = 2 s⁻¹ + SMO +
/// measured bus-voltage feed-forward + torque-authority gain), exactly as `vd-sim` flies it on
/// the paper preset, carried to scalar `T` through their serde form (each value rounded to the
/// nearest `T`; for f64 the identity).
pub fn recommended_params<T: Real + serde::de::DeserializeOwned>() -> CascadeParams<T> {
    let p = SimConfig::paper().cascade_params(ControllerKind::Vdrone);
    let json = serde_json::to_value(p).expect("parameters serialise");
    serde_json::from_value(json).expect("f64 parameters deserialise in T")
}

/// The measured bus voltage (V) the recommended controller gets at tick `k`: a pack sagging by
/// 1 mV per tick from 22.8 V (below `controller.reference_voltage`, so the feed-forward acts).
pub fn bus_voltage<T: Real>(k: usize) -> AuxiliaryMeasurements<T> {
    AuxiliaryMeasurements {
        bus_voltage: Some(nalgebra::convert(22.8 - 1e-3 * k as f64)),
        ..Default::default()
    }
}

/// The recommended controller (`recommended_params`) after one second of ticks on (nudged
/// copies of) `flight_state`, each with its bus voltage (`bus_voltage`).
pub fn warm_recommended<T: Real + serde::de::DeserializeOwned>() -> CascadeController<T> {
    let c = CascadeController::new(recommended_params::<T>()).expect("vd-sim's parameters");
    warm(c, bus_voltage::<T>)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_recommended_fixture_is_vd_sims_vdrone() {
        let p = SimConfig::paper().cascade_params(ControllerKind::Vdrone);
        assert_eq!(recommended_params::<f64>(), p);
        let p32 = recommended_params::<f32>();
        assert_eq!(p32.translational.kp.x, p.translational.kp.x as f32);
        assert_eq!(
            p32.esc_voltage,
            vd_core::EscVoltage::FeedForward(match p.esc_voltage {
                vd_core::EscVoltage::FeedForward(f) => vd_core::VoltageFeedForwardParams {
                    time_constant: f.time_constant as f32,
                    min_fraction: f.min_fraction as f32,
                },
                other => panic!("vdrone flies the feed-forward, not {other:?}"),
            })
        );
        // the warmed-up controllers tick (the benchmarked call) in both scalars
        let s = flight_state::<f32>();
        let out = warm_recommended::<f32>()
            .translational_tick_with(&reference(1.0), &s, &bus_voltage(100), 0.01)
            .expect("the benchmarked tick is accepted");
        // the VDO runs: its lift-loss estimate Δf̂ has moved off zero during the warm-up
        assert!(
            out.lift_loss.is_finite() && out.lift_loss != 0.0,
            "{}",
            out.lift_loss
        );
        let s = flight_state::<f64>();
        let out = warm_recommended::<f64>()
            .rotational_tick_with(&s.attitude, &s.body_rate, &bus_voltage(100), 0.002)
            .expect("the benchmarked tick is accepted");
        assert!(out.esc_voltage < 22.8);
    }
}
