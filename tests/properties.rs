//! Property tests of the engine's mathematical invariants.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use proptest::prelude::*;

use abscomp::compensate::{rotation_error, Compensator, Settings};
use abscomp::config::ParamFile;
use abscomp::kinematics::{ErrorParams, ErrorVector, Kinematics, RobotModel, N_PARAM_COLS};

/// Joint angles (rad) inside the IRB 120 limits.
fn joints() -> impl Strategy<Value = [f64; 6]> {
    let r = RobotModel::irb120();
    let l = r
        .limits_deg
        .map(|(lo, hi)| (lo.to_radians(), hi.to_radians()));
    (
        l[0].0..l[0].1,
        l[1].0..l[1].1,
        l[2].0..l[2].1,
        l[3].0..l[3].1,
        l[4].0..l[4].1,
        l[5].0..l[5].1,
    )
        .prop_map(|(a, b, c, d, e, f)| [a, b, c, d, e, f])
}

/// Joint angles in degrees, inside the limits and away from the wrist (|q5| ≥ 20°), elbow
/// (q3 ≈ −77°) and shoulder (wrist centre on axis 1) singularities, where the exact pose is reachable with a small correction.
fn regular_joints_deg() -> impl Strategy<Value = [f64; 6]> {
    (
        -160.0..160.0f64,
        -80.0..80.0f64,
        -60.0..60.0f64,
        -150.0..150.0f64,
        prop_oneof![-115.0..-20.0f64, 20.0..115.0f64],
        -300.0..300.0f64,
    )
        .prop_map(|(a, b, c, d, e, f)| [a, b, c, d, e, f])
        .prop_filter("wrist centre near axis 1 (shoulder singularity)", |q| {
            let k = Kinematics::nominal(&RobotModel::irb120(), [0.0; 3]);
            let wc = k.frames(&q.map(f64::to_radians)).after[4].pos;
            wc.x.hypot(wc.y) > 100.0
        })
}

/// Errors of the Table II magnitude, each scaled by a factor in [-1, 1].
fn errors() -> impl Strategy<Value = ErrorParams> {
    proptest::collection::vec(-1.0..1.0f64, 29).prop_map(|s| {
        let t = ErrorParams::paper_table_ii().to_vector();
        ErrorParams::from_vector(&ErrorVector::from_iterator(
            t.iter().zip(s).map(|(v, k)| v * k),
        ))
    })
}

fn tool() -> impl Strategy<Value = [f64; 3]> {
    (-50.0..50.0f64, -50.0..50.0f64, 0.0..150.0f64).prop_map(|(x, y, z)| [x, y, z])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn zero_errors_give_the_nominal_model(q in joints(), t in tool()) {
        let robot = RobotModel::irb120();
        let a = Kinematics::new(&robot, &ErrorParams::zero(), t);
        let n = Kinematics::nominal(&robot, t);
        prop_assert_eq!(a.point(&q), n.point(&q));
    }

    #[test]
    fn zero_errors_give_zero_correction(q in regular_joints_deg()) {
        let robot = RobotModel::irb120();
        let c = Compensator::new(&robot, &ParamFile::from_parts(ErrorParams::zero(), [0.0, 0.0, 17.8]), Settings::default());
        let r = c.compensate(&q).unwrap();
        prop_assert_eq!(r.q_deg.map(|v| (v * 1e9).round()), q.map(|v| (v * 1e9).round()));
        prop_assert!(r.max_correction_deg < 1e-12);
        prop_assert!(r.residual_mm < 1e-9);
    }

    #[test]
    fn flange_jacobian_matches_central_differences(q in joints(), e in errors()) {
        let k = Kinematics::new(&RobotModel::irb120(), &e, [0.0; 3]);
        let j = k.flange_jacobian(&q);
        let h = 1e-6;
        for c in 0..6 {
            let mut qp = q;
            let mut qm = q;
            qp[c] += h;
            qm[c] -= h;
            let fp = k.flange_frame(&qp);
            let fm = k.flange_frame(&qm);
            let dv = (fp.pos - fm.pos) / (2.0 * h);
            let dw = rotation_error(&fp.rot, &fm.rot) / (2.0 * h);
            for r in 0..3 {
                prop_assert!((j[(r, c)] - dv[r]).abs() < 1e-4, "v[{}] col {}: {} vs {}", r, c, j[(r, c)], dv[r]);
                prop_assert!((j[(r + 3, c)] - dw[r]).abs() < 1e-7, "w[{}] col {}: {} vs {}", r, c, j[(r + 3, c)], dw[r]);
            }
        }
    }

    #[test]
    fn point_jacobian_matches_central_differences(q in joints(), e in errors(), t in tool()) {
        let k = Kinematics::new(&RobotModel::irb120(), &e, t);
        let j = k.point_jacobian(&q);
        let h = 1e-6;
        for c in 0..6 {
            let mut qp = q;
            let mut qm = q;
            qp[c] += h;
            qm[c] -= h;
            let d = (k.point(&qp) - k.point(&qm)) / (2.0 * h);
            for r in 0..3 {
                prop_assert!((j[(r, c)] - d[r]).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn param_jacobian_matches_central_differences(q in joints(), e in errors(), t in tool()) {
        let robot = RobotModel::irb120();
        let j = Kinematics::new(&robot, &e, t).param_jacobian(&q);
        let h = 1e-6;
        for c in 0..N_PARAM_COLS {
            let eval = |s: f64| {
                let mut v = e.to_vector();
                let mut tt = t;
                if c < 29 { v[c] += s } else { tt[c - 29] += s }
                Kinematics::new(&robot, &ErrorParams::from_vector(&v), tt).point(&q)
            };
            let d = (eval(h) - eval(-h)) / (2.0 * h);
            for r in 0..3 {
                prop_assert!((j[(r, c)] - d[r]).abs() < 1e-4, "col {}: {} vs {}", c, j[(r, c)], d[r]);
            }
        }
    }

    #[test]
    fn compensation_then_actual_kinematics_returns_the_nominal_pose(q in regular_joints_deg(), e in errors(), t in tool()) {
        let robot = RobotModel::irb120();
        let c = Compensator::new(&robot, &ParamFile::from_parts(e, t), Settings::default());
        let r = c.compensate(&q).unwrap();
        let qr = q.map(f64::to_radians);
        let qc = r.q_deg.map(f64::to_radians);
        let want = c.nominal().flange_frame(&qr);
        let got = c.actual().flange_frame(&qc);
        prop_assert!(!r.singular);
        prop_assert!((want.pos - got.pos).norm() < 1e-6, "flange position off by {}", (want.pos - got.pos).norm());
        prop_assert!(rotation_error(&want.rot, &got.rot).norm() < 1e-9);
        prop_assert!((c.actual().point(&qc) - c.nominal().point(&qr)).norm() < 1e-6);
    }
}
