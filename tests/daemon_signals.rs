//! Signals to a child `abscomp serve`: SIGHUP reloads the parameter file (a bad file keeps
//! the old one, a good one applies from the next statement, each statement with exactly
//! one version), SIGTERM during a stream ends the session cleanly and exits 0.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
mod daemon_support;

use abscomp::rapid::RewriteOptions;
use daemon_support::*;

const X: [f64; 6] = [30.0, 30.0, 30.0, 30.0, 30.0, 30.0];

fn mv(q: &[f64; 6]) -> String {
    format!("MoveAbsJ {}, v100, fine, tool0;\n", jointtarget(q))
}

#[test]
fn sighup_keeps_the_old_file_when_the_new_one_is_bad_and_applies_a_good_one_from_the_next_statement(
) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cell.toml");
    let table_ii = std::fs::read(params("paper-table-ii-smr.toml")).unwrap();
    let zero = std::fs::read(params("zero.toml")).unwrap();
    std::fs::write(&p, &table_ii).unwrap();
    let ledger_path = dir.path().join("ledger.csv");
    let (_mock, daemon, audit) =
        Proc::cell(&p, &["--record", ledger_path.to_str().unwrap()], dir.path());
    let mut s = Sender::connect(daemon.addr);
    s.write(mv(&X).as_bytes()).unwrap();
    s.wait_for("ACK 1 1\n");

    std::fs::write(&p, b"[errors]\nda_mm = [0.01, 0.01\n").unwrap();
    let mark = daemon.log_len();
    daemon.signal("HUP");
    let refused = daemon.wait_log("reload refused", mark);
    assert!(refused.contains("cell.toml"), "{refused}");
    s.write(mv(&X).as_bytes()).unwrap();
    s.wait_for("ACK 2 2\n");

    // A statement that starts before the reload and ends after it uses the new file only.
    let two_lines = mv(&X).replacen("30,30,30,", "30,30,30,\n  ", 1);
    let (head, tail) = two_lines.split_at(two_lines.find('\n').unwrap() + 1);
    s.write(head.as_bytes()).unwrap();
    std::fs::write(&p, &zero).unwrap();
    let mark = daemon.log_len();
    daemon.signal("HUP");
    daemon.wait_log("reloaded parameter file", mark);
    s.write(tail.as_bytes()).unwrap();
    s.write(mv(&X).as_bytes()).unwrap();
    s.finish();
    assert_eq!(s.replies(), "ACK 1 1\nACK 2 2\nACK 3 4\nACK 4 5\nDONE 4\n");

    let old = expected_rewrite(
        mv(&X).as_bytes(),
        &params("paper-table-ii-smr.toml"),
        RewriteOptions::default(),
    );
    let old_q = scan_q(&old);
    assert_ne!(old_q, X);
    let rows = ledger(&ledger_path);
    let got: Vec<[f64; 6]> = rows.iter().map(|r| r.q_deg).collect();
    assert_eq!(got, vec![old_q, old_q, X, X]);

    let records: Vec<serde_json::Value> = std::fs::read_to_string(&audit)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .filter(|r: &serde_json::Value| r["record"] == "target")
        .collect();
    let shas: Vec<&str> = records
        .iter()
        .map(|r| r["params_sha256"].as_str().unwrap())
        .collect();
    let (a, b) = (sha256(&table_ii), sha256(&zero));
    assert_eq!(shas.len(), 4, "one record per target");
    assert_eq!(shas.first(), Some(&a.as_str()));
    assert_eq!(shas.iter().filter(|s| **s == a).count(), 2, "{shas:?}");
    assert!(shas[2..].iter().all(|s| *s == b), "{shas:?}");
}

fn scan_q(text: &[u8]) -> [f64; 6] {
    abscomp::rapid::scan_targets(text).unwrap().targets[0].rax_deg
}

#[test]
fn sigterm_during_a_stream_ends_the_session_cleanly_and_exits_0() {
    let dir = tempfile::tempdir().unwrap();
    let p = params("paper-table-ii-smr.toml");
    let ledger_path = dir.path().join("ledger.csv");
    let audit = dir.path().join("audit.jsonl");
    let mock = Proc::mock(&[
        "--truth",
        p.to_str().unwrap(),
        "--record",
        ledger_path.to_str().unwrap(),
        "--ack-delay-ms",
        "5",
    ]);
    let mut daemon = Proc::daemon(
        mock.addr,
        &[
            "--params",
            p.to_str().unwrap(),
            "--audit-log",
            audit.to_str().unwrap(),
        ],
    );
    let program: Vec<String> = (0..40)
        .map(|i| mv(&common::PAPER_CONFIGS_DEG[i % 15]))
        .collect();
    let mut s = Sender::connect(daemon.addr);
    for (i, line) in program.iter().take(5).enumerate() {
        s.write(line.as_bytes()).unwrap();
        s.wait_for(&format!("ACK {} {}\n", i + 1, i + 1));
    }
    // Half a statement is on its way when the stop comes: it must never arrive.
    s.write(b"MoveAbsJ [[10,20,\n").unwrap();
    let from = daemon.log_len();
    daemon.signal("TERM");
    // The rest is sent once the stop is in force (logged after it), so that the daemon
    // cannot read it first and refuse the broken statement instead of stopping.
    daemon.wait_log("stopped accepting", from);
    for line in &program[5..] {
        if s.write(line.as_bytes()).is_err() {
            break;
        }
    }
    let _ = s.stream.shutdown(std::net::Shutdown::Write);
    let replies = s.replies();
    assert!(daemon.wait_exit().success(), "exit status");
    assert_eq!(
        replies,
        "ACK 1 1\nACK 2 2\nACK 3 3\nACK 4 4\nACK 5 5\nDONE 5\n\
         ABSCOMP ERR 5 shutdown: the daemon is stopping; forwarded through line 5\n"
    );
    let want: String = program[..5].concat();
    let expected = expected_rewrite(want.as_bytes(), &p, RewriteOptions::default());
    let closed = mock.closed_connections(1);
    assert!(!closed[0].dropped);
    assert_eq!(closed[0].moves, 5);
    assert_eq!(closed[0].sha256, sha256(&expected));
    assert_eq!(ledger(&ledger_path).len(), 5);
    daemon.wait_log("stopped", 0);
}
