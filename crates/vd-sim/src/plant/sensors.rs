//! Sensor model: latency, constant bias and white Gaussian noise on the rigid-body state.
//!
//! A measurement requested at time `t` (s) is built from the newest true state recorded at a time
//! `≤ t − latency` (within [`LATENCY_TOLERANCE`]) (a ring buffer of past states; before enough
//! history exists, the oldest one):
//!
//! * position (m, NED): `p + b_p + n_p`, velocity (m/s, NED): `v + b_v + n_v`
//! * attitude: `q ⊗ exp(b_q + n_q)` with `b_q, n_q` body-frame rotation vectors (rad)
//! * body rate (rad/s, FRD): `ω + b_ω + n_ω`
//!
//! Each noise component is independent `N(0, σ²)` from a ChaCha8 RNG seeded by the caller
//! (Box–Muller).
//! With `enabled = false` (the default) [`Sensors::measure`] returns the true state unchanged and
//! draws
//! nothing.
//!
//! Fault injection (`fault_rate`, `fault_windows`, `fault_kind`; off by default, applied whether or
//! not `enabled`): a faulty measurement is all-NaN, or the previous measurement repeated bit for
//! bit
//! (frozen). The fault draws come from a second RNG, so turning faults on leaves the noise
//! unchanged.

use std::collections::VecDeque;

use nalgebra::{UnitQuaternion, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub use super::config::PowerSensorConfig;
use super::config::{SensorConfig, SensorFaultKind};
use super::rigid_body::RigidBodyState;
use crate::error::{Result, SimError, check_finite};

/// Tolerance on sample times when looking up a delayed state (s).
pub const LATENCY_TOLERANCE: f64 = 1e-9;

/// The sensor suite.
#[derive(Debug, Clone)]
pub struct Sensors {
    config: SensorConfig,
    rng: ChaCha8Rng,
    history: VecDeque<(f64, RigidBodyState)>,
    spare: Option<f64>,
    fault_rng: ChaCha8Rng,
    last: Option<RigidBodyState>,
    injected: u64,
}

impl Sensors {
    /// Builds the sensors from `config` (validated), the noise drawn from `seed`.
    pub fn new(config: &SensorConfig, seed: u64) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config: config.clone(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            history: VecDeque::new(),
            spare: None,
            fault_rng: ChaCha8Rng::seed_from_u64(seed ^ 0xFA17_FA17_FA17_FA17),
            last: None,
            injected: 0,
        })
    }

    /// Number of faulty measurements injected so far.
    pub fn injected_faults(&self) -> u64 {
        self.injected
    }

    /// The configuration.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// The measurement at time `time` (s) of the true state `truth` at that time.
    ///
    /// Times must not decrease from call to call; `truth` must be finite.
    pub fn measure(&mut self, truth: &RigidBodyState, time: f64) -> Result<RigidBodyState> {
        let clean = self.measure_clean(truth, time)?;
        let c = &self.config;
        let faulty = c.fault_windows.iter().any(|[a, b]| time >= *a && time < *b)
            || (c.fault_rate > 0.0 && self.fault_rng.random::<f64>() < c.fault_rate);
        if !faulty {
            self.last = Some(clean);
            return Ok(clean);
        }
        self.injected += 1;
        Ok(match c.fault_kind {
            SensorFaultKind::Nan => {
                let nan = Vector3::repeat(f64::NAN);
                RigidBodyState {
                    position: nan,
                    velocity: nan,
                    attitude: UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
                        f64::NAN,
                        f64::NAN,
                        f64::NAN,
                        f64::NAN,
                    )),
                    body_rate: nan,
                }
            }
            // the held value stays `last`
            SensorFaultKind::Frozen => *self.last.get_or_insert(clean),
        })
    }

    /// The measurement without injected faults.
    fn measure_clean(&mut self, truth: &RigidBodyState, time: f64) -> Result<RigidBodyState> {
        check_finite("time", time)?;
        if !truth.is_finite() {
            return Err(SimError::invalid_input(
                "truth",
                format!("{truth:?}"),
                "a finite state",
            ));
        }
        if !self.config.enabled {
            return Ok(*truth);
        }
        if let Some((last, _)) = self.history.back()
            && time < *last
        {
            return Err(SimError::invalid_input(
                "time",
                time,
                format!(">= {last} s (the previous measurement time)"),
            ));
        }
        self.history.push_back((time, *truth));
        // a small tolerance so that a latency that is a multiple of the step picks the intended sample
        let wanted = time - self.config.latency_s + LATENCY_TOLERANCE;
        // drop samples that a later one supersedes for every future request
        while self.history.len() > 1 && self.history.get(1).is_some_and(|(t, _)| *t <= wanted) {
            self.history.pop_front();
        }
        let delayed = self.history.front().map(|(_, s)| *s).unwrap_or(*truth);

        let c = &self.config;
        let (sp, sv, sq, sw) = (
            c.position_noise_std,
            c.velocity_noise_std,
            c.attitude_noise_std,
            c.rate_noise_std,
        );
        let (bp, bv, bq, bw) = (
            c.position_bias,
            c.velocity_bias,
            c.attitude_bias,
            c.rate_bias,
        );
        let np = self.noise3(sp);
        let nv = self.noise3(sv);
        let nq = self.noise3(sq);
        let nw = self.noise3(sw);
        // without attitude bias and noise the rotation is the identity: `q ⊗ (1, 0, 0, 0)` is `q`
        // itself (each product component is one term plus exact zeros; only a component that is
        // −0 would come out +0), so it is skipped
        let attitude = if sq == 0.0 && bq == [0.0; 3] {
            delayed.attitude
        } else {
            delayed.attitude * UnitQuaternion::from_scaled_axis(Vector3::from(bq) + nq)
        };
        Ok(RigidBodyState {
            position: delayed.position + Vector3::from(bp) + np,
            velocity: delayed.velocity + Vector3::from(bv) + nv,
            attitude,
            body_rate: delayed.body_rate + Vector3::from(bw) + nw,
        })
    }

    /// Clears the latency buffer (e.g. at the start of a new run).
    pub fn reset(&mut self) {
        self.history.clear();
    }

    fn noise3(&mut self, std: f64) -> Vector3<f64> {
        if std > 0.0 {
            Vector3::new(self.gaussian(), self.gaussian(), self.gaussian()) * std
        } else {
            Vector3::zeros()
        }
    }

    /// A standard normal sample.
    fn gaussian(&mut self) -> f64 {
        standard_normal(&mut self.rng, &mut self.spare)
    }
}

/// A standard normal sample (Box–Muller, the second value of each pair kept in `spare`).
fn standard_normal(rng: &mut ChaCha8Rng, spare: &mut Option<f64>) -> f64 {
    if let Some(z) = spare.take() {
        return z;
    }
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    *spare = Some(r * s);
    r * c
}

/// Noisy, delayed bus voltage and current (seeded).
#[derive(Debug, Clone)]
pub struct PowerSensor {
    config: PowerSensorConfig,
    rng: ChaCha8Rng,
    spare: Option<f64>,
    delay: VecDeque<(f64, f64)>,
    delay_steps: usize,
}

impl PowerSensor {
    /// A sensor sampled every `dt` (s), noise drawn from `seed`.
    pub fn new(config: &PowerSensorConfig, dt: f64, seed: u64) -> Result<Self> {
        config.validate()?;
        let delay_steps = (config.latency_s / dt).round() as usize;
        Ok(Self {
            config: *config,
            rng: ChaCha8Rng::seed_from_u64(seed),
            spare: None,
            delay: VecDeque::with_capacity(delay_steps + 1),
            delay_steps,
        })
    }

    /// Feeds the true voltage (V) and current (A) of this sample; returns what the sensor reports.
    pub fn measure(&mut self, voltage: f64, current: f64) -> (f64, f64) {
        let c = self.config;
        let mut v = voltage;
        let mut i = current;
        if c.voltage_noise_std > 0.0 {
            v += c.voltage_noise_std * standard_normal(&mut self.rng, &mut self.spare);
        }
        if c.current_noise_std > 0.0 {
            i += c.current_noise_std * standard_normal(&mut self.rng, &mut self.spare);
        }
        if self.delay_steps == 0 {
            return (v, i);
        }
        self.delay.push_back((v, i));
        if self.delay.len() > self.delay_steps {
            self.delay.pop_front().unwrap_or((v, i))
        } else {
            *self.delay.front().unwrap_or(&(v, i))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn state(x: f64) -> RigidBodyState {
        RigidBodyState::at_rest(Vector3::new(x, 0.0, 0.0))
    }

    #[test]
    fn disabled_is_identity() {
        let mut s = Sensors::new(&SensorConfig::default(), 1).unwrap();
        let t = RigidBodyState {
            body_rate: Vector3::new(0.1, 0.2, 0.3),
            ..state(1.5)
        };
        assert_eq!(s.measure(&t, 0.0).unwrap(), t);
        assert!(s.measure(&state(f64::NAN), 0.0).is_err());
    }

    #[test]
    fn latency_returns_the_delayed_state() {
        let cfg = SensorConfig {
            enabled: true,
            latency_s: 0.01,
            ..SensorConfig::default()
        };
        let mut s = Sensors::new(&cfg, 1).unwrap();
        for k in 0..100 {
            let t = k as f64 * 1e-3;
            let m = s.measure(&state(t), t).unwrap();
            let expected = if k < 10 { 0.0 } else { t - 0.01 };
            assert_relative_eq!(m.position.x, expected, epsilon = 1e-12);
        }
        assert!(s.measure(&state(0.0), 0.0).is_err()); // time went backwards
    }

    #[test]
    fn noise_has_the_configured_statistics_and_bias() {
        let cfg = SensorConfig {
            enabled: true,
            position_noise_std: 0.1,
            position_bias: [0.5, 0.0, 0.0],
            ..SensorConfig::default()
        };
        let mut s = Sensors::new(&cfg, 42).unwrap();
        let n = 20_000;
        let xs: Vec<f64> = (0..n)
            .map(|k| s.measure(&state(0.0), k as f64).unwrap().position.x)
            .collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
        // standard error of the mean 0.1/√n ≈ 7e-4; of the std ≈ 0.1/√(2n) ≈ 5e-4
        assert!((mean - 0.5).abs() < 4e-3, "mean {mean}");
        assert!((var.sqrt() - 0.1).abs() < 3e-3, "std {}", var.sqrt());
        // same seed, same noise
        let mut a = Sensors::new(&cfg, 7).unwrap();
        let mut b = Sensors::new(&cfg, 7).unwrap();
        for k in 0..10 {
            assert_eq!(
                a.measure(&state(0.0), k as f64).unwrap(),
                b.measure(&state(0.0), k as f64).unwrap()
            );
        }
    }
}
