//! `abscomp plan`: which poses to measure.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use abscomp::identify::plan::{plan_poses, Index, PlanSettings, DEFAULT_CANDIDATES};

use super::identify::parse_xyz;
use super::io::load_robot;

/// Arguments of `abscomp plan`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Number of poses to plan.
    #[arg(long)]
    poses: usize,
    /// Seed of the random candidates.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Robot file (TOML); default the built-in ABB IRB 120.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// The observability index to maximise: o1 (default) or o4.
    #[arg(long, default_value = "o1")]
    index: Index,
    /// Number of random candidates to choose from.
    #[arg(long, default_value_t = DEFAULT_CANDIDATES)]
    candidates: usize,
    /// Measured-point offset X,Y,Z (mm, flange frame); default the robot file's tool.
    #[arg(long, value_parser = parse_xyz, allow_hyphen_values = true)]
    tool: Option<[f64; 3]>,
}

/// Writes the planned poses as CSV on stdout and the indices on stderr.
pub fn run(args: Args) -> Result<ExitCode> {
    let robot = load_robot(args.robot.as_deref())?;
    let mut settings = PlanSettings::new(
        args.poses,
        args.seed,
        args.tool.unwrap_or(robot.default_tool_mm),
    );
    settings.index = args.index;
    settings.n_candidates = args.candidates;
    let plan = plan_poses(&robot, &settings).context("planning")?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    writeln!(out, "q1,q2,q3,q4,q5,q6")?;
    for q in &plan.poses_deg {
        writeln!(
            out,
            "{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
            q[0], q[1], q[2], q[3], q[4], q[5]
        )?;
    }
    out.flush()?;
    eprintln!(
        "{} of the {} planned poses: {:.6e}; of {} random poses: {:.6e} ({:.2}× better; rank {}, {} exchanges from {} candidates)",
        plan.index,
        plan.poses_deg.len(),
        plan.value,
        plan.poses_deg.len(),
        plan.random_value,
        plan.value / plan.random_value,
        plan.rank,
        plan.exchanges,
        settings.n_candidates
    );
    Ok(ExitCode::SUCCESS)
}
