//! `abscomp compensate`: compensate joint rows offline.

use anyhow::Result;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use abscomp::compensate::{Mode, DEFAULT_MAX_CORRECTION_DEG};

use super::io::{load_compensator, read_joint_rows};

/// Arguments of `abscomp compensate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Parameter file (TOML): errors and measured-point offset.
    #[arg(long)]
    params: PathBuf,
    /// pose (flange pose, default), position (measured point) or paper (one step, eq. 12–14).
    #[arg(long, default_value = "pose")]
    mode: Mode,
    /// Largest allowed correction per joint, degrees.
    #[arg(long, default_value_t = DEFAULT_MAX_CORRECTION_DEG)]
    max_correction_deg: f64,
    /// Robot file (TOML); default the built-in ABB IRB 120.
    #[arg(long)]
    robot: Option<PathBuf>,
}

/// Reads `q1..q6` (deg) on stdin; writes the compensated joints, residuals and a status.
pub fn run(args: Args) -> Result<ExitCode> {
    let comp = load_compensator(
        &args.params,
        args.robot.as_deref(),
        args.mode,
        args.max_correction_deg,
    )?;
    let rows = read_joint_rows(std::io::stdin().lock())?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    writeln!(
        out,
        "q1,q2,q3,q4,q5,q6,residual_mm,orientation_residual_rad,max_correction_deg,singular,status"
    )?;
    let mut refused = 0;
    for row in rows {
        let q = match row.q_deg {
            Ok(q) => q,
            Err(msg) => {
                refused += 1;
                eprintln!("abscomp compensate: line {}: {msg}", row.line);
                writeln!(
                    out,
                    ",,,,,,,,,,error: line {}: {}",
                    row.line,
                    msg.replace(',', ";")
                )?;
                continue;
            }
        };
        match comp.compensate(&q) {
            Ok(c) => {
                let j = c.q_deg;
                writeln!(
                    out,
                    "{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.3e},{:.3e},{:.6},{},ok",
                    j[0],
                    j[1],
                    j[2],
                    j[3],
                    j[4],
                    j[5],
                    c.residual_mm,
                    c.orientation_residual_rad,
                    c.max_correction_deg,
                    c.singular
                )?;
            }
            Err(e) => {
                refused += 1;
                eprintln!("abscomp compensate: line {}: refused: {e}", row.line);
                // The joint columns stay empty: a refused target must not be usable by mistake.
                writeln!(
                    out,
                    ",,,,,,,,,,refused: line {}: {}: {}",
                    row.line,
                    e.code(),
                    e.to_string().replace(',', ";")
                )?;
            }
        }
    }
    out.flush()?;
    Ok(if refused > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
