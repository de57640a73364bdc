//! End-to-end: the four real processes over DDS on loopback, each test on its own
//! ROS_DOMAIN_ID (`suite_tests::domain`), goals sent with the real send_goal tool, outcomes
//! judged from the recorded /joint_states; one module per kind (goals, seeds, jog, interop,
//! start-up, faults, force, security).

use std::process::Command;
use std::time::{Duration, Instant};

use manipulator_core::kinematics::{forward_kinematics, orientation_error, KinematicsData};
use manipulator_core::robots::embedded;
use manipulator_core::Frame;
use manipulator_msgs::manipulator_msgs::CartesianReference;
use suite_ros::convert::frame_from_pose;
use suite_tests::*;

mod faults;
mod force;
mod goals;
mod interop;
mod jog;
mod security;
mod seeds;
mod startup;

/// Runs a shipped scenario on the lockstep clock and returns the recording. These are 1 s
/// motions at the joint speed limit: on the host's clock a pause of the machine let the
/// reference run ahead of the stopped loops, and the tests were rerun after one; on the
/// lockstep clock a pause holds the clock instead.
///
/// Returns send_goal's recording and the independent judge's ([`Judge`]: Cyclone DDS and
/// Pinocchio), which also holds the samples at rest before and after the goal.
fn scenario(tag: &str, name: &str, domain: u16) -> (GoalRun, Recording, Recording) {
    let mut suite = Suite::start_lockstep(tag, &format!("config/scenarios/{name}.yaml"), domain, &[]);
    let robot = ["vp6242", "panda"].into_iter().find(|r| name.starts_with(r)).unwrap_or("planar3r");
    let judge = Judge::start(tag, domain, robot);
    let csv = record_path(tag);
    let run = suite.send_goal(&["scenario", "--record", &csv]);
    suite.sleep_clock(0.1);
    let judged = judge.finish();
    let clock = suite.finish_clock().unwrap();
    assert_eq!(clock.servo_timeouts, 0, "{tag}: the servo fell silent on the lockstep clock: {clock:?}");
    (run, Recording::read(std::path::Path::new(&csv)), judged)
}

fn rpy(r: f64, p: f64, y: f64) -> nalgebra::Matrix3<f64> {
    nalgebra::Rotation3::from_euler_angles(r, p, y).into_inner()
}

fn probe_node(domain: u16, name: &str) -> (ros2_client::Context, ros2_client::Node) {
    let ctx = ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(domain)).unwrap();
    let node = ctx.new_node(ros2_client::NodeName::new("/", name).unwrap(), ros2_client::NodeOptions::new()).unwrap();
    (ctx, node)
}

/// The planar 3R's tip from its joints (L = 1.0, 1.0, 0.3 m, robots/planar3r*.urdf), written
/// out here rather than taken from the core under test.
fn planar3r_tip(q: &[f64]) -> (f64, f64) {
    let (a1, a2, a3) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
    (a1.cos() + a2.cos() + 0.3 * a3.cos(), a1.sin() + a2.sin() + 0.3 * a3.sin())
}

/// The position limits of a URDF file, read from its `<limit lower= upper=>` elements as text.
fn urdf_position_limits(path: &str) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(root().join(path)).unwrap();
    let attr = |s: &str, name: &str| -> f64 {
        let at = s.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        s[at..at + s[at..].find('"').unwrap()].parse().unwrap()
    };
    text.split("<limit ").skip(1).map(|s| (attr(s, "lower"), attr(s, "upper"))).collect()
}
