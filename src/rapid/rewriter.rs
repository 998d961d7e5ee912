//! The streaming rewriter: bytes in, in chunks of any size; final bytes out, with every
//! statement that holds a joint target held back until its `;` and emitted whole,
//! compensated. The emission rules are stated in the [module docs](super).

use crate::compensate::Compensator;

use super::axis_texts::AxisTexts;
use super::error::{RewriteError, RewriteErrorKind};
use super::fast::{self, FastTarget};
use super::finding::{Finding, FindingKind, Policy};
use super::format::{DEFAULT_DECIMALS, MAX_DECIMALS, MIN_DECIMALS};
use super::jointtarget::{Cursor, JointLiteral};
use super::keyword::{keyword, Kw};
use super::lexer::{Lexer, TokKind, Token};
use super::names::{Entry, Names, Storage};
use super::scan::ScannedTarget;
use super::statement::{
    compensate_literal, declare, finding, note_compensated_use, plan_declaration, plan_moveabsj,
    Ctx, DeclWords, Plan, MAX_NAME_BYTES,
};

/// Default limit on a held statement, bytes.
pub const DEFAULT_MAX_STATEMENT_BYTES: usize = 64 * 1024;

/// How the rewriter decides and prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RewriteOptions {
    /// What a target that text cannot reach does: error (`Reject`) or event (`Warn`).
    pub policy: Policy,
    /// Decimals of a rewritten joint value (fewer where a single-precision `num` could
    /// not keep them), 1 to 7.
    pub decimals: usize,
    /// Largest statement that may be held back, bytes; longer is an error.
    pub max_statement_bytes: usize,
}

impl Default for RewriteOptions {
    fn default() -> RewriteOptions {
        RewriteOptions {
            policy: Policy::Reject,
            decimals: DEFAULT_DECIMALS,
            max_statement_bytes: DEFAULT_MAX_STATEMENT_BYTES,
        }
    }
}

/// What the rewriter reports besides its output bytes.
// The variants' shapes are the API the daemon codes against; events are short-lived.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// A target was compensated.
    Rewritten(Change),
    /// A target that text cannot reach (policy `warn`; under `reject` it is an error).
    Finding(Finding),
}

/// One compensated target.
#[derive(Clone, Debug, PartialEq)]
pub struct Change {
    /// 1-based line of the target's opening `[`.
    pub line: u64,
    /// 1-based column (characters) of the target's opening `[`.
    pub column: u64,
    /// The declared name (`jHome`, `jPath{3}`), `None` for an inline MoveAbsJ target.
    pub name: Option<String>,
    /// The original text of `rax_1..rax_6` (degrees).
    pub old_rax: AxisTexts,
    /// The text written instead (unchanged where the value moved by less than half a unit
    /// of the last printed decimal).
    pub new_rax: AxisTexts,
    /// Predicted distance of the measured point from its nominal position, mm.
    pub residual_mm: f64,
    /// Predicted angle between the actual and nominal flange orientation, rad.
    pub orientation_residual_rad: f64,
}

/// Longest token in progress that is held back in pass-through text, bytes; a longer one
/// can be neither a keyword nor a declared name, so it streams.
const MAX_PENDING_TOKEN_BYTES: u64 = MAX_NAME_BYTES as u64;

/// What the rewriter is doing at the statement level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// Pass-through text.
    Pass,
    /// `LOCAL`/`TASK`/`CONST`/`VAR`/`PERS` seen: held until the type shows whether this
    /// declares a `jointtarget`. `storage` tells whether `CONST`/`VAR`/`PERS` was seen.
    DeclCandidate {
        /// Whether `CONST`, `VAR` or `PERS` was among the keywords.
        storage: bool,
    },
    /// A `jointtarget` declaration, held to its `;`.
    Decl,
    /// A `MoveAbsJ`, held to its `;`.
    MoveAbsJ,
    /// A declared jointtarget name in pass-through code: held until the next tokens show
    /// whether it is assigned (`name :=`, `name.robax.rax_2 :=`, `name{i} :=`).
    AssignCandidate(AssignStep),
}

/// Where an assignment candidate is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum AssignStep {
    /// After the name or a component or an index.
    AfterName,
    /// After a `.`.
    AfterDot,
    /// Inside `{…}`, at this nesting.
    InIndex(u32),
}

/// Counts the lines of the bytes emitted so far.
#[derive(Clone, Copy, Debug, Default)]
struct LineCount {
    /// Newlines emitted.
    newlines: u64,
    /// Whether anything was emitted.
    any: bool,
    /// Whether the last emitted byte is `\n`.
    last_nl: bool,
}

impl LineCount {
    fn note(&mut self, bytes: &[u8]) {
        if let Some(&last) = bytes.last() {
            let newlines = crate::lines::count_line_feeds(bytes);
            self.note_counted(newlines, last == b'\n');
        }
    }

    /// Notes some (at least one) bytes holding `newlines` line feeds, the last byte one
    /// if `ends_with_newline`.
    fn note_counted(&mut self, newlines: u64, ends_with_newline: bool) {
        self.newlines += newlines;
        self.any = true;
        self.last_nl = ends_with_newline;
    }

    fn line(&self) -> u64 {
        if self.any {
            self.newlines + 1 - u64::from(self.last_nl)
        } else {
            0
        }
    }
}

/// The streaming RAPID rewriter. One per stream; see the [module docs](super) for what it
/// guarantees.
#[derive(Debug)]
pub struct StreamRewriter {
    /// Policy, decimals and the statement limit.
    options: RewriteOptions,
    /// The resumable lexer.
    lexer: Lexer,
    /// Bytes received and not yet emitted (plus, transiently, emitted ones before
    /// compaction); `buf[0]` is at absolute offset `origin`.
    buf: Vec<u8>,
    /// Absolute stream offset of `buf[0]`.
    origin: u64,
    /// Absolute offset up to which output has been produced.
    emitted: u64,
    /// The statement-level state.
    mode: Mode,
    /// Where the held region starts (valid while `mode` holds).
    hold_start: u64,
    /// Line of the held region's first token.
    hold_line: u64,
    /// Column of the held region's first token.
    hold_col: u64,
    /// The held statement's tokens (no comments).
    toks: Vec<Token>,
    /// The plan of the statement being completed (kept for its allocations).
    plan: Plan,
    /// The name token of an assignment candidate.
    assign_name: Option<Token>,
    /// Bracket nesting of pass-through code (reset at `;`).
    depth: u32,
    /// Inside a declaration of another type, up to its `;`: its name is no assignment.
    other_decl: bool,
    /// The previous token was `jointtarget` inside parentheses: a parameter name follows.
    param_type: bool,
    /// Declared jointtarget names.
    names: Names,
    /// Statements completed (`;` outside strings and comments).
    statements: u64,
    /// Lines of the emitted bytes.
    lines: LineCount,
    /// The error that stopped the rewriter, returned again by every later call.
    failed: Option<RewriteError>,
    /// Whether [`StreamRewriter::finish`] has run.
    finished: bool,
}

impl StreamRewriter {
    /// A rewriter at the start of a stream.
    pub fn new(options: RewriteOptions) -> StreamRewriter {
        StreamRewriter {
            options,
            lexer: Lexer::default(),
            buf: Vec::new(),
            origin: 0,
            emitted: 0,
            mode: Mode::Pass,
            hold_start: 0,
            hold_line: 1,
            hold_col: 1,
            toks: Vec::new(),
            plan: Plan::default(),
            assign_name: None,
            depth: 0,
            other_decl: false,
            param_type: false,
            names: Names::default(),
            statements: 0,
            lines: LineCount::default(),
            failed: None,
            finished: false,
        }
    }

    /// The options in force.
    pub fn options(&self) -> &RewriteOptions {
        &self.options
    }

    /// Feeds the next chunk (any split, even mid-UTF-8 or mid-number). Appends to `out`
    /// only bytes that are final; every statement completed inside this call is compensated
    /// with `comp` (so a reload between calls changes statements atomically).
    pub fn feed(
        &mut self,
        chunk: &[u8],
        comp: &Compensator,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
    ) -> Result<(), RewriteError> {
        self.process(chunk, Some(comp), out, events, &mut Vec::new(), false)
    }

    /// End of input: flushes the remainder; an unterminated statement that holds a
    /// target is an error (nothing of it is emitted).
    pub fn finish(
        &mut self,
        comp: &Compensator,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
    ) -> Result<(), RewriteError> {
        self.process(&[], Some(comp), out, events, &mut Vec::new(), true)
    }

    /// Statements completed so far (each `;` outside strings and comments).
    pub fn statements(&self) -> u64 {
        self.statements
    }

    /// 1-based line of the last byte emitted to `out` (0 before any).
    pub fn emitted_line(&self) -> u64 {
        self.lines.line()
    }

    /// Line feeds emitted to `out` so far (replacement texts hold none).
    pub fn emitted_line_feeds(&self) -> u64 {
        self.lines.newlines
    }

    /// Bytes received but not yet emitted (held or pending), for monitoring.
    pub fn held_bytes(&self) -> u64 {
        self.lexer.pos() - self.emitted
    }

    /// The error that stopped this rewriter, if any.
    pub fn error(&self) -> Option<&RewriteError> {
        self.failed.as_ref()
    }

    /// The one mechanism behind [`feed`](Self::feed), [`finish`](Self::finish) and the
    /// scan: `comp = None` records targets into `scanned` instead of compensating them.
    pub(crate) fn process(
        &mut self,
        chunk: &[u8],
        comp: Option<&Compensator>,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
        scanned: &mut Vec<ScannedTarget>,
        eof: bool,
    ) -> Result<(), RewriteError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        if self.finished {
            if chunk.is_empty() && eof {
                return Ok(());
            }
            return Err(RewriteError {
                line: self.lexer.line(),
                column: self.lexer.col(),
                kind: RewriteErrorKind::AfterFinish,
            });
        }
        if let Err(e) = self.check_options() {
            return self.fail(e, out);
        }
        self.buf.extend_from_slice(chunk);
        while let Some(t) = self.lexer.next(&self.buf, self.origin, eof) {
            if let Err(e) = self.on_token(t, comp, out, events, scanned) {
                return self.fail(e, out);
            }
        }
        if self.holding() && self.lexer.pos() - self.hold_start > self.limit() {
            let e = self.too_long();
            return self.fail(e, out);
        }
        if eof {
            match self.mode {
                Mode::Decl | Mode::MoveAbsJ => {
                    let e = RewriteError {
                        line: self.hold_line,
                        column: self.hold_col,
                        kind: RewriteErrorKind::Unterminated,
                    };
                    return self.fail(e, out);
                }
                Mode::DeclCandidate { .. } | Mode::AssignCandidate(_) => self.release(),
                Mode::Pass => {}
            }
            self.finished = true;
        }
        let limit = self.emit_limit();
        self.emit_upto(limit, out);
        self.compact();
        Ok(())
    }

    fn check_options(&self) -> Result<(), RewriteError> {
        let o = &self.options;
        let bad = |m: String| RewriteError {
            line: 1,
            column: 1,
            kind: RewriteErrorKind::InvalidOptions(m),
        };
        if !(MIN_DECIMALS..=MAX_DECIMALS).contains(&o.decimals) {
            return Err(bad(format!(
                "decimals must be {MIN_DECIMALS} to {MAX_DECIMALS}, got {}",
                o.decimals
            )));
        }
        if o.max_statement_bytes == 0 {
            return Err(bad("max_statement_bytes must be positive".to_string()));
        }
        Ok(())
    }

    fn limit(&self) -> u64 {
        self.options.max_statement_bytes as u64
    }

    fn too_long(&self) -> RewriteError {
        RewriteError {
            line: self.hold_line,
            column: self.hold_col,
            kind: RewriteErrorKind::StatementTooLong {
                limit_bytes: self.options.max_statement_bytes,
            },
        }
    }

    /// Records the error, emits the final bytes before the failing statement, and stops.
    fn fail(&mut self, e: RewriteError, out: &mut Vec<u8>) -> Result<(), RewriteError> {
        if self.holding() {
            self.emit_upto(self.hold_start, out);
        }
        self.failed = Some(e.clone());
        Err(e)
    }

    fn holding(&self) -> bool {
        self.mode != Mode::Pass
    }

    /// Up to where the received bytes are final.
    fn emit_limit(&self) -> u64 {
        if self.holding() {
            return self.hold_start;
        }
        match self.lexer.pending_start() {
            Some(s) if self.lexer.pos() - s <= MAX_PENDING_TOKEN_BYTES => s.max(self.emitted),
            _ => self.lexer.pos(),
        }
    }

    fn emit_upto(&mut self, limit: u64, out: &mut Vec<u8>) {
        if limit <= self.emitted {
            return;
        }
        let a = (self.emitted - self.origin) as usize;
        let b = (limit - self.origin) as usize;
        let bytes = &self.buf[a..b];
        self.lines.note(bytes);
        out.extend_from_slice(bytes);
        self.emitted = limit;
    }

    /// Drops emitted bytes from the buffer (amortised: only when they are a large part).
    fn compact(&mut self) {
        let k = (self.emitted - self.origin) as usize;
        if k > 0 && (k >= self.buf.len() / 2 || self.buf.len() - k < 4096) {
            self.buf.drain(..k);
            self.origin = self.emitted;
        }
    }

    fn hold(&mut self, mode: Mode, t: &Token) {
        self.mode = mode;
        self.hold_start = t.start;
        self.hold_line = t.line;
        self.hold_col = t.col;
        self.toks.clear();
        self.toks.push(*t);
    }

    fn release(&mut self) {
        self.mode = Mode::Pass;
        self.toks.clear();
        self.assign_name = None;
    }

    fn text(&self, t: &Token) -> &[u8] {
        tok_text(&self.buf, self.origin, t)
    }

    fn on_token(
        &mut self,
        t: Token,
        comp: Option<&Compensator>,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
        scanned: &mut Vec<ScannedTarget>,
    ) -> Result<(), RewriteError> {
        if self.holding() && t.end - self.hold_start > self.limit() {
            return Err(self.too_long());
        }
        match self.mode {
            Mode::Pass => self.pass_token(t, comp, out, events, scanned),
            Mode::DeclCandidate { storage } => {
                if t.kind == TokKind::Ident {
                    match keyword(self.text(&t)) {
                        Some(Kw::Scope | Kw::Storage) => {
                            let storage = storage || keyword(self.text(&t)) == Some(Kw::Storage);
                            self.mode = Mode::DeclCandidate { storage };
                            self.toks.push(t);
                            return Ok(());
                        }
                        Some(Kw::JointTarget) if storage => {
                            if self.fast_declaration(&t, comp, out, events, scanned) {
                                return Ok(());
                            }
                            self.mode = Mode::Decl;
                            self.toks.push(t);
                            return Ok(());
                        }
                        _ => {}
                    }
                }
                // Not a jointtarget declaration: the held keywords are final after all.
                self.release();
                self.other_decl = storage;
                self.pass_token(t, comp, out, events, scanned)
            }
            Mode::Decl | Mode::MoveAbsJ => {
                self.toks.push(t);
                if t.is(b';') {
                    self.statements += 1;
                    self.complete(comp, out, events, scanned)?;
                    self.release();
                    self.depth = 0;
                    self.other_decl = false;
                    self.param_type = false;
                }
                Ok(())
            }
            Mode::AssignCandidate(step) => {
                let next = match (step, t.kind) {
                    (AssignStep::AfterName, TokKind::Assign) => {
                        self.assignment(events)?;
                        self.release();
                        return Ok(());
                    }
                    (AssignStep::AfterName, TokKind::Punct(b'.')) => Some(AssignStep::AfterDot),
                    (AssignStep::AfterName, TokKind::Punct(b'{')) => Some(AssignStep::InIndex(1)),
                    (AssignStep::AfterDot, TokKind::Ident) => Some(AssignStep::AfterName),
                    (AssignStep::InIndex(_), TokKind::Punct(b';')) => None,
                    (AssignStep::InIndex(n), TokKind::Punct(b'{')) => {
                        Some(AssignStep::InIndex(n + 1))
                    }
                    (AssignStep::InIndex(1), TokKind::Punct(b'}')) => Some(AssignStep::AfterName),
                    (AssignStep::InIndex(n), TokKind::Punct(b'}')) => {
                        Some(AssignStep::InIndex(n - 1))
                    }
                    (AssignStep::InIndex(n), _) => Some(AssignStep::InIndex(n)),
                    _ => None,
                };
                match next {
                    Some(s) => {
                        self.mode = Mode::AssignCandidate(s);
                        self.toks.push(t);
                        Ok(())
                    }
                    None => {
                        self.release();
                        self.pass_token(t, comp, out, events, scanned)
                    }
                }
            }
        }
    }

    /// A token of pass-through code: tracks nesting, scopes and parameters, and starts a
    /// hold where a target or an assignment may begin (or, for a `MoveAbsJ` the fast path
    /// takes, emits the whole statement).
    fn pass_token(
        &mut self,
        t: Token,
        comp: Option<&Compensator>,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
        scanned: &mut Vec<ScannedTarget>,
    ) -> Result<(), RewriteError> {
        let param_type = std::mem::take(&mut self.param_type);
        match t.kind {
            TokKind::Punct(b';') => {
                self.statements += 1;
                self.depth = 0;
                self.other_decl = false;
            }
            TokKind::Punct(b'(' | b'[' | b'{') => self.depth += 1,
            TokKind::Punct(b')' | b']' | b'}') => self.depth = self.depth.saturating_sub(1),
            TokKind::Ident if t.end - t.start <= MAX_NAME_BYTES as u64 => {
                let w = self.text(&t);
                if self.depth > 0 {
                    if param_type {
                        let entry = Entry {
                            display: String::from_utf8_lossy(w).into_owned(),
                            storage: Storage::Param,
                            literal: false,
                            dims: 0,
                            module_local: false,
                            decl_line: t.line,
                            assigned_line: None,
                            used_line: None,
                        };
                        let key = w.to_vec();
                        self.names.declare(&key, entry);
                    } else if keyword(w) == Some(Kw::JointTarget) {
                        self.param_type = true;
                    }
                    return Ok(());
                }
                match keyword(w) {
                    Some(Kw::MoveAbsJ) => {
                        if !self.fast_moveabsj(&t, comp, out, events, scanned) {
                            self.hold(Mode::MoveAbsJ, &t);
                        }
                    }
                    Some(Kw::Storage) => self.hold(Mode::DeclCandidate { storage: true }, &t),
                    Some(Kw::Scope) => self.hold(Mode::DeclCandidate { storage: false }, &t),
                    Some(Kw::Routine) => self.names.enter_routine(),
                    Some(Kw::EndRoutine) => self.names.leave_routine(),
                    Some(Kw::EndModule) => self.names.end_module(),
                    Some(Kw::JointTarget) => {}
                    None => {
                        if !self.other_decl
                            && !self.names.is_empty()
                            && self
                                .names
                                .get_mut(tok_text(&self.buf, self.origin, &t))
                                .is_some()
                        {
                            self.hold(Mode::AssignCandidate(AssignStep::AfterName), &t);
                            self.assign_name = Some(t);
                        }
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// `name … :=` outside a declaration: the name's value changes at run time.
    fn assignment(&mut self, events: &mut Vec<Event>) -> Result<(), RewriteError> {
        let Some(at) = self.assign_name else {
            return Ok(());
        };
        let Some(e) = self.names.get_mut(tok_text(&self.buf, self.origin, &at)) else {
            return Ok(());
        };
        if e.storage == Storage::Param {
            return Ok(());
        }
        e.assigned_line.get_or_insert(at.line);
        let Some(used) = e.used_line else {
            return Ok(());
        };
        let message = format!(
            "`{}` is assigned at run time here, after the MoveAbsJ on line {used} used its declared value: that move may run with an uncompensated target",
            e.display
        );
        finding(
            self.options.policy,
            FindingKind::RuntimeRecord,
            &at,
            message,
            events,
        )
    }

    /// The held statement's `;` has arrived: plan it, and emit it whole if it succeeds.
    fn complete(
        &mut self,
        comp: Option<&Compensator>,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
        scanned: &mut Vec<ScannedTarget>,
    ) -> Result<(), RewriteError> {
        let toks = std::mem::take(&mut self.toks);
        let mut plan = self.take_plan();
        let result = {
            let mut cur = Cursor {
                toks: &toks,
                i: 0,
                text: &self.buf,
                origin: self.origin,
            };
            let mut ctx = Ctx {
                names: &mut self.names,
                options: &self.options,
                comp,
            };
            match self.mode {
                Mode::MoveAbsJ => plan_moveabsj(&mut cur, &mut ctx, &mut plan),
                _ => plan_declaration(&mut cur, &mut ctx, &mut plan),
            }
        };
        let end = toks.last().map(|t| t.end).unwrap_or(self.hold_start);
        self.toks = toks;
        if let Err(e) = result {
            self.plan = plan;
            return Err(e);
        }
        self.emit_plan(self.hold_start, end, plan, out, events, scanned);
        Ok(())
    }

    /// A `MoveAbsJ` in plain text, whole in the buffer, with an inline literal or a name
    /// that passes ([`note_compensated_use`]: declared with a literal, compensated there):
    /// planned and emitted straight from the bytes ([`super::fast`]), as [`plan_moveabsj`]
    /// would. `false` (nothing done) sends it through the token path, which also reports
    /// every error and finding.
    fn fast_moveabsj(
        &mut self,
        kw: &Token,
        comp: Option<&Compensator>,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
        scanned: &mut Vec<ScannedTarget>,
    ) -> bool {
        let rest = after(&self.buf, self.origin, kw);
        let Some(m) = fast::moveabsj(rest, kw.end, self.lexer.line(), self.lexer.col()) else {
            return false;
        };
        let end = kw.end + m.extent.len as u64;
        if end - kw.start > self.limit() {
            return false;
        }
        let plan = match &m.target {
            FastTarget::Literal(lit) => match self.plan_literal(lit, None, comp) {
                Some(plan) => plan,
                None => return false,
            },
            FastTarget::Name { span, line } => {
                let name = rest.get(span.0..span.1).unwrap_or(&[]);
                if !note_compensated_use(&mut self.names, name, *line) {
                    return false;
                }
                self.take_plan()
            }
        };
        // The keyword holds no line feed.
        self.emit_fast(kw.start, end, 0, m.extent, plan, out, events, scanned);
        true
    }

    /// The reused plan buffer, emptied (hand it back through `self.plan` once used).
    fn take_plan(&mut self) -> Plan {
        let mut plan = std::mem::take(&mut self.plan);
        plan.clear();
        plan
    }

    /// The plan for one literal read by the fast path, or `None` (the plan buffer kept)
    /// where [`compensate_literal`] fails: the token path then reports the error.
    fn plan_literal(
        &mut self,
        lit: &JointLiteral,
        name: Option<String>,
        comp: Option<&Compensator>,
    ) -> Option<Plan> {
        let mut plan = self.take_plan();
        let cur = Cursor {
            toks: &[],
            i: 0,
            text: &self.buf,
            origin: self.origin,
        };
        let ctx = Ctx {
            names: &mut self.names,
            options: &self.options,
            comp,
        };
        let declaration = name.is_some();
        match compensate_literal(&cur, lit, name, declaration, &ctx, &mut plan) {
            Ok(()) => Some(plan),
            Err(_) => {
                self.plan = plan;
                None
            }
        }
    }

    /// Ends a statement `[start, end)` read by the fast path: the lexer moves past the
    /// bytes after the keyword (`extent`), and the statement, with `head_newlines` line
    /// feeds before those bytes, is emitted with `plan`.
    #[allow(clippy::too_many_arguments)]
    fn emit_fast(
        &mut self,
        start: u64,
        end: u64,
        head_newlines: u64,
        extent: fast::Extent,
        plan: Plan,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
        scanned: &mut Vec<ScannedTarget>,
    ) {
        self.lexer
            .skip_ascii_counted(extent.len, extent.newlines, extent.last_newline);
        self.statements += 1;
        self.release();
        self.depth = 0;
        self.other_decl = false;
        self.param_type = false;
        self.emit_upto(start, out);
        // The statement ends with its `;`.
        self.lines
            .note_counted(head_newlines + extent.newlines, false);
        self.emit_counted(start, end, plan, out, events, scanned);
    }

    /// A `CONST` or `VAR` jointtarget declaration with a literal value in plain text, whole
    /// in the buffer, whose keywords up to `jointtarget` (`kw`) are held: planned and
    /// emitted straight from the bytes ([`super::fast`]), as [`plan_declaration`] would.
    /// `false` (nothing done) sends it through the token path: also every `PERS` (a
    /// finding), array and error.
    fn fast_declaration(
        &mut self,
        kw: &Token,
        comp: Option<&Compensator>,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
        scanned: &mut Vec<ScannedTarget>,
    ) -> bool {
        let mut words = DeclWords::default();
        for t in &self.toks {
            if !words.take(tok_text(&self.buf, self.origin, t)) {
                return false;
            }
        }
        if words.storage == Storage::Pers {
            return false;
        }
        let rest = after(&self.buf, self.origin, kw);
        let Some(d) = fast::declaration(rest, kw.end, self.lexer.line(), self.lexer.col()) else {
            return false;
        };
        let end = kw.end + d.extent.len as u64;
        let (n0, n1) = d.name;
        let Some(name) = rest
            .get(n0..n1)
            .filter(|n| n.len() <= MAX_NAME_BYTES)
            .and_then(|n| std::str::from_utf8(n).ok())
            .map(str::to_string)
        else {
            return false;
        };
        if end - self.hold_start > self.limit() {
            return false;
        }
        let Some(plan) = self.plan_literal(&d.lit, Some(name.clone()), comp) else {
            return false;
        };
        declare(&mut self.names, name, words, true, 0, self.hold_line);
        let a = (kw.end - self.origin) as usize;
        let held = self
            .buf
            .get((self.hold_start - self.origin) as usize..a)
            .unwrap_or(&[]);
        let head_newlines = crate::lines::count_line_feeds(held);
        self.emit_fast(
            self.hold_start,
            end,
            head_newlines,
            d.extent,
            plan,
            out,
            events,
            scanned,
        );
        true
    }

    /// Emits the completed statement `[start, end)` with its planned replacements, and
    /// hands over its events.
    fn emit_plan(
        &mut self,
        start: u64,
        end: u64,
        plan: Plan,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
        scanned: &mut Vec<ScannedTarget>,
    ) {
        self.emit_upto(start, out);
        // Replaced numbers and their new texts hold no newline, and the statement ends with
        // its `;` either way: the output has the lines of the original span.
        let whole = &self.buf[(start - self.origin) as usize..(end - self.origin) as usize];
        self.lines.note(whole);
        self.emit_counted(start, end, plan, out, events, scanned);
    }

    /// [`StreamRewriter::emit_plan`] once everything before `start` is emitted and the
    /// statement's lines are counted.
    fn emit_counted(
        &mut self,
        start: u64,
        end: u64,
        mut plan: Plan,
        out: &mut Vec<u8>,
        events: &mut Vec<Event>,
        scanned: &mut Vec<ScannedTarget>,
    ) {
        out.reserve((end - start) as usize + plan.text.len());
        let mut pos = start;
        for &(s, e, ta, tb) in &plan.replacements {
            let a = (pos - self.origin) as usize;
            let b = (s - self.origin) as usize;
            out.extend_from_slice(&self.buf[a..b]);
            out.extend_from_slice(plan.text.as_bytes().get(ta..tb).unwrap_or(&[]));
            pos = e;
        }
        let a = (pos - self.origin) as usize;
        let b = (end - self.origin) as usize;
        out.extend_from_slice(&self.buf[a..b]);
        self.emitted = end;
        events.append(&mut plan.events);
        scanned.append(&mut plan.scanned);
        self.plan = plan;
    }
}

/// The bytes after the token `kw` in `buf` (whose first byte is at absolute offset
/// `origin`): what the fast paths read.
fn after<'a>(buf: &'a [u8], origin: u64, kw: &Token) -> &'a [u8] {
    buf.get((kw.end.saturating_sub(origin)) as usize..)
        .unwrap_or(&[])
}

/// The bytes of `t` in `buf` (whose first byte is at absolute offset `origin`).
fn tok_text<'a>(buf: &'a [u8], origin: u64, t: &Token) -> &'a [u8] {
    let a = (t.start.saturating_sub(origin)) as usize;
    let b = (t.end.saturating_sub(origin)) as usize;
    buf.get(a..b).unwrap_or(&[])
}
