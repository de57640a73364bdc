//! kinematic_controller: at a fixed rate, turns the Cartesian reference into a joint reference
//! with the core's redundancy resolution (seed 000 §5.2). Behaviour (sources, jogging, watchdogs,
//! restarts) is `node_logic::kinematic_controller`; this file is wiring.
//!
//! Topics: sub `joint_states`, `reference/cartesian` (manipulator_msgs/CartesianReference),
//! `reference/joint` (manipulator_msgs/JointReference), `cmd_vel` (geometry_msgs/Twist) and
//! `cmd_vel_stamped` (TwistStamped) for jogging; pub the joint reference on `output_topic` as
//! `output` says, `controller_status` (manipulator_msgs/NodeStatus) and, while a Cartesian
//! reference drives it, `time_scale` (std_msgs/Float64: the share of the reference's speed it
//! follows, for the generator); with `admittance.*` set, sub `wrench` (geometry_msgs/WrenchStamped,
//! the wrist sensor, in the tip link's or the base frame) offsets the reference by the admittance
//! and feeds the force goals: sub `force_goal` (manipulator_msgs/ForceGoal) and `goal_wrench`
//! (WrenchStamped, a new setpoint), pub `force_status` (manipulator_msgs/ForceStatus).

mod config;
mod messages;
mod output;
mod sync;

use manipulator_core::redundancy::RedundancyResolver;
use manipulator_msgs::geometry_msgs::{Twist, TwistStamped, WrenchStamped};
use manipulator_msgs::manipulator_msgs::{CartesianReference as RefMsg, ForceGoal, ForceStatus, JointReference};
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::Float64;
use manipulator_msgs::std_srvs::{TriggerRequest, TriggerResponse};
use node_logic::hybrid_force::HybridForce;
use node_logic::kinematic_controller::{ControllerInput, KinematicController, SensorRequest, Source};
use node_logic::LogThrottle;
use ros2_client::service::Server;
use suite_ros::actuator::{log_limits, ActuatorParameters};
use suite_ros::convert::frame_wrench;
use suite_ros::declare::Declared;
use suite_ros::fail;
use suite_ros::io::take_latest;
use suite_ros::node::{idle_stride, Flow, NodeSetup};
use suite_ros::qos::{reliable_qos, stream_pub_qos, stream_qos};
use suite_ros::status::StatusPublisher;

fn main() {
    let mut setup = NodeSetup::from_env("kinematic_controller").unwrap_or_else(|e| fail(e));
    let urdf_model = setup.common.load_task_model().unwrap_or_else(|e| fail(e));
    let mut declared: config::ControllerParameters = setup.parameters().unwrap_or_else(|e| fail(e));
    let actuators: ActuatorParameters = setup.parameters().unwrap_or_else(|e| fail(e));
    // The speed and acceleration bounds the motors keep, derived as the servo derives them.
    let (limits, model) = actuators.limits(&urdf_model).unwrap_or_else(|e| fail(e));
    log_limits(&limits);
    let cfg = declared.validate(&setup.common, &model, &limits).unwrap_or_else(|e| fail(e));
    let names = &["admittance.mass", "admittance.damping", "admittance.stiffness"];
    setup.live_rule(names, config::admittance_rule(cfg.admittance.is_some()));
    setup.live_rule(&["payload.com"], config::payload_com_rule);
    let mut resolver = RedundancyResolver::new(&model, cfg.resolver).unwrap_or_else(|e| fail(e));
    if !cfg.joint_target.is_empty() {
        let zero = vec![0.0; model.nq()];
        resolver.set_secondary_target(0, &cfg.joint_target, &zero).unwrap_or_else(|e| fail(e));
    }
    let rate = cfg.controller.rate_hz;
    // On a driver's joint_states every sample counts, and the loop polls for it.
    let mut sync = cfg.sync_to_joint_states.then(|| sync::DriverSync::new(rate));
    let (poll_rate, state_sample_period) = match sync {
        Some(_) => (rate * sync::POLLS_PER_PERIOD, 0.0),
        None => (rate, declared.state_sample_period),
    };
    let mut logic = KinematicController::new(&model, cfg.controller, resolver);
    if let Some(a) = cfg.admittance {
        logic = logic.with_admittance(a);
    }
    logic = logic.with_force(HybridForce::new(declared.force_params()));
    logic.sensor_mut().set_params(cfg.sensor_params);
    let (base, tip) = (model.base_link.clone(), model.tip_link.clone());

    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let js_sub = node
        .subscription_sampled::<JointState>("joint_states", stream_qos(), state_sample_period)
        .unwrap_or_else(|e| fail(e));
    let cart_sub = node.subscription::<RefMsg>("reference/cartesian", stream_qos()).unwrap_or_else(|e| fail(e));
    let joint_sub = node.subscription::<JointReference>("reference/joint", stream_qos()).unwrap_or_else(|e| fail(e));
    let jog_sub = node.subscription::<Twist>("cmd_vel", stream_qos()).unwrap_or_else(|e| fail(e));
    let jog_st_sub = node.subscription::<TwistStamped>("cmd_vel_stamped", stream_qos()).unwrap_or_else(|e| fail(e));
    let wrench_sub = node
        .subscription_sampled::<WrenchStamped>("wrench", stream_qos(), declared.wrench_sample_period)
        .unwrap_or_else(|e| fail(e));
    // While force control wants every sample: a second, unfiltered reader (`every_wrench`).
    let mut wrench_every: Option<ros2_client::Subscription<WrenchStamped>> = None;
    let force_sub = node.subscription::<ForceGoal>("force_goal", reliable_qos()).unwrap_or_else(|e| fail(e));
    let goal_wrench_sub = node.subscription::<WrenchStamped>("goal_wrench", reliable_qos()).unwrap_or_else(|e| fail(e));
    let tare_srv = node.trigger_server("tare_sensor").unwrap_or_else(|e| fail(e));
    let pose_srv = node.trigger_server("capture_payload_pose").unwrap_or_else(|e| fail(e));
    let force_pub = node.publisher::<ForceStatus>("force_status", reliable_qos()).unwrap_or_else(|e| fail(e));
    let status_pub = StatusPublisher::new(&mut node, "controller_status").unwrap_or_else(|e| fail(e));
    let scale_pub = node.publisher::<Float64>("time_scale", stream_pub_qos()).unwrap_or_else(|e| fail(e));
    let names: Vec<String> = model.joint_names().map(String::from).collect();
    let mut out = output::Output::new(&mut node, cfg.output, &cfg.output_topic, names, rate, sync.is_some())
        .unwrap_or_else(|e| fail(e));
    log::info!("{} joints, {rate} Hz, output {:?} on {}", model.nq(), cfg.output, node.resolve(&cfg.output_topic));

    let name_refs: Vec<&str> = model.joint_names().collect();
    let mut unsent = LogThrottle::new(1.0);
    let idle_stride = idle_stride(rate, declared.idle_command_rate_hz);
    let (cycles, missed) = node.run_at(poll_rate, |tick| {
        if declared.apply_changes(node.parameter_changes()) {
            config::apply_live(&declared, &mut logic);
        }
        let joint_state = take_latest(&js_sub);
        let state_stamp = joint_state.as_ref().map(|js| js.header.stamp.seconds());
        let t = match sync.as_mut().map(|s| s.due(tick.t, state_stamp)) {
            Some(None) => return Flow::Continue,
            Some(Some(at)) => at,
            None => tick.t,
        };
        // Cycles on the driver's joint_states are aligned with it, not with the generator.
        let wait = if sync.is_none() && logic.cartesian_streaming(t) { cfg.reference_sync_wait } else { 0.0 };
        let cart = take_cartesian(&cart_sub, wait);
        serve_sensor(&node, &tare_srv, SensorRequest::Tare, t, &mut logic);
        serve_sensor(&node, &pose_srv, SensorRequest::CapturePose, t, &mut logic);
        let input = ControllerInput {
            joint_state: joint_state.map(|js| messages::joint_state(&model, &name_refs, &js)),
            cartesian: cart.map(|r| messages::cartesian(&r, tick.stamp.seconds())),
            joint: take_latest(&joint_sub).map(|r| messages::joint_reference(&name_refs, &r)),
            jog: take_latest(&jog_st_sub)
                .map(|t| t.twist)
                .or_else(|| take_latest(&jog_sub))
                .map(|t| messages::finite_twist(&t)),
            wrench: wrench_every
                .as_ref()
                .and_then(take_latest)
                .or_else(|| take_latest(&wrench_sub))
                .map(|w| frame_wrench(&base, &tip, cfg.sensor.as_ref(), &w, "wrench")),
            force_goal: take_latest(&force_sub).map(|g| messages::force_goal(&g)),
            goal_wrench: take_latest(&goal_wrench_sub).map(|w| messages::goal_wrench(&base, &w)),
        };
        if declared.wrench_sample_period > 0.0 {
            every_wrench(&node, logic.wants_every_wrench(t), &mut wrench_every);
        }
        if let Some(o) = logic.step(t, input) {
            // On /clock a cycle is stamped with the clock's step after the state's, and a
            // driver stepping with the clock waits for the command: none is late.
            let answering = state_stamp.filter(|_| !tick.sim);
            if o.command && !out.publish(&o, tick.now_stamp(), answering) && unsent.ready(t) {
                log::warn!("joint reference not published");
            }
            if o.command && o.source == Some(Source::Cartesian) {
                let _ = scale_pub.publish(Float64 { data: o.time_scale });
            }
            if let Some(s) = o.status {
                status_pub.publish(s, tick.stamp);
            }
            for a in &o.force {
                let _ = force_pub.publish(messages::force_status(a, tick.stamp));
            }
            if o.idle && sync.is_none() {
                return Flow::Idle(idle_stride);
            }
        }
        Flow::Continue
    });
    log::info!(
        "stopped after {cycles} cycles, {missed} missed, longest cycle interval {:.1} ms",
        node.longest_interval_us() as f64 / 1e3
    );
}

/// The newest Cartesian reference; with none yet, waiting up to `wait` s for this period's
/// sample while one streams: that aligns the cycle with the generator's instead of adding up to
/// one period of delay.
fn take_cartesian(sub: &ros2_client::Subscription<RefMsg>, wait: f64) -> Option<RefMsg> {
    let start = std::time::Instant::now();
    let mut cart = take_latest(sub);
    while cart.is_none() && start.elapsed().as_secs_f64() < wait {
        std::thread::sleep(std::time::Duration::from_micros(20));
        cart = take_latest(sub);
    }
    cart
}

/// While force control wants every wrench sample, a second, unfiltered reader: the servo then
/// sends every sample to this participant, whose readers of a topic share one cache, so the
/// first reader gets them all too.
fn every_wrench(
    node: &suite_ros::SuiteNode,
    wanted: bool,
    every: &mut Option<ros2_client::Subscription<WrenchStamped>>,
) {
    match (wanted, every.is_some()) {
        (true, false) => {
            *every = node
                .extra_subscription("wrench", stream_qos())
                .map_err(|e| log::warn!("{e}: the force loop gets the sampled wrench"))
                .ok();
        }
        (false, true) => *every = None,
        _ => {}
    }
}

/// Answers the calls waiting on `server` with `request`; an identified payload is set as the
/// parameters payload.mass and payload.com, so `ros2 param get` shows what the loop uses.
fn serve_sensor(
    node: &suite_ros::SuiteNode,
    server: &Server<TriggerRequest, TriggerResponse>,
    request: SensorRequest,
    t: f64,
    logic: &mut KinematicController,
) {
    while let Ok(Some((id, _))) = server.receive_request() {
        let before = logic.sensor_mut().params().payload;
        let response = match logic.serve_sensor(t, request) {
            Ok(message) => TriggerResponse { success: true, message },
            Err(message) => TriggerResponse { success: false, message },
        };
        log::info!("{request:?}: {}", response.message);
        let after = logic.sensor_mut().params().payload;
        if after != before {
            use ros2_client::ParameterValue::{Double, DoubleArray};
            for (name, value) in
                [("payload.mass", Double(after.mass)), ("payload.com", DoubleArray(after.com.as_slice().to_vec()))]
            {
                if let Err(e) = node.node.set_parameter(name, value) {
                    log::warn!("parameter '{name}' not set to the identified payload: {e}");
                }
            }
        }
        let _ = server.send_response(id, response);
    }
}
