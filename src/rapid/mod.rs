//! RAPID rewriting: a streaming scanner that finds every `MoveAbsJ` joint target and every
//! `jointtarget` declaration, and rewrites only the six `rax` numbers of each with their
//! compensated values. Every other byte passes through unchanged.
//!
//! # Layout
//!
//! - `lexer`: the resumable byte lexer (comments `!`, strings with `""`, numbers,
//!   names); it can stop at any byte, even inside a token or a UTF-8 sequence.
//! - `jointtarget`: reading `[[rax×6],[eax×6]]` literals (and arrays of them) from
//!   tokens, with the exact span of every number.
//! - `keyword`: the few keywords the rewriter acts on, case-insensitive.
//! - `names`: the declared `jointtarget` names by scope, and what the stream did to them.
//! - `statement`: reading a held `MoveAbsJ` or declaration once its `;` has arrived.
//! - [`format`](mod@format): printing the new numbers (fixed decimals, at most 7 significant digits).
//! - [`finding`]: targets text cannot reach, and the [`Policy`] (`reject` | `warn`).
//! - [`error`]: [`RewriteError`], a kind plus line and column.
//! - [`rewriter`]: [`StreamRewriter`], the streaming state machine and its emission.
//! - [`scan`]: [`rewrite_all`] and [`scan_targets`], whole-buffer entries on top of it.
//!
//! # What is rewritten
//!
//! - The first argument of `MoveAbsJ` (any case, after an optional `\Conc`) when it is an
//!   inline `[[…],[…]]`. A later `[…]` argument (an inline speeddata) is not a target.
//! - The value of every `[LOCAL|TASK] CONST|VAR|PERS jointtarget name[{n,…}] := […];`,
//!   each element of an array value included.
//! - Only the six `rax` numbers: the external axes keep their text (`9E9`, `9E+09`,
//!   `3399.99`), and so does everything else, down to spacing and line endings. A new
//!   number has [`RewriteOptions::decimals`] decimals (default 4), no `+`, and never more
//!   than 7 significant digits (a RAPID `num` is single precision). A number whose
//!   compensated value moves by less than half a unit of its last printed decimal keeps its
//!   original text: the zero-error parameter file gives a byte-identical program.
//! - `MoveAbsJ name` with `name` declared earlier in the stream with a literal value passes
//!   through unchanged: the declaration was already rewritten. `MoveExtJ` moves only the
//!   external axes and is left alone; comments and strings are never rewritten.
//!
//! # Targets text cannot reach: findings
//!
//! Each is reported with line and column, and the [`Policy`] decides: under `reject`
//! (default) it is a [`RewriteErrorKind::Finding`] error naming the line; under `warn` it
//! is an [`Event::Finding`] and its text passes through unchanged.
//! - [`FindingKind::UndeclaredName`]: `MoveAbsJ name` with no declaration earlier in the
//!   stream (declarations come before use in a module; one in a later module or another
//!   file is not seen), or with a routine parameter.
//! - [`FindingKind::ArrayElement`]: `MoveAbsJ j{5}` or `J{idx + 1}` where `j` is not an
//!   array declared earlier with a literal value, or is assigned at run time. An element
//!   of an array declared with a literal and never assigned passes, like a named target.
//! - [`FindingKind::RuntimeRecord`]: a name declared without a literal (`VAR jointtarget
//!   p;`, `:= CJointT()`), a record component (`rec.jt`), or a name assigned at run time
//!   (`p := …`, `p.robax.rax_2 := -14`, `j{i} := …`). An assignment seen *after* a
//!   MoveAbsJ already passed the name on is reported at the assignment, since that move
//!   may run after it.
//! - [`FindingKind::FunctionResult`]: `MoveAbsJ CalcJointT(…), …`.
//! - [`FindingKind::Pers`]: a persistent keeps its value on the controller, so rewriting
//!   a `PERS` declaration's initial value may change nothing if the persistent already
//!   exists in the task. Design: the PERS declaration is rewritten like any other and the
//!   `Pers` finding is reported with it. Under `reject` the finding is an error, so a
//!   program with a PERS jointtarget is refused until the operator chooses `warn` (and
//!   makes sure the persistent is reloaded) or turns it into a `CONST`. A `PERS` without
//!   a value here is reported where a MoveAbsJ uses it.
//!
//! A compensation [`Refusal`](crate::compensate::Refusal) of any target is a
//! [`RewriteErrorKind::Refused`] error naming the line under both policies: `warn` never
//! forwards an uncompensated target. A target that is not a literal of six numbers and six
//! numbers is [`RewriteErrorKind::Malformed`], also under both policies.
//!
//! # Emission rules (what the daemon relies on)
//!
//! 1. A statement that holds a target (a `MoveAbsJ`, with inline or named target, or a
//!    `jointtarget` declaration, arrays and PERS included) is never emitted, not one byte
//!    of it, before its `;` has arrived and every target in it is compensated. It is then
//!    emitted whole, rewritten, compensated with the [`Compensator`](crate::compensate::Compensator)
//!    of the call in which its `;` arrived. A held statement starts at its first token
//!    (`MoveAbsJ`, or the first of `LOCAL`/`TASK`/`CONST`/`VAR`/`PERS`); the indentation
//!    before it is pass-through text.
//! 2. Text that holds no target is emitted as soon as it is known to be final: every byte
//!    up to the name or number being read at the end of the chunk (which may still turn
//!    out to be `MoveAbsJ`), so at least every complete line that is not inside a held
//!    statement. Two short holds exist besides targets: declaration keywords until the
//!    type name shows whether they declare a `jointtarget`, and a declared jointtarget
//!    name until the next token shows whether it is assigned. Memory stays bounded: a
//!    held statement (or hold) longer than [`RewriteOptions::max_statement_bytes`] is a
//!    [`RewriteErrorKind::StatementTooLong`] error; pass-through lines of any length stream
//!    through (a name or number longer than 256 bytes is no longer held). The table of
//!    declared names grows with the declarations of the program.
//! 3. On any error the failing statement is not emitted: the bytes before it are, and
//!    then nothing more, and every later call returns the same error. Output is never
//!    reordered or duplicated, and the same input gives the same output and events however
//!    it is split into chunks.
//! 4. Untouched text is byte-identical: CRLF, a BOM, UTF-8, `%%%` headers, a missing final
//!    newline and long lines pass through unchanged.
//!
//! Two readers, one result: an inline `MoveAbsJ` in plain ASCII text (no comment or
//! string before its `;`) whose `;` is already in the buffer is read straight from the
//! bytes (`fast.rs`); everything else, and every error, goes through tokens. Both give the
//! same output and events (`tests/rapid_props.rs`).
//!
//! Counting: [`StreamRewriter::statements`] counts `;` outside strings and comments.
//! Lines count `\n`; columns count characters (UTF-8 lead bytes), both 1-based.
//!
//! Known limits, by design of a text rewriter: a value changed through an `INOUT`
//! parameter, by `CallByVar`, or in another task is not seen; `ALIAS` types of
//! `jointtarget` are not followed (a target declared with one is then an undeclared name).

mod axis_texts;
pub mod error;
mod fast;
pub mod finding;
pub mod format;
mod jointtarget;
mod keyword;
mod lexer;
mod names;
mod number;
pub mod rewriter;
pub mod scan;
mod statement;

pub use axis_texts::AxisTexts;
pub use error::{RewriteError, RewriteErrorKind};
pub use finding::{Finding, FindingKind, Policy};
pub use format::{
    format_deg, DEFAULT_DECIMALS, MAX_DECIMALS, MIN_DECIMALS, NUM_SIGNIFICANT_DIGITS,
};
pub use rewriter::{Change, Event, RewriteOptions, StreamRewriter, DEFAULT_MAX_STATEMENT_BYTES};
pub use scan::{rewrite_all, scan_targets, RewriteOutput, Scan, ScannedTarget};
