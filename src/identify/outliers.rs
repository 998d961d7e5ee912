//! Outliers: rows whose residual is far outside what the rest of the data show.
//!
//! The robust spread is the median absolute deviation of all residual components, turned
//! into a standard deviation (`σ ≈ 1.4826·MAD` for Gaussian noise). A row is flagged when
//! any of its components lies more than `k·σ` from the median (`k` = 5 by default), with a
//! floor of [`MIN_THRESHOLD_MM`] so noise-free data do not flag rounding. Flagged rows are
//! never dropped silently: the caller refuses, refits without them or keeps them, and
//! reports them in every case.

use nalgebra::DVector;

/// Default multiple of the robust σ beyond which a row is an outlier.
pub const DEFAULT_OUTLIER_K: f64 = 5.0;
/// MAD to standard deviation for Gaussian data.
pub const MAD_TO_SIGMA: f64 = 1.4826;
/// The threshold never goes below this, mm: a micrometre is below any tracker's noise.
pub const MIN_THRESHOLD_MM: f64 = 1e-3;

/// What to do when rows are flagged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum OutlierPolicy {
    /// Stop with an error listing the rows (the default: nothing is dropped unasked).
    #[default]
    Refuse,
    /// Refit without the flagged rows, repeating until the flags no longer change.
    Refit,
    /// Keep them in the fit and list them in the report (for studying a data set).
    Keep,
}

impl std::str::FromStr for OutlierPolicy {
    type Err = String;
    fn from_str(s: &str) -> Result<OutlierPolicy, String> {
        match s {
            "refuse" => Ok(OutlierPolicy::Refuse),
            "refit" => Ok(OutlierPolicy::Refit),
            "keep" => Ok(OutlierPolicy::Keep),
            other => Err(format!(
                "unknown outlier policy `{other}`: expected refuse, refit or keep"
            )),
        }
    }
}

/// One flagged row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flagged {
    /// Index of the row in the measurement set.
    pub index: usize,
    /// Its 1-based line in the file (0 for data made in memory).
    pub line: u64,
    /// Its largest residual component's distance from the median, mm.
    pub deviation_mm: f64,
}

/// The rule applied to one set of residuals.
#[derive(Clone, Debug, PartialEq)]
pub struct OutlierScan {
    /// The robust σ of the residual components, mm.
    pub robust_sigma_mm: f64,
    /// The threshold applied, mm.
    pub threshold_mm: f64,
    /// Indices (into the poses) of the flagged rows, with their deviation, mm.
    pub flagged: Vec<(usize, f64)>,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Flags the poses of `residuals` (`per_pose` components each) beyond `k` robust σ.
pub fn scan(residuals: &DVector<f64>, per_pose: usize, k: f64) -> OutlierScan {
    let mut comps: Vec<f64> = residuals.iter().copied().collect();
    let med = median(&mut comps);
    let mut dev: Vec<f64> = residuals.iter().map(|r| (r - med).abs()).collect();
    let mad = median(&mut dev);
    let robust_sigma_mm = MAD_TO_SIGMA * mad;
    let threshold_mm = (k * robust_sigma_mm).max(MIN_THRESHOLD_MM);
    let per_pose = per_pose.max(1);
    let flagged = (0..residuals.len() / per_pose)
        .filter_map(|i| {
            let d = residuals
                .rows(per_pose * i, per_pose)
                .iter()
                .map(|r| (r - med).abs())
                .fold(0.0f64, f64::max);
            (d > threshold_mm).then_some((i, d))
        })
        .collect();
    OutlierScan {
        robust_sigma_mm,
        threshold_mm,
        flagged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_gross_rows_among_gaussian_ones_are_flagged_and_nothing_else() {
        let mut rng = crate::sim::Rng::new(11);
        let mut r = DVector::from_fn(150, |_, _| 0.01 * rng.gaussian());
        r[3 * 7 + 1] += 2.0;
        r[3 * 31] -= 0.5;
        let s = scan(&r, 3, DEFAULT_OUTLIER_K);
        let idx: Vec<usize> = s.flagged.iter().map(|f| f.0).collect();
        assert_eq!(idx, [7, 31]);
        assert!((s.robust_sigma_mm - 0.01).abs() < 0.003, "{s:?}");
    }

    #[test]
    fn noise_free_residuals_use_the_floor() {
        let r = DVector::from_fn(30, |i, _| 1e-9 * i as f64);
        let s = scan(&r, 1, DEFAULT_OUTLIER_K);
        assert_eq!(s.threshold_mm, MIN_THRESHOLD_MM);
        assert!(s.flagged.is_empty());
    }
}
