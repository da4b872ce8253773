#![no_std]
#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
// The library never panics (docs/RELIABILITY.md, invariant 1): no unwrap, expect, panic! or
// slice indexing outside its unit tests. The workspace clippy of the test command enforces it.
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]

pub use nalgebra;

pub mod allocation;
pub mod attitude_reference;
pub mod cascade;
pub mod check;
pub mod compensation;
pub mod error;
pub mod estimator;
pub mod frames;
mod input;
pub mod observer;
pub mod rotational;
pub mod scalar;
pub mod translational;
pub mod vehicle;

pub use allocation::{AllocationOutput, AllocationParams, Allocator, ROTOR_COUNT, SaturationFlags};
pub use attitude_reference::{AttitudeReference, AttitudeReferenceParams, attitude_reference};
pub use cascade::{
    AttitudeSetpoint, AuxiliaryMeasurements, CascadeController, CascadeParams, ForceObserver,
    LiftLossAxis, PositionCascadeGains, RotationalTickOutput, StaleStateParams, TorqueAuthority,
    TorqueAuthorityParams, TorqueObserver, TranslationalTickOutput,
};
pub use compensation::{
    ArduPilotLift, BatteryCompensation, BatteryCompensator, BatteryScalingParams, BusVoltageInput,
    CompensationTerms, EscVoltage, HoverThrust, HoverThrustEstimator, HoverThrustInput,
    HoverThrustParams, HoverThrustTerms, LiftCompensationParams, PowerInput, Px4BatteryScaling,
    ResistanceEstimate, ResistanceEstimator, ResistanceParams, SagCompensation, SagLaw,
    VoltageFeedForward, VoltageFeedForwardOutput, VoltageFeedForwardParams,
};
pub use error::{Error, Result, Singularity};
pub use estimator::Estimator;
pub use input::{MAX_TIME_STEP, UNIT_NORM_TOLERANCE};
pub use observer::{
    ForceObserverInput, NdoOutput, NdoParams, NdoState, NonlinearDisturbanceObserver,
    SlidingModeObserver, SmoInput, SmoOutput, SmoParams, SmoState, VdoOutput, VdoParams, VdoState,
    VdoVariant, VoltageDropObserver,
};
pub use rotational::{RotationalController, RotationalInput, RotationalOutput, RotationalParams};
pub use scalar::Real;
pub use translational::{ThrustMagnitude, TranslationalParams, TranslationalTerms};
pub use vehicle::{TrajectoryPoint, VehicleParams, VehicleState};
