//! The generator's messages: goals from the three goal topics into the logic's requests, its
//! answers and references into messages.

use manipulator_core::trajectory::CartesianSample;
use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::geometry_msgs::{Accel, PoseStamped};
use manipulator_msgs::manipulator_msgs::{CartesianReference, ForceStatus, Goal, GoalStatus, JointReference};
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::Header;
use node_logic::trajectory_generator::ForceAxes;
use node_logic::trajectory_generator::{GoalRequest, GoalTarget};
use node_logic::types::{GoalAnswer, GoalState};
use suite_ros::convert::{by_joint_name, frame_from_pose, pose_from_frame, twist_to_msg};

/// A PoseStamped on `goal_pose` as a pose goal with the derived duration.
pub fn pose_goal(p: PoseStamped) -> Goal {
    Goal { header: p.header, kind: Goal::POSE, pose: p.pose, ..Default::default() }
}

/// A JointState on `goal_joints` as a joint goal with the derived duration.
pub fn joints_goal(j: JointState) -> Goal {
    Goal {
        header: j.header,
        kind: Goal::JOINTS,
        joint_names: j.name,
        joint_positions: j.position,
        ..Default::default()
    }
}

pub fn goal(names: &[&str], g: Goal) -> GoalRequest {
    let target = match g.kind {
        Goal::POSE | Goal::POSE_JOINT_SPACE => GoalTarget::Pose {
            frame_id: g.header.frame_id,
            pose: frame_from_pose(&g.pose),
            joint_space: g.kind == Goal::POSE_JOINT_SPACE,
        },
        Goal::JOINTS => GoalTarget::Joints(by_joint_name(names, &g.joint_names, &g.joint_positions, "joint goal")),
        k => GoalTarget::Unknown(k),
    };
    GoalRequest {
        stamp: (g.header.stamp.sec, g.header.stamp.nanosec),
        tag: 0,
        target,
        duration: g.duration,
        reachability: None,
    }
}

/// A goal state's code on goal_status (also the MoveTo result's outcome: the same values).
pub fn state_code(state: GoalState) -> u8 {
    match state {
        GoalState::Accepted => GoalStatus::ACCEPTED,
        GoalState::Executing => GoalStatus::EXECUTING,
        GoalState::Reached => GoalStatus::REACHED,
        GoalState::Aborted => GoalStatus::ABORTED,
        GoalState::Rejected => GoalStatus::REJECTED,
        GoalState::Canceled => GoalStatus::CANCELED,
    }
}

pub fn answer(a: &GoalAnswer, stamp: Time) -> GoalStatus {
    let state = state_code(a.state);
    GoalStatus {
        header: Header { stamp, frame_id: String::new() },
        goal_stamp: Time { sec: a.stamp.0, nanosec: a.stamp.1 },
        goal_id: a.id,
        state,
        progress: a.progress,
        position_error: a.error.0,
        orientation_error: a.error.1,
        time_scale: a.time_scale,
        reason: a.reason.clone(),
    }
}

pub fn cartesian(s: &CartesianSample, goal_id: u32, base_link: &str, stamp: Time) -> CartesianReference {
    let t = twist_to_msg(&s.accel);
    CartesianReference {
        header: Header { stamp, frame_id: base_link.to_string() },
        pose: pose_from_frame(&s.pose),
        twist: twist_to_msg(&s.twist),
        accel: Accel { linear: t.linear, angular: t.angular },
        goal_id,
    }
}

/// A joint reference; `stamp` is the cycle's (the time it was sampled for).
pub fn joint(
    names: &[String],
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    goal_id: u32,
    base_link: &str,
    stamp: Time,
) -> JointReference {
    JointReference {
        header: Header { stamp, frame_id: base_link.to_string() },
        name: names.to_vec(),
        position: q.to_vec(),
        velocity: qd.to_vec(),
        acceleration: qdd.to_vec(),
        goal_id,
        reference_stamp: Time::default(),
    }
}

/// The force goal a force_status describes; `None` when it cannot be read (then not counted on).
pub fn force_axes(f: &ForceStatus) -> Option<ForceAxes> {
    let frame = suite_ros::convert::rotation_from_msg(&f.frame_orientation).ok()?;
    let position_axes: [bool; 6] = f.position_axes.as_slice().try_into().ok()?;
    let running = matches!(f.state, ForceStatus::SEEKING | ForceStatus::IN_CONTACT);
    Some(ForceAxes { frame, position_axes, running })
}
