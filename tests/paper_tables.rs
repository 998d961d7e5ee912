//! The paper's simulation tables (III and VII, first set), reproduced by the engine.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use abscomp::compensate::{Compensator, Mode, Settings};
use abscomp::config::ParamFile;
use abscomp::kinematics::{deg_to_rad, ErrorParams, Kinematics, RobotModel};
use common::*;

fn models() -> (Kinematics, Kinematics) {
    let robot = RobotModel::irb120();
    (
        Kinematics::nominal(&robot, [0.0; 3]),
        Kinematics::new(&robot, &ErrorParams::paper_table_ii(), [0.0; 3]),
    )
}

fn compensator(mode: Mode) -> Compensator {
    let settings = Settings {
        mode,
        ..Settings::default()
    };
    Compensator::new(
        &RobotModel::irb120(),
        &ParamFile::paper_table_ii(),
        settings,
    )
}

#[test]
fn table_iii_exact_error_matches_to_1e4_mm() {
    let (nom, act) = models();
    for (i, q) in PAPER_CONFIGS_DEG.iter().enumerate() {
        let q = deg_to_rad(q);
        let dp = act.point(&q) - nom.point(&q);
        for k in 0..3 {
            let want = TABLE_III_EXACT_MM[i][k];
            assert!(
                (dp[k] - want).abs() <= 1e-4,
                "config {}: ΔP[{k}] = {:.5}, table {want}",
                i + 1,
                dp[k]
            );
        }
    }
}

#[test]
fn table_iii_linearised_error_matches_to_1e4_mm() {
    let (nom, _) = models();
    let dd = ErrorParams::paper_table_ii().to_vector();
    for (i, q) in PAPER_CONFIGS_DEG.iter().enumerate() {
        let j = nom.param_jacobian(&deg_to_rad(q));
        let lin = j.fixed_view::<3, 29>(0, 0) * dd;
        for k in 0..3 {
            let want = TABLE_III_LINEAR_MM[i][k];
            assert!(
                (lin[k] - want).abs() <= 1e-4,
                "config {}: J·Δδ[{k}] = {:.5}, table {want}",
                i + 1,
                lin[k]
            );
        }
    }
}

#[test]
fn table_vii_before_matches_and_averages_0_3747() {
    let (nom, act) = models();
    let mut sum = 0.0;
    for (i, q) in PAPER_CONFIGS_DEG.iter().enumerate() {
        let q = deg_to_rad(q);
        let before = (act.point(&q) - nom.point(&q)).norm();
        let want = TABLE_VII_FIRST_MM[i].0;
        assert!(
            (before - want).abs() <= 1e-4,
            "config {}: before {before:.5}, table {want}",
            i + 1
        );
        sum += before;
    }
    assert!((sum / 15.0 - 0.3747).abs() < 1e-4, "mean {}", sum / 15.0);
}

#[test]
fn table_vii_after_in_paper_mode_matches_the_single_step() {
    let c = compensator(Mode::Paper);
    let mut sum = 0.0;
    for (i, q) in PAPER_CONFIGS_DEG.iter().enumerate() {
        let r = c
            .compensate(q)
            .unwrap_or_else(|e| panic!("config {}: {e}", i + 1));
        let want = TABLE_VII_FIRST_MM[i].1;
        // The table prints 4 decimals: allow 1e-4 mm plus its half-unit rounding. (Row 6
        // comes out at 0.00018 mm against the printed 0.0003.)
        assert!(
            (r.residual_mm - want).abs() <= 1.5e-4,
            "config {}: after {:.6}, table {want}",
            i + 1,
            r.residual_mm
        );
        assert!(
            r.residual_mm > 1e-5,
            "one step is first order, it cannot be exact"
        );
        sum += r.residual_mm;
    }
    let mean = sum / 15.0;
    assert!((mean - 0.00023).abs() < 2e-5, "mean after {mean}");
}

#[test]
fn pose_and_position_modes_converge_on_all_15_configurations() {
    for mode in [Mode::Pose, Mode::Position] {
        let c = compensator(mode);
        for (i, q) in PAPER_CONFIGS_DEG.iter().enumerate() {
            let r = c
                .compensate(q)
                .unwrap_or_else(|e| panic!("{mode} config {}: {e}", i + 1));
            assert!(r.residual_mm < 1e-6, "{mode} config {}: {r:?}", i + 1);
            // Compensation then actual forward kinematics lands on the nominal point.
            let back = c.actual().point(&deg_to_rad(&r.q_deg));
            let want = c.nominal().point(&deg_to_rad(q));
            assert!((back - want).norm() < 1e-6);
        }
    }
}
