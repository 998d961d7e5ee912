//! Shared CLI plumbing: loading the robot and parameter files, building the compensator,
//! reading joint CSV.

use anyhow::{Context, Result};
use std::io::Read;
use std::path::Path;

use abscomp::compensate::{Compensator, Mode, Settings};
use abscomp::config::ParamFile;
use abscomp::kinematics::RobotModel;
use abscomp::lines::LineIndex;

/// The robot model from `--robot FILE`, or the built-in IRB 120.
pub fn load_robot(path: Option<&Path>) -> Result<RobotModel> {
    match path {
        Some(p) => Ok(RobotModel::load(p)?),
        None => Ok(RobotModel::irb120()),
    }
}

/// A parameter file, refused with its reason.
pub fn load_params(path: &Path) -> Result<ParamFile> {
    Ok(ParamFile::load(path)?)
}

/// The compensator of `--params`, `--robot`, `--mode` and `--max-correction-deg` (a
/// positive number of degrees).
pub fn load_compensator(
    params: &Path,
    robot: Option<&Path>,
    mode: Mode,
    max_correction_deg: f64,
) -> Result<Compensator> {
    anyhow::ensure!(
        max_correction_deg.is_finite() && max_correction_deg > 0.0,
        "--max-correction-deg must be a positive number of degrees, got {max_correction_deg}"
    );
    let robot = load_robot(robot)?;
    let params = load_params(params)?;
    let settings = Settings {
        mode,
        max_correction_deg,
        ..Settings::default()
    };
    Ok(Compensator::new(&robot, &params, settings))
}

/// One joint row of an input CSV, or the reason it is malformed.
pub struct JointRow {
    /// 1-based line number in the input.
    pub line: u64,
    /// The joints in degrees, or what is wrong with the row.
    pub q_deg: Result<[f64; 6], String>,
}

/// Reads CSV with the columns `q1..q6` (degrees; extra columns ignored) from `input`.
/// A malformed row becomes an `Err` with its line number; a bad header is an error.
pub fn read_joint_rows(mut input: impl Read) -> Result<Vec<JointRow>> {
    let mut bytes = Vec::new();
    input
        .read_to_end(&mut bytes)
        .context("reading the joint CSV")?;
    let lines = LineIndex::new(&bytes);
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(bytes.as_slice());
    let headers = rdr.headers().context("reading the CSV header")?.clone();
    let mut cols = [0usize; 6];
    for (k, col) in cols.iter_mut().enumerate() {
        let name = format!("q{}", k + 1);
        *col = headers
            .iter()
            .position(|h| h.eq_ignore_ascii_case(&name))
            .with_context(|| {
                format!(
                    "the CSV header has no column `{name}` (expected q1,q2,q3,q4,q5,q6 in degrees)"
                )
            })?;
    }
    let mut rows = Vec::new();
    for rec in rdr.records() {
        match rec {
            Ok(r) => {
                let line = r.position().map(|p| lines.line_of(p.byte())).unwrap_or(0);
                rows.push(JointRow {
                    line,
                    q_deg: parse_joints(&r, &cols),
                });
            }
            Err(e) => {
                let line = e.position().map(|p| lines.line_of(p.byte())).unwrap_or(0);
                rows.push(JointRow {
                    line,
                    q_deg: Err(format!("unreadable CSV row: {e}")),
                });
            }
        }
    }
    Ok(rows)
}

fn parse_joints(r: &csv::StringRecord, cols: &[usize; 6]) -> Result<[f64; 6], String> {
    let mut q = [0.0; 6];
    for k in 0..6 {
        let text = r
            .get(cols[k])
            .ok_or_else(|| format!("q{} is missing", k + 1))?;
        let v: f64 = text
            .parse()
            .map_err(|_| format!("q{} = `{text}` is not a number", k + 1))?;
        if !v.is_finite() {
            return Err(format!("q{} = `{text}` is not finite", k + 1));
        }
        q[k] = v;
    }
    Ok(q)
}

/// Whether an error is a closed stdout (`abscomp … | head`), which is a clean exit.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            || c.downcast_ref::<csv::Error>()
                .is_some_and(|ce| match ce.kind() {
                    csv::ErrorKind::Io(io) => io.kind() == std::io::ErrorKind::BrokenPipe,
                    _ => false,
                })
    })
}
