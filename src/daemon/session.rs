//! One sender session, generic over the two byte streams so that tests can run it over
//! `tokio::io::duplex`.
//!
//! Two directions run together:
//! - **uplink** (sender → controller): lines go through the rewriter; only what it emits is
//!   forwarded, each batch after its audit records are flushed. A write to the controller
//!   is awaited before the sender is read again, so a slow controller slows the sender and
//!   memory stays bounded by one line, one statement and one read chunk.
//! - **downlink** (controller → sender): bytes are copied unchanged.
//!
//! The session ends when the controller closes after the uplink half-closed it. The
//! daemon's own line (`ABSCOMP ERR …`, see [`super::reply`]) comes after every controller
//! reply, as the connection's last line.

use bytes::BytesMut;
use std::sync::Arc;
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::sync::{watch, OwnedSemaphorePermit};
use tokio::time::{timeout, Instant};
use tokio_util::codec::Decoder;
use tokio_util::sync::CancellationToken;

use super::audit::{rfc3339_utc, AuditLog, AuditRecord};
use super::codec::{LineCodecError, RawLineCodec};
use super::reload::Snapshot;
use super::reply::{err_line, Code};
use crate::compensate::Mode;
use crate::config::daemon::Limits;
use crate::rapid::{Event, RewriteError, StreamRewriter};

/// Bytes asked of the kernel per read, in both directions.
pub const READ_CHUNK_BYTES: usize = 64 * 1024;
/// After its last line, how long the daemon keeps reading (and dropping) what the sender
/// still sends, so that closing does not reset the connection before the sender has read
/// that line.
pub const CLOSE_LINGER: Duration = Duration::from_secs(2);

/// Everything a session needs besides its two streams.
pub struct SessionContext {
    /// Session number, for the log and the audit records.
    pub id: u64,
    /// The sender's address, for the audit records.
    pub peer: String,
    /// Line length and timeouts.
    pub limits: Limits,
    /// The parameter file in force; checked before every run of lines fed to the rewriter.
    pub params: watch::Receiver<Arc<Snapshot>>,
    /// The compensation mode, for the audit records.
    pub mode: Mode,
    /// Where rewritten targets are recorded.
    pub audit: Arc<AuditLog>,
    /// This session's rewriter.
    pub rewriter: StreamRewriter,
    /// Cancelled when the daemon is asked to stop.
    pub shutdown: CancellationToken,
    /// Exclusive control of the controller, released as soon as its connection is closed.
    pub control: Option<OwnedSemaphorePermit>,
}

/// How a session ended. `after_line`: every sender line up to it was forwarded whole.
#[derive(Clone, Debug, PartialEq)]
pub enum End {
    /// The sender half-closed, everything was forwarded, the controller closed.
    Completed,
    /// A statement was refused; nothing from it on was forwarded.
    Refused {
        /// Where, in the sender's stream.
        line: u64,
        /// Why.
        reason: String,
    },
    /// A line exceeded the limit; nothing from it on was forwarded.
    LineTooLong {
        /// The line.
        line: u64,
    },
    /// The audit log could not be written; nothing from `line` on was forwarded.
    Audit {
        /// The first line not forwarded.
        line: u64,
        /// The I/O error.
        reason: String,
    },
    /// The sender's connection broke (not a clean half-close).
    SenderLost {
        /// Lines forwarded whole.
        after_line: u64,
        /// The I/O error.
        reason: String,
    },
    /// The sender was silent for too long.
    SenderIdle {
        /// Lines forwarded whole.
        after_line: u64,
    },
    /// The controller closed or broke the connection before the end.
    ControllerLost {
        /// Lines forwarded whole.
        after_line: u64,
        /// What happened.
        reason: String,
    },
    /// The controller neither read nor answered for too long.
    ControllerStalled {
        /// Lines forwarded whole.
        after_line: u64,
    },
    /// The daemon was asked to stop.
    Shutdown {
        /// Lines forwarded whole.
        after_line: u64,
    },
}

/// A log's words for how a session ended: `completed`, `refused at line 3: …`.
impl std::fmt::Display for End {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            End::Completed => write!(f, "completed"),
            End::Refused { line, reason } => write!(f, "refused at line {line}: {reason}"),
            End::LineTooLong { line } => write!(f, "line {line} too long"),
            End::Audit { line, reason } => {
                write!(f, "audit log not written at line {line}: {reason}")
            }
            End::SenderLost { after_line, reason } => {
                write!(f, "sender lost after line {after_line}: {reason}")
            }
            End::SenderIdle { after_line } => write!(f, "sender idle after line {after_line}"),
            End::ControllerLost { after_line, reason } => {
                write!(f, "controller lost after line {after_line}: {reason}")
            }
            End::ControllerStalled { after_line } => {
                write!(f, "controller stalled after line {after_line}")
            }
            End::Shutdown { after_line } => write!(f, "shut down after line {after_line}"),
        }
    }
}

impl End {
    /// The daemon's last line to the sender, if it gets one.
    pub fn daemon_line(&self, limits: &Limits) -> Option<String> {
        let forwarded = |l: &u64| format!("forwarded through line {l}");
        Some(match self {
            End::Completed | End::SenderLost { .. } => return None,
            End::Refused { line, reason } => err_line(
                *line,
                Code::Refused,
                &format!("{reason}; nothing from this statement on was forwarded"),
            ),
            End::LineTooLong { line } => err_line(
                *line,
                Code::TooLong,
                &format!(
                    "line longer than {} bytes; nothing from this line on was forwarded",
                    limits.max_line_bytes
                ),
            ),
            End::Audit { line, reason } => err_line(
                *line,
                Code::Audit,
                &format!(
                    "cannot write the audit log ({reason}); nothing from this line on was forwarded"
                ),
            ),
            End::SenderIdle { after_line } => err_line(
                *after_line,
                Code::SenderTimeout,
                &format!(
                    "no data for {} s; {}",
                    limits.sender_idle_timeout.as_secs(),
                    forwarded(after_line)
                ),
            ),
            End::ControllerLost { after_line, reason } => err_line(
                *after_line,
                Code::ControllerLost,
                &format!("{reason}; {}", forwarded(after_line)),
            ),
            End::ControllerStalled { after_line } => err_line(
                *after_line,
                Code::ControllerTimeout,
                &format!(
                    "the controller did not read or answer for {} s; {}",
                    limits.controller_idle_timeout.as_secs(),
                    forwarded(after_line)
                ),
            ),
            End::Shutdown { after_line } => err_line(
                *after_line,
                Code::Shutdown,
                &format!("the daemon is stopping; {}", forwarded(after_line)),
            ),
        })
    }
}

/// What a session did.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// How it ended.
    pub end: End,
    /// Complete lines received from the sender.
    pub lines_received: u64,
    /// Lines forwarded whole to the controller.
    pub lines_forwarded: u64,
    /// Bytes forwarded to the controller.
    pub bytes_forwarded: u64,
    /// Targets rewritten.
    pub targets_rewritten: u64,
    /// Bytes the controller sent back.
    pub reply_bytes: u64,
}

/// Runs one session to its end: relays, then the daemon's last line, then closes.
pub async fn relay<S, C>(sender: S, controller: C, ctx: SessionContext) -> Report
where
    S: AsyncRead + AsyncWrite + Send,
    C: AsyncRead + AsyncWrite + Send,
{
    let (mut sender_r, mut sender_w) = tokio::io::split(sender);
    let (mut ctrl_r, mut ctrl_w) = tokio::io::split(controller);
    let limits = ctx.limits;
    let shutdown = ctx.shutdown.clone();
    let up_done = CancellationToken::new();
    let down_done = CancellationToken::new();
    let gone = CancellationToken::new();
    let mut up = Uplink::new(ctx);

    let (up_end, down) = tokio::join!(
        async {
            let end = up.run(&mut sender_r, &mut ctrl_w, &gone).await;
            let _ = ctrl_w.shutdown().await;
            up_done.cancel();
            if up.sender_open {
                up.sender_open = drain_until(&mut sender_r, &down_done).await;
            }
            end
        },
        async {
            let down = downlink(&mut ctrl_r, &mut sender_w, &up_done, &shutdown, &limits).await;
            if !matches!(down.end, DownEnd::Closed { .. }) {
                gone.cancel();
            }
            down_done.cancel();
            down
        }
    );

    // The controller connection is finished: close it and give up control.
    drop((ctrl_r, ctrl_w));
    drop(up.ctx.control.take());

    let after_line = up.lines_forwarded;
    let lost = |reason: &str| End::ControllerLost {
        after_line,
        reason: reason.to_string(),
    };
    let end = match (up_end, &down.end) {
        (UpEnd::Failed(end), _) => end,
        (UpEnd::Finished, DownEnd::Closed { done: true }) => End::Completed,
        (UpEnd::Finished, DownEnd::Closed { done: false }) => {
            lost("the controller closed the connection without confirming the end (no DONE)")
        }
        (_, DownEnd::Closed { .. } | DownEnd::ClosedEarly) => {
            lost("the controller closed the connection before the end of the stream")
        }
        (_, DownEnd::Error(e)) => lost(&format!("the connection to the controller broke ({e})")),
        (_, DownEnd::Stalled) => End::ControllerStalled { after_line },
    };

    // The last line, while still draining the sender: one that writes everything before
    // it reads must not block the daemon's write, nor be reset before it reads the line.
    let written = CancellationToken::new();
    let (_, open) = tokio::join!(
        async {
            if down.sender_ok {
                if let Some(line) = end.daemon_line(&limits) {
                    let mut bytes = Vec::with_capacity(line.len() + 1);
                    if !down.ends_with_newline {
                        bytes.push(b'\n');
                    }
                    bytes.extend_from_slice(line.as_bytes());
                    let _ = timeout(limits.sender_idle_timeout, sender_w.write_all(&bytes)).await;
                }
                let _ = sender_w.shutdown().await;
            }
            written.cancel();
        },
        async { up.sender_open && drain_until(&mut sender_r, &written).await }
    );
    if open {
        let _ = timeout(
            CLOSE_LINGER,
            drain_until(&mut sender_r, &CancellationToken::new()),
        )
        .await;
    }
    Report {
        end,
        lines_received: up.lines_received,
        lines_forwarded: up.lines_forwarded,
        bytes_forwarded: up.bytes_forwarded,
        targets_rewritten: up.targets_rewritten,
        reply_bytes: down.reply_bytes,
    }
}

/// Why the uplink stopped.
#[derive(Debug)]
enum UpEnd {
    /// The sender half-closed and everything was forwarded.
    Finished,
    /// The downlink saw the controller go first: how it went decides the end.
    ControllerGone,
    /// The uplink itself ended the session.
    Failed(End),
}

/// The sender-to-controller direction and its counters.
struct Uplink {
    /// The session's context (rewriter, parameters, audit log, limits).
    ctx: SessionContext,
    /// Splits the sender's bytes into lines.
    codec: RawLineCodec,
    /// Bytes read from the sender and not yet decoded into lines.
    buf: BytesMut,
    /// Bytes the rewriter emitted and not yet forwarded.
    out: Vec<u8>,
    /// The rewriter's events for the current batch.
    events: Vec<Event>,
    /// The parameter version used for the next run of lines.
    snapshot: Arc<Snapshot>,
    /// Whether the sender may still send (no end of stream or error seen).
    sender_open: bool,
    /// Complete lines received.
    lines_received: u64,
    /// Lines forwarded whole.
    lines_forwarded: u64,
    /// Bytes forwarded.
    bytes_forwarded: u64,
    /// Targets rewritten.
    targets_rewritten: u64,
}

impl Uplink {
    fn new(mut ctx: SessionContext) -> Uplink {
        let snapshot = ctx.params.borrow_and_update().clone();
        Uplink {
            codec: RawLineCodec::new(ctx.limits.max_line_bytes),
            buf: BytesMut::with_capacity(READ_CHUNK_BYTES),
            out: Vec::with_capacity(READ_CHUNK_BYTES),
            events: Vec::new(),
            snapshot,
            sender_open: true,
            lines_received: 0,
            lines_forwarded: 0,
            bytes_forwarded: 0,
            targets_rewritten: 0,
            ctx,
        }
    }

    async fn run<R, W>(&mut self, reader: &mut R, writer: &mut W, gone: &CancellationToken) -> UpEnd
    where
        R: AsyncRead + Unpin,
        W: AsyncWrite + Unpin,
    {
        let idle = self.ctx.limits.sender_idle_timeout;
        loop {
            let stop = self.process(false);
            if let Err(end) = self.forward(writer).await {
                return end;
            }
            if let Some(end) = stop {
                return end;
            }
            self.buf.reserve(READ_CHUNK_BYTES);
            let read = tokio::select! {
                biased;
                _ = self.ctx.shutdown.cancelled() => return self.failed(|after_line| End::Shutdown { after_line }),
                _ = gone.cancelled() => return UpEnd::ControllerGone,
                r = timeout(idle, reader.read_buf(&mut self.buf)) => r,
            };
            match read {
                Err(_) => return self.failed(|after_line| End::SenderIdle { after_line }),
                Ok(Err(e)) => {
                    self.sender_open = false;
                    return self.sender_lost(&e);
                }
                Ok(Ok(0)) => {
                    self.sender_open = false;
                    let stop = self.process(true);
                    if let Err(end) = self.forward(writer).await {
                        return end;
                    }
                    return stop.unwrap_or(UpEnd::Finished);
                }
                Ok(Ok(_)) => {}
            }
        }
    }

    /// An end of the uplink's own, with the lines forwarded so far.
    fn failed(&self, end: impl FnOnce(u64) -> End) -> UpEnd {
        UpEnd::Failed(end(self.lines_forwarded))
    }

    fn sender_lost(&self, e: &std::io::Error) -> UpEnd {
        self.failed(|after_line| End::SenderLost {
            after_line,
            reason: e.to_string(),
        })
    }

    /// Feeds every complete line in the buffer (and at the end of the stream the rest, then
    /// `finish`) to the rewriter, then records the batch in the audit log. `Some` means
    /// stop after forwarding what `out` holds.
    fn process(&mut self, eof: bool) -> Option<UpEnd> {
        let mut stop = None;
        loop {
            let decoded = if eof {
                self.codec.decode_eof(&mut self.buf)
            } else {
                self.codec.decode(&mut self.buf)
            };
            let lines = match decoded {
                Ok(Some(lines)) => lines,
                Ok(None) => break,
                Err(LineCodecError::MaxLineLengthExceeded { .. }) => {
                    stop = Some(UpEnd::Failed(End::LineTooLong {
                        line: self.lines_received + 1,
                    }));
                    break;
                }
                Err(LineCodecError::Io(e)) => {
                    stop = Some(self.sender_lost(&e));
                    break;
                }
            };
            self.lines_received += lines.count;
            if self.ctx.params.has_changed().unwrap_or(false) {
                self.snapshot = self.ctx.params.borrow_and_update().clone();
            }
            if let Err(r) = self.ctx.rewriter.feed(
                &lines.bytes,
                &self.snapshot.compensator,
                &mut self.out,
                &mut self.events,
            ) {
                stop = Some(refused(&r));
                break;
            }
        }
        if eof && stop.is_none() {
            if let Err(r) = self.ctx.rewriter.finish(
                &self.snapshot.compensator,
                &mut self.out,
                &mut self.events,
            ) {
                stop = Some(refused(&r));
            }
        }
        if let Err(e) = self.record() {
            // Nothing of this batch may reach the controller unrecorded.
            self.out.clear();
            return Some(UpEnd::Failed(End::Audit {
                line: self.lines_forwarded + 1,
                reason: e.to_string(),
            }));
        }
        stop
    }

    /// Writes the batch's audit records and logs its warnings.
    fn record(&mut self) -> std::io::Result<()> {
        if self.events.is_empty() {
            return Ok(());
        }
        let time = rfc3339_utc(std::time::SystemTime::now());
        let mut records = Vec::with_capacity(self.events.len());
        for ev in &self.events {
            match ev {
                Event::Rewritten(c) => records.push(AuditRecord {
                    time: &time,
                    session: self.ctx.id,
                    peer: &self.ctx.peer,
                    line: c.line,
                    column: c.column,
                    name: c.name.as_deref(),
                    old_rax: &c.old_rax,
                    new_rax: &c.new_rax,
                    residual_mm: c.residual_mm,
                    orientation_residual_rad: c.orientation_residual_rad,
                    params_sha256: &self.snapshot.sha256,
                    mode: self.ctx.mode,
                }),
                Event::Finding(f) => tracing::warn!("forwarded unchanged (policy warn): {f}"),
            }
        }
        let result = self.ctx.audit.write_all(&records);
        if result.is_ok() {
            self.targets_rewritten += records.len() as u64;
        }
        drop(records);
        self.events.clear();
        result
    }

    /// Forwards what the rewriter emitted. A write is never cut short (that could leave
    /// half a statement at the controller); it is bounded by the controller's timeout.
    async fn forward<W: AsyncWrite + Unpin>(&mut self, writer: &mut W) -> Result<(), UpEnd> {
        if self.out.is_empty() {
            return Ok(());
        }
        let limit = self.ctx.limits.controller_idle_timeout;
        match timeout(limit, writer.write_all(&self.out)).await {
            Err(_) => Err(self.failed(|after_line| End::ControllerStalled { after_line })),
            Ok(Err(e)) => Err(self.failed(|after_line| End::ControllerLost {
                after_line,
                reason: format!("writing to the controller failed ({e})"),
            })),
            Ok(Ok(())) => {
                // Everything the rewriter emitted is in `out`, now written: its own count
                // of line feeds is the count forwarded.
                self.lines_forwarded = self.ctx.rewriter.emitted_line_feeds();
                self.bytes_forwarded += self.out.len() as u64;
                self.out.clear();
                Ok(())
            }
        }
    }
}

/// A statement the rewriter refused.
fn refused(e: &RewriteError) -> UpEnd {
    UpEnd::Failed(End::Refused {
        line: e.line,
        reason: format!("column {}: {}", e.column, e.kind),
    })
}

/// Reads and drops the sender's bytes until its end of stream, an error, or `stop`.
/// Returns whether the sender may still send.
pub(crate) async fn drain_until<R: AsyncRead + Unpin>(
    reader: &mut R,
    stop: &CancellationToken,
) -> bool {
    let mut scratch = vec![0u8; READ_CHUNK_BYTES];
    loop {
        tokio::select! {
            biased;
            _ = stop.cancelled() => return true,
            r = reader.read(&mut scratch) => match r {
                Ok(0) | Err(_) => return false,
                Ok(_) => {}
            },
        }
    }
}

/// How the controller's side ended.
#[derive(Clone, Debug, PartialEq, Eq)]
enum DownEnd {
    /// It closed after the uplink half-closed; `done`: its last line was `DONE …`, the
    /// normal end (else it dropped the connection before confirming the end).
    Closed {
        /// Whether the last line was `DONE …`.
        done: bool,
    },
    /// It closed while the uplink was still forwarding.
    ClosedEarly,
    /// Reading from it failed.
    Error(String),
    /// It was silent for too long while the daemon waited for its last answers.
    Stalled,
}

/// The controller's line that confirms the end of the stream (`DONE <n>`).
pub const CONTROLLER_DONE: &[u8] = b"DONE ";

/// The first bytes of the controller's last line, to tell a confirmed end from a drop.
#[derive(Debug, Default)]
struct LastLine {
    /// First bytes of the line in progress.
    current: Vec<u8>,
    /// First bytes of the last complete line.
    complete: Vec<u8>,
}

impl LastLine {
    /// Bytes kept of each line: enough to recognise [`CONTROLLER_DONE`].
    const KEEP: usize = 8;

    fn note(&mut self, chunk: &[u8]) {
        for segment in chunk.split_inclusive(|b| *b == b'\n') {
            let room = Self::KEEP.saturating_sub(self.current.len());
            self.current
                .extend_from_slice(&segment[..room.min(segment.len())]);
            if segment.ends_with(b"\n") {
                std::mem::swap(&mut self.current, &mut self.complete);
                self.current.clear();
            }
        }
    }

    /// Whether the last line (complete or not) is `DONE …`.
    fn is_done(&self) -> bool {
        let last = if self.current.is_empty() {
            &self.complete
        } else {
            &self.current
        };
        last.starts_with(CONTROLLER_DONE)
    }
}

/// What the downlink did.
struct DownReport {
    /// How the controller's side ended.
    end: DownEnd,
    /// Bytes relayed from the controller.
    reply_bytes: u64,
    /// Whether the last byte written to the sender was a line feed (or none was written).
    ends_with_newline: bool,
    /// Whether the sender still takes bytes.
    sender_ok: bool,
}

/// Copies the controller's replies to the sender unchanged until the controller closes.
async fn downlink<R, W>(
    reader: &mut R,
    writer: &mut W,
    up_done: &CancellationToken,
    shutdown: &CancellationToken,
    limits: &Limits,
) -> DownReport
where
    R: AsyncRead + Unpin,
    W: AsyncWrite + Unpin,
{
    let mut last = LastLine::default();
    let mut report = DownReport {
        end: DownEnd::Closed { done: false },
        reply_bytes: 0,
        ends_with_newline: true,
        sender_ok: true,
    };
    let mut buf = vec![0u8; READ_CHUNK_BYTES];
    let mut grace_deadline: Option<Instant> = None;
    loop {
        let read = if !up_done.is_cancelled() {
            tokio::select! {
                biased;
                r = reader.read(&mut buf) => r,
                _ = up_done.cancelled() => continue,
            }
        } else {
            // Waiting for the controller's last answers: bounded by its timeout, and by
            // the grace period once a stop was asked.
            if shutdown.is_cancelled() && grace_deadline.is_none() {
                grace_deadline = Some(Instant::now() + limits.shutdown_grace);
            }
            let mut deadline = Instant::now() + limits.controller_idle_timeout;
            if let Some(g) = grace_deadline {
                deadline = deadline.min(g);
            }
            tokio::select! {
                biased;
                r = reader.read(&mut buf) => r,
                _ = tokio::time::sleep_until(deadline) => {
                    report.end = DownEnd::Stalled;
                    return report;
                }
                _ = shutdown.cancelled(), if grace_deadline.is_none() => continue,
            }
        };
        match read {
            Ok(0) => {
                report.end = if up_done.is_cancelled() {
                    DownEnd::Closed {
                        done: last.is_done(),
                    }
                } else {
                    DownEnd::ClosedEarly
                };
                return report;
            }
            Err(e) => {
                report.end = DownEnd::Error(e.to_string());
                return report;
            }
            Ok(n) => {
                report.reply_bytes += n as u64;
                last.note(&buf[..n]);
                if report.sender_ok {
                    match timeout(limits.sender_idle_timeout, writer.write_all(&buf[..n])).await {
                        Ok(Ok(())) => report.ends_with_newline = buf[n - 1] == b'\n',
                        // The sender is gone or stuck: keep reading the controller to its end.
                        _ => report.sender_ok = false,
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compensate::{Compensator, Settings};
    use crate::config::ParamFile;
    use crate::kinematics::RobotModel;
    use crate::rapid::{rewrite_all, RewriteOptions};
    use tokio::io::{duplex, DuplexStream};

    struct Harness {
        ctx: SessionContext,
        _dir: tempfile::TempDir,
        audit_path: std::path::PathBuf,
        shutdown: CancellationToken,
    }

    fn compensator() -> Compensator {
        Compensator::new(
            &RobotModel::irb120(),
            &ParamFile::paper_table_ii(),
            Settings::default(),
        )
    }

    fn harness(audit: Option<&str>) -> Harness {
        let dir = tempfile::tempdir().unwrap();
        let audit_path = audit
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|| dir.path().join("audit.jsonl"));
        let (_tx, rx) = watch::channel(Arc::new(Snapshot {
            compensator: compensator(),
            sha256: "cafe".into(),
            version: 1,
        }));
        let shutdown = CancellationToken::new();
        Harness {
            ctx: SessionContext {
                id: 7,
                peer: "127.0.0.1:1".into(),
                limits: Limits {
                    max_line_bytes: 256,
                    ..Limits::default()
                },
                params: rx,
                mode: Mode::Pose,
                audit: Arc::new(AuditLog::open(&audit_path).unwrap()),
                rewriter: StreamRewriter::new(RewriteOptions::default()),
                shutdown: shutdown.clone(),
                control: None,
            },
            _dir: dir,
            audit_path,
            shutdown,
        }
    }

    /// A controller that answers `ACK <n>` per `;` it reads, `DONE <n>` at the end of
    /// stream, then closes; or drops the connection after `drop_after` bytes.
    async fn controller(mut s: DuplexStream, drop_after: Option<usize>) -> Vec<u8> {
        let mut got = Vec::new();
        let mut buf = [0u8; 7];
        let mut acks = 0;
        loop {
            let n = s.read(&mut buf).await.unwrap();
            if n == 0 {
                break;
            }
            got.extend_from_slice(&buf[..n]);
            if drop_after.is_some_and(|d| got.len() >= d) {
                return got;
            }
            for _ in buf[..n].iter().filter(|b| **b == b';') {
                acks += 1;
                s.write_all(format!("ACK {acks}\n").as_bytes())
                    .await
                    .unwrap();
            }
        }
        s.write_all(format!("DONE {acks}\n").as_bytes())
            .await
            .unwrap();
        got
    }

    /// Writes `text` in pieces of 5 bytes, half-closes, reads every reply.
    async fn sender(mut s: DuplexStream, text: &[u8]) -> Vec<u8> {
        for piece in text.chunks(5) {
            if s.write_all(piece).await.is_err() {
                break;
            }
        }
        let _ = s.shutdown().await;
        let mut replies = Vec::new();
        let _ = s.read_to_end(&mut replies).await;
        replies
    }

    async fn session(
        h: Harness,
        text: &[u8],
        drop_after: Option<usize>,
    ) -> (Report, Vec<u8>, String, String) {
        let (snd_a, snd_b) = duplex(16);
        let (ctl_a, ctl_b) = duplex(16);
        let audit_path = h.audit_path.clone();
        let (report, at_controller, replies) = tokio::join!(
            relay(snd_b, ctl_a, h.ctx),
            controller(ctl_b, drop_after),
            sender(snd_a, text),
        );
        // (/dev/full reads as endless zeros: only a file of ours is read back.)
        let audit = if audit_path.starts_with("/dev") {
            String::new()
        } else {
            std::fs::read_to_string(audit_path).unwrap()
        };
        (
            report,
            at_controller,
            String::from_utf8(replies).unwrap(),
            audit,
        )
    }

    const PROGRAM: &[u8] = b"MODULE M\r\n\
  CONST jointtarget j1 := [[10,20,30,0,40,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\r\n\
  PROC main()\r\n\
    MoveAbsJ j1, v100, fine, tool0;\r\n\
    MoveAbsJ [[0,10,\r\n      20,0,30,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;\r\n\
  ENDPROC\r\n\
ENDMODULE";

    #[test]
    fn the_controllers_last_line_tells_a_confirmed_end() {
        let mut l = LastLine::default();
        l.note(b"ACK 1 1\nACK 2 2\nDO");
        assert!(!l.is_done());
        l.note(b"NE 2\n");
        assert!(l.is_done());
        l.note(b"ACK 3 3\n");
        assert!(!l.is_done());
        let mut l = LastLine::default();
        l.note(b"ERR 4 unknown target `jX`\nDONE 3");
        assert!(
            l.is_done(),
            "a last line without its line feed still counts"
        );
        assert!(!LastLine::default().is_done());
    }

    #[tokio::test]
    async fn a_clean_session_forwards_the_rewrite_and_relays_every_reply() {
        let (report, got, replies, audit) = session(harness(None), PROGRAM, None).await;
        let want = rewrite_all(PROGRAM, &compensator(), RewriteOptions::default()).unwrap();
        assert_ne!(want.output, PROGRAM, "the program has targets to rewrite");
        assert_eq!(got, want.output);
        assert_eq!(replies, "ACK 1\nACK 2\nACK 3\nDONE 3\n");
        assert_eq!(report.end, End::Completed);
        assert_eq!(report.lines_received, 8);
        assert_eq!(report.lines_forwarded, 7);
        assert_eq!(report.targets_rewritten, 2);
        let rows: Vec<serde_json::Value> = audit
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0]["session"], 7);
        assert_eq!(rows[0]["line"], 2);
        assert_eq!(rows[0]["name"], "j1");
        assert_eq!(rows[1]["line"], 5);
        assert_eq!(rows[1]["old_rax"][2], "20");
        assert_eq!(rows[1]["params_sha256"], "cafe");
        assert_eq!(rows[1]["mode"], "pose");
    }

    #[tokio::test]
    async fn a_refusal_stops_forwarding_and_comes_last() {
        let text =
            b"a;\nb;\nMoveAbsJ [[0,111,0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v1, fine, t;\nc;\n";
        let (report, got, replies, audit) = session(harness(None), text, None).await;
        assert_eq!(got, b"a;\nb;\n".to_vec());
        let (acks, last) = replies.rsplit_once("ABSCOMP ERR ").unwrap();
        assert_eq!(acks, "ACK 1\nACK 2\nDONE 2\n");
        assert!(
            last.starts_with("3 refused: column 10: compensation refused"),
            "{last}"
        );
        assert!(last.ends_with("nothing from this statement on was forwarded\n"));
        assert!(matches!(report.end, End::Refused { line: 3, .. }));
        assert!(audit.is_empty());
    }

    #[tokio::test]
    async fn a_half_close_inside_a_target_statement_forwards_nothing_of_it() {
        let text = b"a;\nMoveAbsJ [[1,\n 2";
        let (report, got, replies, audit) = session(harness(None), text, None).await;
        assert_eq!(got, b"a;\n".to_vec());
        assert!(
            replies.starts_with("ACK 1\nDONE 1\nABSCOMP ERR 2 refused: "),
            "{replies}"
        );
        assert!(matches!(report.end, End::Refused { line: 2, .. }));
        assert!(audit.is_empty());
    }

    #[tokio::test]
    async fn an_over_long_line_is_not_forwarded() {
        let long = [&b"a;\n"[..], &[b'x'; 300][..], b";\nb;\n"].concat();
        let (report, got, replies, _) = session(harness(None), &long, None).await;
        assert_eq!(got, b"a;\n".to_vec());
        assert!(
            replies.ends_with(
                "ABSCOMP ERR 2 too-long: line longer than 256 bytes; \
                 nothing from this line on was forwarded\n"
            ),
            "{replies}"
        );
        assert_eq!(report.end, End::LineTooLong { line: 2 });
    }

    #[tokio::test]
    async fn a_lost_controller_is_reported_with_the_last_line_forwarded() {
        let text = b"a;\nb;\nc;\nd;\ne;\nf;\n";
        // The controller reads 6 bytes ("a;\nb;\n") and then drops the connection.
        let (report, got, replies, _) = session(harness(None), text, Some(6)).await;
        assert!(got.starts_with(b"a;\nb;\n"));
        let last = replies.lines().last().unwrap();
        let End::ControllerLost { after_line, .. } = report.end else {
            panic!("{:?}", report.end)
        };
        assert!(
            last.starts_with(&format!("ABSCOMP ERR {after_line} controller-lost: ")),
            "{last}"
        );
        assert!(last.ends_with(&format!("forwarded through line {after_line}")));
        assert!((2..=6).contains(&after_line), "{after_line}");
    }

    #[tokio::test]
    async fn an_unwritable_audit_log_forwards_nothing_unrecorded() {
        if !std::path::Path::new("/dev/full").exists() {
            eprintln!("skipped: no /dev/full");
            return;
        }
        let text =
            b"a;\nMoveAbsJ [[0,10,\n20,0,30,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v, fine, t;\nb;\n";
        let (report, got, replies, _) = session(harness(Some("/dev/full")), text, None).await;
        assert_eq!(got, b"a;\n".to_vec());
        assert!(
            matches!(report.end, End::Audit { line: 2, .. }),
            "{:?}",
            report.end
        );
        assert!(replies.contains("ABSCOMP ERR 2 audit:"), "{replies}");
    }

    #[tokio::test]
    async fn a_controller_that_does_not_read_stops_the_sender() {
        let h = harness(None);
        let (mut snd_a, snd_b) = duplex(64);
        let (ctl_a, mut ctl_b) = duplex(64);
        let session = tokio::spawn(relay(snd_b, ctl_a, h.ctx));
        let big = b"a;\n".repeat(10_000);
        // Nothing reads the controller's end: with 64-byte buffers the sender must block
        // long before 30 kB are taken (unblocked, the write would take microseconds).
        let blocked = timeout(Duration::from_millis(200), snd_a.write_all(&big)).await;
        assert!(blocked.is_err(), "the sender was never slowed down");
        // Start reading: everything arrives, in order.
        let reader = tokio::spawn(async move {
            let mut got = Vec::new();
            ctl_b.read_to_end(&mut got).await.unwrap();
            ctl_b.write_all(b"DONE 0\n").await.unwrap();
            got
        });
        snd_a.write_all(&big).await.unwrap();
        snd_a.shutdown().await.unwrap();
        let got = reader.await.unwrap();
        assert!(got.len() >= big.len() && got.len() <= 2 * big.len());
        assert!(got.chunks(3).all(|c| c == b"a;\n"));
        let report = session.await.unwrap();
        assert_eq!(report.end, End::Completed);
        drop(h.shutdown);
    }

    #[tokio::test]
    async fn a_stop_request_ends_the_session_at_a_whole_statement() {
        let h = harness(None);
        let shutdown = h.shutdown.clone();
        let (mut snd_a, snd_b) = duplex(64);
        let (ctl_a, ctl_b) = duplex(64);
        let session = tokio::spawn(relay(snd_b, ctl_a, h.ctx));
        let ctl = tokio::spawn(controller(ctl_b, None));
        snd_a.write_all(b"a;\nb;\nMoveAbsJ [[1,\n").await.unwrap();
        // Wait until the controller acknowledged both whole statements.
        let mut seen = Vec::new();
        while !String::from_utf8_lossy(&seen).contains("ACK 2\n") {
            let mut b = [0u8; 64];
            let n = snd_a.read(&mut b).await.unwrap();
            seen.extend_from_slice(&b[..n]);
        }
        shutdown.cancel();
        // A sender that has nothing more to say half-closes (else the daemon lingers).
        snd_a.shutdown().await.unwrap();
        let mut rest = Vec::new();
        snd_a.read_to_end(&mut rest).await.unwrap();
        seen.extend(rest);
        assert_eq!(
            String::from_utf8(seen).unwrap(),
            "ACK 1\nACK 2\nDONE 2\nABSCOMP ERR 2 shutdown: the daemon is stopping; \
             forwarded through line 2\n"
        );
        assert_eq!(ctl.await.unwrap(), b"a;\nb;\n".to_vec());
        assert_eq!(session.await.unwrap().end, End::Shutdown { after_line: 2 });
    }
}
