//! A pose or joint goal through trajectory_generator's MoveTo action: send it, show its
//! feedback on one line, and wait for its result. Ctrl-C cancels the goal (the arm slows to rest
//! on its path) and waits for the canceled result, as `ros2 action send_goal` does.

use std::time::{Duration, Instant};

use manipulator_msgs::geometry_msgs::PoseStamped;
use manipulator_msgs::manipulator_msgs::{Goal, MoveToGoal, MoveToResult, NodeStatus};
use manipulator_msgs::sensor_msgs::JointState;
use ros2_client::action_msgs::GoalStatusEnum;
use suite_ros::action::{client, MOVE_TO};
use suite_ros::io::{take_all, take_latest};
use suite_ros::qos::{reliable_qos, stream_qos};
use suite_ros::SuiteNode;

use crate::record::Recorder;

pub struct Options {
    pub timeout: f64,
    pub quiet: bool,
}

/// The error on the progress line: the tip's (m, rad) for a pose, the largest joint error for
/// joints.
fn error_text(joints: bool, position: f64, orientation: f64) -> String {
    if joints {
        format!("joint error {position:.4}")
    } else {
        format!("error {position:.4} m {orientation:.4} rad")
    }
}

fn action_goal(g: Goal) -> MoveToGoal {
    MoveToGoal {
        kind: g.kind,
        pose: PoseStamped { header: g.header, pose: g.pose },
        joint_names: g.joint_names,
        joint_positions: g.joint_positions,
        duration: g.duration,
    }
}

fn outcome_name(o: u8) -> &'static str {
    manipulator_msgs::manipulator_msgs::GoalStatus::state_name(o)
}

/// Waits until trajectory_generator's status says it hears its inputs (not STALE_INPUT), so a
/// goal sent while the suite starts (a secured one's handshakes take seconds) is not rejected
/// for "no joint_states received yet". Bounded by `deadline`; a generator without a status
/// publisher (none matched within STATUS_WAIT) is not waited for. Either way the goal goes, and
/// a generator still not ready answers it with its reason.
async fn generator_ready(
    status: &ros2_client::Subscription<NodeStatus>,
    node: &ros2_client::Node,
    deadline: Instant,
    quiet: bool,
) {
    const STATUS_WAIT: Duration = Duration::from_secs(1);
    let no_publisher_by = Instant::now() + STATUS_WAIT;
    let mut told = false;
    loop {
        match take_latest(status) {
            Some(s) if s.code != NodeStatus::STALE_INPUT => return,
            Some(s) if !told && !quiet => {
                eprintln!("waiting for trajectory_generator: {}", s.message);
                told = true;
            }
            None if Instant::now() > no_publisher_by && status.get_publisher_count(node) == 0 => return,
            _ => {}
        }
        if Instant::now() > deadline {
            return;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// (exit code, message): 0 reached; 1 rejected, aborted or canceled; 3 nobody answered.
pub fn run(node: &mut SuiteNode, goal: Goal, o: Options, mut csv: Option<&mut Recorder>) -> (i32, String) {
    let name = node.resolve(MOVE_TO);
    let c = match client(node, MOVE_TO) {
        Ok(c) => c,
        Err(e) => return (2, format!("error: {e}")),
    };
    // joint_states only for --record: a subscriber costs the servo a 1 kHz stream to it.
    let js_sub = match csv.is_some().then(|| node.subscription::<JointState>("joint_states", stream_qos())) {
        Some(Ok(s)) => Some(s),
        Some(Err(e)) => return (2, format!("error: {e}")),
        None => None,
    };
    let status = match node.subscription::<NodeStatus>("generator_status", reliable_qos()) {
        Ok(s) => s,
        Err(e) => return (2, format!("error: {e}")),
    };
    // Discovery: the goal and result services matched both ways, and the feedback publisher.
    // Each wait is retried in short slices: ros2-client's wait resolves on a match event, and
    // with many endpoints appearing at once (a bag recorder, a whole suite) an event can be
    // missed; a new wait reads the match state afresh.
    let deadline = Instant::now() + Duration::from_secs_f64(o.timeout.max(0.1));
    let slice = Duration::from_millis(250);
    let matched = || async {
        c.goal_client().wait_for_service(&node.node).await;
        c.result_client().wait_for_service(&node.node).await;
        while c.feedback_subscription().get_publisher_count(&node.node) == 0 {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    };
    // --record: joint_states flowing before the goal, so the recording has the whole motion (a
    // secured reader gets samples only once its key exchange is done, which can take longer
    // than the action's matching).
    let flowing = || async {
        if let Some(sub) = &js_sub {
            while !matches!(sub.take(), Ok(Some(_))) {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        }
    };
    let (ready, flows) = node.runtime.block_on(async {
        while tokio::time::timeout(slice, matched()).await.is_err() {
            if Instant::now() > deadline {
                return (false, false);
            }
        }
        let left = deadline.saturating_duration_since(Instant::now());
        (true, tokio::time::timeout(left.max(slice), flowing()).await.is_ok())
    });
    if ready && flows && !node.stopped() {
        node.runtime.block_on(generator_ready(&status, &node.node, deadline, o.quiet));
    }
    if !ready || node.stopped() {
        return (
            3,
            format!(
                "error: no trajectory_generator serving the action {name} (is the suite running, same ROS_DOMAIN_ID?)"
            ),
        );
    }
    if !flows {
        let js = node.resolve("joint_states");
        return (3, format!("error: --record: no samples on {js} (is the joint servo or driver running?)"));
    }
    let joints = goal.kind == Goal::JOINTS;
    let (goal_req, goal_id) = match c.send_goal(action_goal(goal)) {
        Ok(ids) => ids,
        Err(e) => return (2, format!("error: goal not sent: {e:?}")),
    };
    let mut accepted: Option<bool> = None;
    let mut result_req = None;
    let mut result: Option<(GoalStatusEnum, MoveToResult)> = None;
    let poll_result = |r: Option<_>| r.and_then(|r| c.receive_result(r).ok().flatten());
    let mut states = Vec::new();
    // The slowest time scale in the feedback (1: never slowed).
    let mut slowest: f64 = 1.0;
    // The timeout runs on the node's clock (under use_sim_time, /clock's), from the first cycle.
    let mut sent_at: Option<f64> = None;
    node.run_at(1000.0, |tick| {
        let since_sent = tick.t - *sent_at.get_or_insert(tick.t);
        if let (Some(sub), Some(w)) = (&js_sub, csv.as_deref_mut()) {
            states.clear();
            take_all(sub, &mut states, 1000);
            w.joint_states(&states, tick.stamp.seconds());
        }
        if accepted.is_none() {
            if let Ok(Some(resp)) = c.receive_goal_response(goal_req) {
                accepted = Some(resp.accepted);
                // Also for a refused goal: the generator serves its result with the reason.
                result_req = c.request_result(goal_id).ok();
            }
        }
        while let Ok(Some(f)) = c.receive_feedback(goal_id) {
            if f.time_scale.is_finite() {
                slowest = slowest.min(f.time_scale);
            }
            if !o.quiet {
                eprint!(
                    "\r[{name}] {:5.1}%  {}  time scale {:.2}  w {:.4}   ",
                    100.0 * f.progress,
                    error_text(joints, f.position_error, f.orientation_error),
                    f.time_scale,
                    f.manipulability
                );
            }
        }
        result = result.take().or_else(|| poll_result(result_req));
        result.is_none() && since_sent <= o.timeout
    });
    if result.is_none() && node.stopped() && accepted == Some(true) {
        // Interrupted: cancel, and wait (2 s at most) for the canceled result.
        let _ = c.cancel_goal(goal_id);
        let t = Instant::now();
        while result.is_none() && t.elapsed() < Duration::from_secs(2) {
            result = poll_result(result_req);
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    if let Some(w) = csv {
        w.flush();
    }
    if !o.quiet {
        eprintln!();
    }
    match result {
        Some((_, r)) if r.outcome == MoveToResult::REACHED => {
            let slowed =
                if slowest < 0.995 { format!(", slowed to time scale {slowest:.3} on the way") } else { String::new() };
            // A joint goal's error is the largest joint's (rad or m), with no orientation part.
            let error = if joints {
                format!("joint error {:.5}", r.position_error)
            } else {
                format!("error {:.5} m, {:.5} rad", r.position_error, r.orientation_error)
            };
            let msg = format!("goal {} reached ({error}) after {:.3} s{slowed}", r.goal_id, r.elapsed);
            (0, msg)
        }
        Some((_, r)) => (1, format!("goal {} {}: {}", r.goal_id, outcome_name(r.outcome), r.reason)),
        None if node.stopped() => (3, "interrupted".into()),
        None => match accepted {
            None => (3, format!("no answer to the goal within {} s", o.timeout)),
            Some(_) => (3, format!("no end reported within {} s", o.timeout)),
        },
    }
}
