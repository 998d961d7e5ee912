//! Identification on real measurements: 1042 draw-wire distances of an ABB IRB 120 (the
//! public RobotCali set, read from `shared/`; skipped when it is not there).
//!
//! Every 5th row (0, 5, 10, … counted from 0) is held out; the rest are fitted with a free
//! tool (the data's tool is unknown). The `nominal_*` columns are the controller's display,
//! not measurements, and are never read. The last test looks at the residuals in the order
//! the rows were measured (drift), and validates on contiguous blocks.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use abscomp::identify::drift::diagnose;
use abscomp::identify::model::MeasurementModel;
use abscomp::identify::outliers::OutlierPolicy;
use abscomp::identify::{
    holdout, identify, nominal_unknowns, validate, Holdout, HoldoutReport, IdentifyError,
    IdentifyOptions, MeasurementSet, Trained,
};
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

fn parts(h: &HoldoutReport) -> String {
    h.parts
        .iter()
        .map(|p| match &p.outcome {
            Ok((_, after)) => format!("{:.3}", after.rms_mm),
            Err(e) => format!("refused ({e})"),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[test]
fn robotcali_residuals_drift_and_blocks_show_what_every_5th_row_hides() {
    let Some((_, set)) = load("robotcali_residuals_drift_and_blocks_show_what_every_5th_row_hides")
    else {
        return;
    };
    let robot = RobotModel::irb120();
    // The plausible fit the pipeline makes of these data today: the nominal model with the
    // anchor and length offset fitted (zero errors, zero tool). A bounded fit of the errors
    // (issue 16) would be judged the same way.
    let x0 = nominal_unknowns(&robot, &set, [0.0; 3]).unwrap();
    let model = MeasurementModel::new(&robot, &set);
    let q: Vec<[f64; 6]> = set.rows.iter().map(|m| m.q_deg).collect();
    let d = diagnose(&model.residuals(&x0), 1, &q);
    eprintln!(
        "RobotCali, nominal + anchor on all {} rows: residual RMS {:.4} mm, lag-1 {:.3}, the mean \
         of {} neighbouring rows explains {:.0} % ({:.4} mm drift, {:.4} mm left); nearest \
         configurations at other times (median {:.1}° away) correlate {:.3}",
        d.rows,
        d.residual_rms_mm,
        d.lag1,
        d.window_rows,
        100.0 * d.share,
        d.drift_rms_mm,
        d.remaining_rms_mm,
        d.neighbour_median_deg,
        d.neighbour_correlation
    );
    eprintln!("warning: {}", d.warning_text().unwrap_or_default());
    assert!(d.warning && d.lag1 > 0.8, "{d:?}");
    assert!(d.drift_rms_mm > 0.5 * d.residual_rms_mm, "{d:?}");
    // Drift, not robot error: configurations a few degrees away, measured at other times,
    // do not share the residuals.
    assert!(
        d.neighbour_correlation < 0.3 && d.neighbour_median_deg < 15.0,
        "{d:?}"
    );

    let nominal = |t: &MeasurementSet| {
        nominal_unknowns(&robot, t, [0.0; 3]).map(|x| Trained {
            nominal_x: x.clone(),
            x,
        })
    };
    let blocks = holdout(&robot, &set, Holdout::Blocks(5), nominal).unwrap();
    let every = holdout(&robot, &set, Holdout::Every(5), nominal).unwrap();
    let (b, e) = (blocks.mean_rms_mm().unwrap(), every.mean_rms_mm().unwrap());
    eprintln!(
        "RobotCali, nominal + anchor: blocks:5 RMS of L [{}] mean {b:.4} mm; every:5 {e:.4} mm",
        parts(&blocks)
    );
    assert_eq!(blocks.refused(), 0);
    assert!(b > e, "blocks {b} vs every:5 {e}");

    // The study fit (absurd parameters, trust checks off) learns the drift from the
    // neighbours of every 5th row, and looks good on them; on blocks it does not.
    let mut opts = IdentifyOptions::free_tool([0.0; 3]);
    opts.outliers = OutlierPolicy::Keep;
    opts.trust_checks = false;
    let id = identify(&robot, &set, &opts).unwrap();
    assert!(id.drift.warning, "{:?}", id.drift);
    assert!(id
        .warnings
        .iter()
        .any(|w| w.contains("drift with the measurement order")));
    let fit = |t: &MeasurementSet| identify(&robot, t, &opts).map(|id| Trained::from(&id));
    let sb = holdout(&robot, &set, Holdout::Blocks(5), fit).unwrap();
    let se = holdout(&robot, &set, Holdout::Every(5), fit).unwrap();
    let (sb_mm, se_mm) = (sb.mean_rms_mm().unwrap(), se.mean_rms_mm().unwrap());
    eprintln!(
        "RobotCali, study fit (residual RMS {:.4} mm, lag-1 {:.3}, drift {:.4} mm): every:5 \
         {se_mm:.4} mm, blocks:5 [{}] mean {sb_mm:.4} mm",
        id.residual_rms_mm,
        id.drift.lag1,
        id.drift.drift_rms_mm,
        parts(&sb)
    );
    assert!(se_mm <= 1.5, "every:5 {se_mm}");
    assert!(sb_mm > 1.5 * se_mm, "blocks {sb_mm} vs every:5 {se_mm}");
}
