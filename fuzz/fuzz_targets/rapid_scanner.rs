//! Fuzz target for the RAPID scanner and rewriter: any bytes, fed whole and in chunks
//! chosen by the input itself, must never panic, must give the same output, events and
//! error either way, and may only ever emit a prefix-consistent output.

#![no_main]

use abscomp::compensate::{Compensator, Settings};
use abscomp::config::ParamFile;
use abscomp::kinematics::{ErrorParams, RobotModel};
use abscomp::rapid::{scan_targets, Event, Policy, RewriteError, RewriteOptions, StreamRewriter};
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

fn comp() -> &'static Compensator {
    static COMP: OnceLock<Compensator> = OnceLock::new();
    COMP.get_or_init(|| {
        let params = ParamFile::from_parts(ErrorParams::paper_table_ii(), [0.0, 0.0, 17.8109]);
        Compensator::new(&RobotModel::irb120(), &params, Settings::default())
    })
}

fn run(
    input: &[u8],
    chunk: usize,
    options: RewriteOptions,
) -> (Vec<u8>, Vec<Event>, Option<RewriteError>) {
    let mut rw = StreamRewriter::new(options);
    let mut out = Vec::new();
    let mut events = Vec::new();
    for part in input.chunks(chunk.max(1)) {
        if let Err(e) = rw.feed(part, comp(), &mut out, &mut events) {
            return (out, events, Some(e));
        }
    }
    match rw.finish(comp(), &mut out, &mut events) {
        Ok(()) => (out, events, None),
        Err(e) => (out, events, Some(e)),
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&head, body)) = data.split_first() else {
        return;
    };
    let options = RewriteOptions {
        policy: if head & 1 == 0 {
            Policy::Reject
        } else {
            Policy::Warn
        },
        max_statement_bytes: 64 + usize::from(head) * 8,
        ..RewriteOptions::default()
    };
    let chunk = 1 + usize::from(head >> 1) % 17;
    let whole = run(body, body.len().max(1), options);
    let chunked = run(body, chunk, options);
    assert_eq!(whole, chunked, "chunking changed the result");
    let _ = scan_targets(body);
});
