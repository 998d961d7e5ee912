//! The line tools' whole path on 200 000 joint rows: `abscomp fk`'s CSV in, FK, CSV out,
//! against a copy of the same file through the same CSV reader and writer (`cat`). The
//! target: `fk` within 2× of `cat`. Run: `cargo bench --bench linetools`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};

use abscomp::config::ParamFile;
use abscomp::kinematics::{Kinematics, RobotModel};
use abscomp::linetools::{cat_csv, fk_csv};
use abscomp::sim::Rng;

/// Rows of the bench file.
const ROWS: usize = 200_000;

/// A joint CSV as `abscomp plan` writes it: random joints inside the limits, 4 decimals.
fn joint_csv(robot: &RobotModel) -> Vec<u8> {
    let mut rng = Rng::new(17);
    let mut s = String::from("q1,q2,q3,q4,q5,q6\n");
    for _ in 0..ROWS {
        let q: Vec<String> = robot
            .limits_deg
            .iter()
            .map(|(lo, hi)| format!("{:.4}", rng.range(*lo, *hi)))
            .collect();
        s += &q.join(",");
        s.push('\n');
    }
    s.into_bytes()
}

fn line_tools(c: &mut Criterion) {
    let robot = RobotModel::irb120();
    let params = ParamFile::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("config/params/paper-table-ii-smr.toml"),
    )
    .unwrap();
    let kin = Kinematics::new(&robot, &params.errors, params.tool_mm);
    let input = joint_csv(&robot);
    let mut out = Vec::with_capacity(input.len() * 4);
    let mut g = c.benchmark_group("line_tools_200k");
    g.sample_size(10);
    g.throughput(Throughput::Elements(ROWS as u64));
    g.bench_function("cat", |b| {
        b.iter(|| {
            out.clear();
            cat_csv(black_box(&input), &mut out).unwrap()
        })
    });
    g.bench_function("fk", |b| {
        b.iter(|| {
            out.clear();
            fk_csv(black_box(&input), &kin, params.tool_mm, &mut out)
                .unwrap()
                .rows_ok
        })
    });
    g.finish();
}

criterion_group!(benches, line_tools);
criterion_main!(benches);
