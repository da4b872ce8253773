//! Tracking metrics exactly as the paper defines them (§IV-C):
//! `RMSE r1 = ‖e‖ / √n`, `MAE r2 = ‖e‖₁ / n`, per axis over the `n` samples of a window; plus the
//! same for the 3-D error norm `‖e_k‖` and for the lift-loss estimate error `Δf̂ − Δf`.

use nalgebra::Vector3;
use serde::Serialize;

/// RMSE and MAE of one signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct ErrorStats {
    /// `‖e‖ / √n`.
    pub rmse: f64,
    /// `‖e‖₁ / n`.
    pub mae: f64,
    /// `max |e|`.
    pub max: f64,
}

impl ErrorStats {
    /// Stats of the samples `e` (empty ⇒ zeros).
    pub fn of(e: impl IntoIterator<Item = f64>) -> Self {
        let (mut n, mut sq, mut abs, mut max) = (0usize, 0.0, 0.0, 0.0f64);
        for x in e {
            n += 1;
            sq += x * x;
            abs += x.abs();
            max = max.max(x.abs());
        }
        if n == 0 {
            return Self::default();
        }
        Self {
            rmse: (sq / n as f64).sqrt(),
            mae: abs / n as f64,
            max,
        }
    }
}

/// Per-axis metrics of one metrics window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct TrackingMetrics {
    /// Window start (s).
    pub from: f64,
    /// Window end (s).
    pub to: f64,
    /// Number of samples `n`.
    pub samples: usize,
    /// North error (m).
    pub x: ErrorStats,
    /// East error (m).
    pub y: ErrorStats,
    /// Down error (m).
    pub z: ErrorStats,
    /// 3-D error norm (m).
    pub norm: ErrorStats,
    /// Lift-loss estimate error `Δf̂ − Δf` (N).
    pub lift_loss: ErrorStats,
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
        let idx: Vec<usize> = (0..t.len())
            .filter(|&i| t[i] >= from && t[i] <= to)
            .collect();
        let e = |i: usize| Vector3::from(reference[i]) - Vector3::from(position[i]);
        Self {
            from,
            to,
            samples: idx.len(),
            x: ErrorStats::of(idx.iter().map(|&i| e(i).x)),
            y: ErrorStats::of(idx.iter().map(|&i| e(i).y)),
            z: ErrorStats::of(idx.iter().map(|&i| e(i).z)),
            norm: ErrorStats::of(idx.iter().map(|&i| e(i).norm())),
            lift_loss: ErrorStats::of(idx.iter().map(|&i| lift_loss_estimate[i] - lift_loss[i])),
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
        assert_eq!(ErrorStats::of([]), ErrorStats::default());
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
    }
}
