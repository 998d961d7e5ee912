//! Identification and planning speed: targets 1000 point poses under 50 ms, planning 30
//! poses from 2000 candidates under 1 s. Figures in benches/README.md.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

use abscomp::identify::plan::{plan_poses, random_poses, PlanSettings, PoseSpace};
use abscomp::identify::simulate::simulate_points;
use abscomp::identify::{identify, IdentifyOptions};
use abscomp::kinematics::{ErrorParams, Kinematics, RobotModel};
use abscomp::sim::{Rng, Tracker};

const TOOL: [f64; 3] = [0.0, 0.0, 17.8109];

fn identification(c: &mut Criterion) {
    let robot = RobotModel::irb120();
    let mut e = ErrorParams::paper_table_ii();
    e.dd_mm[6] = 0.0;
    e.dtheta_rad[6] = 0.0;
    let truth = Kinematics::new(&robot, &e, TOOL);
    let mut group = c.benchmark_group("identify_points");
    for n in [100usize, 1000] {
        let poses = random_poses(&robot, &PoseSpace::new(TOOL), n, &mut Rng::new(7)).unwrap();
        let set = simulate_points(&truth, &poses, &mut Tracker::new(0.01, 8));
        let opts = IdentifyOptions::with_tool(TOOL);
        group.bench_with_input(BenchmarkId::from_parameter(n), &set, |b, set| {
            b.iter(|| identify(&robot, set, &opts).unwrap())
        });
    }
    group.finish();
}

fn planning(c: &mut Criterion) {
    let robot = RobotModel::irb120();
    let settings = PlanSettings::new(30, 1, TOOL);
    assert_eq!(settings.n_candidates, 2000);
    let mut group = c.benchmark_group("plan");
    group.sample_size(10);
    group.bench_function("30_of_2000", |b| {
        b.iter(|| plan_poses(&robot, &settings).unwrap())
    });
    group.finish();
}

criterion_group!(benches, identification, planning);
criterion_main!(benches);
