//! Drift: do the residuals follow the order the rows were measured in?
//!
//! A geometric model explains errors that depend on the **configuration**. A tracker that
//! warms up, a fixture that creeps or a cell that heats during a long session adds an error
//! that depends on **when** a row was measured. No kinematic parameter can remove it, and a
//! fit that absorbs some of it is wrong elsewhere. This module looks at the residuals of a
//! fit in row order (the file's order is taken as the measurement order):
//!
//! - **Lag-1 autocorrelation** `ρ1 = Σ (r_i − r̄)·(r_{i+1} − r̄) / Σ |r_i − r̄|²`. Chosen over
//!   the Durbin–Watson statistic, which carries the same information (`DW ≈ 2(1 − ρ1)`):
//!   DW's tabulated bounds hold for a linear regression with an intercept and leave an
//!   inconclusive band that depends on the design matrix, which a rank-deficient
//!   nonlinear fit does not give; ρ1 reads directly as the share of a row's residual that is
//!   carried over to the next, is about 0 (standard deviation `1/√(rows × components)`)
//!   for independent noise and near 1 for a slow drift, and extends to vectors as written.
//! - **Moving-average share.** Each residual is predicted by the mean of its
//!   [`DRIFT_WINDOW_ROWS`] neighbours in row order (half before, half after, fewer at the
//!   ends), **not counting the row itself**, so independent noise is not "explained" by
//!   itself: its share is then about −1/W, reported as 0. The share of the residuals' mean
//!   square the prediction removes is the drift share; `√share × RMS` is the drift's RMS.
//! - **Configuration neighbours.** For each row, the row nearest in joint space (Euclidean,
//!   degrees) among those measured at least [`OTHER_TIME_ROWS`] rows (or a tenth of the
//!   session) away. If the residuals were configuration-dependent robot error (compliance,
//!   gears), that row would share them; drift it does not. Reported with the neighbours'
//!   median distance, so the reader can judge how near "near" is.
//!
//! **Points** use the 3-D residual vectors, pooled: the tracker's frame is arbitrary, and a
//! statistic of the vectors does not depend on how it is oriented (a per-axis test would,
//! and would need a rule to combine three verdicts); a drift in any direction counts in
//! full. **Distances** use the scalar residual of L.
//!
//! The warning fires when `ρ1 ≥` [`DRIFT_LAG1_LIMIT`] (the drift then carries about as much
//! of the mean square as the noise, or more), there are at least [`DRIFT_MIN_ROWS`] rows,
//! and the drift's RMS is at least [`DRIFT_MIN_MM`].

use nalgebra::DVector;

/// Lag-1 autocorrelation at or above which the residuals are said to drift.
pub const DRIFT_LAG1_LIMIT: f64 = 0.5;
/// Rows needed before the order of the residuals is judged.
pub const DRIFT_MIN_ROWS: usize = 20;
/// Neighbours in row order whose mean predicts a row's residual (half before, half after).
pub const DRIFT_WINDOW_ROWS: usize = 10;
/// A drift below this RMS (mm) is not reported: a micrometre is below any tracker's noise,
/// and noise-free simulated data leave rounding in their residuals.
pub const DRIFT_MIN_MM: f64 = 1e-3;
/// Configuration neighbours must be measured at least this many rows apart (or a tenth of
/// the rows, if more), so that they do not share a drift.
pub const OTHER_TIME_ROWS: usize = 10;

/// The order diagnostic of one fit's residuals.
#[derive(Clone, Debug, PartialEq)]
pub struct Drift {
    /// Rows (poses) looked at, in measurement order.
    pub rows: usize,
    /// Lag-1 autocorrelation of the residuals in row order (pooled over x, y, z for points).
    pub lag1: f64,
    /// Neighbours in the moving average, rows.
    pub window_rows: usize,
    /// RMS of the residual components, mm (the fit's residual RMS).
    pub residual_rms_mm: f64,
    /// Share of the residuals' mean square (about their mean) that the moving average of
    /// the neighbours explains, 0–1.
    pub share: f64,
    /// RMS of the part of the residuals that follows the measurement order, mm.
    pub drift_rms_mm: f64,
    /// RMS of what the moving average leaves, mm.
    pub remaining_rms_mm: f64,
    /// Correlation of each residual with that of its nearest configuration measured at
    /// another time (NaN when no row has such a neighbour).
    pub neighbour_correlation: f64,
    /// Median joint-space distance to those neighbours, degrees.
    pub neighbour_median_deg: f64,
    /// Whether the report warns that the residuals drift.
    pub warning: bool,
}

/// Diagnoses `residuals` (`per_pose` components per row, rows in measurement order) of the
/// poses `q_deg` (degrees).
pub fn diagnose(residuals: &DVector<f64>, per_pose: usize, q_deg: &[[f64; 6]]) -> Drift {
    let per = per_pose.max(1);
    let n = (residuals.len() / per).min(q_deg.len());
    let row = |i: usize| residuals.rows(per * i, per);
    let mut mean = vec![0.0; per];
    for i in 0..n {
        for (k, m) in mean.iter_mut().enumerate() {
            *m += row(i)[k] / n.max(1) as f64;
        }
    }
    let centred = |i: usize| -> Vec<f64> { (0..per).map(|k| row(i)[k] - mean[k]).collect() };
    let c: Vec<Vec<f64>> = (0..n).map(centred).collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let ss: f64 = c.iter().map(|v| dot(v, v)).sum();
    let components = (n * per).max(1) as f64;
    let residual_rms_mm = (residuals.rows(0, n * per).norm_squared() / components).sqrt();

    let lag1 = if n >= 2 && ss > 0.0 {
        (0..n - 1).map(|i| dot(&c[i], &c[i + 1])).sum::<f64>() / ss
    } else {
        0.0
    };

    let half = DRIFT_WINDOW_ROWS / 2;
    let mut ss_left = 0.0;
    for i in 0..n {
        let lo = i.saturating_sub(half);
        let hi = (i + half).min(n.saturating_sub(1));
        let count = hi - lo; // the window without row i
        if count == 0 {
            ss_left += dot(&c[i], &c[i]);
            continue;
        }
        for k in 0..per {
            let sum: f64 = (lo..=hi).filter(|&j| j != i).map(|j| c[j][k]).sum();
            let d = c[i][k] - sum / count as f64;
            ss_left += d * d;
        }
    }
    let share = if ss > 0.0 {
        (1.0 - ss_left / ss).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let drift_rms_mm = (share * ss / components).sqrt();
    let remaining_rms_mm = (ss_left / components).sqrt();

    let (neighbour_correlation, neighbour_median_deg) = neighbours(&c, q_deg, n);
    let warning = n >= DRIFT_MIN_ROWS
        && lag1 >= DRIFT_LAG1_LIMIT
        && drift_rms_mm >= DRIFT_MIN_MM
        && drift_rms_mm.is_finite();
    Drift {
        rows: n,
        lag1,
        window_rows: DRIFT_WINDOW_ROWS,
        residual_rms_mm,
        share,
        drift_rms_mm,
        remaining_rms_mm,
        neighbour_correlation,
        neighbour_median_deg,
        warning,
    }
}

/// Correlation of each centred residual with that of its nearest configuration measured at
/// another time, and the median distance to those neighbours (degrees).
fn neighbours(c: &[Vec<f64>], q_deg: &[[f64; 6]], n: usize) -> (f64, f64) {
    let apart = OTHER_TIME_ROWS.max(n / 10);
    let mut num = 0.0;
    let mut aa = 0.0;
    let mut bb = 0.0;
    let mut dist = Vec::new();
    for i in 0..n {
        let best = (0..n)
            .filter(|&j| j.abs_diff(i) >= apart)
            .map(|j| {
                let d2: f64 = (0..6).map(|k| (q_deg[i][k] - q_deg[j][k]).powi(2)).sum();
                (j, d2)
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((j, d2)) = best else { continue };
        for k in 0..c[i].len() {
            num += c[i][k] * c[j][k];
            aa += c[i][k] * c[i][k];
            bb += c[j][k] * c[j][k];
        }
        dist.push(d2.sqrt());
    }
    if dist.is_empty() || aa <= 0.0 || bb <= 0.0 {
        return (f64::NAN, f64::NAN);
    }
    dist.sort_by(f64::total_cmp);
    (num / (aa * bb).sqrt(), dist[dist.len() / 2])
}

impl Drift {
    /// The warning in plain words, with the figures; `None` when it does not fire.
    pub fn warning_text(&self) -> Option<String> {
        if !self.warning {
            return None;
        }
        let mut s = format!(
            "the residuals drift with the measurement order (lag-1 autocorrelation {:.2}, \
             warning at {DRIFT_LAG1_LIMIT}): {:.4} mm of the {:.4} mm residual RMS ({:.0} % \
             of its mean square) follows the order in which the rows were measured. Check the tracker's or sensor's warm-up, the fixture and the \
             temperature during the session; the fit cannot remove drift, and a validation \
             that holds out rows between fitted ones (--holdout every:N) cannot see it: use \
             --holdout blocks:K",
            self.lag1,
            self.drift_rms_mm,
            self.residual_rms_mm,
            100.0 * self.share
        );
        if self.neighbour_correlation.is_finite() {
            if self.neighbour_correlation >= DRIFT_LAG1_LIMIT {
                s.push_str(&format!(
                    ". Poses near in configuration measured at other times (median {:.1}° \
                     away) share these residuals (correlation {:.2}): part of it may be \
                     configuration-dependent robot error the geometric model lacks \
                     (compliance, gears) rather than drift",
                    self.neighbour_median_deg, self.neighbour_correlation
                ));
            } else {
                s.push_str(&format!(
                    ". Poses near in configuration measured at other times (median {:.1}° \
                     away) do not share them (correlation {:.2})",
                    self.neighbour_median_deg, self.neighbour_correlation
                ));
            }
        }
        Some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Rng;

    fn poses(n: usize, rng: &mut Rng) -> Vec<[f64; 6]> {
        (0..n)
            .map(|_| std::array::from_fn(|_| rng.range(-60.0, 60.0)))
            .collect()
    }

    #[test]
    fn independent_noise_does_not_drift_and_a_random_walk_does() {
        let mut rng = Rng::new(5);
        let n = 200;
        let q = poses(n, &mut rng);
        let noise = DVector::from_fn(3 * n, |_, _| 0.01 * rng.gaussian());
        let d = diagnose(&noise, 3, &q);
        assert!(d.lag1.abs() < 0.15, "{d:?}");
        assert!(d.share < 0.05 && !d.warning, "{d:?}");
        assert!((d.residual_rms_mm - 0.01).abs() < 0.002, "{d:?}");
        assert!(d.warning_text().is_none());

        let mut walk = noise.clone();
        let mut w = [0.0; 3];
        for i in 0..n {
            for k in 0..3 {
                w[k] += 0.5 / (n as f64).sqrt() * rng.gaussian();
                walk[3 * i + k] += w[k];
            }
        }
        // A fit removes the mean offset (frame {m}, or the length offset).
        for k in 0..3 {
            let m = (0..n).map(|i| walk[3 * i + k]).sum::<f64>() / n as f64;
            (0..n).for_each(|i| walk[3 * i + k] -= m);
        }
        let d = diagnose(&walk, 3, &q);
        assert!(d.lag1 > 0.9 && d.share > 0.9 && d.warning, "{d:?}");
        assert!(d.drift_rms_mm > 0.9 * d.residual_rms_mm, "{d:?}");
        assert!(d.remaining_rms_mm < 0.5 * d.drift_rms_mm, "{d:?}");
        // Random poses: the nearest configuration at another time has another drift.
        let text = d.warning_text().unwrap();
        assert!(text.contains("warm-up") && text.contains("cannot remove drift"));
    }

    #[test]
    fn a_configuration_dependent_error_is_told_apart_from_drift() {
        // A smooth function of the joints, measured along a slow sweep that returns to the
        // same configurations later: correlated in time and in configuration.
        let n = 120;
        let q: Vec<[f64; 6]> = (0..n)
            .map(|i| {
                let t = (i % 40) as f64;
                [t, 0.5 * t, -t, 10.0, 30.0, 0.0]
            })
            .collect();
        let r = DVector::from_fn(n, |i, _| 0.2 * (q[i][0] / 10.0).sin());
        let d = diagnose(&r, 1, &q);
        assert!(d.lag1 > 0.5 && d.warning, "{d:?}");
        assert!(d.neighbour_correlation > 0.9, "{d:?}");
        assert!(d.warning_text().unwrap().contains("robot error"));
    }

    #[test]
    fn tiny_or_short_residuals_never_warn() {
        let q = vec![[0.0; 6]; 50];
        let r = DVector::from_fn(50, |i, _| 1e-6 * i as f64);
        let d = diagnose(&r, 1, &q);
        assert!(d.lag1 > 0.9 && !d.warning, "{d:?}");
        let r = DVector::from_fn(10, |i, _| i as f64);
        assert!(!diagnose(&r, 1, &q[..10]).warning);
        let zero = diagnose(&DVector::zeros(30), 1, &q[..30]);
        assert_eq!((zero.lag1, zero.share, zero.warning), (0.0, 0.0, false));
    }
}
