//! Data sets that cannot support an identification are refused with a clear reason.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use abscomp::identify::plan::{random_poses, PoseSpace};
use abscomp::identify::simulate::simulate_points;
use abscomp::identify::tool_offset::{tool_offset, ToolOffsetError};
use abscomp::identify::{
    identify, validate, IdentifyError, IdentifyOptions, Kind, MeasurementError, MeasurementSet,
};
use abscomp::kinematics::{ErrorParams, Kinematics, RobotModel};
use abscomp::sim::{Rng, Tracker};

const TOOL: [f64; 3] = [0.0, 0.0, 17.8109];

fn truth() -> Kinematics {
    Kinematics::new(&RobotModel::irb120(), &ErrorParams::paper_table_ii(), TOOL)
}

fn random(n: usize, seed: u64) -> Vec<[f64; 6]> {
    random_poses(
        &RobotModel::irb120(),
        &PoseSpace::new(TOOL),
        n,
        &mut Rng::new(seed),
    )
    .unwrap()
}

#[test]
fn three_poses_are_too_few() {
    let set = simulate_points(&truth(), &random(3, 1), &mut Tracker::new(0.01, 1));
    let e = identify(
        &RobotModel::irb120(),
        &set,
        &IdentifyOptions::with_tool(TOOL),
    )
    .unwrap_err();
    let IdentifyError::TooFewPoses {
        poses,
        rows,
        structural_rank,
        min_poses,
        ..
    } = &e
    else {
        panic!("{e}")
    };
    assert_eq!((*poses, *rows), (3, 9));
    assert_eq!(*structural_rank, 23);
    assert!(*min_poses > 3);
    assert!(e.to_string().contains("too few poses"), "{e}");
}

#[test]
fn a_nan_row_is_refused_with_its_line() {
    let set = simulate_points(&truth(), &random(20, 2), &mut Tracker::new(0.01, 1));
    let mut text = set.to_csv();
    text = text.replacen('\n', "\n0,10,20,30,40,50,NaN,1,2\n", 1);
    let e = MeasurementSet::parse(text.as_bytes(), &RobotModel::irb120()).unwrap_err();
    let MeasurementError::BadRows { rows } = &e else {
        panic!("{e}")
    };
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].line, 2, "{e}");
    assert!(e.to_string().contains("x = `NaN` is not finite"), "{e}");
}

#[test]
fn poses_all_near_one_configuration_are_refused() {
    let mut rng = Rng::new(4);
    let centre = [20.0, 15.0, 10.0, 30.0, 45.0, 60.0];
    let poses: Vec<[f64; 6]> = (0..40)
        .map(|_| centre.map(|c| c + rng.range(-0.5, 0.5)))
        .collect();
    let set = simulate_points(&truth(), &poses, &mut Tracker::new(0.01, 1));
    let e = identify(
        &RobotModel::irb120(),
        &set,
        &IdentifyOptions::with_tool(TOOL),
    )
    .unwrap_err();
    // The rank is complete, but the directions a small spread sees least come with
    // deviations of metres: refused, naming the direction.
    assert!(matches!(e, IdentifyError::Undetermined { .. }), "{e}");
    assert!(
        e.to_string().contains("cannot support identification"),
        "{e}"
    );
}

#[test]
fn a_validation_set_of_the_other_kind_is_refused() {
    use abscomp::identify::simulate::{simulate_distances, DEFAULT_ANCHOR};
    let robot = RobotModel::irb120();
    let set = simulate_points(&truth(), &random(40, 5), &mut Tracker::new(0.01, 1));
    let id = identify(&robot, &set, &IdentifyOptions::with_tool(TOOL)).unwrap();
    let other = simulate_distances(
        &truth(),
        &random(10, 6),
        &DEFAULT_ANCHOR,
        &mut Tracker::new(0.0, 1),
    );
    assert_eq!(other.kind, Kind::Distances);
    let e = validate(&robot, &id, &other).unwrap_err();
    assert!(e.to_string().contains("distances"), "{e}");
    assert_eq!(
        tool_offset(&robot, &other, [0.0, 0.0]).unwrap_err(),
        ToolOffsetError::NotPoints
    );
}

#[test]
fn a_wrist_that_never_moves_is_refused_as_poor_data() {
    let poses: Vec<[f64; 6]> = random(40, 7)
        .into_iter()
        .map(|q| [q[0], q[1], q[2], 10.0, 45.0, 30.0])
        .collect();
    let set = simulate_points(&truth(), &poses, &mut Tracker::new(0.01, 1));
    let e = identify(
        &RobotModel::irb120(),
        &set,
        &IdentifyOptions::with_tool(TOOL),
    )
    .unwrap_err();
    let IdentifyError::PoorData {
        rank,
        structural_rank,
        ..
    } = &e
    else {
        panic!("{e}")
    };
    assert!(rank < structural_rank, "{e}");
    assert!(
        e.to_string().contains("cannot support identification"),
        "{e}"
    );
}

#[test]
fn a_fifth_of_the_rows_beyond_the_rule_is_the_model_not_the_rows() {
    use abscomp::identify::outliers::OutlierPolicy;
    use abscomp::identify::Observed;
    let mut set = simulate_points(&truth(), &random(50, 8), &mut Tracker::new(0.01, 1));
    for m in set.rows.iter_mut().step_by(5) {
        if let Observed::Point(p) = &mut m.observed {
            p[1] += 2.0;
        }
    }
    let mut opts = IdentifyOptions::with_tool(TOOL);
    opts.outliers = OutlierPolicy::Refit;
    let e = identify(&RobotModel::irb120(), &set, &opts).unwrap_err();
    assert!(
        matches!(
            e,
            IdentifyError::TooManyOutliers {
                flagged: 10,
                poses: 50,
                ..
            }
        ),
        "{e}"
    );
}
