//! The seam between a session and the RAPID rewriter: a session feeds the sender's lines in
//! and forwards only what comes out. Kept narrow so that the session can be tested with a
//! small fake and does not depend on the rewriter's internals.

use std::sync::Arc;

use crate::compensate::Compensator;

/// A target the rewriter compensated.
#[derive(Clone, Debug, PartialEq)]
pub struct Rewritten {
    /// 1-based line of the target in the sender's stream.
    pub line: u64,
    /// 1-based column of the target.
    pub column: u64,
    /// The declared name, none for an inline target.
    pub name: Option<String>,
    /// The joint values as written by the sender, degrees.
    pub old_rax: [String; 6],
    /// The joint values forwarded, degrees.
    pub new_rax: [String; 6],
    /// Predicted measured-point residual after compensation, mm.
    pub residual_mm: f64,
    /// Predicted flange orientation residual after compensation, rad.
    pub orientation_residual_rad: f64,
}

/// What the rewriter reports while it works.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// A target was compensated.
    Rewritten(Box<Rewritten>),
    /// Something was forwarded unchanged that a person should know about (policy `warn`).
    Warning {
        /// 1-based line.
        line: u64,
        /// 1-based column.
        column: u64,
        /// What it is.
        message: String,
    },
}

/// Why the rewriter stopped: nothing from this statement on may be forwarded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Refused {
    /// 1-based line of the statement at fault.
    pub line: u64,
    /// 1-based column.
    pub column: u64,
    /// Why, for the person holding the program.
    pub reason: String,
}

/// The rewriter as a session uses it. Output appended to `out` is final and in order; a
/// statement holding a target is appended only whole; after an error nothing more is.
pub trait Rewrite: Send {
    /// Feeds the next chunk of the sender's stream; every statement completed inside this
    /// call is compensated with `comp`.
    fn feed(
        &mut self,
        chunk: &[u8],
        comp: &Compensator,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
    ) -> Result<(), Refused>;

    /// End of the stream: flushes the rest; an unterminated target statement is refused.
    fn finish(
        &mut self,
        comp: &Compensator,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
    ) -> Result<(), Refused>;
}

/// Makes a fresh rewriter for each session.
pub type RewriterFactory = Arc<dyn Fn() -> Box<dyn Rewrite> + Send + Sync>;
