//! `abscomp rewrite`: compensate the joint targets of a RAPID program offline.
//!
//! Streams the input through [`StreamRewriter`]. Output goes to a temporary file beside
//! `-o OUT` that is renamed over it only when the whole program succeeded (or, for stdout,
//! is held in memory and written at the end), so no partial program is ever written.

use anyhow::{Context, Result};
use clap::builder::TypedValueParser;
use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use abscomp::compensate::{Mode, DEFAULT_MAX_CORRECTION_DEG};
use abscomp::rapid::{
    Event, Policy, RewriteOptions, StreamRewriter, DEFAULT_DECIMALS, DEFAULT_MAX_STATEMENT_BYTES,
    MAX_DECIMALS, MIN_DECIMALS,
};

use super::io::load_compensator;

/// Bytes read from the input per call.
const CHUNK_BYTES: usize = 64 * 1024;

/// Arguments of `abscomp rewrite`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Parameter file (TOML): errors and measured-point offset.
    #[arg(long)]
    params: PathBuf,
    /// What a target that text cannot reach does: reject (error) or warn (report, pass).
    #[arg(long, default_value = "reject")]
    policy: Policy,
    /// Decimals of a rewritten joint value, degrees (fewer where single precision cannot
    /// keep them).
    #[arg(long, default_value_t = DEFAULT_DECIMALS,
          value_parser = clap::value_parser!(u8).range(MIN_DECIMALS as i64..=MAX_DECIMALS as i64).map(usize::from))]
    decimals: usize,
    /// pose (flange pose, default), position (measured point) or paper (one step, eq. 12–14).
    #[arg(long, default_value = "pose")]
    mode: Mode,
    /// Largest allowed correction per joint, degrees.
    #[arg(long, default_value_t = DEFAULT_MAX_CORRECTION_DEG)]
    max_correction_deg: f64,
    /// Largest statement holding a target, bytes.
    #[arg(long, default_value_t = DEFAULT_MAX_STATEMENT_BYTES)]
    max_statement_bytes: usize,
    /// Robot file (TOML); default the built-in ABB IRB 120.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// The RAPID program; stdin when absent or `-`.
    input: Option<PathBuf>,
    /// Where to write the rewritten program; stdout when absent or `-`.
    #[arg(short = 'o', long = "output")]
    output: Option<PathBuf>,
    /// Write every change and finding to this CSV file.
    #[arg(long)]
    report: Option<PathBuf>,
}

/// `Some(path)` unless the argument is absent or `-`.
fn real_path(p: &Option<PathBuf>) -> Option<&Path> {
    p.as_deref().filter(|p| p.as_os_str() != "-")
}

/// A file written under a temporary name and renamed into place on [`commit`]; removed if
/// dropped before.
struct AtomicFile {
    /// The temporary file, beside the final one.
    tmp: PathBuf,
    /// The final name.
    path: PathBuf,
    /// The open temporary file (`None` once committed).
    file: Option<BufWriter<File>>,
}

impl AtomicFile {
    fn create(path: &Path) -> Result<AtomicFile> {
        let name = path
            .file_name()
            .with_context(|| format!("{} is not a file name", path.display()))?;
        let tmp = path.with_file_name(format!(
            ".{}.{}.abscomp-tmp",
            name.to_string_lossy(),
            std::process::id()
        ));
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .with_context(|| format!("creating {}", tmp.display()))?;
        Ok(AtomicFile {
            tmp,
            path: path.to_path_buf(),
            file: Some(BufWriter::new(file)),
        })
    }

    fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        if let Some(f) = self.file.as_mut() {
            f.write_all(bytes)
                .with_context(|| format!("writing {}", self.tmp.display()))?;
        }
        Ok(())
    }

    fn commit(mut self) -> Result<()> {
        if let Some(f) = self.file.take() {
            let file = f
                .into_inner()
                .map_err(|e| e.into_error())
                .with_context(|| format!("writing {}", self.tmp.display()))?;
            file.sync_all()
                .with_context(|| format!("writing {}", self.tmp.display()))?;
        }
        std::fs::rename(&self.tmp, &self.path)
            .with_context(|| format!("renaming {} to {}", self.tmp.display(), self.path.display()))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Where the rewritten bytes go until the program is complete.
enum Sink {
    /// stdout: held in memory, written at the end.
    Memory(Vec<u8>),
    /// A file: written to a temporary name, renamed at the end.
    File(AtomicFile),
}

/// Rewrites the program; prints a one-line summary on stderr.
pub fn run(args: Args) -> Result<ExitCode> {
    let comp = load_compensator(
        &args.params,
        args.robot.as_deref(),
        args.mode,
        args.max_correction_deg,
    )?;
    let options = RewriteOptions {
        policy: args.policy,
        decimals: args.decimals,
        max_statement_bytes: args.max_statement_bytes,
    };
    let in_name = real_path(&args.input)
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "<stdin>".to_string());
    let mut input: Box<dyn Read> = match real_path(&args.input) {
        Some(p) => Box::new(File::open(p).with_context(|| format!("opening {}", p.display()))?),
        None => Box::new(std::io::stdin().lock()),
    };
    let mut sink = match real_path(&args.output) {
        Some(p) => Sink::File(AtomicFile::create(p)?),
        None => Sink::Memory(Vec::new()),
    };
    let mut rw = StreamRewriter::new(options);
    let mut chunk = vec![0u8; CHUNK_BYTES];
    let mut out = Vec::with_capacity(CHUNK_BYTES * 2);
    let mut events = Vec::new();
    let mut all_events = Vec::new();
    loop {
        let n = match input.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e).with_context(|| format!("reading {in_name}")),
        };
        rw.feed(&chunk[..n], &comp, &mut out, &mut events)
            .with_context(|| format!("{in_name}: nothing was written"))?;
        drain(&mut sink, &mut out, &mut events, &mut all_events)?;
    }
    rw.finish(&comp, &mut out, &mut events)
        .with_context(|| format!("{in_name}: nothing was written"))?;
    drain(&mut sink, &mut out, &mut events, &mut all_events)?;
    if let Some(p) = &args.report {
        write_report(p, &all_events)?;
    }
    match sink {
        Sink::File(f) => f.commit()?,
        Sink::Memory(bytes) => {
            let mut stdout = std::io::stdout().lock();
            stdout.write_all(&bytes)?;
            stdout.flush()?;
        }
    }
    let rewritten = all_events
        .iter()
        .filter(|e| matches!(e, Event::Rewritten(_)))
        .count();
    eprintln!(
        "abscomp rewrite: {} statements, {} targets rewritten, {} findings",
        rw.statements(),
        rewritten,
        all_events.len() - rewritten
    );
    Ok(ExitCode::SUCCESS)
}

/// Moves emitted bytes to the sink and events to the list, logging findings.
fn drain(
    sink: &mut Sink,
    out: &mut Vec<u8>,
    events: &mut Vec<Event>,
    all: &mut Vec<Event>,
) -> Result<()> {
    match sink {
        Sink::Memory(v) => v.extend_from_slice(out),
        Sink::File(f) => f.write_all(out)?,
    }
    out.clear();
    for e in events.drain(..) {
        if let Event::Finding(f) = &e {
            eprintln!("abscomp rewrite: warning: {f}");
        }
        all.push(e);
    }
    Ok(())
}

/// The CSV report: one row per change or finding.
fn write_report(path: &Path, events: &[Event]) -> Result<()> {
    let mut file = AtomicFile::create(path)?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["event", "line", "column", "name"];
    let old: Vec<String> = (1..=6).map(|k| format!("old_rax_{k}")).collect();
    let new: Vec<String> = (1..=6).map(|k| format!("new_rax_{k}")).collect();
    header.extend(old.iter().map(String::as_str));
    header.extend(new.iter().map(String::as_str));
    header.extend([
        "residual_mm",
        "orientation_residual_rad",
        "finding",
        "message",
    ]);
    w.write_record(&header)?;
    for e in events {
        let mut row: Vec<String> = Vec::with_capacity(header.len());
        match e {
            Event::Rewritten(c) => {
                row.extend([
                    "rewritten".to_string(),
                    c.line.to_string(),
                    c.column.to_string(),
                    c.name.clone().unwrap_or_default(),
                ]);
                row.extend(c.old_rax.iter().map(str::to_owned));
                row.extend(c.new_rax.iter().map(str::to_owned));
                row.extend([
                    format!("{:.3e}", c.residual_mm),
                    format!("{:.3e}", c.orientation_residual_rad),
                    String::new(),
                    String::new(),
                ]);
            }
            Event::Finding(f) => {
                row.extend([
                    "finding".to_string(),
                    f.line.to_string(),
                    f.column.to_string(),
                    String::new(),
                ]);
                row.extend((0..14).map(|_| String::new()));
                row.extend([f.kind.code().to_string(), f.message.clone()]);
            }
        }
        w.write_record(&row)?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    file.write_all(&bytes)?;
    file.commit()
}
