//! Unit tests of the translational tick.

use super::*;
use crate::estimator::contract;
use crate::observer::{NdoParams, VdoParams, VdoVariant};

#[test]
fn the_force_observer_follows_the_estimator_contract() {
    let inputs = || {
        (0..200).map(|k| {
            let t = k as f64 * 0.01;
            let eta = Vector3::new(0.2 * t.sin(), -0.1 * t.cos(), 0.3 * t);
            ForceObserverInput {
                velocity: Vector3::new(t.cos(), -t.sin(), 0.1),
                attitude: crate::frames::quaternion_from_euler(&eta),
                body_rate: Vector3::new(0.2, -0.1, 0.3),
                applied_thrust: 25.0 + t.sin(),
                // every 7th step is rejected
                dt: if k % 7 == 3 { 0.0 } else { 0.01 },
            }
        })
    };
    let vdo = VoltageDropObserver::new(VdoParams::default(), VdoVariant::Corrected, 2.8, 9.81);
    let ndo = NonlinearDisturbanceObserver::new(NdoParams::default(), 2.8, 9.81);
    for o in [
        ForceEstimator::None,
        ForceEstimator::Vdo(vdo.unwrap()),
        ForceEstimator::Ndo(ndo.unwrap()),
    ] {
        let accepted = contract::check(o, inputs(), |o, out| match o {
            ForceEstimator::None => out.lift_loss == 0.0,
            ForceEstimator::Vdo(v) => v.lift_loss() == out.lift_loss,
            ForceEstimator::Ndo(n) => n.force() == out.disturbance,
        });
        let expected = if o == ForceEstimator::None { 200 } else { 171 };
        assert_eq!(accepted, expected);
    }
}
