//! The daemon in the motion path, measured against the mock controller alone, in one run:
//! - `stream_200k`: a 200 000-statement program (half MoveAbsJ) streamed straight to the
//!   mock, and through the daemon; throughput in program bytes per second. The daemon's
//!   resident memory is sampled while it streams and printed, and so is the same
//!   comparison with the two streams alternating (medians of eight pairs), which a drift
//!   of the machine's speed during the run cannot bias.
//! - `roundtrip`: one inline MoveAbsJ and its acknowledgement, straight and through the
//!   daemon; the difference of the medians is the latency the daemon adds.
//! - `rewrite_200k`, `rewrite_one`: the rewriter alone (no sockets) on the same program,
//!   whole and line by line as the daemon feeds it, and on one MoveAbsJ: the share of the
//!   daemon's time that is the rewriter's.
//!
//! Both use the real binaries (`abscomp serve`, `abscomp mock-controller`, bench profile)
//! over 127.0.0.1. The mock keeps no ledger here, so that it is as fast as it can be and the
//! daemon's share shows; the daemon's audit log is a file in a temporary directory, emptied
//! before each stream through the daemon (outside the timing). Run:
//! `cargo bench --bench daemon -- --warm-up-time 1 --measurement-time 5`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::Mutex;
use std::time::Duration;

#[path = "../tests/daemon_support/mod.rs"]
mod daemon_support;

use daemon_support::{load_program, params, Proc};

/// The daemon's VmRSS samples (kB) over all streamed runs.
static RSS_KB: Mutex<Vec<u64>> = Mutex::new(Vec::new());

struct Rig {
    _dir: tempfile::TempDir,
    /// The daemon's audit log (about 43 MB per stream of the 200k program).
    audit: std::path::PathBuf,
    mock: Proc,
    daemon: Proc,
}

impl Rig {
    /// Empties the audit log, so that a bench run does not fill the disk; the daemon
    /// appends, so its next record starts the file again.
    fn truncate_audit(&self) {
        std::fs::File::create(&self.audit).unwrap();
    }
}

fn rig() -> Rig {
    let dir = tempfile::tempdir().unwrap();
    let p = params("paper-table-ii-smr.toml");
    let audit = dir.path().join("audit.jsonl");
    let mock = Proc::mock(&["--truth", p.to_str().unwrap()]);
    let daemon = Proc::daemon(
        mock.addr,
        &[
            "--params",
            p.to_str().unwrap(),
            "--audit-log",
            audit.to_str().unwrap(),
        ],
    );
    Rig {
        _dir: dir,
        audit,
        mock,
        daemon,
    }
}

/// Streams `program`, half-closes, reads every reply; checks it ended with `DONE`.
fn stream(addr: SocketAddr, program: &[u8], moves: usize, sample: Option<&Proc>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_nodelay(true).unwrap();
    let mut r = s.try_clone().unwrap();
    let reader = std::thread::spawn(move || {
        let mut all = Vec::with_capacity(moves * 16);
        r.read_to_end(&mut all).unwrap();
        all
    });
    for (k, piece) in program.chunks(64 * 1024).enumerate() {
        s.write_all(piece).unwrap();
        if let (Some(p), 0) = (sample, k % 32) {
            RSS_KB.lock().unwrap().push(p.rss_kb());
        }
    }
    s.shutdown(std::net::Shutdown::Write).unwrap();
    let replies = reader.join().unwrap();
    let want = format!("DONE {moves}\n");
    assert!(replies.ends_with(want.as_bytes()), "no {want:?}");
}

fn stream_200k(c: &mut Criterion) {
    let rig = rig();
    let program = load_program(200_000);
    let moves = 100_000;
    let mut g = c.benchmark_group("stream_200k");
    g.sample_size(10);
    g.throughput(Throughput::Bytes(program.len() as u64));
    g.bench_function("direct", |b| {
        b.iter(|| stream(rig.mock.addr, &program, moves, None))
    });
    g.bench_function("through_daemon", |b| {
        // The log is emptied before each stream, outside the timing.
        b.iter_batched(
            || rig.truncate_audit(),
            |()| stream(rig.daemon.addr, &program, moves, Some(&rig.daemon)),
            BatchSize::PerIteration,
        )
    });
    g.finish();
    let rss = RSS_KB.lock().unwrap();
    println!(
        "daemon VmRSS while streaming: min {} kB, max {} kB over {} samples",
        rss.iter().min().unwrap_or(&0),
        rss.iter().max().unwrap_or(&0),
        rss.len()
    );
    interleaved(&rig, &program, moves);
}

/// The same comparison with the two streams alternating, so that a drift of the machine's
/// speed during the run (this VM's drifts by up to 1.8×) falls on both alike: medians of
/// `PAIRS` pairs and the median of the pairs' ratios.
fn interleaved(rig: &Rig, program: &[u8], moves: usize) {
    const PAIRS: usize = 8;
    let time = |addr| {
        let t = std::time::Instant::now();
        stream(addr, program, moves, None);
        t.elapsed().as_secs_f64() * 1e3
    };
    let (mut direct, mut through, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..PAIRS {
        rig.truncate_audit();
        let d = time(rig.mock.addr);
        let t = time(rig.daemon.addr);
        direct.push(d);
        through.push(t);
        ratio.push(d / t);
    }
    println!(
        "interleaved, {PAIRS} pairs: direct median {:.1} ms, through the daemon median {:.1} ms, \
         throughput of direct median {:.0} % (pairs {:.0}–{:.0} %)",
        median(&mut direct),
        median(&mut through),
        median(&mut ratio) * 100.0,
        ratio.iter().copied().fold(f64::INFINITY, f64::min) * 100.0,
        ratio.iter().copied().fold(0.0, f64::max) * 100.0,
    );
}

/// The median of `v` (sorted in place).
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// A connection that sends one MoveAbsJ at a time and waits for its `ACK`.
struct PingPong {
    s: TcpStream,
    buf: Vec<u8>,
}

impl PingPong {
    fn new(addr: SocketAddr) -> PingPong {
        let s = TcpStream::connect(addr).unwrap();
        s.set_nodelay(true).unwrap();
        PingPong {
            s,
            buf: vec![0; 256],
        }
    }

    fn once(&mut self, statement: &[u8]) {
        self.s.write_all(statement).unwrap();
        let mut got = 0;
        loop {
            let n = self.s.read(&mut self.buf[got..]).unwrap();
            assert!(n > 0, "closed");
            got += n;
            if self.buf[..got].ends_with(b"\n") {
                assert!(self.buf.starts_with(b"ACK "));
                return;
            }
        }
    }
}

fn roundtrip(c: &mut Criterion) {
    let rig = rig();
    let statement =
        b"MoveAbsJ [[42,11,45,5,26,12],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;\n";
    let mut g = c.benchmark_group("roundtrip");
    g.measurement_time(Duration::from_secs(3));
    {
        // The mock serves one connection at a time: this one must end before the next.
        let mut direct = PingPong::new(rig.mock.addr);
        g.bench_function("direct", |b| b.iter(|| direct.once(statement)));
    }
    let mut through = PingPong::new(rig.daemon.addr);
    g.bench_function("through_daemon", |b| b.iter(|| through.once(statement)));
    g.finish();
}

/// The rewriter alone on the same program, fed whole and line by line (as the daemon does).
fn rewrite_200k(c: &mut Criterion) {
    use abscomp::rapid::{Event, RewriteOptions, StreamRewriter};
    let program = load_program(200_000);
    let comp = daemon_support::compensator(&params("paper-table-ii-smr.toml"));
    let mut g = c.benchmark_group("rewrite_200k");
    g.sample_size(10);
    g.throughput(Throughput::Bytes(program.len() as u64));
    g.bench_function("whole", |b| {
        b.iter(|| {
            abscomp::rapid::rewrite_all(&program, &comp, RewriteOptions::default())
                .unwrap()
                .output
                .len()
        })
    });
    g.bench_function("line_by_line", |b| {
        b.iter(|| {
            let mut rw = StreamRewriter::new(RewriteOptions::default());
            let mut out = Vec::new();
            let mut events: Vec<Event> = Vec::new();
            for line in program.split_inclusive(|c| *c == b'\n') {
                rw.feed(line, &comp, &mut out, &mut events).unwrap();
                events.clear();
                out.clear();
            }
            rw.finish(&comp, &mut out, &mut events).unwrap();
        })
    });
    g.finish();

    // The rewriter's share of one round trip: the same statement, fed to one rewriter.
    let mut g = c.benchmark_group("rewrite_one");
    let statement =
        b"MoveAbsJ [[42,11,45,5,26,12],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;\n";
    let mut rw = StreamRewriter::new(RewriteOptions::default());
    let mut out = Vec::new();
    let mut events: Vec<Event> = Vec::new();
    g.bench_function("moveabsj", |b| {
        b.iter(|| {
            rw.feed(statement, &comp, &mut out, &mut events).unwrap();
            out.clear();
            events.clear();
        })
    });
    g.finish();
}

criterion_group!(benches, rewrite_200k, stream_200k, roundtrip);
criterion_main!(benches);
