//! Load: a 200 000-statement program, half of them MoveAbsJ (named and inline), goes
//! through the daemon to the mock without loss: the move count and the checksum of the
//! bytes match at the mock, every move is acknowledged, and the daemon's resident memory
//! stays flat while it streams.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod daemon_support;

use abscomp::rapid::RewriteOptions;
use daemon_support::*;

/// Statements in the program.
const STATEMENTS: usize = 200_000;

#[test]
fn two_hundred_thousand_statements_arrive_whole_with_flat_daemon_memory() {
    let dir = tempfile::tempdir().unwrap();
    let p = params("paper-table-ii-smr.toml");
    let ledger_path = dir.path().join("ledger.csv");
    let (mock, daemon, audit) =
        Proc::cell(&p, &["--record", ledger_path.to_str().unwrap()], dir.path());
    let input = load_program(STATEMENTS);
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
        std::fs::read_to_string(&audit)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("{\"record\":\"target\""))
            .count(),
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
