//! The emission rules the daemon relies on: held statements leave whole at their `;`,
//! pass-through text leaves at once, memory stays bounded, a reload between calls changes
//! statements atomically, errors stop everything.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod rapid_support;

use abscomp::compensate::{Mode, Refusal};
use abscomp::rapid::{
    rewrite_all, Event, Policy, RewriteErrorKind, RewriteOptions, StreamRewriter,
};
use rapid_support::{table_ii, table_ii_mode, zero};

fn feed(rw: &mut StreamRewriter, chunk: &str, comp: &abscomp::compensate::Compensator) -> String {
    let mut out = Vec::new();
    let mut events = Vec::new();
    rw.feed(chunk.as_bytes(), comp, &mut out, &mut events)
        .unwrap();
    String::from_utf8(out).unwrap()
}

#[test]
fn a_statement_leaves_whole_at_its_semicolon() {
    let comp = table_ii();
    let mut rw = StreamRewriter::new(RewriteOptions::default());
    assert_eq!(
        feed(&mut rw, "MODULE M\n  PROC main()\n", &comp),
        "MODULE M\n  PROC main()\n"
    );
    assert_eq!(rw.emitted_line(), 2);
    // The statement is held from the start of its line to its `;`.
    assert_eq!(feed(&mut rw, "    MoveAbsJ [[10,20,", &comp), "");
    assert!(rw.held_bytes() > 0);
    assert_eq!(
        feed(
            &mut rw,
            "30,0,40,0],\n      [9E9,9E9,9E9,9E9,9E9,9E9]],\n",
            &comp
        ),
        ""
    );
    assert_eq!(feed(&mut rw, "      v100, fine, tool0", &comp), "");
    assert_eq!(rw.statements(), 0);
    // The `;` arrives, the rest of its line too: both leave.
    let out = feed(&mut rw, "; ! done\n  ENDPROC\n", &comp);
    assert_eq!(
        out,
        "    MoveAbsJ [[9.9644,19.9591,30.0232,-0.1645,39.9509,0.0836],\n      [9E9,9E9,9E9,9E9,9E9,9E9]],\n      v100, fine, tool0; ! done\n  ENDPROC\n"
    );
    assert_eq!(rw.statements(), 1);
    assert_eq!(rw.emitted_line(), 6);
    assert_eq!(rw.held_bytes(), 0);
}

#[test]
fn lines_leave_when_complete_and_statements_at_their_semicolon() {
    let comp = table_ii();
    let mut rw = StreamRewriter::new(RewriteOptions::default());
    // Header lines leave once complete; the line in progress is held.
    assert_eq!(
        feed(&mut rw, "%%%\n  VERSION:1\n  LANG", &comp),
        "%%%\n  VERSION:1\n"
    );
    assert_eq!(
        feed(&mut rw, "UAGE:ENGLISH\n%%%\nMODULE M\n", &comp),
        "  LANGUAGE:ENGLISH\n%%%\nMODULE M\n"
    );
    assert_eq!(
        feed(&mut rw, "    WaitTime 1;\n", &comp),
        "    WaitTime 1;\n"
    );
    // A statement is held until its `;` and the end of that line, whatever its first word
    // turns out to be.
    assert_eq!(feed(&mut rw, "    Wait", &comp), "");
    assert_eq!(feed(&mut rw, "Time 2;", &comp), "");
    assert_eq!(feed(&mut rw, " ! MoveAbsJ [[1,2", &comp), "");
    assert_eq!(
        feed(&mut rw, "\n    TPWrite \"MoveAbsJ [[", &comp),
        "    WaitTime 2; ! MoveAbsJ [[1,2\n"
    );
    assert_eq!(
        feed(&mut rw, "\";\n", &comp),
        "    TPWrite \"MoveAbsJ [[\";\n"
    );
    assert_eq!(rw.statements(), 3);
    assert_eq!(rw.emitted_line(), 8);
}

#[test]
fn a_line_longer_than_the_limit_is_refused_with_bounded_buffering() {
    let comp = table_ii();
    let mut rw = StreamRewriter::new(RewriteOptions::default());
    // A 4 MB line: a comment, which is never complete within the limit.
    let mut input = String::from("MODULE M\n    ! ");
    input.push_str(&"x".repeat(4 << 20));
    input.push('\n');
    let mut out = Vec::new();
    let mut events = Vec::new();
    let mut worst = 0;
    let mut error = None;
    for chunk in input.as_bytes().chunks(4093) {
        if let Err(e) = rw.feed(chunk, &comp, &mut out, &mut events) {
            error = Some(e);
            break;
        }
        worst = worst.max(rw.held_bytes());
    }
    let e = error.expect("refused");
    assert_eq!(
        e.kind,
        RewriteErrorKind::StatementTooLong {
            limit_bytes: abscomp::rapid::DEFAULT_MAX_STATEMENT_BYTES
        }
    );
    assert_eq!(e.line, 2);
    assert_eq!(out, b"MODULE M\n");
    assert!(
        worst <= (abscomp::rapid::DEFAULT_MAX_STATEMENT_BYTES + 4093) as u64,
        "held {worst} bytes"
    );
    assert!(events.is_empty());
}

#[test]
fn a_held_statement_longer_than_the_limit_is_an_error() {
    let comp = table_ii();
    let o = RewriteOptions {
        max_statement_bytes: 1000,
        ..RewriteOptions::default()
    };
    let mut src = String::from("MODULE M\n  MoveAbsJ [[10,20,30,0,40,0],");
    src.push_str(&" ".repeat(2000));
    src.push_str("[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;\n");
    for cut in [0, 50, 500, 1500, src.len()] {
        let run = rapid_support::run_chunked(src.as_bytes(), &[cut], &comp, o);
        let e = run.error.expect("too long");
        assert_eq!(
            e.kind,
            RewriteErrorKind::StatementTooLong { limit_bytes: 1000 }
        );
        assert_eq!((e.line, e.column), (2, 3));
        assert_eq!(run.output, b"MODULE M\n");
    }
    // The same statement under the limit passes.
    let big = RewriteOptions {
        max_statement_bytes: 4000,
        ..RewriteOptions::default()
    };
    assert_eq!(
        rewrite_all(src.as_bytes(), &comp, big).unwrap().rewritten,
        1
    );
}

#[test]
fn a_reload_between_calls_changes_whole_statements() {
    let before = zero();
    let after = table_ii();
    let src = "MoveAbsJ [[10,20,30,0,40,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;\n";
    let mut rw = StreamRewriter::new(RewriteOptions::default());
    let mut out = Vec::new();
    let mut events = Vec::new();
    rw.feed(&src.as_bytes()[..30], &before, &mut out, &mut events)
        .unwrap();
    assert!(out.is_empty());
    // The statement completes in a call with the new parameters: all of it uses them.
    rw.feed(&src.as_bytes()[30..], &after, &mut out, &mut events)
        .unwrap();
    rw.finish(&after, &mut out, &mut events).unwrap();
    let want = rewrite_all(src.as_bytes(), &after, RewriteOptions::default()).unwrap();
    assert_eq!(out, want.output);
    assert_eq!(events, want.events);
}

#[test]
fn after_an_error_every_call_returns_it_and_emits_nothing() {
    let comp = table_ii();
    let mut rw = StreamRewriter::new(RewriteOptions::default());
    let mut out = Vec::new();
    let mut events = Vec::new();
    let e = rw
        .feed(
            b"MoveAbsJ jUnknown, v100, fine, tool0;\nMoveJ p1, v1, z1, t;\n",
            &comp,
            &mut out,
            &mut events,
        )
        .unwrap_err();
    assert!(matches!(e.kind, RewriteErrorKind::Finding(..)));
    assert!(out.is_empty());
    for _ in 0..2 {
        assert_eq!(
            rw.feed(b"\n\n", &comp, &mut out, &mut events),
            Err(e.clone())
        );
        assert_eq!(rw.finish(&comp, &mut out, &mut events), Err(e.clone()));
    }
    assert!(out.is_empty());
    assert!(events.is_empty());
    assert_eq!(rw.error(), Some(&e));
}

#[test]
fn feeding_after_finish_is_an_error_and_finish_twice_is_not() {
    let comp = table_ii();
    let mut rw = StreamRewriter::new(RewriteOptions::default());
    let mut out = Vec::new();
    let mut events = Vec::new();
    rw.feed(b"x := 1;", &comp, &mut out, &mut events).unwrap();
    rw.finish(&comp, &mut out, &mut events).unwrap();
    rw.finish(&comp, &mut out, &mut events).unwrap();
    let e = rw.feed(b"y", &comp, &mut out, &mut events).unwrap_err();
    assert_eq!(e.kind, RewriteErrorKind::AfterFinish);
    assert_eq!(out, b"x := 1;");
}

#[test]
fn a_named_target_declared_earlier_passes_unchanged() {
    let comp = table_ii();
    let src = "MODULE M\n  CONST jointtarget jHome := [[0,0,0,0,30,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\n  PROC main()\n    MoveAbsJ jHome, v100, fine, tool0;\n    MoveAbsj JHOME\\NoEOffs, v100, fine, tool0;\n  ENDPROC\nENDMODULE\n";
    let out = rewrite_all(src.as_bytes(), &comp, RewriteOptions::default()).unwrap();
    assert_eq!(out.rewritten, 1);
    assert_eq!(out.statements, 3);
    let text = String::from_utf8(out.output).unwrap();
    assert!(text
        .contains("\n    MoveAbsJ jHome, v100, fine, tool0;\n    MoveAbsj JHOME\\NoEOffs, v100"));
    let Event::Rewritten(c) = &out.events[0] else {
        panic!()
    };
    assert_eq!(c.name.as_deref(), Some("jHome"));
    assert_eq!((c.line, c.column), (2, 30));
}

#[test]
fn the_compensation_mode_is_the_compensators() {
    let src = b"MoveAbsJ [[10,20,30,0,40,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;";
    let pose = rewrite_all(src, &table_ii_mode(Mode::Pose), RewriteOptions::default()).unwrap();
    let pos = rewrite_all(
        src,
        &table_ii_mode(Mode::Position),
        RewriteOptions::default(),
    )
    .unwrap();
    assert_ne!(pose.output, pos.output);
    let Event::Rewritten(c) = &pos.events[0] else {
        panic!()
    };
    assert!(c.residual_mm < 1e-6);
    assert!(
        c.orientation_residual_rad > 1e-5,
        "position mode leaves orientation: {c:?}"
    );
}

#[test]
fn decimals_are_configurable_and_capped_by_single_precision() {
    let src = b"MoveAbsJ [[10,120.5,30,0,40,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;";
    let comp = table_ii();
    let with = |d: usize| {
        let o = RewriteOptions {
            decimals: d,
            policy: Policy::Reject,
            ..RewriteOptions::default()
        };
        rewrite_all(src, &comp, o)
    };
    // 120.5 on joint 2 is outside its limits (±110): refused whatever the decimals.
    assert!(matches!(
        with(4).unwrap_err().kind,
        RewriteErrorKind::Refused(Refusal::InputOutsideLimits { .. })
    ));
    let src = b"MoveAbsJ [[10,100.5,30,0,40,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;";
    let o = |d| RewriteOptions {
        decimals: d,
        ..RewriteOptions::default()
    };
    let six = rewrite_all(src, &comp, o(6)).unwrap();
    let Event::Rewritten(c) = &six.events[0] else {
        panic!()
    };
    // 100.xxxx keeps 4 decimals (7 digits), 9.xxxxxx six.
    assert_eq!(c.new_rax[1].split('.').nth(1).unwrap().len(), 4, "{c:?}");
    assert_eq!(c.new_rax[0].split('.').nth(1).unwrap().len(), 6, "{c:?}");
    let two = rewrite_all(src, &comp, o(2)).unwrap();
    let Event::Rewritten(c) = &two.events[0] else {
        panic!()
    };
    assert_eq!(c.new_rax[0].split('.').nth(1).unwrap().len(), 2, "{c:?}");
}
