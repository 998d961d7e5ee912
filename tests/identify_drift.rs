//! Drift against robot error on simulated data: a slow random walk of 0.5 mm over the
//! session (standard deviation on the last row, per axis for points, on L for distances)
//! on top of σ = 0.01 mm tracker noise, against the same data without it.
//!
//! The poses are random and measured in random order, as a planned set is; the truth is the
//! paper's Table II with Δd_6 = Δθ_6 = 0 and the tool is given (see identify_simulated.rs).
//! Every fit keeps flagged rows (`--outliers keep`): a walk of this size can push the first
//! or last rows past the outlier rule, and the comparisons need every fit to see the same
//! rows.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use abscomp::config::{Anchor, ParamFile};
use abscomp::identify::outliers::OutlierPolicy;
use abscomp::identify::plan::{random_poses, PoseSpace};
use abscomp::identify::simulate::{add_random_walk_drift, simulate_distances, simulate_points};
use abscomp::identify::{
    holdout, identify, report, Holdout, Identified, IdentifyOptions, Kind, MeasurementSet,
    Observed, Provenance, Trained,
};
use abscomp::kinematics::{deg_to_rad, ErrorParams, Kinematics, RobotModel};
use abscomp::sim::{Rng, Tracker};

const SIGMA_MM: f64 = 0.01;
const DRIFT_MM: f64 = 0.5;
/// The paper's SMR offset, for points.
const PAPER_TOOL: [f64; 3] = [0.0, 0.0, 17.8109];
/// A nest off the z6 axis, for distances (as identify_simulated.rs).
const OFF_AXIS_TOOL: [f64; 3] = [25.0, -15.0, 60.0];
const ANCHOR: Anchor = Anchor {
    x_mm: 250.0,
    y_mm: -550.0,
    z_mm: 350.0,
    length_offset_mm: 12.5,
};

fn truth_errors() -> ErrorParams {
    let mut e = ErrorParams::paper_table_ii();
    e.dd_mm[6] = 0.0;
    e.dtheta_rad[6] = 0.0;
    e
}

fn tool(kind: Kind) -> [f64; 3] {
    match kind {
        Kind::Points => PAPER_TOOL,
        Kind::Distances => OFF_AXIS_TOOL,
    }
}

fn poses(kind: Kind, n: usize, seed: u64) -> Vec<[f64; 6]> {
    random_poses(
        &RobotModel::irb120(),
        &PoseSpace::new(tool(kind)),
        n,
        &mut Rng::new(seed),
    )
    .unwrap()
}

fn options(kind: Kind) -> IdentifyOptions {
    let mut o = IdentifyOptions::with_tool(tool(kind));
    o.outliers = OutlierPolicy::Keep;
    o
}

fn simulate(
    truth: &Kinematics,
    kind: Kind,
    q: &[[f64; 6]],
    sigma_mm: f64,
    seed: u64,
) -> MeasurementSet {
    let mut tracker = Tracker::new(sigma_mm, seed);
    match kind {
        Kind::Points => simulate_points(truth, q, &mut tracker),
        Kind::Distances => simulate_distances(truth, q, &ANCHOR, &mut tracker),
    }
}

/// One seed of one kind: the same noisy data without drift, with the drift, and with only
/// the drift's mean added.
struct Case {
    kind: Kind,
    truth: Kinematics,
    clean: MeasurementSet,
    drifted: MeasurementSet,
    shifted: MeasurementSet,
    /// Mean of the drift (per axis; distances in `[0]`), mm.
    mean_mm: [f64; 3],
    /// Per-pose RMS of the drift about its mean (3-D for points), mm.
    spread_mm: f64,
}

fn case(kind: Kind, seed: u64) -> Case {
    let robot = RobotModel::irb120();
    let truth = Kinematics::new(&robot, &truth_errors(), tool(kind));
    let n = match kind {
        Kind::Points => 100,
        Kind::Distances => 250,
    };
    let q = poses(kind, n, 100 + seed);
    let clean = simulate(&truth, kind, &q, SIGMA_MM, seed);
    let mut drifted = clean.clone();
    let drift = add_random_walk_drift(&mut drifted, DRIFT_MM, &mut Rng::new(1000 + seed));
    let rows = drift.len() as f64;
    let mean_mm: [f64; 3] = std::array::from_fn(|k| drift.iter().map(|d| d[k]).sum::<f64>() / rows);
    let spread_mm = (drift
        .iter()
        .map(|d| (0..3).map(|k| (d[k] - mean_mm[k]).powi(2)).sum::<f64>())
        .sum::<f64>()
        / rows)
        .sqrt();
    let mut shifted = clean.clone();
    for m in &mut shifted.rows {
        match &mut m.observed {
            Observed::Point(p) => (0..3).for_each(|k| p[k] += mean_mm[k]),
            Observed::Length(l) => *l += mean_mm[0],
        }
    }
    Case {
        kind,
        truth,
        clean,
        drifted,
        shifted,
        mean_mm,
        spread_mm,
    }
}

fn kinds_and_seeds() -> impl Iterator<Item = (Kind, u64)> {
    [Kind::Points, Kind::Distances]
        .into_iter()
        .flat_map(|k| (1..=4).map(move |s| (k, s)))
}

/// What the identified model predicts at `q` (the point, or the distance with its anchor)
/// minus what the true robot gives without noise or drift.
fn prediction_errors(id: &Identified, c: &Case, q: &[[f64; 6]]) -> Vec<f64> {
    let robot = RobotModel::irb120();
    let kin = Kinematics::new(&robot, &id.errors, id.tool_mm);
    let truth = simulate(&c.truth, c.kind, q, 0.0, 0);
    let predicted = match (c.kind, id.anchor) {
        (Kind::Distances, Some(a)) => simulate_distances(&kin, q, &a, &mut Tracker::new(0.0, 0)),
        _ => simulate_points(&kin, q, &mut Tracker::new(0.0, 0)),
    };
    predicted
        .rows
        .iter()
        .zip(&truth.rows)
        .map(|(p, t)| match (p.observed, t.observed) {
            (Observed::Point(a), Observed::Point(b)) => {
                (nalgebra::Vector3::from(a) - nalgebra::Vector3::from(b)).norm()
            }
            (Observed::Length(a), Observed::Length(b)) => a - b,
            _ => panic!("one kind"),
        })
        .collect()
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn a_slow_drift_fires_the_warning_and_the_same_data_without_it_do_not() {
    let robot = RobotModel::irb120();
    for (kind, seed) in kinds_and_seeds() {
        let c = case(kind, seed);
        let clean = identify(&robot, &c.clean, &options(kind)).unwrap();
        let drifted = identify(&robot, &c.drifted, &options(kind)).unwrap();
        let (dc, dd) = (&clean.drift, &drifted.drift);
        eprintln!(
            "{kind} seed {seed}: without drift lag-1 {:+.3}, share {:.2}; with drift lag-1 {:+.3}, \
             share {:.2}, drift {:.4} mm of {:.4} mm RMS (true spread {:.4} mm per component)",
            dc.lag1,
            dc.share,
            dd.lag1,
            dd.share,
            dd.drift_rms_mm,
            dd.residual_rms_mm,
            c.spread_mm / (kind.residuals_per_pose() as f64).sqrt()
        );
        assert!(!dc.warning && dc.lag1.abs() < 0.3, "{kind} {seed}: {dc:?}");
        assert!(
            clean.warnings.iter().all(|w| !w.contains("drift")),
            "{:?}",
            clean.warnings
        );
        assert!(dd.warning && dd.lag1 > 0.6, "{kind} {seed}: {dd:?}");
        // The figure of how much is drift: the true spread per residual component, less
        // what the fit's own parameters absorbed and the window missed.
        let per_component = c.spread_mm / (kind.residuals_per_pose() as f64).sqrt();
        assert!(
            (0.5 * per_component..1.2 * per_component).contains(&dd.drift_rms_mm),
            "{kind} {seed}: drift figure {} mm, true {per_component} mm",
            dd.drift_rms_mm
        );
        let text = report::text(&drifted, None);
        for want in [
            "drift with the measurement order",
            "warm-up",
            "fixture",
            "temperature",
            "cannot remove drift",
            &format!("{:.4} mm of the", dd.drift_rms_mm),
        ] {
            assert!(text.contains(want), "{want} missing:\n{text}");
        }
        assert!(report::text(&clean, None).contains("no drift found"));
        // Part of [identification], and it survives the round trip.
        let file = drifted.param_file(&robot, &Provenance::default());
        let back = ParamFile::from_bytes(file.to_toml_string().as_bytes(), "p.toml").unwrap();
        let meta = back.identification.unwrap();
        assert_eq!(meta.drift_warning, Some(true));
        assert_eq!(meta.drift_lag1, Some(dd.lag1));
        assert_eq!(meta.drift_rms_mm, Some(dd.drift_rms_mm));
        assert_eq!(meta.drift_window_rows, Some(dd.window_rows as u64));
    }
}

#[test]
fn the_drift_moves_the_model_little_beyond_what_its_mean_explains() {
    // Three fits of the same noisy data: without drift, with it, and with only its mean
    // added. What the mean explains is the difference between the first and the third (a
    // constant offset the frame {m} or the length offset takes up, in part or whole). What
    // the drift's variation adds on top is its leak into the identified combinations: a
    // series unrelated to the poses leaks about √(p/m) of its RMS into p combinations of m
    // residual rows (0.29 for 25 of 300, 0.33 for 27 of 250). The bound is twice that.
    let robot = RobotModel::irb120();
    for (kind, seed) in kinds_and_seeds() {
        let c = case(kind, seed);
        let opts = options(kind);
        let clean = identify(&robot, &c.clean, &opts).unwrap();
        let drifted = identify(&robot, &c.drifted, &opts).unwrap();
        let shifted = identify(&robot, &c.shifted, &opts).unwrap();
        let check = poses(kind, 200, 4242);
        let e_clean = prediction_errors(&clean, &c, &check);
        let e_drift = prediction_errors(&drifted, &c, &check);
        let e_mean = prediction_errors(&shifted, &c, &check);
        // For points, compare predicted points; for distances, predicted lengths.
        let robot_kin = |id: &Identified| Kinematics::new(&robot, &id.errors, id.tool_mm);
        let moved: Vec<f64> = match kind {
            Kind::Points => check
                .iter()
                .map(|q| {
                    let q = deg_to_rad(q);
                    (robot_kin(&drifted).point(&q) - robot_kin(&shifted).point(&q)).norm()
                })
                .collect(),
            Kind::Distances => e_drift.iter().zip(&e_mean).map(|(a, b)| a - b).collect(),
        };
        let p = drifted.analysis.rank as f64;
        let m = (c.drifted.len() * kind.residuals_per_pose()) as f64;
        let bound = 2.0 * (p / m).sqrt() * c.spread_mm;
        eprintln!(
            "{kind} seed {seed}: prediction RMS without drift {:.4} mm, with its mean only {:.4} mm, \
             with the drift {:.4} mm; drift − mean-only {:.4} mm (bound {bound:.4}, drift mean {:?} mm, \
             spread {:.4} mm)",
            rms(&e_clean),
            rms(&e_mean),
            rms(&e_drift),
            rms(&moved),
            c.mean_mm.map(|v| (v * 1000.0).round() / 1000.0),
            c.spread_mm
        );
        // The baseline is good, so the comparison means something.
        assert!(rms(&e_clean) < 0.03, "{kind} {seed}: {}", rms(&e_clean));
        assert!(
            rms(&moved) <= bound,
            "{kind} {seed}: the drift moved the model {} mm beyond its mean, bound {bound}",
            rms(&moved)
        );
        assert!(
            rms(&e_drift) <= rms(&e_mean) + bound,
            "{kind} {seed}: {} vs {} + {bound}",
            rms(&e_drift),
            rms(&e_mean)
        );
    }
}

#[test]
fn blocked_validation_reports_the_drift_and_only_the_noise_without_it() {
    let robot = RobotModel::irb120();
    for (kind, seed) in kinds_and_seeds() {
        let c = case(kind, seed);
        let opts = options(kind);
        let fit = |t: &MeasurementSet| identify(&robot, t, &opts).map(|id| Trained::from(&id));
        let with = holdout(&robot, &c.drifted, Holdout::Blocks(5), fit).unwrap();
        let without = holdout(&robot, &c.clean, Holdout::Blocks(5), fit).unwrap();
        let blocks: Vec<String> = with
            .parts
            .iter()
            .map(|p| format!("{:.3}", p.outcome.as_ref().unwrap().1.rms_mm))
            .collect();
        let (w, wo) = (with.mean_rms_mm().unwrap(), without.mean_rms_mm().unwrap());
        eprintln!(
            "{kind} seed {seed}: blocks:5 with drift [{}] mean {w:.4} mm (drift spread {:.4} mm), \
             without {wo:.4} mm",
            blocks.join(", "),
            c.spread_mm
        );
        assert_eq!(with.parts.len(), 5);
        assert_eq!(with.refused(), 0);
        assert_eq!(
            with.parts.iter().map(|p| p.poses).sum::<usize>(),
            c.drifted.len()
        );
        // Each block is predicted by the other blocks' drift level: its error is of the
        // drift's size, not of the noise.
        assert!(
            (0.7 * c.spread_mm..2.0 * c.spread_mm).contains(&w),
            "{kind} {seed}: blocked RMS {w} mm, drift spread {} mm",
            c.spread_mm
        );
        // Without drift, about the noise (per pose: √3 σ for a point, σ for a length).
        let noise = SIGMA_MM * (kind.residuals_per_pose() as f64).sqrt();
        assert!(wo < 2.0 * noise, "{kind} {seed}: {wo} mm");
        assert!(w > 5.0 * wo, "{kind} {seed}: {w} vs {wo}");
    }
}

fn abscomp(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_abscomp"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_cli_reports_drift_and_both_hold_outs_and_records_them_in_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let c = case(Kind::Points, 1);
    std::fs::write(d.join("drift.csv"), c.drifted.to_csv()).unwrap();
    let base = [
        "identify",
        "--measurements",
        "drift.csv",
        "--tool",
        "0,0,17.8109",
        "--outliers",
        "keep",
        "--out",
        "p.toml",
    ];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        let out = abscomp(d, &args);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let report = run(&["--holdout", "blocks:5"]);
    for want in [
        "residuals in measurement order (100 rows",
        "DRIFT",
        "drift with the measurement order",
        "hold-out validation --holdout blocks:5",
        "mean of the 5 parts' RMS",
        "     5        81–100        82–101",
    ] {
        assert!(report.contains(want), "{want} missing:\n{report}");
    }
    let p = ParamFile::load(&d.join("p.toml")).unwrap();
    let meta = p.identification.unwrap();
    assert_eq!(meta.drift_warning, Some(true));
    assert_eq!(meta.holdout.as_deref(), Some("blocks:5"));
    let h = meta.holdout_rms_mm.unwrap();
    assert!(
        report.contains(&format!("after {h:.4} mm")),
        "{h}\n{report}"
    );

    let report = run(&["--holdout", "every:5"]);
    assert!(
        report.contains("1 row in 5 (rows 1, 6, 11, …)") && report.contains("flatters the fit"),
        "{report}"
    );

    let out = abscomp(d, &["identify", "--help"]);
    let help = String::from_utf8(out.stdout).unwrap();
    assert!(
        help.contains("blocks:K") && help.contains("every:N flatters a fit"),
        "{help}"
    );
    for bad in ["blocks:1", "every", "folds:3"] {
        let args: Vec<&str> = base.iter().copied().chain(["--holdout", bad]).collect();
        let out = abscomp(d, &args);
        assert!(!out.status.success(), "{bad}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("blocks:K or every:N"));
    }
    // More blocks than the rows can fill: refused before any file is written.
    std::fs::remove_file(d.join("p.toml")).unwrap();
    let args: Vec<&str> = base
        .iter()
        .copied()
        .chain(["--holdout", "blocks:60"])
        .collect();
    let out = abscomp(d, &args);
    assert!(!out.status.success() && !d.join("p.toml").exists());
    assert!(String::from_utf8_lossy(&out.stderr).contains("blocks:60"));
}

#[test]
fn a_parameter_file_without_the_drift_keys_still_loads() {
    let text = "[errors]\n\
        da_mm = [0, 0, 0, 0, 0, 0, 0]\n\
        dd_mm = [0, 0, 0, 0, 0, 0, 0]\n\
        dalpha_rad = [0, 0, 0, 0, 0, 0, 0]\n\
        dtheta_rad = [0, 0, 0, 0, 0, 0, 0]\n\
        dbeta_rad = 0\n\
        [identification]\n\
        poses = 30\n\
        rank = 21\n\
        residual_rms_mm = 0.01\n";
    let p = ParamFile::from_bytes(text.as_bytes(), "old.toml").unwrap();
    let meta = p.identification.unwrap();
    assert_eq!(meta.poses, Some(30));
    assert_eq!(
        (meta.drift_lag1, meta.drift_warning, meta.holdout),
        (None, None, None)
    );
    // And a misspelt key is still refused.
    let bad = text.replace("rank = 21", "drift_lag = 0.9");
    assert!(ParamFile::from_bytes(bad.as_bytes(), "bad.toml").is_err());
}

#[test]
fn the_hold_out_uses_the_rows_the_fit_used() {
    // With --outliers refit, the rows left out of the fit stay out of the hold-out too.
    let robot = RobotModel::irb120();
    let c = case(Kind::Points, 2);
    let mut set = c.clean.clone();
    for i in [7, 63] {
        if let Observed::Point(p) = &mut set.rows[i].observed {
            p[1] += 3.0;
        }
        set.rows[i].line = 1000 + i as u64;
    }
    let mut opts = IdentifyOptions::with_tool(PAPER_TOOL);
    opts.outliers = OutlierPolicy::Refit;
    let id = identify(&robot, &set, &opts).unwrap();
    let used = id.used_rows(&set);
    assert_eq!(used.len(), set.len() - 2);
    assert!(used.rows.iter().all(|m| m.line < 1000));
    opts.outliers = OutlierPolicy::Keep;
    let kept = identify(&robot, &set, &opts).unwrap();
    assert_eq!(kept.used_rows(&set).len(), set.len());
}
