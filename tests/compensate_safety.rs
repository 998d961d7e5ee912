//! Singular configurations and refusals of the compensation.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use abscomp::compensate::{Compensator, Mode, Refusal, Settings};
use abscomp::config::ParamFile;
use abscomp::kinematics::{ErrorParams, RobotModel};

fn params() -> ParamFile {
    ParamFile::from_parts(ErrorParams::paper_table_ii(), [0.0, 0.0, 17.8109])
}

fn compensator(settings: Settings) -> Compensator {
    Compensator::new(&RobotModel::irb120(), &params(), settings)
}

#[test]
fn wrist_singular_targets_are_compensated_in_position_with_small_corrections() {
    let c = compensator(Settings::default());
    for q in [
        [0.0; 6],
        [10.0, 20.0, -10.0, 30.0, 0.0, 15.0],
        [-45.0, 30.0, 20.0, -90.0, 0.3, 90.0],
    ] {
        let r = c
            .compensate(&q)
            .unwrap_or_else(|e| panic!("{q:?} refused: {e}"));
        assert!(
            r.residual_mm < 1e-6,
            "{q:?}: position residual {}",
            r.residual_mm
        );
        assert!(
            r.singular,
            "{q:?} is wrist singular: the fallback must be reported"
        );
        // No opposite q4/q6 swings: the correction stays of the size of the errors.
        let d4 = (r.q_deg[3] - q[3]).abs();
        let d6 = (r.q_deg[5] - q[5]).abs();
        assert!(d4 < 0.1 && d6 < 0.1, "{q:?}: q4 moved {d4}°, q6 {d6}°");
        assert!(r.max_correction_deg < 0.2, "{q:?}: {r:?}");
        // The orientation the singular Jacobian cannot reach is reported, and it is small.
        assert!(
            r.orientation_residual_rad.is_finite() && r.orientation_residual_rad < 2e-3,
            "{r:?}"
        );
    }
}

#[test]
fn away_from_singularities_pose_mode_leaves_no_orientation_residual() {
    let c = compensator(Settings::default());
    let r = c.compensate(&[30.0, 30.0, 30.0, 30.0, 30.0, 30.0]).unwrap();
    assert!(!r.singular);
    assert!(r.orientation_residual_rad < 1e-9, "{r:?}");
}

#[test]
fn a_correction_above_the_maximum_is_refused() {
    let settings = Settings {
        max_correction_deg: 0.01,
        ..Settings::default()
    };
    for mode in [Mode::Pose, Mode::Position, Mode::Paper] {
        let c = compensator(Settings { mode, ..settings });
        match c.compensate(&[42.0, 11.0, 45.0, 0.0, 26.0, 12.0]) {
            Err(Refusal::CorrectionTooLarge {
                correction_deg,
                max_deg,
                ..
            }) => {
                assert!(correction_deg.abs() > 0.01);
                assert_eq!(max_deg, 0.01);
            }
            other => panic!("{mode}: expected CorrectionTooLarge, got {other:?}"),
        }
    }
}

#[test]
fn a_target_at_a_joint_limit_whose_correction_crosses_it_is_refused() {
    let robot = RobotModel::irb120();
    let c = compensator(Settings::default());
    let base = [20.0, 15.0, 10.0, 30.0, 45.0, 60.0];
    let mut crossing = 0;
    let mut inward = 0;
    for joint in 0..6 {
        for (side, limit) in [
            (-1.0, robot.limits_deg[joint].0),
            (1.0, robot.limits_deg[joint].1),
        ] {
            // Learn the direction of this joint's correction a little inside the limit.
            let mut probe = base;
            probe[joint] = limit - side * 0.5;
            let Ok(inside) = c.compensate(&probe) else {
                continue;
            };
            let outward = (inside.q_deg[joint] - probe[joint]) * side > 1e-6;
            let mut q = base;
            q[joint] = limit;
            match c.compensate(&q) {
                Err(Refusal::LeavesLimits {
                    joint: j,
                    value_deg,
                    ..
                }) => {
                    assert!(
                        outward,
                        "joint {} refused at {limit} but corrects inward",
                        joint + 1
                    );
                    assert_eq!(j, joint + 1);
                    assert!((value_deg - limit) * side > 0.0);
                    crossing += 1;
                }
                Ok(r) => {
                    assert!(
                        !outward,
                        "joint {} at {limit}: {r:?} crosses the limit",
                        joint + 1
                    );
                    inward += 1;
                }
                Err(Refusal::CorrectionTooLarge { .. }) => {}
                Err(e) => panic!("joint {} at {limit}: unexpected {e}", joint + 1),
            }
        }
    }
    assert!(crossing >= 1, "no limit case was found to cross");
    assert!(inward >= 1, "no limit case was found to correct inward");
}

#[test]
fn a_target_outside_the_limits_is_refused_before_any_solve() {
    let c = compensator(Settings::default());
    let e = c.compensate(&[0.0, 0.0, 75.0, 0.0, 30.0, 0.0]).unwrap_err();
    assert!(
        matches!(e, Refusal::InputOutsideLimits { joint: 3, .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("joint 3"), "{e}");
}

#[test]
fn the_elbow_singularity_is_refused_not_traded_for_orientation() {
    // The IRB 120's arm is stretched at q3 = −90° + atan(70/302) ≈ −76.95°: the flange
    // cannot be corrected along the arm without a large motion. Pose mode must refuse
    // rather than tilt the wrist (which would move any longer tool).
    let q3 = -90.0 + (70.0f64 / 302.0).atan().to_degrees();
    let c = compensator(Settings::default());
    for dq3 in [0.0, 1.0] {
        let e = c
            .compensate(&[0.0, 0.0, q3 + dq3, 0.0, 30.0, 0.0])
            .unwrap_err();
        assert!(
            matches!(
                e,
                Refusal::CorrectionTooLarge { .. } | Refusal::NotConverged { .. }
            ),
            "{e:?}"
        );
    }
    // Well away from it the same pose compensates.
    assert!(c.compensate(&[0.0, 0.0, q3 + 40.0, 0.0, 30.0, 0.0]).is_ok());
}

#[test]
fn refusals_have_stable_codes_and_name_the_joint() {
    let e = Refusal::CorrectionTooLarge {
        joint: 4,
        correction_deg: 0.7,
        max_deg: 0.5,
    };
    assert_eq!(e.code(), "correction_too_large");
    assert!(e.to_string().contains("joint 4") && e.to_string().contains("0.5"));
}
