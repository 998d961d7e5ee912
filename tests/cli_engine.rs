//! The `fk` and `compensate` command-line contract that other tools script against.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn run(args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_abscomp"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The command may refuse and exit before reading its input: a closed pipe is fine.
    if let Err(e) = child.stdin.take().unwrap().write_all(stdin.as_bytes()) {
        assert_eq!(e.kind(), std::io::ErrorKind::BrokenPipe, "{e}");
    }
    child.wait_with_output().unwrap()
}

fn params() -> String {
    format!(
        "{}/config/params/paper-table-ii.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn rows(out: &Output) -> (Vec<String>, Vec<Vec<String>>) {
    let text = String::from_utf8(out.stdout.clone()).unwrap();
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .from_reader(text.as_bytes());
    let headers = rdr.headers().unwrap().iter().map(String::from).collect();
    let rows = rdr
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    (headers, rows)
}

fn col(headers: &[String], name: &str) -> usize {
    headers
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {headers:?}"))
}

fn paper_input() -> String {
    let mut s = String::from("q1,q2,q3,q4,q5,q6\n");
    for q in common::PAPER_CONFIGS_DEG {
        s += &format!("{},{},{},{},{},{}\n", q[0], q[1], q[2], q[3], q[4], q[5]);
    }
    s
}

#[test]
fn fk_writes_the_measured_point_and_nominal_differs_by_table_vii_before() {
    let input = paper_input();
    let actual = run(&["fk", "--params", &params()], &input);
    let nominal = run(&["fk", "--params", &params(), "--nominal"], &input);
    assert!(actual.status.success() && nominal.status.success());
    let (ha, ra) = rows(&actual);
    let (hn, rn) = rows(&nominal);
    assert_eq!(ra.len(), 15);
    for i in 0..15 {
        let d: f64 = ["x", "y", "z"]
            .iter()
            .map(|c| {
                let a: f64 = ra[i][col(&ha, c)].parse().unwrap();
                let n: f64 = rn[i][col(&hn, c)].parse().unwrap();
                (a - n).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        let want = common::TABLE_VII_FIRST_MM[i].0;
        assert!((d - want).abs() < 1e-4, "row {i}: {d} vs {want}");
    }
}

#[test]
fn compensate_writes_six_decimals_residual_and_status() {
    let out = run(&["compensate", "--params", &params()], &paper_input());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (h, r) = rows(&out);
    assert_eq!(r.len(), 15);
    for row in &r {
        assert_eq!(row[col(&h, "status")], "ok");
        let q1 = &row[col(&h, "q1")];
        assert!(q1.split('.').nth(1).is_some_and(|d| d.len() >= 6), "{q1}");
        let res: f64 = row[col(&h, "residual_mm")].parse().unwrap();
        assert!(res < 1e-6);
    }
}

#[test]
fn refused_and_malformed_rows_stay_aligned_and_fail_the_exit_code() {
    let input = "q1,q2,q3,q4,q5,q6\n\
                 42,11,45,0,26,12\n\
                 0,0,99,0,30,0\n\
                 1,2,three,4,5,6\n\
                 30,30,30,30,30,30\n";
    let out = run(
        &[
            "compensate",
            "--params",
            &params(),
            "--max-correction-deg",
            "0.5",
        ],
        input,
    );
    assert_eq!(out.status.code(), Some(1));
    let (h, r) = rows(&out);
    assert_eq!(r.len(), 4, "one output row per input row");
    let status: Vec<&str> = r
        .iter()
        .map(|row| row[col(&h, "status")].as_str())
        .collect();
    assert_eq!(status[0], "ok");
    assert!(
        status[1].starts_with("refused: line 3: outside_limits"),
        "{}",
        status[1]
    );
    assert!(
        status[2].contains("line 4") && status[2].contains("three"),
        "{}",
        status[2]
    );
    assert_eq!(status[3], "ok");
    // A refused row carries no joint values that could be sent by mistake.
    assert_eq!(r[1][col(&h, "q1")], "");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("line 4"), "{stderr}");
}

#[test]
fn line_numbers_are_right_with_crlf_line_ends() {
    let input = "q1,q2,q3,q4,q5,q6\r\n42,11,45,0,26,12\r\n1,2,x,4,5,6\r\n";
    let out = run(&["compensate", "--params", &params()], input);
    let (h, r) = rows(&out);
    assert!(r[1][col(&h, "status")].contains("line 3"), "{:?}", r[1]);
}

#[test]
fn compensate_refuses_a_correction_above_the_maximum() {
    let out = run(
        &[
            "compensate",
            "--params",
            &params(),
            "--max-correction-deg",
            "0.01",
        ],
        "q1,q2,q3,q4,q5,q6\n42,11,45,0,26,12\n",
    );
    assert_eq!(out.status.code(), Some(1));
    let (h, r) = rows(&out);
    assert!(
        r[0][col(&h, "status")].contains("correction_too_large"),
        "{:?}",
        r[0]
    );
}

#[test]
fn paper_mode_leaves_the_first_order_residual() {
    let out = run(
        &["compensate", "--params", &params(), "--mode", "paper"],
        &paper_input(),
    );
    assert!(out.status.success());
    let (h, r) = rows(&out);
    let mean: f64 = r
        .iter()
        .map(|row| row[col(&h, "residual_mm")].parse::<f64>().unwrap())
        .sum::<f64>()
        / 15.0;
    assert!((mean - 0.00023).abs() < 2e-5, "{mean}");
}

#[test]
fn a_parameter_file_with_a_typo_is_refused_by_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    let text = std::fs::read_to_string(params())
        .unwrap()
        .replace("dd_mm ", "dd_m ");
    std::fs::write(&bad, text).unwrap();
    let out = run(
        &["compensate", "--params", bad.to_str().unwrap()],
        "q1,q2,q3,q4,q5,q6\n0,0,0,0,30,0\n",
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        out.stdout.is_empty(),
        "nothing is written with a bad parameter file"
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("dd_m") && stderr.contains("bad.toml"),
        "{stderr}"
    );
}

#[test]
fn a_missing_joint_column_is_an_error_naming_it() {
    let out = run(
        &["fk", "--params", &params()],
        "q1,q2,q3,q4,q5\n0,0,0,0,0\n",
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("q6"));
}
