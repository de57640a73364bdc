//! trajectory_generator: plans a quintic from the current state to each goal and streams the
//! reference at a fixed rate. Behaviour (checks, re-planning, preemption, aborts, answers) is
//! `node_logic::trajectory_generator`; this file is wiring.
//!
//! Topics: sub `goal` (manipulator_msgs/Goal), `goal_pose` (geometry_msgs/PoseStamped),
//! `goal_joints` (sensor_msgs/JointState), `joint_states`, `controller_status`, `servo_status`
//! (a servo without commands aborts the goal), `time_scale`
//! (std_msgs/Float64, the controller's share of the reference it follows: the motion's time
//! is slowed by it); pub
//! `reference/cartesian`, `reference/joint`, `goal_status` (manipulator_msgs/GoalStatus),
//! `generator_status` (manipulator_msgs/NodeStatus). Action: `move_to`
//! (manipulator_msgs/action/MoveTo): the same goals with feedback, cancel and a result.

mod action;
mod config;
mod messages;
mod planner;

use manipulator_msgs::geometry_msgs::PoseStamped;
use manipulator_msgs::manipulator_msgs::{
    CartesianReference, ForceStatus, Goal, GoalStatus, JointReference, NodeStatus,
};
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::Float64;
use node_logic::trajectory_generator::{GeneratorInput, GoalRequest, Reference, TrajectoryGenerator};
use suite_ros::actuator::ActuatorParameters;
use suite_ros::convert::{by_joint_name, plausible};
use suite_ros::declare::Declared;
use suite_ros::fail;
use suite_ros::io::{take_all, take_latest};
use suite_ros::node::{idle_stride, Flow, NodeSetup};
use suite_ros::qos::{answer_qos, goal_qos, reliable_qos, stream_qos};
use suite_ros::status::StatusPublisher;

/// Goals taken per topic and cycle, so a flood cannot stall the loop.
const GOALS_PER_CYCLE: usize = 200;

fn main() {
    let mut setup = NodeSetup::from_env("trajectory_generator").unwrap_or_else(|e| fail(e));
    let urdf_model = setup.common.load_task_model().unwrap_or_else(|e| fail(e));
    let mut declared: config::GeneratorParameters = setup.parameters().unwrap_or_else(|e| fail(e));
    // Joint goals are planned within the speeds the motors keep, as the servo derives them.
    let actuators: ActuatorParameters = setup.parameters().unwrap_or_else(|e| fail(e));
    let (_, model) = actuators.limits(&urdf_model).unwrap_or_else(|e| fail(e));
    let common = setup.common.clone();
    let (params, rate) = (declared.logic(&setup.common), declared.rate_hz);
    let idle_stride = idle_stride(rate, declared.idle_rate_hz);
    let task_rows = params.task.rows().to_vec();
    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let mut gen = TrajectoryGenerator::new(&model, params, 0.0);
    let goal_sub = node.subscription::<Goal>("goal", goal_qos()).unwrap_or_else(|e| fail(e));
    let pose_sub = node.subscription::<PoseStamped>("goal_pose", goal_qos()).unwrap_or_else(|e| fail(e));
    let joints_sub = node.subscription::<JointState>("goal_joints", goal_qos()).unwrap_or_else(|e| fail(e));
    let js_sub = node
        .subscription_sampled::<JointState>("joint_states", stream_qos(), declared.state_sample_period)
        .unwrap_or_else(|e| fail(e));
    let controller_sub =
        node.subscription::<NodeStatus>("controller_status", reliable_qos()).unwrap_or_else(|e| fail(e));
    let servo_sub = node.subscription::<NodeStatus>("servo_status", reliable_qos()).unwrap_or_else(|e| fail(e));
    let scale_sub = node.subscription::<Float64>("time_scale", stream_qos()).unwrap_or_else(|e| fail(e));
    let force_sub = node.subscription::<ForceStatus>("force_status", reliable_qos()).unwrap_or_else(|e| fail(e));
    let cart_pub =
        node.publisher::<CartesianReference>("reference/cartesian", reliable_qos()).unwrap_or_else(|e| fail(e));
    let joint_pub = node.publisher::<JointReference>("reference/joint", reliable_qos()).unwrap_or_else(|e| fail(e));
    let answer_pub = node.publisher::<GoalStatus>("goal_status", answer_qos()).unwrap_or_else(|e| fail(e));
    let status_pub = StatusPublisher::new(&mut node, "generator_status").unwrap_or_else(|e| fail(e));
    let mut move_to = action::MoveToAction::new(
        suite_ros::action::server(&mut node, suite_ros::action::MOVE_TO).unwrap_or_else(|e| fail(e)),
    );
    log::info!("{} joints, {rate} Hz, task rows {task_rows:?}", model.nq());

    let names: Vec<String> = model.joint_names().map(String::from).collect();
    let name_refs: Vec<&str> = model.joint_names().collect();
    let (mut goals, mut poses, mut joints) = (Vec::new(), Vec::new(), Vec::new());
    let mut planner = planner::Planner::new(&model).unwrap_or_else(|e| fail(e));
    let (cycles, missed) = node.run_at(rate, |tick| {
        if declared.apply_changes(node.parameter_changes()) {
            gen.set_params(declared.logic(&common));
        }
        let joint_state = take_latest(&js_sub).map(|js| {
            by_joint_name(&name_refs, &js.name, &js.position, "joint_states").and_then(|q| plausible(&model, q))
        });
        let controller_heard = take_latest(&controller_sub).is_some();
        let servo_status = take_latest(&servo_sub).map(|m| (m.code == NodeStatus::STALE_INPUT, m.message));
        take_all(&goal_sub, &mut goals, GOALS_PER_CYCLE);
        take_all(&pose_sub, &mut poses, GOALS_PER_CYCLE);
        take_all(&joints_sub, &mut joints, GOALS_PER_CYCLE);
        let mut requests: Vec<GoalRequest> = goals.drain(..).map(|g| messages::goal(&name_refs, g)).collect();
        requests.extend(poses.drain(..).map(|p| messages::goal(&name_refs, messages::pose_goal(p))));
        requests.extend(joints.drain(..).map(|j| messages::goal(&name_refs, messages::joints_goal(j))));
        let t = tick.t;
        let cancel =
            move_to.take(t, (tick.stamp.sec, tick.stamp.nanosec), &name_refs, gen.active_goal(), &mut requests);
        let goals_arrived = !requests.is_empty();
        // New goals go to the planner thread; those it has checked come back here, in order.
        if goals_arrived {
            planner.submit(&mut requests, gen.measured(), &declared.logic(&common));
        }
        planner.take_ready(&mut requests);
        let time_scale = take_latest(&scale_sub).map(|m| m.data);
        let force_axes = take_latest(&force_sub).and_then(|f| messages::force_axes(&f));
        let input = GeneratorInput {
            joint_state,
            controller_heard,
            servo_status,
            goals: requests,
            time_scale,
            force_axes,
            cancel,
        };
        let out = gen.step(t, input);
        move_to.answered(t, out.answers);
        if let Some(s) = out.status {
            status_pub.publish(s, tick.stamp);
        }
        match out.reference {
            Some((Reference::Cartesian(r), id)) => {
                _ = cart_pub.publish(messages::cartesian(r, id, &model.base_link, tick.stamp))
            }
            Some((Reference::Joint { position, velocity, acceleration }, id)) => {
                _ = joint_pub.publish(messages::joint(
                    &names,
                    position,
                    velocity,
                    acceleration,
                    id,
                    &model.base_link,
                    tick.stamp,
                ))
            }
            None => {}
        }
        for a in out.answers {
            let _ = answer_pub.publish(messages::answer(a, tick.stamp));
        }
        if out.idle && !goals_arrived && planner.pending == 0 {
            Flow::Idle(idle_stride)
        } else {
            Flow::Continue
        }
    });
    log::info!(
        "stopped after {cycles} cycles, {missed} missed, longest cycle interval {:.1} ms",
        node.longest_interval_us() as f64 / 1e3
    );
}
