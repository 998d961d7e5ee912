//! The accept loop: allow list, exclusive control, one upstream connection per session,
//! and a clean stop.
//!
//! Control is a semaphore with one permit, taken when a session starts and released as soon
//! as its controller connection is closed (before its last line goes to the sender, so that
//! a sender told of an error can reconnect at once): a second sender is told it is busy and
//! closed, the first is unaffected.
//! Refusals (busy, denied) are answered by small tasks of their own, at most
//! [`MAX_PENDING_REFUSALS`] at a time; beyond that a connection is simply closed.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;
use tokio::io::AsyncWriteExt;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tokio::time::timeout;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;
use tracing::Instrument;

use super::allow::AllowList;
use super::audit::AuditLog;
use super::reload::ParamsCell;
use super::reply::{err_line, Code};
use super::session::{drain_until, relay, SessionContext, CLOSE_LINGER};
use crate::compensate::Settings;
use crate::config::daemon::DaemonConfig;
use crate::config::ParamFileError;
use crate::kinematics::{RobotFileError, RobotModel};
use crate::rapid::{RewriteOptions, StreamRewriter};

/// Refusals answered at the same time; more connections than this are closed unanswered.
pub const MAX_PENDING_REFUSALS: usize = 8;
/// First pause after a failed `accept` (e.g. out of file descriptors); doubled up to
/// [`MAX_ACCEPT_BACKOFF`].
const FIRST_ACCEPT_BACKOFF: Duration = Duration::from_millis(50);
/// Longest pause between `accept` retries.
const MAX_ACCEPT_BACKOFF: Duration = Duration::from_secs(2);

/// Why the daemon could not start.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The robot file is bad.
    #[error(transparent)]
    Robot(#[from] RobotFileError),
    /// The parameter file is bad: the daemon never starts without a valid one.
    #[error(transparent)]
    Params(#[from] ParamFileError),
    /// The audit log cannot be opened.
    #[error("cannot open the audit log {path}: {source}")]
    Audit {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// A configured daemon, ready to [`run`].
pub struct Daemon {
    /// The validated configuration.
    config: DaemonConfig,
    /// Peers allowed to connect.
    allow: AllowList,
    /// The parameter file in force (reloadable).
    params: Arc<ParamsCell>,
    /// Where rewritten targets are recorded.
    audit: Arc<AuditLog>,
    /// Options of each session's rewriter.
    rewrite: RewriteOptions,
}

impl Daemon {
    /// Loads the robot and parameter files and opens the audit log.
    pub fn new(config: DaemonConfig) -> Result<Daemon, DaemonError> {
        let robot = match &config.robot {
            Some(p) => RobotModel::load(p)?,
            None => RobotModel::irb120(),
        };
        let settings = Settings {
            mode: config.compensation.mode,
            max_correction_deg: config.compensation.max_correction_deg,
            ..Settings::default()
        };
        let params = Arc::new(ParamsCell::load(&config.params, robot, settings)?);
        let audit = AuditLog::open(&config.audit_log).map_err(|source| DaemonError::Audit {
            path: config.audit_log.display().to_string(),
            source,
        })?;
        let rewrite = RewriteOptions {
            policy: config.compensation.policy,
            decimals: config.compensation.decimals,
            max_statement_bytes: config.limits.max_statement_bytes,
        };
        Ok(Daemon {
            allow: AllowList::new(config.allow.clone()),
            config,
            params,
            audit: Arc::new(audit),
            rewrite,
        })
    }

    /// The parameter file in force, to reload it (SIGHUP).
    pub fn params(&self) -> Arc<ParamsCell> {
        self.params.clone()
    }
}

/// Serves senders on `listener` until `shutdown` is cancelled, then waits for the current
/// session to end. Logs `listening on ADDR` first.
pub async fn run(
    listener: TcpListener,
    daemon: Daemon,
    shutdown: CancellationToken,
) -> std::io::Result<()> {
    let addr = listener.local_addr()?;
    let daemon = Arc::new(daemon);
    tracing::info!(
        controller = %daemon.config.controller,
        params = %daemon.params.path().display(),
        sha256 = %daemon.params.current().sha256,
        audit_log = %daemon.audit.path().display(),
        allow = ?daemon.allow.nets(),
        "abscomp daemon ready"
    );
    tracing::info!("listening on {addr}");
    let control = Arc::new(Semaphore::new(1));
    let refusals = Arc::new(Semaphore::new(MAX_PENDING_REFUSALS));
    let tracker = TaskTracker::new();
    let mut next_id = 1u64;
    let mut backoff = FIRST_ACCEPT_BACKOFF;
    loop {
        let accepted = tokio::select! {
            biased;
            _ = shutdown.cancelled() => break,
            r = listener.accept() => r,
        };
        let (stream, peer) = match accepted {
            Ok(a) => {
                backoff = FIRST_ACCEPT_BACKOFF;
                a
            }
            Err(e) => {
                tracing::error!("accept failed, retrying in {backoff:?}: {e}");
                tokio::select! {
                    _ = shutdown.cancelled() => break,
                    _ = tokio::time::sleep(backoff) => {}
                }
                backoff = (backoff * 2).min(MAX_ACCEPT_BACKOFF);
                continue;
            }
        };
        let id = next_id;
        next_id += 1;
        let span = tracing::info_span!("session", id, peer = %peer);
        if !daemon.allow.allows(peer.ip()) {
            span.in_scope(|| tracing::warn!("refused: peer not in the allow list"));
            let line = err_line(
                0,
                Code::Denied,
                &format!("{} is not in the allow list", peer.ip()),
            );
            refuse(&tracker, &refusals, stream, line, span);
            continue;
        }
        match control.clone().try_acquire_owned() {
            Ok(permit) => {
                let d = daemon.clone();
                let stop = shutdown.clone();
                tracker.spawn(serve(stream, peer, id, d, permit, stop).instrument(span));
            }
            Err(_) => {
                span.in_scope(|| tracing::warn!("refused: another sender has control"));
                let line = err_line(
                    0,
                    Code::Busy,
                    "another sender has control of the controller; try again when it is done",
                );
                refuse(&tracker, &refusals, stream, line, span);
            }
        }
    }
    drop(listener);
    tracing::info!("stopped accepting; waiting for the current session to end");
    tracker.close();
    tracker.wait().await;
    tracing::info!("stopped");
    Ok(())
}

/// Answers a refused connection with its one line; nothing it sends is forwarded.
fn refuse(
    tracker: &TaskTracker,
    refusals: &Arc<Semaphore>,
    stream: TcpStream,
    line: String,
    span: tracing::Span,
) {
    let Ok(permit) = refusals.clone().try_acquire_owned() else {
        // Too many at once: close without an answer rather than queue without bound.
        return;
    };
    tracker.spawn(
        async move {
            let _permit = permit;
            send_last_line(stream, &line).await;
        }
        .instrument(span),
    );
}

/// Writes `line`, half-closes, and lingers briefly so that the peer reads it.
async fn send_last_line(mut stream: TcpStream, line: &str) {
    let _ = stream.set_nodelay(true);
    let _ = timeout(CLOSE_LINGER, stream.write_all(line.as_bytes())).await;
    let _ = stream.shutdown().await;
    let _ = timeout(
        CLOSE_LINGER,
        drain_until(&mut stream, &CancellationToken::new()),
    )
    .await;
}

/// One session: connect upstream, relay, log the outcome.
async fn serve(
    stream: TcpStream,
    peer: SocketAddr,
    id: u64,
    daemon: Arc<Daemon>,
    permit: OwnedSemaphorePermit,
    shutdown: CancellationToken,
) {
    let _ = stream.set_nodelay(true);
    let target = &daemon.config.controller;
    let limits = daemon.config.limits;
    tracing::info!("sender connected");
    let controller = match timeout(limits.connect_timeout, TcpStream::connect(target)).await {
        Ok(Ok(c)) => c,
        Ok(Err(e)) => {
            drop(permit);
            tracing::error!("controller {target} unreachable: {e}");
            let text = format!("cannot connect to the controller {target}: {e}");
            send_last_line(stream, &err_line(0, Code::Unreachable, &text)).await;
            return;
        }
        Err(_) => {
            drop(permit);
            tracing::error!(
                "controller {target} unreachable: no answer in {:?}",
                limits.connect_timeout
            );
            let text = format!(
                "cannot connect to the controller {target}: no answer within {} ms",
                limits.connect_timeout.as_millis()
            );
            send_last_line(stream, &err_line(0, Code::Unreachable, &text)).await;
            return;
        }
    };
    let _ = controller.set_nodelay(true);
    tracing::info!("connected to the controller {target}");
    let ctx = SessionContext {
        id,
        peer: peer.to_string(),
        limits,
        params: daemon.params.subscribe(),
        mode: daemon.config.compensation.mode,
        audit: daemon.audit.clone(),
        rewriter: StreamRewriter::new(daemon.rewrite),
        shutdown,
        control: Some(permit),
    };
    let report = relay(stream, controller, ctx).await;
    tracing::info!(
        lines_received = report.lines_received,
        lines_forwarded = report.lines_forwarded,
        bytes_forwarded = report.bytes_forwarded,
        targets_rewritten = report.targets_rewritten,
        reply_bytes = report.reply_bytes,
        end = %report.end,
        "session ended"
    );
}
