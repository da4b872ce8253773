//! The schedule of a flight in plant steps: the tick, log, progress and cancellation periods of
//! its `run` rates ([`Schedule`]), and the count-down that says which events are due at a step
//! ([`Every`], [`Due`]). Ticks are scheduled by integer step counts, so no time error accumulates.

use super::simulation::CANCEL_POLL_PERIOD;
use crate::config::{RecordMode, SimConfig};

/// The step counts of a flight, from its `run` rates (all in plant steps).
#[derive(Debug, Clone, Copy)]
pub(super) struct Schedule {
    pub(super) plant_hz: f64,
    pub(super) plant_dt: f64,
    pub(super) rot_every: u64,
    pub(super) trans_every: u64,
    pub(super) log_every: u64,
    /// Log samples per stored record sample (0: none is stored, `run.record = "metrics"`).
    pub(super) record_every: u64,
    pub(super) rot_dt: f64,
    pub(super) trans_dt: f64,
    pub(super) steps: u64,
    pub(super) hold_steps: u64,
    pub(super) progress_every: u64,
    pub(super) cancel_every: u64,
}

impl Schedule {
    pub(super) fn new(config: &SimConfig) -> Self {
        let run = &config.run;
        let plant_hz = f64::from(run.plant_hz);
        Self {
            plant_hz,
            plant_dt: 1.0 / plant_hz,
            rot_every: (run.plant_hz / run.rotational_hz) as u64,
            trans_every: (run.plant_hz / run.translational_hz) as u64,
            log_every: (run.plant_hz / run.log_hz) as u64,
            record_every: match run.record {
                RecordMode::Full => run.record_every(),
                RecordMode::Metrics => 0,
            },
            rot_dt: 1.0 / f64::from(run.rotational_hz),
            trans_dt: 1.0 / f64::from(run.translational_hz),
            steps: (config.scenario.duration * plant_hz).round() as u64,
            hold_steps: (run.fault_hold_time * plant_hz).round() as u64,
            progress_every: u64::from(run.plant_hz),
            cancel_every: ((plant_hz * CANCEL_POLL_PERIOD).floor() as u64).max(1),
        }
    }

    /// The number of samples the record keeps if the flight runs to its end: one per log sample
    /// `k·log_every ≤ steps` that is a multiple of `record_every`; 0 for `run.record = "metrics"`.
    pub(super) fn record_capacity(&self) -> usize {
        if self.record_every == 0 {
            return 0;
        }
        let log_samples = self.steps / self.log_every + 1;
        usize::try_from(log_samples.div_ceil(self.record_every)).unwrap_or(0)
    }
}

/// Whether an event of period `every` steps is due at each step `k = k₀, k₀ + 1, …`: the same as
/// `k % every == 0`, counted down instead of divided (a 64-bit division per step and event is the
/// dearer part of the schedule).
#[derive(Debug, Clone, Copy)]
pub(super) struct Every {
    every: u64,
    /// Steps until the next due step (0: the current step is due).
    left: u64,
}

impl Every {
    /// Period `every` (≥ 1) steps, the first step asked about being `k`.
    pub(super) fn from_step(every: u64, k: u64) -> Self {
        let every = every.max(1);
        Self {
            every,
            left: (every - k % every) % every,
        }
    }

    /// `true` if the current step is due; moves on to the next step.
    #[inline]
    pub(super) fn next(&mut self) -> bool {
        let due = self.left == 0;
        self.left = if due { self.every - 1 } else { self.left - 1 };
        due
    }
}

/// The translational, rotational and log events of [`Simulation::step`](super::Simulation::step) ([`Every`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Due {
    pub(super) trans: Every,
    pub(super) rot: Every,
    pub(super) log: Every,
}

impl Due {
    pub(super) fn new(s: &Schedule) -> Self {
        Self {
            trans: Every::from_step(s.trans_every, 0),
            rot: Every::from_step(s.rot_every, 0),
            log: Every::from_step(s.log_every, 0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Every;

    #[test]
    fn every_counts_what_the_remainder_says() {
        for every in [1_u64, 2, 3, 7, 10, 1000] {
            for start in [0_u64, 1, 5, 999, 1000, 12_345] {
                let mut due = Every::from_step(every, start);
                for k in start..start + 3 * every + 5 {
                    assert_eq!(
                        due.next(),
                        k % every == 0,
                        "every {every}, from {start}, k {k}"
                    );
                }
            }
        }
    }
}
