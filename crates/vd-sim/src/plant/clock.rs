//! The plant's clock: `t = t₀ + n/f` over the `n` steps of one length `1/f` taken since the epoch
//! `t₀`, so that a fixed-rate caller's time is the exact quotient `k/f` of its step count (no
//! accumulated rounding); a step of another length starts a new epoch at the current time.

use crate::error::{Result, SimError, check_finite};

/// The plant's clock (module docs).
#[derive(Debug, Clone, Copy)]
pub(super) struct Clock {
    /// Time of the epoch (s).
    epoch: f64,
    /// Step rate of the current epoch `f` (Hz).
    rate: f64,
    /// Step length of the current epoch (s).
    dt: f64,
    /// Steps since the epoch.
    steps: u64,
    /// The nominal step `1/rate_hz` (s).
    nominal: f64,
}

impl Clock {
    /// A clock at 0 s whose first epoch steps at `rate_hz` (Hz, finite, > 0).
    pub(super) fn new(rate_hz: f64) -> Result<Self> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(SimError::invalid_input("rate_hz", rate_hz, "> 0 Hz"));
        }
        let nominal = 1.0 / rate_hz;
        Ok(Self {
            epoch: 0.0,
            rate: rate_hz,
            dt: nominal,
            steps: 0,
            nominal,
        })
    }

    /// The nominal step (s).
    pub(super) fn step(&self) -> f64 {
        self.nominal
    }

    /// The time now (s).
    #[inline]
    pub(super) fn now(&self) -> f64 {
        self.epoch + self.steps as f64 / self.rate
    }

    /// One step of `dt` (s, already checked) taken.
    #[inline]
    pub(super) fn advance(&mut self, dt: f64) {
        if dt.to_bits() != self.dt.to_bits() {
            *self = Self {
                epoch: self.now(),
                rate: 1.0 / dt,
                dt,
                steps: 0,
                nominal: self.nominal,
            };
        }
        self.steps += 1;
    }

    /// Sets the time to `time` (s, finite); the steps that follow count from it.
    pub(super) fn set(&mut self, time: f64) -> Result<()> {
        check_finite("time", time)?;
        self.epoch = time;
        self.steps = 0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::Clock;

    #[test]
    fn a_fixed_rate_is_the_exact_quotient_of_the_step_count() {
        let mut c = Clock::new(1000.0).unwrap();
        for k in 1..=100_000_u64 {
            c.advance(1.0 / 1000.0);
            assert_eq!(c.now().to_bits(), (k as f64 / 1000.0).to_bits(), "step {k}");
        }
    }

    #[test]
    fn another_step_length_starts_an_epoch_at_the_current_time() {
        let mut c = Clock::new(1000.0).unwrap();
        for _ in 0..10 {
            c.advance(1e-3);
        }
        for _ in 0..4 {
            c.advance(0.25);
        }
        assert!((c.now() - 1.01).abs() < 1e-12, "{}", c.now());
        c.set(-3.0).unwrap();
        c.advance(0.25);
        assert_eq!(c.now(), -2.75);
        assert!(Clock::new(0.0).is_err() && Clock::new(f64::NAN).is_err());
        assert!(c.set(f64::INFINITY).is_err());
    }
}
