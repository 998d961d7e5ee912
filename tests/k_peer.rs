//! The `k` chain of the kinematics bench computes the same nominal chain as ours, so the
//! bench compares like with like.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../benches/peer_k.rs"]
mod peer_k;

use abscomp::kinematics::{Kinematics, RobotModel};
use abscomp::sim::Rng;

#[test]
fn k_and_abscomp_agree_on_the_nominal_flange_position() {
    let robot = RobotModel::irb120();
    let ours = Kinematics::nominal(&robot, [0.0; 3]);
    let chain = peer_k::chain(&robot);
    let mut rng = Rng::new(11);
    for _ in 0..100 {
        let q: [f64; 6] = std::array::from_fn(|i| {
            let (lo, hi) = robot.limits_deg[i];
            rng.range(lo, hi).to_radians()
        });
        let a = ours.flange_frame(&q).pos;
        let b = peer_k::flange_position(&chain, &q);
        for i in 0..3 {
            assert!((a[i] - b[i]).abs() < 1e-9, "{q:?}: {a} vs {b:?}");
        }
    }
}
