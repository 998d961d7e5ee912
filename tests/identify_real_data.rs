//! Identification on real measurements: 1042 draw-wire distances of an ABB IRB 120 (the
//! public RobotCali set, read from `shared/`; skipped when it is not there).
//!
//! Every 5th row (0, 5, 10, … counted from 0) is held out; the rest are fitted with a free
//! tool (the data's tool is unknown). The `nominal_*` columns are the controller's display,
//! not measurements, and are never read.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use abscomp::identify::outliers::OutlierPolicy;
use abscomp::identify::{identify, validate, IdentifyError, IdentifyOptions, MeasurementSet};
use abscomp::kinematics::RobotModel;

fn load(test: &str) -> Option<(Vec<u8>, MeasurementSet)> {
    let dir = common::shared_dir(test)?;
    let bytes = std::fs::read(dir.join("data/robotcali/irb120_robotcali_1042.csv")).unwrap();
    let set = MeasurementSet::parse(&bytes, &RobotModel::irb120()).unwrap();
    Some((bytes, set))
}

#[test]
fn robotcali_held_out_rms_of_l_is_at_most_1_5_mm() {
    let Some((_, set)) = load("robotcali_held_out_rms_of_l_is_at_most_1_5_mm") else {
        return;
    };
    assert_eq!(set.len(), 1042);
    let robot = RobotModel::irb120();
    let fit = set.filtered(|i| i % 5 != 0);
    let held = set.filtered(|i| i % 5 == 0);
    assert_eq!((fit.len(), held.len()), (833, 209));

    // A plain fit of every row, as the independent scipy check did (1.43 mm); the outlier
    // rule's flags are listed, not acted on. Its parameters are absurd (see below), so the
    // trust checks are off for this study.
    let mut opts = IdentifyOptions::free_tool([0.0; 3]);
    opts.outliers = OutlierPolicy::Keep;
    opts.trust_checks = false;
    let id = identify(&robot, &fit, &opts).unwrap();
    let v = validate(&robot, &id, &held).unwrap();
    eprintln!(
        "RobotCali, {} rows fitted (rank {}, condition {:.3e}), {} held out: RMS of L nominal {:.4} mm, identified {:.4} mm",
        id.poses_used,
        id.analysis.rank,
        id.analysis.condition_number,
        v.poses,
        v.before.rms_mm,
        v.after.rms_mm
    );
    let lines: Vec<String> = id
        .flagged
        .iter()
        .map(|f| format!("line {} ({:.2} mm)", f.line, f.deviation_mm))
        .collect();
    eprintln!(
        "outlier rule (beyond {:.3} mm) flags {} rows: {}",
        id.outlier_threshold_mm,
        lines.len(),
        lines.join(", ")
    );
    assert!(v.after.rms_mm <= 1.5, "held-out RMS {} mm", v.after.rms_mm);
    // The nominal model with a fitted anchor: ≈ 2.6 mm.
    assert!(
        (2.4..2.8).contains(&v.before.rms_mm),
        "nominal {}",
        v.before.rms_mm
    );
    // Row 950 (line 952) shows a nominal position 99 mm off, but its joints and L agree
    // with the rest: it must not look like an outlier.
    assert!(id.flagged.iter().all(|f| f.line != 952), "{lines:?}");

    // Refitting without the flagged rows (a contiguous stretch of the trajectory, where
    // the geometric model fits worst) is shown for comparison.
    let mut refit = opts;
    refit.outliers = OutlierPolicy::Refit;
    let r = identify(&robot, &fit, &refit).unwrap();
    let vr = validate(&robot, &r, &held).unwrap();
    eprintln!(
        "refit without {} flagged rows: held-out RMS of L {:.4} mm",
        r.flagged.len(),
        vr.after.rms_mm
    );
}

#[test]
fn robotcali_fit_is_refused_as_a_parameter_file() {
    // The weakest of the 23 identified directions have singular values 1e-5 of the
    // largest: the fit reaches 1.4 mm by giving the wrist metres of offsets. With the trust
    // checks on, no parameter file comes out of it.
    let Some((_, set)) = load("robotcali_fit_is_refused_as_a_parameter_file") else {
        return;
    };
    let robot = RobotModel::irb120();
    let fit = set.filtered(|i| i % 5 != 0);
    let mut opts = IdentifyOptions::free_tool([0.0; 3]);
    opts.outliers = OutlierPolicy::Keep;
    let e = identify(&robot, &fit, &opts).unwrap_err();
    eprintln!("RobotCali with trust checks: {e}");
    assert!(
        matches!(
            e,
            IdentifyError::Undetermined { .. } | IdentifyError::Implausible { .. }
        ),
        "{e}"
    );
    // By default outliers are refused, listing their lines.
    let e = identify(&robot, &fit, &IdentifyOptions::free_tool([0.0; 3])).unwrap_err();
    assert!(matches!(e, IdentifyError::Outliers { .. }), "{e}");
}

#[test]
fn robotcali_nominal_columns_are_not_read() {
    let Some((bytes, set)) = load("robotcali_nominal_columns_are_not_read") else {
        return;
    };
    // The same file with the nominal_* columns cut away (in memory) reads identically.
    let text = String::from_utf8(bytes).unwrap();
    let cut: String = text
        .lines()
        .map(|l| l.split(',').take(7).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    let without = MeasurementSet::parse(cut.as_bytes(), &RobotModel::irb120()).unwrap();
    assert_eq!(without.len(), set.len());
    for (a, b) in without.rows.iter().zip(&set.rows) {
        assert_eq!(a, b, "line {}", b.line);
    }
}
