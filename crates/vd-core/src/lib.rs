#![no_std]
#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod allocation;
mod check;
pub mod error;
pub mod frames;
pub mod scalar;

pub use check::{MAX_TIME_STEP, UNIT_NORM_TOLERANCE};
pub use error::{Error, Result, Singularity};
pub use scalar::Real;
