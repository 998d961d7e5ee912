//! Validation on a second measurement set, the way the paper's Table VIII reports it.
//!
//! - **Before** is the measurement minus the nominal model (with the tool prior, or the
//!   start value of a free tool, and for distances the anchor fitted to the nominal model):
//!   what the robot does without compensation.
//! - **After** is the measurement minus the identified model's prediction at the measured
//!   joints. Compensation makes the identified model reach the nominal target, so what
//!   remains at the target is exactly this prediction error.

use super::error::IdentifyError;
use super::measurements::MeasurementSet;
use super::model::MeasurementModel;
use super::pipeline::Identified;
use crate::kinematics::RobotModel;

/// Mean, maximum and RMS of per-pose errors, mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorStats {
    /// Mean, mm.
    pub mean_mm: f64,
    /// Maximum, mm.
    pub max_mm: f64,
    /// Root mean square, mm.
    pub rms_mm: f64,
}

impl ErrorStats {
    /// The statistics of `errors_mm` (all zero for an empty slice).
    pub fn of(errors_mm: &[f64]) -> ErrorStats {
        if errors_mm.is_empty() {
            return ErrorStats {
                mean_mm: 0.0,
                max_mm: 0.0,
                rms_mm: 0.0,
            };
        }
        let n = errors_mm.len() as f64;
        ErrorStats {
            mean_mm: errors_mm.iter().sum::<f64>() / n,
            max_mm: errors_mm.iter().copied().fold(0.0, f64::max),
            rms_mm: (errors_mm.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        }
    }
}

/// Errors of a validation set before and after compensation.
#[derive(Clone, Debug, PartialEq)]
pub struct Validation {
    /// Poses in the validation set.
    pub poses: usize,
    /// Per-pose error with the nominal model, mm.
    pub before_mm: Vec<f64>,
    /// Per-pose error with the identified model, mm.
    pub after_mm: Vec<f64>,
    /// Statistics of `before_mm`.
    pub before: ErrorStats,
    /// Statistics of `after_mm`.
    pub after: ErrorStats,
}

impl Validation {
    /// The reduction of the mean error, percent (the paper's "compensation rate").
    pub fn improvement_percent(&self) -> f64 {
        if self.before.mean_mm > 0.0 {
            100.0 * (1.0 - self.after.mean_mm / self.before.mean_mm)
        } else {
            0.0
        }
    }
}

/// Validates `identified` on `set` (same kind).
pub fn validate(
    robot: &RobotModel,
    identified: &Identified,
    set: &MeasurementSet,
) -> Result<Validation, IdentifyError> {
    if set.kind != identified.kind {
        return Err(IdentifyError::KindMismatch {
            expected: identified.kind.as_str(),
            found: set.kind.as_str(),
        });
    }
    let model = MeasurementModel::new(robot, set);
    let nominal = identified.nominal_x();
    let before_mm = model.per_pose_errors(&model.residuals(&nominal));
    let after_mm = model.per_pose_errors(&model.residuals(&identified.x));
    Ok(Validation {
        poses: set.len(),
        before: ErrorStats::of(&before_mm),
        after: ErrorStats::of(&after_mm),
        before_mm,
        after_mm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_of_a_small_set() {
        let s = ErrorStats::of(&[3.0, 4.0]);
        assert_eq!(s.mean_mm, 3.5);
        assert_eq!(s.max_mm, 4.0);
        assert!((s.rms_mm - 12.5f64.sqrt()).abs() < 1e-12);
        assert_eq!(ErrorStats::of(&[]).max_mm, 0.0);
    }
}
