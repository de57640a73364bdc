//! Decoding the controller's inputs into the logic's types (an input that cannot be used
//! becomes `Err(reason)`, reported by the logic).

use manipulator_core::redundancy::CartesianReference;
use manipulator_core::RobotModel;
use manipulator_msgs::geometry_msgs::Twist;
use manipulator_msgs::geometry_msgs::WrenchStamped;
use manipulator_msgs::manipulator_msgs::{CartesianReference as RefMsg, ForceGoal, ForceStatus, JointReference};
use manipulator_msgs::sensor_msgs::JointState;
use node_logic::hybrid_force::{ForceAnswer, ForceRequest, ForceState};
use node_logic::kinematic_controller::{JointSample, StampedReference};
use suite_ros::convert::{
    by_joint_name, frame_from_pose, plausible, pose_from_frame, quaternion_to_msg, rotation_from_msg, twist_from_msg,
    wrench_from_msg, wrench_to_msg,
};

/// Measured positions in joint order, inside the limits up to the plausibility margin.
pub fn joint_state(model: &RobotModel, names: &[&str], js: &JointState) -> Result<Vec<f64>, String> {
    by_joint_name(names, &js.name, &js.position, "joint_states").and_then(|q| plausible(model, q))
}

pub fn joint_reference(names: &[&str], r: &JointReference) -> Result<JointSample, String> {
    let q = by_joint_name(names, &r.name, &r.position, "reference/joint")?;
    Ok((q, by_joint_name(names, &r.name, &r.velocity, "reference/joint")?))
}

pub fn finite_twist(t: &Twist) -> Result<manipulator_core::Twist, String> {
    let a = twist_from_msg(t);
    if a.iter().all(|v| v.is_finite()) {
        Ok(a)
    } else {
        Err("non-finite twist ignored".into())
    }
}

/// A Cartesian reference, with its age at the cycle stamped `now` (s).
pub fn cartesian(r: &RefMsg, now: f64) -> Result<StampedReference, String> {
    let pose = frame_from_pose(&r.pose)?;
    let twist = finite_twist(&r.twist)?;
    let stamp = (r.header.stamp.sec, r.header.stamp.nanosec);
    let age = now - r.header.stamp.seconds();
    let a = &r.accel;
    let accel = nalgebra::Vector6::new(a.linear.x, a.linear.y, a.linear.z, a.angular.x, a.angular.y, a.angular.z);
    if !accel.iter().all(|v| v.is_finite()) {
        return Err(format!("accel not finite: {:?}", accel.as_slice()));
    }
    Ok(StampedReference { reference: CartesianReference { pose, twist }, stamp, goal_id: r.goal_id, accel, age })
}

pub fn force_goal(g: &ForceGoal) -> ForceRequest {
    ForceRequest {
        stamp: (g.header.stamp.sec, g.header.stamp.nanosec),
        release: g.command == ForceGoal::RELEASE,
        frame: if g.command == ForceGoal::PRESS || g.command == ForceGoal::RELEASE {
            rotation_from_msg(&g.frame_orientation).map_err(|e| format!("frame_orientation: {e}"))
        } else {
            Err(format!("command {} is neither PRESS (0) nor RELEASE (1)", g.command))
        },
        position_axes: g.position_axes.clone(),
        wrench: wrench_from_msg(&g.wrench),
        contact_timeout: g.contact_timeout,
        approach_distance: g.approach_distance,
    }
}

/// A goal_wrench in the goal's task frame (frame_id empty or "task") or in the base frame.
pub fn goal_wrench(base: &str, w: &WrenchStamped) -> Result<(manipulator_core::Wrench, bool), String> {
    let id = w.header.frame_id.trim_start_matches('/');
    match id {
        "" | "task" => Ok((wrench_from_msg(&w.wrench), false)),
        _ if id == base => Ok((wrench_from_msg(&w.wrench), true)),
        _ => Err(format!("frame_id '{}' is neither empty, 'task', nor the base link '{base}'", w.header.frame_id)),
    }
}

pub fn force_status(a: &ForceAnswer, stamp: manipulator_msgs::builtin_interfaces::Time) -> ForceStatus {
    ForceStatus {
        header: manipulator_msgs::std_msgs::Header { stamp, frame_id: String::new() },
        goal_stamp: manipulator_msgs::builtin_interfaces::Time { sec: a.stamp.0, nanosec: a.stamp.1 },
        state: match a.state {
            ForceState::Seeking => ForceStatus::SEEKING,
            ForceState::InContact => ForceStatus::IN_CONTACT,
            ForceState::Released => ForceStatus::RELEASED,
            ForceState::Aborted => ForceStatus::ABORTED,
            ForceState::Rejected => ForceStatus::REJECTED,
        },
        wrench: wrench_to_msg(&a.exerted),
        force_error: a.force_error,
        reason: a.reason.clone(),
        frame_orientation: quaternion_to_msg(&a.selection.frame),
        position_axes: a.selection.axes.to_vec(),
        reference_pose: a.reference.as_ref().map(pose_from_frame).unwrap_or_default(),
    }
}
