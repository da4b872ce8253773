//! # A flight: the vd-core cascade flying the plant
//!
//! [`Simulation`] is the closed loop (`simulation.rs`): the configured scenario's reference, the
//! vd-core `CascadeController` chosen by a [`ControllerKind`] at its two rates, and the plant
//! ([`crate::plant::Plant`]) driven through its public API only, like any other controller would
//! drive it; it keeps the flight's record and metrics ([`crate::record`]). [`simulate`] flies one
//! to its end, and a finished flight is a [`Flight`] that ended for an [`EndReason`]. The
//! schedule of the ticks (`schedule.rs`) and the record sample of an instant (`sample.rs`) are
//! the loop's parts.
//!
//! Several flights at once are the batch runner's (`crate::batch`); logging a flight while it
//! flies is `crate::mcap_log`'s. Both build on this module, never the reverse.

mod sample;
mod schedule;
mod simulation;

use serde::Serialize;

use crate::config::SimConfig;
use crate::controller::ControllerKind;
use crate::error::Result;
pub use crate::record::FlightRecord;
pub use crate::record::metrics::BatterySummary;
use crate::record::metrics::{FlightMetrics, TrackingMetrics};
pub use simulation::{
    CANCEL_POLL_PERIOD, PREFLIGHT_CAPACITY_FACTOR, RunHooks, SamplesHook, Simulation, StepOutcome,
};

/// Why a flight ended. Its name (`battery-cutoff`) is the serde / strum kebab-case name, turned
/// into text and back through [`crate::names`] like every named enum: `Display`,
/// [`EndReason::name`], [`EndReason::from_name`] and the JSON all use it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
#[derive(
    strum::Display,
    strum::EnumString,
    strum::IntoStaticStr,
    strum::VariantNames,
    strum::VariantArray,
    strum::EnumIter,
)]
#[strum(serialize_all = "kebab-case")]
pub enum EndReason {
    /// The whole scenario was flown.
    Completed,
    /// The pack protector cut the pack off: the loaded cell voltage, filtered over
    /// `battery.cutoff_filter_s`, fell below `battery.cutoff_cell_voltage`
    /// ([`crate::plant::protector`]).
    BatteryCutoff,
    /// The pack could not deliver the demanded power.
    PowerLimit,
    /// The position error exceeded `run.abort_distance`, or the state stopped being finite.
    Diverged,
    /// The controller rejected its input for longer than `run.fault_hold_time`.
    ControllerFault,
    /// Stopped by the caller (e.g. Ctrl-C).
    Interrupted,
}

impl EndReason {
    /// Every end reason, in declaration order.
    pub const ALL: &'static [EndReason] = <Self as strum::VariantArray>::VARIANTS;

    /// The machine-readable name (as in `--json`).
    pub fn name(self) -> &'static str {
        crate::names::name(self)
    }

    /// Parses a name (`"battery-cutoff"`); the error lists the valid names.
    pub fn from_name(name: &str) -> Result<Self> {
        crate::names::parse("end_reason", name)
    }
}

/// One finished flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Flight {
    /// Which controller flew.
    pub controller: ControllerKind,
    /// The configuration flown.
    #[serde(skip)]
    pub config: SimConfig,
    /// Why it ended.
    pub end_reason: EndReason,
    /// Simulated time flown (s).
    pub duration: f64,
    /// Number of ticks (translational and rotational, counted separately) whose input the
    /// controller rejected.
    pub controller_faults: u64,
    /// Wall-clock time of the run (s).
    pub wall_time: f64,
    /// The samples (at `run.record_hz`, or none for `run.record = "metrics"`).
    #[serde(skip)]
    pub record: FlightRecord,
    /// The metrics of the flight, accumulated from every sample at `run.log_hz` while it flew
    /// (bit-identical to [`FlightMetrics::of_record`] of the full record).
    #[serde(skip)]
    pub metrics: FlightMetrics,
}

impl Flight {
    /// A flight whose metrics are those of its (full) `record`: how a flight read back from a
    /// log or converted from Python is rebuilt ([`FlightMetrics::of_record`]).
    pub fn from_record(
        controller: ControllerKind,
        config: SimConfig,
        end_reason: EndReason,
        duration: f64,
        controller_faults: u64,
        wall_time: f64,
        record: FlightRecord,
    ) -> Self {
        let metrics = FlightMetrics::of_record(&record, config.scenario.transient, duration);
        Self {
            controller,
            config,
            end_reason,
            duration,
            controller_faults,
            wall_time,
            record,
            metrics,
        }
    }

    /// Metrics over the whole flight (NaN figures if it has no sample).
    pub fn metrics_whole(&self) -> TrackingMetrics {
        self.metrics.whole
    }

    /// Metrics after the initial transient (`scenario.transient`; NaN figures if the flight
    /// ended before it).
    pub fn metrics_after_transient(&self) -> TrackingMetrics {
        self.metrics.after_transient
    }

    /// Endurance (s): the time of the battery cut-off if the flight ended
    /// [`EndReason::BatteryCutoff`], else `None` (the flight did not run the pack down).
    pub fn endurance(&self) -> Option<f64> {
        (self.end_reason == EndReason::BatteryCutoff).then_some(self.duration)
    }

    /// Battery summary (NaN figures for a flight without a sample).
    pub fn battery(&self) -> BatterySummary {
        self.metrics.battery
    }
}

/// Flies `controller` through `config`'s scenario: [`Simulation::new`] then
/// [`Simulation::run`].
pub fn simulate(
    config: &SimConfig,
    controller: ControllerKind,
    hooks: RunHooks<'_>,
) -> Result<Flight> {
    Simulation::new(config, controller)?.run(hooks)
}
