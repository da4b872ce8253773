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
    ForceObserver, ForceObserverInput, HoverThrust, LiftLossAxis, NdoParams,
    NonlinearDisturbanceObserver, SlidingModeObserver, SmoInput, SmoParams, StaleStateParams,
    TorqueObserver, TrajectoryPoint, VdoParams, VdoVariant, VehicleState, VoltageDropObserver,
    VoltageFeedForwardParams, attitude_reference,
};

mod generators;
mod targets;

pub use generators::{SPECIAL, attitude_q, dt, scalar};
use targets::*;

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
