//! Tracking metrics exactly as the paper defines them (§IV-C):
//! `RMSE r1 = ‖e‖ / √n`, `MAE r2 = ‖e‖₁ / n`, per axis over the `n` samples of a window; plus the
//! same for the 3-D error norm `‖e_k‖` and for the lift-loss estimate error `Δf̂ − Δf`.
//!
//! Every figure is accumulated sample by sample, in sample order, by one accumulator
//! ([`ErrorAccumulator`], [`TrackingAccumulator`], [`BatteryAccumulator`]): the same code whether
//! it is fed from a stored [`FlightRecord`] ([`FlightMetrics::of_record`]) or while flying
//! (the closed loop of `crate::flight`, `run.record = "metrics"`), so both give the same bits, in O(1) memory.
//!
//! **An empty window is not a perfect score**: every statistic of a window without samples is
//! NaN (`null` in the JSON documents, NaN in numpy and Parquet), and every window and the battery
//! summary carry their sample count `samples` beside the figures. **Nor is a window too short to
//! say anything** (a flight that ended at its first sample): a window whose samples span less
//! than [`MIN_WINDOW_SPAN`] (from its first sample's time to its last's) is scored like an empty
//! one — NaN figures — and keeps its true `samples`.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::FlightRecord;

/// The shortest span of sample times (s) a tracking window is scored over: 0.1 s, ten ticks of
/// the paper's 100 Hz translational loop (and of the default 100 Hz record). A window whose
/// samples span less (a flight that diverged, faulted or was cut off at its first samples) has
/// NaN figures, as an empty window: one sample has an RMSE of its own error, often 0, which is
/// not a score.
pub const MIN_WINDOW_SPAN: f64 = 0.1;

/// Bit identity of two floats (NaN equals NaN; `0.0` differs from `-0.0`): how metrics compare.
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

/// RMSE, MAE and maximum of one signal over a window (NaN for an empty window). Equality is bit
/// identity (the NaN of an empty window equals itself).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct ErrorStats {
    /// `‖e‖ / √n` (unit of the signal).
    pub rmse: f64,
    /// `‖e‖₁ / n` (unit of the signal).
    pub mae: f64,
    /// `max |e|` (unit of the signal).
    pub max: f64,
}

impl PartialEq for ErrorStats {
    fn eq(&self, o: &Self) -> bool {
        same(self.rmse, o.rmse) && same(self.mae, o.mae) && same(self.max, o.max)
    }
}

impl Default for ErrorStats {
    /// The stats of an empty window: NaN.
    fn default() -> Self {
        Self::EMPTY
    }
}

impl ErrorStats {
    /// The stats of an empty window: every figure NaN.
    pub const EMPTY: Self = Self {
        rmse: f64::NAN,
        mae: f64::NAN,
        max: f64::NAN,
    };

    /// Stats of the samples `e`, in order (empty ⇒ [`ErrorStats::EMPTY`]).
    pub fn of(e: impl IntoIterator<Item = f64>) -> Self {
        let mut acc = ErrorAccumulator::default();
        for x in e {
            acc.push(x);
        }
        acc.stats()
    }

    /// `true` if every figure is NaN (the stats of an empty window).
    pub fn is_empty(&self) -> bool {
        self.rmse.is_nan() && self.mae.is_nan() && self.max.is_nan()
    }
}

/// Running sums of one signal: `n`, `Σ e²`, `Σ |e|`, `max |e|` (O(1) memory).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ErrorAccumulator {
    n: usize,
    sq: f64,
    abs: f64,
    max: f64,
}

impl ErrorAccumulator {
    /// Adds one sample `e`.
    #[inline]
    pub fn push(&mut self, e: f64) {
        self.n += 1;
        self.sq += e * e;
        self.abs += e.abs();
        self.max = self.max.max(e.abs());
    }

    /// Number of samples so far.
    pub fn samples(&self) -> usize {
        self.n
    }

    /// The stats of the samples so far ([`ErrorStats::EMPTY`] without samples).
    pub fn stats(&self) -> ErrorStats {
        if self.n == 0 {
            return ErrorStats::EMPTY;
        }
        ErrorStats {
            rmse: (self.sq / self.n as f64).sqrt(),
            mae: self.abs / self.n as f64,
            max: self.max,
        }
    }
}

/// Per-axis metrics of one metrics window. Equality is bit identity of every figure.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct TrackingMetrics {
    /// Window start (s).
    pub from: f64,
    /// Window end (s).
    pub to: f64,
    /// Number of samples `n` (0: every figure is NaN).
    pub samples: usize,
    /// North error `e_x` (m).
    pub x: ErrorStats,
    /// East error `e_y` (m).
    pub y: ErrorStats,
    /// Down error `e_z` (m).
    pub z: ErrorStats,
    /// 3-D error norm `‖e‖` (m).
    pub norm: ErrorStats,
    /// Lift-loss estimate error `Δf̂ − Δf` (N).
    pub lift_loss: ErrorStats,
}

impl PartialEq for TrackingMetrics {
    fn eq(&self, o: &Self) -> bool {
        same(self.from, o.from)
            && same(self.to, o.to)
            && self.samples == o.samples
            && self.x == o.x
            && self.y == o.y
            && self.z == o.z
            && self.norm == o.norm
            && self.lift_loss == o.lift_loss
    }
}

/// Running sums of the tracking errors of one window (O(1) memory).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingAccumulator {
    /// Time of the first and of the last sample (s; 0 before the first).
    first: f64,
    last: f64,
    x: ErrorAccumulator,
    y: ErrorAccumulator,
    z: ErrorAccumulator,
    norm: ErrorAccumulator,
    lift_loss: ErrorAccumulator,
}

impl Default for TrackingAccumulator {
    fn default() -> Self {
        Self {
            first: 0.0,
            last: 0.0,
            x: ErrorAccumulator::default(),
            y: ErrorAccumulator::default(),
            z: ErrorAccumulator::default(),
            norm: ErrorAccumulator::default(),
            lift_loss: ErrorAccumulator::default(),
        }
    }
}

impl TrackingAccumulator {
    /// Adds one sample at time `t` (s): position `p` and reference `r` (m, NED), true lift loss
    /// `Δf` and its estimate `Δf̂` (N). The error is `e = r − p`.
    #[inline]
    pub fn push(
        &mut self,
        t: f64,
        p: &[f64; 3],
        r: &[f64; 3],
        lift_loss: f64,
        lift_loss_estimate: f64,
    ) {
        if self.x.samples() == 0 {
            self.first = t;
        }
        self.last = t;
        let e = Vector3::from(*r) - Vector3::from(*p);
        self.x.push(e.x);
        self.y.push(e.y);
        self.z.push(e.z);
        self.norm.push(e.norm());
        self.lift_loss.push(lift_loss_estimate - lift_loss);
    }

    /// Number of samples so far.
    pub fn samples(&self) -> usize {
        self.x.samples()
    }

    /// The span of the samples' times so far (s; 0 without samples).
    pub fn span(&self) -> f64 {
        self.last - self.first
    }

    /// The metrics of the samples so far, as the window `[from, to]` (s): NaN figures if the
    /// samples span less than [`MIN_WINDOW_SPAN`] (or there are none), `samples` the true count.
    pub fn metrics(&self, from: f64, to: f64) -> TrackingMetrics {
        let scored = self.span() >= MIN_WINDOW_SPAN;
        let stats = |a: &ErrorAccumulator| if scored { a.stats() } else { ErrorStats::EMPTY };
        TrackingMetrics {
            from,
            to,
            samples: self.samples(),
            x: stats(&self.x),
            y: stats(&self.y),
            z: stats(&self.z),
            norm: stats(&self.norm),
            lift_loss: stats(&self.lift_loss),
        }
    }
}

impl TrackingMetrics {
    /// Metrics of the samples with `from <= t <= to`.
    pub fn compute(
        t: &[f64],
        position: &[[f64; 3]],
        reference: &[[f64; 3]],
        lift_loss: &[f64],
        lift_loss_estimate: &[f64],
        from: f64,
        to: f64,
    ) -> Self {
        let mut acc = TrackingAccumulator::default();
        for (i, &ti) in t.iter().enumerate() {
            if ti >= from && ti <= to {
                acc.push(
                    ti,
                    &position[i],
                    &reference[i],
                    lift_loss[i],
                    lift_loss_estimate[i],
                );
            }
        }
        acc.metrics(from, to)
    }
}

/// Battery figures of a flight (NaN when the flight has no sample). Equality is bit identity.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct BatterySummary {
    /// Number of samples the figures come from (0: every figure is NaN).
    pub samples: usize,
    /// Bus voltage at the first sample (V).
    pub v_start: f64,
    /// Bus voltage at the last sample (V).
    pub v_end: f64,
    /// State of charge at the end (0–1).
    pub soc_end: f64,
    /// Pack temperature at the end (°C).
    pub temperature_end: f64,
    /// Mean battery current over the samples (A).
    pub mean_current: f64,
}

impl PartialEq for BatterySummary {
    fn eq(&self, o: &Self) -> bool {
        self.samples == o.samples
            && same(self.v_start, o.v_start)
            && same(self.v_end, o.v_end)
            && same(self.soc_end, o.soc_end)
            && same(self.temperature_end, o.temperature_end)
            && same(self.mean_current, o.mean_current)
    }
}

/// Running battery figures (O(1) memory).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryAccumulator {
    n: usize,
    v_start: f64,
    v_end: f64,
    soc_end: f64,
    temperature_end: f64,
    current_sum: f64,
}

impl Default for BatteryAccumulator {
    fn default() -> Self {
        Self {
            n: 0,
            v_start: f64::NAN,
            v_end: f64::NAN,
            soc_end: f64::NAN,
            temperature_end: f64::NAN,
            current_sum: 0.0,
        }
    }
}

impl BatteryAccumulator {
    /// Adds one sample: bus voltage (V), current (A), state of charge (0–1), temperature (°C).
    #[inline]
    pub fn push(&mut self, voltage: f64, current: f64, soc: f64, temperature: f64) {
        if self.n == 0 {
            self.v_start = voltage;
        }
        self.n += 1;
        self.v_end = voltage;
        self.soc_end = soc;
        self.temperature_end = temperature;
        self.current_sum += current;
    }

    /// The summary of the samples so far.
    pub fn summary(&self) -> BatterySummary {
        BatterySummary {
            samples: self.n,
            v_start: self.v_start,
            v_end: self.v_end,
            soc_end: self.soc_end,
            temperature_end: self.temperature_end,
            mean_current: if self.n == 0 {
                f64::NAN
            } else {
                self.current_sum / self.n as f64
            },
        }
    }
}

/// The metrics of one flight: the whole flight, after the transient, and the battery (equality:
/// bit identity).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightMetrics {
    /// Over the whole flight, `[0, duration]`.
    pub whole: TrackingMetrics,
    /// After the initial transient, `[scenario.transient, duration]`.
    pub after_transient: TrackingMetrics,
    /// The battery summary.
    pub battery: BatterySummary,
}

/// Running [`FlightMetrics`] of a flight in progress (O(1) memory in the flight length).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightMetricsAccumulator {
    transient: f64,
    whole: TrackingAccumulator,
    after: TrackingAccumulator,
    battery: BatteryAccumulator,
}

/// One sample of what the metrics need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsSample {
    /// Time (s).
    pub t: f64,
    /// True position, NED (m).
    pub position: [f64; 3],
    /// Reference position, NED (m).
    pub position_ref: [f64; 3],
    /// True lift loss `Δf` (N).
    pub lift_loss: f64,
    /// Estimated lift loss `Δf̂` (N).
    pub lift_loss_estimate: f64,
    /// Bus voltage (V).
    pub battery_voltage: f64,
    /// Battery current (A).
    pub battery_current: f64,
    /// State of charge (0–1).
    pub soc: f64,
    /// Pack temperature (°C).
    pub battery_temperature: f64,
}

impl FlightMetricsAccumulator {
    /// An accumulator whose after-transient window starts at `transient` (s).
    pub fn new(transient: f64) -> Self {
        Self {
            transient,
            whole: TrackingAccumulator::default(),
            after: TrackingAccumulator::default(),
            battery: BatteryAccumulator::default(),
        }
    }

    /// Adds one sample (samples in time order, every `t` at most the flight's duration).
    #[inline]
    pub fn push(&mut self, s: &MetricsSample) {
        let (p, r) = (&s.position, &s.position_ref);
        self.whole
            .push(s.t, p, r, s.lift_loss, s.lift_loss_estimate);
        if s.t >= self.transient {
            self.after
                .push(s.t, p, r, s.lift_loss, s.lift_loss_estimate);
        }
        self.battery.push(
            s.battery_voltage,
            s.battery_current,
            s.soc,
            s.battery_temperature,
        );
    }

    /// The metrics of the flight of `duration` (s).
    pub fn finish(&self, duration: f64) -> FlightMetrics {
        FlightMetrics {
            whole: self.whole.metrics(0.0, duration),
            after_transient: self.after.metrics(self.transient, duration),
            battery: self.battery.summary(),
        }
    }
}

impl FlightMetrics {
    /// The metrics of a stored record of a flight of `duration` (s) whose transient ends at
    /// `transient` (s): the whole flight is the samples with `0 ≤ t ≤ duration`, the window after
    /// the transient those with `transient ≤ t ≤ duration`, the battery summary every sample.
    pub fn of_record(record: &FlightRecord, transient: f64, duration: f64) -> Self {
        let r = record;
        let tracking = |from: f64| {
            TrackingMetrics::compute(
                &r.t,
                &r.position,
                &r.position_ref,
                &r.lift_loss,
                &r.lift_loss_estimate,
                from,
                duration,
            )
        };
        let mut battery = BatteryAccumulator::default();
        let samples = r
            .battery_voltage
            .iter()
            .zip(&r.battery_current)
            .zip(r.soc.iter().zip(&r.battery_temperature));
        for ((&v, &i), (&soc, &temperature)) in samples {
            battery.push(v, i, soc, temperature);
        }
        Self {
            whole: tracking(0.0),
            after_transient: tracking(transient),
            battery: battery.summary(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_values() {
        // e = [3, −4]: ‖e‖ = 5, RMSE = 5/√2, MAE = 7/2
        let s = ErrorStats::of([3.0, -4.0]);
        assert!((s.rmse - 5.0 / 2f64.sqrt()).abs() < 1e-15);
        assert!((s.mae - 3.5).abs() < 1e-15);
        assert_eq!(s.max, 4.0);
    }

    #[test]
    fn an_empty_window_is_nan_not_zero() {
        let s = ErrorStats::of([]);
        assert!(s.rmse.is_nan() && s.mae.is_nan() && s.max.is_nan());
        assert!(s.is_empty());
        assert!(!ErrorStats::of([0.0]).is_empty());
        assert_eq!(ErrorStats::of([0.0]).rmse, 0.0);
        // equality is bit identity: an empty window equals itself, -0 is not 0
        assert_eq!(ErrorStats::of([]), ErrorStats::EMPTY);
        let zero = ErrorStats::of([0.0]);
        assert_ne!(zero, ErrorStats { rmse: -0.0, ..zero });
        let m = TrackingMetrics::compute(
            &[0.0, 1.0],
            &[[0.0; 3]; 2],
            &[[1.0; 3]; 2],
            &[0.0; 2],
            &[0.0; 2],
            5.0,
            6.0,
        );
        assert_eq!(m.samples, 0);
        assert!(m.z.is_empty() && m.norm.is_empty() && m.lift_loss.is_empty());
        let b = BatteryAccumulator::default().summary();
        assert_eq!(b.samples, 0);
        assert!(b.v_start.is_nan() && b.v_end.is_nan() && b.soc_end.is_nan());
        assert!(b.temperature_end.is_nan() && b.mean_current.is_nan());
        // and the JSON shows null, not 0
        let v = serde_json::to_value(m).unwrap();
        assert!(v["z"]["rmse"].is_null(), "{v}");
        assert_eq!(v["samples"], 0);
    }

    #[test]
    fn a_window_spanning_less_than_the_minimum_is_not_scored() {
        // one sample of error 0.5 m: an RMSE of 0.5 would be a score of one instant
        let one = TrackingMetrics::compute(
            &[2.0],
            &[[0.0; 3]],
            &[[0.0, 0.0, 0.5]],
            &[0.0],
            &[0.0],
            0.0,
            5.0,
        );
        assert_eq!(one.samples, 1);
        assert!(one.z.is_empty() && one.norm.is_empty() && one.lift_loss.is_empty());
        // samples 0.05 s apart: scored from a span of MIN_WINDOW_SPAN on
        let t: Vec<f64> = (0..4).map(|k| f64::from(k) * 0.05).collect();
        let m = |n: usize| {
            TrackingMetrics::compute(
                &t[..n],
                &vec![[0.0; 3]; n],
                &vec![[0.0, 0.0, 0.5]; n],
                &vec![0.0; n],
                &vec![0.0; n],
                0.0,
                5.0,
            )
        };
        assert!(m(2).z.is_empty(), "0.05 s");
        assert_eq!(m(3).z.rmse, 0.5, "0.1 s");
        assert_eq!(m(4).z.mae, 0.5);
    }

    #[test]
    fn window_selects_samples() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let p = [[0.0; 3]; 4];
        let r = [
            [0.0, 0.0, 9.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [0.0, 0.0, 1.0],
        ];
        let m = TrackingMetrics::compute(&t, &p, &r, &[0.0; 4], &[0.0; 4], 1.0, 3.0);
        assert_eq!(m.samples, 3);
        assert!((m.z.rmse - 1.0).abs() < 1e-15);
        assert!((m.z.mae - 1.0).abs() < 1e-15);
        assert_eq!(m.z.max, 1.0);
        assert_eq!(m.x.max, 0.0);
    }

    #[test]
    fn battery_summary_golden() {
        let mut b = BatteryAccumulator::default();
        b.push(25.0, 10.0, 0.9, 25.0);
        b.push(24.0, 20.0, 0.8, 26.0);
        b.push(23.5, 30.0, 0.7, 27.0);
        let s = b.summary();
        assert_eq!(s.samples, 3);
        assert_eq!((s.v_start, s.v_end, s.soc_end), (25.0, 23.5, 0.7));
        assert_eq!(s.temperature_end, 27.0);
        assert_eq!(s.mean_current, 20.0);
    }

    #[test]
    fn flight_accumulator_splits_the_windows_at_the_transient() {
        let mut acc = FlightMetricsAccumulator::new(1.0);
        for (k, z) in [4.0, 2.0, -2.0].into_iter().enumerate() {
            acc.push(&MetricsSample {
                t: k as f64,
                position: [0.0; 3],
                position_ref: [0.0, 0.0, z],
                lift_loss: 1.0,
                lift_loss_estimate: 1.5,
                battery_voltage: 20.0,
                battery_current: 5.0,
                soc: 0.5,
                battery_temperature: 30.0,
            });
        }
        let m = acc.finish(2.5);
        assert_eq!((m.whole.samples, m.after_transient.samples), (3, 2));
        assert_eq!((m.whole.to, m.after_transient.from), (2.5, 1.0));
        assert_eq!(m.after_transient.z.rmse, 2.0);
        assert_eq!(m.whole.z.max, 4.0);
        assert_eq!(m.whole.lift_loss.mae, 0.5);
        assert_eq!(m.battery.samples, 3);
        // the transient beyond the flight: an empty window
        let m = FlightMetricsAccumulator::new(10.0).finish(2.5);
        assert_eq!(m.after_transient.samples, 0);
        assert!(m.after_transient.z.is_empty());
    }
}
