//! The shipped configuration files load, and every invalid example is refused with a
//! message that names what is wrong.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use abscomp::config::ParamFile;
use abscomp::kinematics::{ErrorParams, RobotModel};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn shipped_robot_file_equals_the_built_in_irb120() {
    let file = RobotModel::load(&root().join("config/robots/irb120.toml")).unwrap();
    let built_in = RobotModel::irb120();
    assert_eq!(file.name, built_in.name);
    assert_eq!(file.limits_deg, built_in.limits_deg);
    assert_eq!(file.hayati_after_link, built_in.hayati_after_link);
    for (a, b) in file.links.iter().zip(built_in.links.iter()) {
        assert!((a.alpha_rad - b.alpha_rad).abs() < 1e-15);
        assert!((a.theta_offset_rad - b.theta_offset_rad).abs() < 1e-15);
        assert_eq!((a.a_mm, a.d_mm), (b.a_mm, b.d_mm));
    }
}

#[test]
fn every_shipped_parameter_file_loads() {
    let files = toml_files(&root().join("config/params"));
    assert!(
        files.len() >= 3,
        "expected the shipped parameter files, found {files:?}"
    );
    for f in &files {
        let p = ParamFile::load(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert_eq!(
            p.robot_model.as_deref(),
            Some("ABB IRB 120"),
            "{}",
            f.display()
        );
    }
    let t2 = ParamFile::load(&root().join("config/params/paper-table-ii.toml")).unwrap();
    assert_eq!(t2.errors, ErrorParams::paper_table_ii());
    assert_eq!(t2.tool_mm, [0.0; 3]);
}

#[test]
fn every_invalid_parameter_file_is_refused_naming_the_fault() {
    let files = toml_files(&root().join("tests/data/params-invalid"));
    assert!(
        files.len() >= 8,
        "the invalid examples are missing: {files:?}"
    );
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: first line must be `# expect: <text>`", f.display()))
            .trim()
            .to_string();
        match ParamFile::load(f) {
            Ok(_) => panic!("{} was accepted", f.display()),
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(&expect),
                    "{}: message `{msg}` does not name `{expect}`",
                    f.display()
                );
                assert!(
                    msg.contains(&f.display().to_string()),
                    "the message names the file: {msg}"
                );
            }
        }
    }
}
