//! The daemon's faults, each end to end with real sockets (sender → `abscomp serve` →
//! `abscomp mock-controller`), each judged by what reached the mock: its ledger and the
//! bytes it received. Nothing partial, duplicated or reordered, nothing after a refusal.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
mod daemon_support;

use std::path::PathBuf;

use abscomp::rapid::{rewrite_all, Event, RewriteOptions};
use daemon_support::*;

/// The daemon and the mock with the same truth, and their files.
struct Cell {
    dir: tempfile::TempDir,
    params: PathBuf,
    mock: Proc,
    daemon: Proc,
}

impl Cell {
    fn start(mock_args: &[&str], daemon_args: &[&str]) -> Cell {
        let dir = tempfile::tempdir().unwrap();
        let params = params("paper-table-ii-smr.toml");
        let ledger = dir.path().join("ledger.csv");
        let mut m = vec![
            "--truth",
            params.to_str().unwrap(),
            "--record",
            ledger.to_str().unwrap(),
        ];
        m.extend_from_slice(mock_args);
        let mock = Proc::mock(&m);
        let audit = dir.path().join("audit.jsonl");
        let mut d = vec![
            "--params",
            params.to_str().unwrap(),
            "--audit-log",
            audit.to_str().unwrap(),
        ];
        d.extend_from_slice(daemon_args);
        let daemon = Proc::daemon(mock.addr, &d);
        Cell {
            dir,
            params,
            mock,
            daemon,
        }
    }

    fn ledger(&self) -> Vec<Row> {
        ledger(&self.dir.path().join("ledger.csv"))
    }

    /// The rewrite of `text`, and the compensated joints of its targets in order.
    fn expected(&self, text: &str) -> (Vec<u8>, Vec<[f64; 6]>) {
        let out = rewrite_all(
            text.as_bytes(),
            &compensator(&self.params),
            RewriteOptions::default(),
        )
        .unwrap();
        let q = out
            .events
            .iter()
            .filter_map(|e| match e {
                Event::Rewritten(c) => Some(std::array::from_fn(|k| c.new_rax[k].parse().unwrap())),
                Event::Finding(_) => None,
            })
            .collect();
        (out.output, q)
    }

    /// Checks that the mock executed exactly the targets of `text`, in order, once.
    fn assert_executed(&self, text: &str) {
        let (_, want) = self.expected(text);
        let got: Vec<[f64; 6]> = self.ledger().iter().map(|r| r.q_deg).collect();
        assert_eq!(got, want);
    }
}

/// `n` inline moves to the paper's configurations, one per line, starting at `from`.
fn moves(from: usize, n: usize) -> String {
    (from..from + n)
        .map(|i| {
            let q = common::PAPER_CONFIGS_DEG[i % 15];
            format!("  MoveAbsJ {}, v100, fine, tool0;\n", jointtarget(&q))
        })
        .collect()
}

fn last_line(replies: &str) -> &str {
    replies.lines().last().unwrap_or("")
}

#[test]
fn an_unreachable_controller_gets_the_sender_one_line_and_nothing_else_happens() {
    let dir = tempfile::tempdir().unwrap();
    let closed = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap()
    };
    let params = params("paper-table-ii-smr.toml");
    let audit = dir.path().join("audit.jsonl");
    let daemon = Proc::daemon(
        closed,
        &[
            "--params",
            params.to_str().unwrap(),
            "--audit-log",
            audit.to_str().unwrap(),
        ],
    );
    for _ in 0..2 {
        let replies = send(daemon.addr, moves(0, 3).as_bytes());
        assert_eq!(replies.lines().count(), 1, "{replies}");
        assert!(
            replies.starts_with(&format!(
                "ABSCOMP ERR 0 unreachable: cannot connect to the controller {closed}: "
            )),
            "{replies}"
        );
    }
    // Two sessions, each closed on record with nothing forwarded.
    let records: Vec<serde_json::Value> = std::fs::read_to_string(&audit)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len(), 2);
    for r in &records {
        assert_eq!(r["record"], "session_end");
        assert_eq!(r["end"], "unreachable");
        assert_eq!(r["bytes_forwarded"], 0);
    }
    assert_ne!(records[0]["session"], records[1]["session"]);
}

#[test]
fn a_controller_lost_mid_stream_is_reported_after_which_line_and_the_daemon_stays_up() {
    let cell = Cell::start(&["--fail-after", "3"], &[]);
    let program = moves(0, 10);
    let replies = send(cell.daemon.addr, program.as_bytes());
    assert_eq!(acks(&replies), 3, "{replies}");
    let last = last_line(&replies);

    let after: u64 = last
        .strip_prefix("ABSCOMP ERR ")
        .and_then(|r| r.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!((3..=10).contains(&after), "{last}");
    assert!(
        last.contains(" controller-lost: ") && last.ends_with(&format!("line {after}")),
        "{last}"
    );
    cell.assert_executed(&moves(0, 3));
    assert!(cell.mock.closed_connections(1)[0].dropped);

    // The daemon is still there for the next session.
    let replies = send(cell.daemon.addr, moves(3, 2).as_bytes());
    assert_eq!(replies, "ACK 1 1\nACK 2 2\nDONE 2\n");
    let rows = cell.ledger();
    assert_eq!(rows.len(), 5);
    assert_eq!(rows[4].n, 5);
}

#[test]
fn a_sender_lost_mid_statement_leaves_the_partial_statement_out_and_closes_upstream() {
    let cell = Cell::start(&[], &[]);
    let complete = moves(0, 3);
    let mut s = Sender::connect(cell.daemon.addr);
    s.write(complete.as_bytes()).unwrap();
    s.write(b"  MoveAbsJ [[10,20,\n      30,").unwrap();
    s.wait_for("ACK 3 3\n");
    s.stream.shutdown(std::net::Shutdown::Both).unwrap();
    drop(s);
    // The mock saw its connection end normally, after exactly the complete statements
    // (and the indentation before the partial one, which is not part of it).
    let closed = cell.mock.closed_connections(1);
    let (mut bytes, _) = cell.expected(&complete);
    bytes.extend_from_slice(b"  ");
    assert_eq!(closed[0].bytes, bytes.len() as u64);
    assert_eq!(closed[0].sha256, sha256(&bytes));
    assert!(!closed[0].dropped);
    cell.assert_executed(&complete);
    cell.daemon.wait_log("session ended", 0);
}

#[test]
fn a_second_sender_is_told_it_is_busy_and_the_first_is_unaffected() {
    let cell = Cell::start(&[], &[]);
    let program = moves(0, 4);
    let (first_half, second_half) = program.split_at(program.find("  MoveAbsJ [[30").unwrap());
    let mut first = Sender::connect(cell.daemon.addr);
    first.write(first_half.as_bytes()).unwrap();
    first.wait_for("ACK 1 1\n");

    let second = send(cell.daemon.addr, moves(5, 2).as_bytes());
    assert_eq!(
        second,
        "ABSCOMP ERR 0 busy: another sender has control of the controller; \
         try again when it is done\n"
    );

    first.write(second_half.as_bytes()).unwrap();
    first.finish();
    assert_eq!(
        first.replies(),
        "ACK 1 1\nACK 2 2\nACK 3 3\nACK 4 4\nDONE 4\n"
    );
    cell.assert_executed(&program);
    assert_eq!(cell.mock.closed_connections(1).len(), 1);
}

#[test]
fn an_over_long_line_stops_the_stream_before_it() {
    let cell = Cell::start(&[], &[]);
    let before = moves(0, 2);
    let program = format!("{before}  ! {}\n{}", "x".repeat(70_000), moves(2, 2));
    let replies = send(cell.daemon.addr, program.as_bytes());
    assert_eq!(
        replies,
        "ACK 1 1\nACK 2 2\nDONE 2\nABSCOMP ERR 3 too-long: line longer than 65536 bytes; \
         nothing from this line on was forwarded\n"
    );
    let (bytes, _) = cell.expected(&before);
    assert_eq!(cell.mock.closed_connections(1)[0].sha256, sha256(&bytes));
    cell.assert_executed(&before);
}

#[test]
fn a_refused_target_and_everything_after_it_stay_with_the_daemon() {
    let cell = Cell::start(&[], &[]);
    let before = moves(0, 2);
    let cases = [
        (
            "  MoveAbsJ [[0,111,0,0,30,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;\n",
            "compensation refused (outside_limits)",
        ),
        (
            "  MoveAbsJ jNowhere, v100, fine, tool0;\n",
            "(undeclared_name)",
        ),
    ];
    for (i, (refused, why)) in cases.iter().enumerate() {
        let program = format!("{before}{refused}{}", moves(2, 2));
        let replies = send(cell.daemon.addr, program.as_bytes());
        let (acks_part, last) = replies.rsplit_once("ABSCOMP ERR ").unwrap();
        assert_eq!(acks_part, "ACK 1 1\nACK 2 2\nDONE 2\n");
        assert!(last.starts_with("3 refused: column "), "{last}");
        assert!(last.contains(why), "{last}");
        assert!(last.ends_with("nothing from this statement on was forwarded\n"));
        // The refused statement starts at `MoveAbsJ`: its indentation went ahead.
        let (mut bytes, _) = cell.expected(&before);
        bytes.extend_from_slice(b"  ");
        let closed = cell.mock.closed_connections(i + 1);
        assert_eq!(closed[i].sha256, sha256(&bytes));
    }
    let twice = format!("{before}{before}");
    cell.assert_executed(&twice);
}

#[test]
fn a_peer_outside_the_allow_list_is_refused_before_anything_is_forwarded() {
    let cell = Cell::start(
        &[],
        &["--allow", "10.0.0.0/8", "--allow", "192.168.125.0/24"],
    );
    let replies = send(cell.daemon.addr, moves(0, 3).as_bytes());
    assert_eq!(
        replies,
        "ABSCOMP ERR 0 denied: 127.0.0.1 is not in the allow list\n"
    );
    cell.daemon
        .wait_log("refused: peer not in the allow list", 0);
    assert!(cell.ledger().is_empty());
    assert!(
        cell.mock.log_lines("connected").is_empty(),
        "the mock saw a connection"
    );
}
