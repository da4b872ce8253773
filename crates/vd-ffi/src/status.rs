//! Status codes and failure details: [`VdStatus`], [`VdError`], `vd_status_name`,
//! `vd_error_message`.

use core::ffi::c_char;
use core::fmt::{self, Write};

use vd_core::{Error, Singularity};

/// What a call did. `VD_STATUS_OK` (0) is success; 1–7 are vd-core's errors (the same numbers as
/// the scripted sequence of embedded/cortex-m7 prints); 8–9 are the ABI's own.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VdStatus {
    /// Success.
    Ok = 0,
    /// An input value is NaN or ±∞ (`VdError.field` names it).
    NonFinite = 1,
    /// The time step is not in `(0, 1]` s (`VdError.value` is it).
    InvalidTimeStep = 2,
    /// A measurement the configuration needs was not given (`VdError.field`).
    MissingMeasurement = 3,
    /// The attitude quaternion's norm is not within 1e-3 of 1 (`VdError.value` is the norm).
    NotUnitQuaternion = 4,
    /// The desired force defines no attitude (`VdError.field`: `free_fall`, `inverted` or
    /// `yaw_undefined`).
    SingularAttitudeReference = 5,
    /// The state estimate is bit-identical to the previous accepted one too often in a row
    /// (`VdError.value`: the repeats): a frozen estimator.
    StaleState = 6,
    /// A parameter is out of range (`VdError.field`, `VdError.value`).
    InvalidParameter = 7,
    /// A required pointer argument is null.
    NullPointer = 8,
    /// The storage was not initialised by its `vd_*_init`.
    NotInitialised = 9,
}

/// Details of a failure: filled when a function that takes an optional `VdError *` fails.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct VdError {
    /// The status returned (a `VdStatus` value).
    pub status: u32,
    /// NUL-terminated name of the offending field or input (e.g. `smo.l1`, `state.attitude`),
    /// empty if none; truncated to 47 bytes.
    pub field: [c_char; 48],
    /// The offending value (the parameter, time step in s, quaternion norm, repeats), NaN if none.
    pub value: f64,
}

impl VdError {
    pub(crate) fn new(status: VdStatus, field: &str, value: f64) -> Self {
        let mut e = Self {
            status: status as u32,
            field: [0; 48],
            value,
        };
        for (slot, b) in e.field.iter_mut().zip(field.bytes().take(47)) {
            *slot = b as c_char;
        }
        e
    }

    pub(crate) fn from_core(error: &Error) -> Self {
        match *error {
            Error::NonFinite { field } => Self::new(VdStatus::NonFinite, field, f64::NAN),
            Error::InvalidTimeStep { dt } => Self::new(VdStatus::InvalidTimeStep, "dt", dt),
            Error::MissingMeasurement { field } => {
                Self::new(VdStatus::MissingMeasurement, field, f64::NAN)
            }
            Error::NotUnitQuaternion { norm } => {
                Self::new(VdStatus::NotUnitQuaternion, "attitude", norm)
            }
            Error::SingularAttitudeReference { cause } => {
                let name = match cause {
                    Singularity::FreeFall => "free_fall",
                    Singularity::Inverted => "inverted",
                    Singularity::YawUndefined => "yaw_undefined",
                };
                Self::new(VdStatus::SingularAttitudeReference, name, f64::NAN)
            }
            Error::StaleState { repeats } => {
                Self::new(VdStatus::StaleState, "state", f64::from(repeats))
            }
            Error::InvalidParameter { field, value, .. } => {
                Self::new(VdStatus::InvalidParameter, field, value)
            }
        }
    }
}

/// Reports `e` through the optional `error` pointer and returns its status.
pub(crate) fn fail(error: *mut VdError, e: VdError) -> VdStatus {
    // SAFETY: a non-null `error` points to a writable `VdError` (the header's contract).
    if let Some(slot) = unsafe { error.as_mut() } {
        *slot = e;
    }
    status_of(e.status)
}

/// The status of a code this crate wrote.
fn status_of(code: u32) -> VdStatus {
    match code {
        0 => VdStatus::Ok,
        1 => VdStatus::NonFinite,
        2 => VdStatus::InvalidTimeStep,
        3 => VdStatus::MissingMeasurement,
        4 => VdStatus::NotUnitQuaternion,
        5 => VdStatus::SingularAttitudeReference,
        6 => VdStatus::StaleState,
        8 => VdStatus::NullPointer,
        9 => VdStatus::NotInitialised,
        _ => VdStatus::InvalidParameter,
    }
}

pub(crate) fn flag(field: &'static str, value: u8) -> Result<bool, VdError> {
    match value {
        0 => Ok(false),
        1 => Ok(true),
        v => Err(VdError::new(
            VdStatus::InvalidParameter,
            field,
            f64::from(v),
        )),
    }
}

/// A static NUL-terminated name of a status code (`"ok"`, `"non_finite"`, …; `"unknown"` for a
/// number that is no status).
#[unsafe(no_mangle)]
pub extern "C" fn vd_status_name(status: u32) -> *const c_char {
    let name: &'static core::ffi::CStr = match status {
        0 => c"ok",
        1 => c"non_finite",
        2 => c"invalid_time_step",
        3 => c"missing_measurement",
        4 => c"not_unit_quaternion",
        5 => c"singular_attitude_reference",
        6 => c"stale_state",
        7 => c"invalid_parameter",
        8 => c"null_pointer",
        9 => c"not_initialised",
        _ => c"unknown",
    };
    name.as_ptr()
}

/// Writes a one-line English message of `*error` into `buffer` (NUL-terminated, truncated to
/// `len − 1` bytes); returns the message's full length (without the NUL), like `snprintf`.
/// Nothing is written when `buffer` is null or `len` is 0.
///
/// # Safety
/// `error` is null or points to a `VdError`; `buffer` is null or points to `len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn vd_error_message(
    error: *const VdError,
    buffer: *mut c_char,
    len: usize,
) -> usize {
    // SAFETY: the caller's contract.
    let e = unsafe { error.as_ref() };
    let mut sink = Truncating {
        buffer: if buffer.is_null() || len == 0 {
            &mut []
        } else {
            // SAFETY: the caller's contract: `len` writable bytes.
            unsafe { core::slice::from_raw_parts_mut(buffer.cast::<u8>(), len) }
        },
        written: 0,
        total: 0,
    };
    let _ = match e {
        None => sink.write_str("no error (null VdError)"),
        Some(e) => {
            let field_len = e
                .field
                .iter()
                .position(|&b| b == 0)
                .unwrap_or(e.field.len());
            let field: &[c_char] = e.field.get(..field_len).unwrap_or(&[]);
            let _ = write!(sink, "{}", Name(e.status));
            if !field.is_empty() {
                let _ = sink.write_str(": ");
                for &b in field {
                    let _ = sink.write_char(char::from(b as u8));
                }
            }
            if e.value.is_nan() {
                Ok(())
            } else {
                write!(sink, " = {}", e.value)
            }
        }
    };
    if let Some(nul) = sink.buffer.get_mut(sink.written) {
        *nul = 0;
    }
    sink.total
}

struct Name(u32);

impl fmt::Display for Name {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // SAFETY: vd_status_name returns a static NUL-terminated string.
        let name = unsafe { core::ffi::CStr::from_ptr(vd_status_name(self.0)) };
        f.write_str(name.to_str().unwrap_or("unknown"))
    }
}

/// Writes into a byte buffer, keeping one byte for the NUL; counts everything.
struct Truncating<'a> {
    buffer: &'a mut [u8],
    written: usize,
    total: usize,
}

impl Write for Truncating<'_> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for &b in s.as_bytes() {
            if self.written + 1 < self.buffer.len()
                && let Some(slot) = self.buffer.get_mut(self.written)
            {
                *slot = b;
                self.written += 1;
            }
            self.total += 1;
        }
        Ok(())
    }
}
