//! Load: a 200 000-statement program, half of them MoveAbsJ (named and inline), goes
//! through the daemon to the mock without loss: the move count and the checksum of the
//! bytes match at the mock, every move is acknowledged, and the daemon's resident memory
//! stays flat while it streams.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
mod daemon_support;

use abscomp::rapid::RewriteOptions;
use daemon_support::*;

/// Statements in the program.
const STATEMENTS: usize = 200_000;

/// Routines of the program; each has 100 jointtarget and 100 num declarations, then 100
/// moves to the declared targets and 100 inline moves: 400 statements, half MoveAbsJ.
const ROUTINES: usize = STATEMENTS / 400;

/// The program: one module of routines, as an OLP system streams a long job. (Routine data
/// is forgotten at `ENDPROC`; the rewriter keeps module-level names for the whole stream,
/// about 200 bytes each, so a stream of distinct module-level declarations grows by that.)
fn program() -> Vec<u8> {
    let mut text = String::with_capacity(STATEMENTS * 60);
    text.push_str("MODULE Load\n");
    for r in 0..ROUTINES {
        text.push_str(&format!("  PROC part{r}()\n"));
        let q = |k: usize, sign: f64| {
            let d = sign * ((r * 100 + k) % 1000) as f64 * 1e-3;
            common::PAPER_CONFIGS_DEG[(r + k) % 15].map(|v| v + d)
        };
        for k in 0..100 {
            text.push_str(&format!(
                "    CONST jointtarget t{k} := {};\n    CONST num n{k} := {k};\n",
                jointtarget(&q(k, 1.0))
            ));
        }
        for k in 0..100 {
            text.push_str(&format!(
                "    MoveAbsJ t{k}, v1000, z10, tool0;\n    MoveAbsJ {}, v1000, z10, tool0;\n",
                jointtarget(&q(k, -1.0))
            ));
        }
        text.push_str("  ENDPROC\n");
    }
    text.push_str("ENDMODULE\n");
    text.into_bytes()
}

#[test]
fn two_hundred_thousand_statements_arrive_whole_with_flat_daemon_memory() {
    let dir = tempfile::tempdir().unwrap();
    let p = params("paper-table-ii-smr.toml");
    let ledger_path = dir.path().join("ledger.csv");
    let audit = dir.path().join("audit.jsonl");
    let mock = Proc::mock(&[
        "--truth",
        p.to_str().unwrap(),
        "--record",
        ledger_path.to_str().unwrap(),
    ]);
    let daemon = Proc::daemon(
        mock.addr,
        &[
            "--params",
            p.to_str().unwrap(),
            "--audit-log",
            audit.to_str().unwrap(),
        ],
    );
    let input = program();
    let moves = STATEMENTS / 2;

    let mut s = Sender::connect(daemon.addr);
    let mut rss_kb = Vec::new();
    for (k, piece) in input.chunks(input.len() / 20 + 1).enumerate() {
        s.write(piece).unwrap();
        if k % 2 == 1 {
            rss_kb.push(daemon.rss_kb());
        }
    }
    s.finish();
    let replies = s.replies();
    rss_kb.push(daemon.rss_kb());

    assert_eq!(acks(&replies), moves);
    assert!(
        replies.ends_with(&format!("DONE {moves}\n")),
        "{}",
        &replies[replies.len() - 200..]
    );
    assert!(!replies.contains("ABSCOMP"));
    let want = expected_rewrite(&input, &p, RewriteOptions::default());
    let closed = mock.closed_connections(1);
    assert_eq!(closed[0].moves, moves as u64);
    assert_eq!(closed[0].bytes, want.len() as u64);
    assert_eq!(closed[0].sha256, sha256(&want));
    let rows = std::fs::read_to_string(&ledger_path)
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(rows, moves);
    assert_eq!(
        std::fs::read_to_string(&audit).unwrap().lines().count(),
        moves,
        "one audit record per rewritten target (100 declarations and 100 inline per routine)"
    );

    // Flat: after the first tenth, the resident set grows by less than 4 MB.
    let first = rss_kb[0];
    let max = *rss_kb.iter().max().unwrap();
    eprintln!("daemon VmRSS during the stream (kB): {rss_kb:?}");
    assert!(
        max - first < 4096,
        "RSS grew from {first} kB to {max} kB: {rss_kb:?}"
    );
}
