//! Decoding the controller's inputs into the logic's types (an input that cannot be used
//! becomes `Err(reason)`, reported by the logic).

use manipulator_core::redundancy::CartesianReference;
use manipulator_core::RobotModel;
use manipulator_msgs::geometry_msgs::Twist;
use manipulator_msgs::manipulator_msgs::{CartesianReference as RefMsg, JointReference};
use manipulator_msgs::sensor_msgs::JointState;
use node_logic::kinematic_controller::{CartesianSample, JointSample};
use suite_ros::convert::{by_joint_name, frame_from_pose, plausible, twist_to_array};

/// Measured positions in joint order, inside the limits up to the plausibility margin.
pub fn joint_state(model: &RobotModel, names: &[&str], js: &JointState) -> Result<Vec<f64>, String> {
    by_joint_name(names, &js.name, &js.position, "joint_states").and_then(|q| plausible(model, q))
}

pub fn joint_reference(names: &[&str], r: &JointReference) -> Result<JointSample, String> {
    let q = by_joint_name(names, &r.name, &r.position, "reference/joint")?;
    Ok((q, by_joint_name(names, &r.name, &r.velocity, "reference/joint")?))
}

pub fn finite_twist(t: &Twist) -> Result<[f64; 6], String> {
    let a = twist_to_array(t);
    if a.iter().all(|v| v.is_finite()) {
        Ok(a)
    } else {
        Err("non-finite twist ignored".into())
    }
}

pub fn cartesian(r: &RefMsg) -> Result<CartesianSample, String> {
    let pose = frame_from_pose(&r.pose)?;
    let twist = finite_twist(&r.twist)?;
    let stamp = (r.header.stamp.sec, r.header.stamp.nanosec);
    Ok(CartesianSample { reference: CartesianReference { pose, twist }, stamp, goal_id: r.goal_id })
}
