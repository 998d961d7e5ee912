//! `abscomp serve`: the daemon between the OLP sender and the controller.

use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;
use tokio::net::TcpListener;
use tokio::signal::unix::{signal, SignalKind};
use tokio_util::sync::CancellationToken;

use abscomp::config::daemon::RawDaemonConfig;
use abscomp::daemon::{run as run_daemon, Daemon};
use abscomp::rapid::Policy;

/// Arguments of `abscomp serve`. The flags override the file; with `--listen`,
/// `--controller` and `--params` no file is needed.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The daemon config (TOML), e.g. config/abscomp.toml.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Address for the sender, IP:PORT (port 0 picks a free one and logs it).
    #[arg(long)]
    listen: Option<String>,
    /// The controller's RAPID server, HOST:PORT.
    #[arg(long)]
    controller: Option<String>,
    /// Parameter file (TOML) to compensate with; re-read on SIGHUP.
    #[arg(long)]
    params: Option<PathBuf>,
    /// A peer network allowed to connect (CIDR); repeatable; replaces the file's list.
    /// Default: loopback only.
    #[arg(long = "allow", value_name = "CIDR")]
    allow: Vec<String>,
    /// Audit log (JSON lines), appended to.
    #[arg(long)]
    audit_log: Option<PathBuf>,
    /// reject (default) or warn: what to do with targets text cannot reach.
    #[arg(long)]
    policy: Option<Policy>,
    /// Robot file (TOML); default the built-in ABB IRB 120.
    #[arg(long)]
    robot: Option<PathBuf>,
}

/// Runs the daemon until SIGTERM or SIGINT; SIGHUP reloads the parameter file and reopens
/// the audit log (log rotation).
pub fn run(args: Args) -> Result<ExitCode> {
    super::logging::init();
    let mut raw = match &args.config {
        Some(p) => RawDaemonConfig::load(p)?,
        None => RawDaemonConfig::default(),
    };
    if args.listen.is_some() {
        raw.listen = args.listen;
    }
    if args.controller.is_some() {
        raw.controller = args.controller;
    }
    if args.params.is_some() {
        raw.params = args.params;
    }
    if !args.allow.is_empty() {
        raw.allow = Some(args.allow);
    }
    if args.audit_log.is_some() {
        raw.audit_log = args.audit_log;
    }
    if args.policy.is_some() {
        raw.compensation.policy = args.policy;
    }
    if args.robot.is_some() {
        raw.robot = args.robot;
    }
    let config = raw.validate()?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    runtime.block_on(async {
        let listen = config.listen;
        let daemon = Daemon::new(config)?;
        let listener = TcpListener::bind(listen)
            .await
            .with_context(|| format!("cannot listen on {listen}"))?;
        let shutdown = CancellationToken::new();
        let mut term = signal(SignalKind::terminate())?;
        let mut int = signal(SignalKind::interrupt())?;
        let mut hup = signal(SignalKind::hangup())?;
        let params = daemon.params();
        let audit = daemon.audit();
        let stop = shutdown.clone();
        tokio::spawn(async move {
            loop {
                tokio::select! {
                    _ = term.recv() => {
                        tracing::info!("SIGTERM: stopping");
                        break;
                    }
                    _ = int.recv() => {
                        tracing::info!("SIGINT: stopping");
                        break;
                    }
                    _ = hup.recv() => {
                        params.reload_logged();
                        audit.reopen_logged();
                    }
                }
            }
            stop.cancel();
        });
        run_daemon(listener, daemon, shutdown).await?;
        Ok(ExitCode::SUCCESS)
    })
}
