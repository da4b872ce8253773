#![no_std]
#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub use nalgebra;

pub mod allocation;
pub mod attitude_reference;
pub mod cascade;
mod check;
pub mod compensation;
pub mod error;
pub mod frames;
pub mod observer;
pub mod rotational;
pub mod scalar;
pub mod translational;
pub mod vehicle;

pub use allocation::{AllocationOutput, AllocationParams, Allocator, SaturationFlags};
pub use attitude_reference::{AttitudeReference, AttitudeReferenceParams, attitude_reference};
pub use cascade::{
    AttitudeSetpoint, AuxiliaryMeasurements, CascadeController, CascadeParams, ForceObserverKind,
    LiftLossAxis, RotationalTickOutput, StaleStateParams, TorqueAuthority, TorqueAuthorityParams,
    TorqueObserverKind, TranslationalTickOutput,
};
pub use check::{MAX_TIME_STEP, UNIT_NORM_TOLERANCE};
pub use compensation::{
    BatteryCompensationKind, BatteryScalingParams, HoverThrustKind, HoverThrustParams,
    LiftCompensationParams, ResistanceParams, VoltageFeedForwardParams,
};
pub use error::{Error, Result, Singularity};
pub use observer::{
    ForceObserverInput, NdoOutput, NdoParams, NonlinearDisturbanceObserver, SlidingModeObserver,
    SmoInput, SmoOutput, SmoParams, VdoOutput, VdoParams, VdoVariant, VoltageDropObserver,
};
pub use rotational::{RotationalController, RotationalInput, RotationalOutput, RotationalParams};
pub use scalar::Real;
pub use translational::{ThrustMagnitude, TranslationalParams, TranslationalTerms};
pub use vehicle::{TrajectoryPoint, VehicleParams, VehicleState};
