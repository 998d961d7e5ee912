//! The independent reference vectors of `shared/reference/irb120-tableII.csv`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use abscomp::compensate::{Compensator, Mode, Settings};
use abscomp::config::ParamFile;
use abscomp::kinematics::{deg_to_rad, Kinematics, RobotModel};

struct Row {
    q: [f64; 6],
    nom: [f64; 3],
    act: [f64; 3],
    comp: [f64; 6],
}

fn load() -> Option<(ParamFile, Vec<Row>)> {
    let dir = common::shared_dir("reference_vectors")?.join("reference");
    let params =
        ParamFile::load(&dir.join("irb120-tableII.params.toml")).expect("reference params load");
    let mut rdr = csv::Reader::from_path(dir.join("irb120-tableII.csv")).expect("reference csv");
    let rows: Vec<Row> = rdr
        .records()
        .map(|r| {
            let r = r.expect("csv row");
            let f = |i: usize| r[i].parse::<f64>().expect("number");
            Row {
                q: [f(0), f(1), f(2), f(3), f(4), f(5)],
                nom: [f(6), f(7), f(8)],
                act: [f(9), f(10), f(11)],
                comp: [f(12), f(13), f(14), f(15), f(16), f(17)],
            }
        })
        .collect();
    assert_eq!(rows.len(), 200, "the reference has 200 rows");
    Some((params, rows))
}

#[test]
fn nominal_and_actual_points_match_the_reference() {
    let Some((params, rows)) = load() else { return };
    let robot = RobotModel::irb120();
    let nom = Kinematics::nominal(&robot, params.tool_mm);
    let act = Kinematics::new(&robot, &params.errors, params.tool_mm);
    for (i, r) in rows.iter().enumerate() {
        let q = deg_to_rad(&r.q);
        let n = nom.point(&q);
        let a = act.point(&q);
        for k in 0..3 {
            assert!(
                (n[k] - r.nom[k]).abs() < 1e-9,
                "row {i}: nominal {n} vs {:?}",
                r.nom
            );
            assert!(
                (a[k] - r.act[k]).abs() < 1e-9,
                "row {i}: actual {a} vs {:?}",
                r.act
            );
        }
    }
}

#[test]
fn pose_mode_reproduces_the_reference_compensation() {
    let Some((params, rows)) = load() else { return };
    let c = Compensator::new(&RobotModel::irb120(), &params, Settings::default());
    for (i, r) in rows.iter().enumerate() {
        let out = c
            .compensate(&r.q)
            .unwrap_or_else(|e| panic!("row {i}: {e}"));
        assert!(out.residual_mm < 1e-6, "row {i}: {out:?}");
        assert!(!out.singular, "row {i} is away from singularities");
        for k in 0..6 {
            assert!(
                (out.q_deg[k] - r.comp[k]).abs() < 1e-6,
                "row {i} joint {}: {} vs {}",
                k + 1,
                out.q_deg[k],
                r.comp[k]
            );
        }
    }
}

#[test]
fn position_mode_converges_on_every_reference_row() {
    let Some((params, rows)) = load() else { return };
    let settings = Settings {
        mode: Mode::Position,
        ..Settings::default()
    };
    let c = Compensator::new(&RobotModel::irb120(), &params, settings);
    for (i, r) in rows.iter().enumerate() {
        let out = c
            .compensate(&r.q)
            .unwrap_or_else(|e| panic!("row {i}: {e}"));
        assert!(out.residual_mm < 1e-6, "row {i}: {out:?}");
    }
}
