//! Burst benchmark (not a timed test): the suite on the VP6242 (pose task, six rows), then 100
//! Cartesian goals in one second on `goal`, in ten volleys of ten, every other one a pose that no
//! configuration inside the joint limits reaches (the generator's reachability search runs its
//! whole length, about 0.5 ms, before it rejects one), the others reachable, each preempting the
//! running motion. Beside it,
//! in the same run, a quiet second of one goal's motion. Reports, for the quiet second and for
//! the burst, the longest interval between two generator cycles (the stamps of
//! `reference/cartesian`, read at each cycle's start) and between two controller commands
//! (`joint_command`), and how many goals were answered.
//!
//!   cargo bench -p suite_tests --bench burst
//!
//! `SUITE_BIN_DIR` picks the build (as `launch_scripts/latency_ab.sh` does), so a build from
//! before a change runs the same burst.

use std::time::{Duration, Instant};

use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::geometry_msgs::{Point, Pose, Quaternion};
use manipulator_msgs::manipulator_msgs::{CartesianReference, Goal, GoalStatus, JointReference};
use manipulator_msgs::std_msgs::Header;
use manipulator_msgs::RosMessage;
use ros2_client::{Context, ContextOptions, Name, NodeName, NodeOptions, QosProfile};
use suite_tests::*;

/// Roll π, pitch 0, yaw π: the tool pointing down, as docs/running.md's VP6242 goals.
const DOWN: Quaternion = Quaternion { x: 0.0, y: 1.0, z: 0.0, w: 0.0 };

/// A pose goal of `duration` s on the `goal` topic.
fn goal(x: f64, y: f64, z: f64, duration: f64) -> Goal {
    Goal {
        header: Header { stamp: Time::now(), frame_id: String::new() },
        kind: Goal::POSE,
        pose: Pose { position: Point { x, y, z }, orientation: DOWN },
        duration,
        ..Default::default()
    }
}

/// The longest interval between consecutive stamps inside [from, to) (host seconds).
fn longest_gap(stamps: &[f64], from: f64, to: f64) -> (f64, usize) {
    let inside: Vec<f64> = stamps.iter().copied().filter(|&t| t >= from && t < to).collect();
    let gap = inside.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    (gap, inside.len())
}

fn main() {
    let domain = domain::BURST_BENCH;
    println!("burst benchmark: the VP6242 suite, ROS_DOMAIN_ID {domain}");
    let mut suite = Suite::start("burst", "config/vp6242.yaml", domain, &[]);
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
    let mut node = ctx.new_node(NodeName::new("/", "burst_probe").unwrap(), NodeOptions::new()).unwrap();
    let deep = QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 5000 });
    let topic = |node: &mut ros2_client::Node, name: &str, ty| {
        let (ns, base) = name.rsplit_once('/').map_or(("/".to_string(), name), |(ns, b)| (format!("/{ns}"), b));
        node.create_topic(&Name::new(&ns, base).unwrap(), ty, &QosProfile::subscription_default()).unwrap()
    };
    let t_goal = topic(&mut node, "goal", Goal::type_name());
    let goals = node.create_publisher::<Goal>(&t_goal, Some(deep.clone())).unwrap();
    let t_ref = topic(&mut node, "reference/cartesian", CartesianReference::type_name());
    let refs = node.create_subscription::<CartesianReference>(&t_ref, Some(deep.clone())).unwrap();
    let t_cmd = topic(&mut node, "joint_command", JointReference::type_name());
    let cmds = node.create_subscription::<JointReference>(&t_cmd, Some(deep.clone())).unwrap();
    let t_ans = topic(&mut node, "goal_status", GoalStatus::type_name());
    let answers = node.create_subscription::<GoalStatus>(&t_ans, Some(deep)).unwrap();
    std::thread::sleep(Duration::from_secs(3)); // discovery

    let (mut ref_stamps, mut cmd_stamps, mut states) = (Vec::new(), Vec::new(), Vec::new());
    let mut drain = |until: Instant| {
        while Instant::now() < until {
            while let Ok(Some((m, _))) = refs.take() {
                ref_stamps.push(m.header.stamp.seconds());
            }
            while let Ok(Some((m, _))) = cmds.take() {
                cmd_stamps.push(m.header.stamp.seconds());
            }
            while let Ok(Some((m, _))) = answers.take() {
                states.push((m.state, m.reason));
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    };
    // Quiet: one 4 s goal; its second second is the quiet window.
    let _ = goals.publish(goal(0.35, 0.1, 0.35, 4.0));
    let quiet_from = Time::now().seconds() + 1.0;
    drain(Instant::now() + Duration::from_secs(2));
    let quiet_to = quiet_from + 1.0;
    // Burst: ten volleys of ten goals, 100 ms apart (as a script or a planner would send them),
    // unreachable and reachable in turn.
    let burst_from = Time::now().seconds();
    let start = Instant::now();
    for v in 0..10u64 {
        for k in 0..10 {
            let g = if k % 2 == 0 {
                goal(0.0, 0.0, -0.2, 2.0)
            } else {
                goal(0.35, if k % 4 == 1 { 0.1 } else { 0.0 }, 0.35, 2.0)
            };
            let _ = goals.publish(g);
        }
        drain(start + Duration::from_millis(100 * (v + 1)));
    }
    let burst_to = Time::now().seconds() + 0.1;
    drain(Instant::now() + Duration::from_secs(3));
    suite.stop();

    let late = |stamps: &[f64], from: f64, to: f64| {
        let inside: Vec<f64> = stamps.iter().copied().filter(|&t| t >= from && t < to).collect();
        inside.windows(2).filter(|w| w[1] - w[0] > 1.5e-3).count()
    };
    println!(
        "generator cycle intervals over 1.5 ms: quiet {}, burst {}",
        late(&ref_stamps, quiet_from, quiet_to),
        late(&ref_stamps, burst_from, burst_to)
    );
    let (gq, nq) = longest_gap(&ref_stamps, quiet_from, quiet_to);
    let (gb, nb) = longest_gap(&ref_stamps, burst_from, burst_to);
    let (cq, _) = longest_gap(&cmd_stamps, quiet_from, quiet_to);
    let (cb, _) = longest_gap(&cmd_stamps, burst_from, burst_to);
    let count = |s: u8| states.iter().filter(|x| x.0 == s).count();
    let mut reasons: Vec<&str> =
        states.iter().filter(|x| x.0 == GoalStatus::REJECTED).map(|x| x.1.split(" (").next().unwrap_or("")).collect();
    reasons.sort();
    reasons.dedup();
    println!(
        "goals: {} accepted, {} rejected, {} aborted (preempted), {} reached",
        count(GoalStatus::ACCEPTED),
        count(GoalStatus::REJECTED),
        count(GoalStatus::ABORTED),
        count(GoalStatus::REACHED)
    );
    println!("rejected for: {reasons:?}");
    println!(
        "trajectory_generator longest cycle interval: quiet {:.2} ms ({nq} cycles), burst {:.2} ms ({nb} cycles)",
        gq * 1e3,
        gb * 1e3
    );
    println!("kinematic_controller longest command interval: quiet {:.2} ms, burst {:.2} ms", cq * 1e3, cb * 1e3);
}
