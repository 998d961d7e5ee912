//! `abscomp fk`: forward kinematics of joint rows.

use anyhow::Result;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use abscomp::kinematics::{deg_to_rad, Kinematics};

use super::io::{load_params, load_robot, read_joint_rows};

/// Arguments of `abscomp fk`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Parameter file (TOML): errors and measured-point offset.
    #[arg(long)]
    params: PathBuf,
    /// Use the nominal model (the file's tool offset, no errors).
    #[arg(long)]
    nominal: bool,
    /// Robot file (TOML); default the built-in ABB IRB 120.
    #[arg(long)]
    robot: Option<PathBuf>,
}

/// Reads `q1..q6` (deg) on stdin; writes `q1..q6,x,y,z,qw,qx,qy,qz,flange_x,flange_y,flange_z`.
pub fn run(args: Args) -> Result<ExitCode> {
    let robot = load_robot(args.robot.as_deref())?;
    let params = load_params(&args.params)?;
    let kin = if args.nominal {
        Kinematics::nominal(&robot, params.tool_mm)
    } else {
        Kinematics::new(&robot, &params.errors, params.tool_mm)
    };
    let rows = read_joint_rows(std::io::stdin().lock())?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    writeln!(
        out,
        "q1,q2,q3,q4,q5,q6,x,y,z,qw,qx,qy,qz,flange_x,flange_y,flange_z,status"
    )?;
    let mut bad = 0;
    for row in rows {
        match row.q_deg {
            Ok(q) => {
                let qr = deg_to_rad(&q);
                let p = kin.point(&qr);
                let pose = kin.flange_pose(&qr);
                let r = pose.rotation;
                let t = pose.translation.vector;
                writeln!(
                    out,
                    "{},{},{},{},{},{},{:.6},{:.6},{:.6},{:.9},{:.9},{:.9},{:.9},{:.6},{:.6},{:.6},ok",
                    q[0], q[1], q[2], q[3], q[4], q[5], p.x, p.y, p.z, r.w, r.i, r.j, r.k, t.x, t.y, t.z
                )?;
            }
            Err(msg) => {
                bad += 1;
                eprintln!("abscomp fk: line {}: {msg}", row.line);
                writeln!(
                    out,
                    ",,,,,,,,,,,,,,,,error: line {}: {}",
                    row.line,
                    msg.replace(',', ";")
                )?;
            }
        }
    }
    out.flush()?;
    Ok(if bad > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
