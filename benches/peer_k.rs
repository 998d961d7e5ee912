//! The nominal IRB 120 chain built with openrr's `k` crate: the peer in the kinematics bench.
//! Each MDH link `Rx(α)·Tx(a)·Rz(θ)·Tz(d)` becomes a k node whose fixed origin is
//! `Rx(α)·Tx(a)·Rz(offset)·Tz(d)` followed by a rotation about z (Rz and Tz commute).

use abscomp::kinematics::RobotModel;
use k::nalgebra as kna;

/// The serial chain of `robot` (nominal, flange frame {6} at the end).
pub fn chain(robot: &RobotModel) -> k::SerialChain<f64> {
    let nodes: Vec<k::Node<f64>> = robot
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let origin = kna::Isometry3::rotation(kna::Vector3::x() * l.alpha_rad)
                * kna::Isometry3::translation(l.a_mm, 0.0, 0.0)
                * kna::Isometry3::rotation(kna::Vector3::z() * l.theta_offset_rad)
                * kna::Isometry3::translation(0.0, 0.0, l.d_mm);
            k::NodeBuilder::new()
                .name(&format!("j{}", i + 1))
                .origin(origin)
                .joint_type(k::JointType::Rotational {
                    axis: kna::Vector3::z_axis(),
                })
                .into_node()
        })
        .collect();
    for w in nodes.windows(2) {
        w[1].set_parent(&w[0]);
    }
    k::SerialChain::new_unchecked(k::Chain::from_root(nodes[0].clone()))
}

/// Flange position (mm) of the k chain at `q` (rad).
pub fn flange_position(chain: &k::SerialChain<f64>, q: &[f64; 6]) -> [f64; 3] {
    chain.set_joint_positions_unchecked(q);
    let t = chain.end_transform();
    [t.translation.x, t.translation.y, t.translation.z]
}
