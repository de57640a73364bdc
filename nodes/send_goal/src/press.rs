//! `send_goal press`: a hybrid force/position goal (manipulator_msgs/ForceGoal to
//! kinematic_controller), then, in contact, the slide along the position-controlled axes as a
//! pose goal for trajectory_generator: from the pose the controller holds (its force_status), so
//! that the slide keeps the commanded orientation, not the servo's tilt under the load.

use std::time::{Duration, Instant};

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::RobotModel;
use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::geometry_msgs::{Vector3 as V3, Wrench};
use manipulator_msgs::manipulator_msgs::{ForceGoal, ForceStatus, Goal, GoalStatus};
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::Header;
use nalgebra::{Matrix3, Vector3};
use suite_ros::convert::{by_joint_name, frame_from_pose, pose_from_frame, quaternion_to_msg};
use suite_ros::io::take_all;
use suite_ros::node::SuiteNode;
use suite_ros::qos::{goal_qos, reliable_qos, stream_qos};

use crate::record::Recorder;

pub struct Press {
    pub force: f64,
    /// The pushing axis of the task frame (0, 1, 2) and the sign of the push along it; `None`:
    /// only complying axes.
    pub axis: Option<(usize, f64)>,
    /// Axes of the task frame that comply (force controlled at 0 N, 0 N·m about a rotation:
    /// across a peg's hole and about its cross axes).
    pub comply: Vec<usize>,
    /// The task frame's orientation in the base frame.
    pub frame: Matrix3<f64>,
    pub slide: Option<Vec<f64>>,
    pub contact_timeout: f64,
    /// How far the tool may move along the force before it can touch anything (m).
    pub approach: f64,
    pub settle: f64,
    pub release: bool,
    pub duration: f64,
    pub timeout: f64,
    pub quiet: bool,
}

enum Phase {
    Seeking,
    /// Since this time on the node's clock (s).
    Settling(f64),
    Sliding(Time),
}

/// Runs the press; returns the exit code and the line to print.
pub fn run(node: &mut SuiteNode, model: &RobotModel, p: Press, mut record: Option<&mut Recorder>) -> (i32, String) {
    if p.axis.is_some() && !(p.force.is_finite() && p.force > 0.0) {
        return (2, format!("error: --force {} must be a force > 0 (N)", p.force));
    }
    if !(p.approach.is_finite() && p.approach >= 0.0) {
        return (2, format!("error: --approach {} must be a distance >= 0 (m)", p.approach));
    }
    if p.axis.is_none() && p.comply.is_empty() {
        return (2, "error: press needs --force with --along, or --comply AXES, or both".into());
    }
    if let Some((i, _)) = p.axis.filter(|(i, _)| p.comply.contains(i)) {
        return (2, format!("error: axis {} both pushes (--along) and complies (--comply)", ["x", "y", "z"][i]));
    }
    let force_axes: Vec<usize> = p.axis.iter().map(|a| a.0).chain(p.comply.iter().copied()).collect();
    if let Some(s) = &p.slide {
        let local = p.frame.transpose() * Vector3::new(s[0], s[1], s[2]);
        if let Some(&i) = force_axes.iter().find(|&&i| i < 3 && local[i].abs() > 1e-9) {
            let along = local[i];
            return (2, format!("error: --slide {s:?} moves {along} m along a force axis: it must be across them"));
        }
    }
    let fail = |e: String| -> (i32, String) { (2, format!("error: {e}")) };
    // Every endpoint or none, the error named.
    let made = (|| -> Result<_, String> {
        Ok((
            node.publisher::<ForceGoal>("force_goal", reliable_qos())?,
            node.subscription::<ForceStatus>("force_status", reliable_qos())?,
            node.publisher::<Goal>("goal", goal_qos())?,
            node.subscription::<GoalStatus>("goal_status", goal_qos())?,
            node.subscription::<JointState>("joint_states", stream_qos())?,
        ))
    })();
    let (force_pub, force_sub, goal_pub, goal_sub, js_sub) = match made {
        Ok(e) => e,
        Err(e) => return fail(e),
    };
    let t_wait = Instant::now();
    let needs_goal = p.slide.is_some();
    while force_pub.get_subscription_count(&node.node) == 0
        || force_sub.get_publisher_count(&node.node) == 0
        || needs_goal
            && (goal_pub.get_subscription_count(&node.node) == 0 || goal_sub.get_publisher_count(&node.node) == 0)
    {
        if t_wait.elapsed().as_secs_f64() > p.timeout || node.stopped() {
            return (
                3,
                format!(
                    "error: no kinematic_controller (and trajectory_generator) answering on {}",
                    node.resolve("force_goal")
                ),
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300)); // let the reliable handshake settle

    let mut axes = vec![true; 6];
    let mut f = [0.0; 3];
    for &i in &force_axes {
        axes[i] = false;
    }
    if let Some((i, sign)) = p.axis {
        f[i] = sign * p.force;
    }
    let stamp = Time::now();
    let goal = ForceGoal {
        header: Header { stamp, frame_id: String::new() },
        command: ForceGoal::PRESS,
        frame_orientation: quaternion_to_msg(&p.frame),
        position_axes: axes.clone(),
        wrench: Wrench { force: V3 { x: f[0], y: f[1], z: f[2] }, torque: V3::default() },
        contact_timeout: p.contact_timeout,
        approach_distance: p.approach,
    };
    if let Err(e) = force_pub.publish(goal.clone()) {
        return fail(format!("force goal not sent: {e:?}"));
    }
    let names: Vec<&str> = model.joint_names().collect();
    let mut kin = KinematicsData::new(model);
    let (mut q, mut statuses, mut answers, mut states) = (None, Vec::new(), Vec::new(), Vec::new());
    // Times on the node's clock (under use_sim_time, /clock's), from the first cycle.
    let mut t0: Option<f64> = None;
    let mut phase = Phase::Seeking;
    let mut outcome: Option<(i32, String)> = None;
    let mut contact_after = 0.0;
    let mut last_force = 0.0;
    let mut held = None;
    node.run_at(200.0, |tick| {
        let now = tick.t;
        let t0 = *t0.get_or_insert(now);
        states.clear();
        take_all(&js_sub, &mut states, 1000);
        if let Some(js) = states.last() {
            q = by_joint_name(&names, &js.name, &js.position, "joint_states").ok().or(q.take());
        }
        if let Some(r) = record.as_deref_mut() {
            r.joint_states(&states, tick.stamp.seconds());
        }
        statuses.clear();
        take_all(&force_sub, &mut statuses, 1000);
        for s in statuses.iter().filter(|s| s.goal_stamp == stamp) {
            let w = &s.wrench.force;
            last_force = p.axis.map_or(0.0, |(i, sign)| [w.x, w.y, w.z][i] * sign);
            held = frame_from_pose(&s.reference_pose).ok().or(held);
            match s.state {
                ForceStatus::IN_CONTACT if matches!(phase, Phase::Seeking) => {
                    contact_after = now - t0;
                    phase = Phase::Settling(now);
                }
                ForceStatus::ABORTED | ForceStatus::REJECTED | ForceStatus::RELEASED => {
                    let name = ForceStatus::state_name(s.state);
                    outcome = Some((1, format!("force goal {name}: {}", s.reason)));
                }
                _ => {}
            }
        }
        if !p.quiet && !statuses.is_empty() {
            if let Some((i, sign)) = p.axis {
                let axis = ["x", "y", "z"][i];
                eprint!("\r[press] {last_force:7.3} N along {}{axis}   ", if sign < 0.0 { "-" } else { "" });
            }
        }
        match phase {
            Phase::Settling(since) if now - since >= p.settle => match (&p.slide, &q) {
                (None, _) => {
                    outcome = Some((0, format!("pressing {last_force:.3} N, in contact after {contact_after:.3} s")));
                }
                (Some(d), Some(q)) => {
                    // A controller that sends no reference pose: the measured one.
                    let mut target = held.unwrap_or_else(|| {
                        forward_kinematics(model, &mut kin, q);
                        kin.tip
                    });
                    target.pos += Vector3::new(d[0], d[1], d[2]);
                    let gs = Time::now();
                    let g = Goal {
                        header: Header { stamp: gs, frame_id: String::new() },
                        kind: Goal::POSE,
                        pose: pose_from_frame(&target),
                        duration: p.duration,
                        ..Default::default()
                    };
                    match goal_pub.publish(g) {
                        Ok(()) => phase = Phase::Sliding(gs),
                        Err(e) => outcome = Some((2, format!("error: slide goal not sent: {e:?}"))),
                    }
                }
                (Some(_), None) => outcome = Some((1, "no joint_states: the tool's pose is unknown".into())),
            },
            Phase::Sliding(gs) => {
                answers.clear();
                take_all(&goal_sub, &mut answers, 1000);
                for a in answers.iter().filter(|a| a.goal_stamp == gs) {
                    match a.state {
                        GoalStatus::REACHED => {
                            outcome = Some((
                                0,
                                format!(
                                    "slide (goal {}) reached (error {:.5} m) pressing {last_force:.3} N, in contact after {contact_after:.3} s",
                                    a.goal_id, a.position_error
                                ),
                            ))
                        }
                        GoalStatus::REJECTED | GoalStatus::ABORTED => {
                            let name = GoalStatus::state_name(a.state);
                            outcome = Some((1, format!("slide (goal {}) {name}: {}", a.goal_id, a.reason)))
                        }
                        _ => {}
                    }
                }
            }
            _ => {}
        }
        if outcome.is_none() && now - t0 > p.timeout {
            outcome = Some((3, format!("no end within {} s", p.timeout)));
        }
        outcome.is_none()
    });
    if !p.quiet {
        eprintln!();
    }
    if let Some(r) = record {
        r.flush();
    }
    if p.release {
        let release = ForceGoal {
            header: Header { stamp: Time::now(), frame_id: String::new() },
            command: ForceGoal::RELEASE,
            ..goal
        };
        let _ = force_pub.publish(release);
        std::thread::sleep(Duration::from_millis(200));
    }
    outcome.unwrap_or((3, "interrupted".into()))
}
