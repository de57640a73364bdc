//! kinematic_controller: at a fixed rate, turns the Cartesian reference into a joint reference
//! with the core's redundancy resolution (seed 000 §5.2), integrating q* = q* + dq*·dt.
//!
//! Watchdogs: stale `joint_states` (state_timeout) hold q*; when they return, q* restarts from
//! the measured state (the servo may have braked elsewhere), so nothing jumps. Joint speeds are
//! scaled to their URDF limits and the change of dq* to `max_joint_acceleration`.
//!
//! Topics: sub `joint_states`, `reference/cartesian` (manipulator_msgs/CartesianReference),
//! `reference/joint` (manipulator_msgs/JointReference, passed through within limits),
//! `cmd_vel` (geometry_msgs/Twist) and `cmd_vel_stamped` (TwistStamped) for jogging;
//! pub the joint reference on `output_topic` as `output` says, and `controller_status`
//! (manipulator_msgs/NodeStatus: ok, near singularity, velocity limited, joint limit, stale).

use std::time::Instant;

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::linalg::max_abs_difference;
use manipulator_core::redundancy::{
    CartesianReference, CriterionGains, RedundancyResolver, Regularisation, ResolverConfig, ResolverStatus,
    SecondaryTask,
};
use manipulator_msgs::builtin_interfaces::{Duration, Time};
use manipulator_msgs::geometry_msgs::{Twist, TwistStamped};
use manipulator_msgs::manipulator_msgs::{CartesianReference as RefMsg, JointReference, NodeStatus};
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::{Float64MultiArray, Header};
use manipulator_msgs::trajectory_msgs::{JointTrajectory, JointTrajectoryPoint};
use suite_ros::convert::{by_joint_name, frame_from_pose, plausible, twist_to_array};
use suite_ros::node::{stream_qos, take_latest, NodeSetup, Throttle};
use suite_ros::status::StatusReporter;
use suite_ros::{fail, robot};

enum Output {
    Reference(ros2_client::Publisher<JointReference>),
    /// ros2_control forward_command_controller (position or velocity interface).
    Forward(ros2_client::Publisher<Float64MultiArray>, bool),
    Trajectory(ros2_client::Publisher<JointTrajectory>),
}

#[derive(Clone, Copy, PartialEq)]
enum Source {
    Cartesian,
    Joint,
    Jog,
}

fn main() {
    let mut setup = NodeSetup::from_env("kinematic_controller").unwrap_or_else(|e| fail(e));
    let p = &mut setup.params;
    let model = robot::load_model(p).unwrap_or_else(|e| fail(e));
    let n = model.nq();
    let cfg = (|| -> Result<_, suite_ros::ParamError> {
        let (_, task) = robot::load_task(p)?;
        let mut c = ResolverConfig::new(task);
        let nonneg = |v: f64| v >= 0.0;
        c.pose_gain = p.f64_where("pose_gain", 20.0, ">= 0 (1/s)", nonneg)?;
        c.regularisation = Regularisation {
            delta0: p.f64_where("regularisation.delta0", 0.0, ">= 0", nonneg)?,
            w0: p.f64_where("regularisation.w0", 0.0, ">= 0", nonneg)?,
        };
        c.criterion = CriterionGains {
            manipulability: p.f64_where("criterion.manipulability", 0.0, ">= 0", nonneg)?,
            joint_limits: p.f64_where("criterion.joint_limits", 0.0, ">= 0", nonneg)?,
        };
        c.limit_velocity = p.bool("limit_velocity", true)?;
        let acc = p.per_joint("max_joint_acceleration", 50.0, n, ">= 0 (rad/s²; 0: unbounded)", |v| v >= 0.0)?;
        c.max_acceleration = if acc.iter().all(|&a| a > 0.0) {
            acc
        } else if acc.iter().all(|&a| a == 0.0) {
            Vec::new()
        } else {
            return Err(suite_ros::ParamError(
                "parameter 'max_joint_acceleration' must be > 0 for every joint, or 0 for all".into(),
            ));
        };
        let target = p.f64_array("null_space.joint_target", &[])?;
        let gain = p.f64_where("null_space.joint_gain", 0.0, ">= 0 (1/s)", nonneg)?;
        if !target.is_empty() {
            if target.len() != n {
                return Err(suite_ros::ParamError(format!(
                    "parameter 'null_space.joint_target' needs {n} values, got {}",
                    target.len()
                )));
            }
            c.secondary.push(SecondaryTask::JointPosition { gain: vec![gain; n] });
        }
        let rate = p.f64_where("rate_hz", 1000.0, "in (0, 10000]", |v| v > 0.0 && v <= 10000.0)?;
        let ref_timeout = p.f64_where("reference_timeout", 0.05, "> 0 (s)", |v| v > 0.0)?;
        let jog_timeout = p.f64_where("jog_timeout", 0.1, "> 0 (s)", |v| v > 0.0)?;
        let state_timeout = p.f64_where("state_timeout", 0.5, "> 0 (s)", |v| v > 0.0)?;
        let max_tracking = p.f64_where("max_tracking_error", 0.2, "> 0 (rad or m)", |v| v > 0.0)?;
        let sync_wait =
            p.f64_where("reference_sync_wait", 0.0008, "in [0, 0.9/rate_hz] (s)", |v| v >= 0.0 && v <= 0.9 / rate)?;
        let output = p.choice(
            "output",
            "joint_reference",
            &["joint_reference", "forward_position", "forward_velocity", "joint_trajectory"],
        )?;
        let default_topic = match output.as_str() {
            "forward_position" => "/forward_position_controller/commands",
            "forward_velocity" => "/forward_velocity_controller/commands",
            "joint_trajectory" => "/joint_trajectory_controller/joint_trajectory",
            _ => "joint_command",
        };
        let topic = p.string("output_topic", default_topic)?;
        Ok((c, target, rate, ref_timeout, jog_timeout, state_timeout, sync_wait, output, topic, max_tracking))
    })();
    let (config, target, rate, ref_timeout, jog_timeout, state_timeout, sync_wait, output, topic, max_tracking) =
        cfg.unwrap_or_else(|e| fail(e));
    let mut resolver = RedundancyResolver::new(&model, config).unwrap_or_else(|e| fail(e));
    if !target.is_empty() {
        resolver.set_secondary_target(0, &target, &vec![0.0; n]).unwrap_or_else(|e| fail(e));
    }
    let names: Vec<String> = model.joint_names().map(String::from).collect();
    let name_refs: Vec<&str> = model.joint_names().collect();

    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let js_sub = node.subscription::<JointState>("joint_states", stream_qos()).unwrap_or_else(|e| fail(e));
    let cart_sub = node.subscription::<RefMsg>("reference/cartesian", stream_qos()).unwrap_or_else(|e| fail(e));
    let joint_sub = node.subscription::<JointReference>("reference/joint", stream_qos()).unwrap_or_else(|e| fail(e));
    let jog_sub = node.subscription::<Twist>("cmd_vel", stream_qos()).unwrap_or_else(|e| fail(e));
    let jog_st_sub = node.subscription::<TwistStamped>("cmd_vel_stamped", stream_qos()).unwrap_or_else(|e| fail(e));
    let mut health = StatusReporter::new(&mut node, "controller_status", 10.0).unwrap_or_else(|e| fail(e));
    let out = match output.as_str() {
        "joint_reference" => Output::Reference(node.publisher(&topic, stream_pub()).unwrap_or_else(|e| fail(e))),
        "joint_trajectory" => Output::Trajectory(node.publisher(&topic, stream_pub()).unwrap_or_else(|e| fail(e))),
        o => Output::Forward(node.publisher(&topic, stream_pub()).unwrap_or_else(|e| fail(e)), o == "forward_velocity"),
    };
    log::info!("{n} joints, {rate} Hz, output {output} on {}", node.resolve(&topic));

    let period = 1.0 / rate;
    let mut last_cycle: Option<Instant> = None;
    let mut q_star: Option<Vec<f64>> = None;
    let mut dq = vec![0.0; n];
    // q̈* for the servo's feed-forward: the difference of consecutive dq* (the resolver works at
    // velocity level).
    let mut dq_prev = vec![0.0; n];
    let mut ddq = vec![0.0; n];
    let mut last_state: Option<Instant> = None;
    let mut q_meas = vec![0.0; n];
    let mut was_stale = false;
    let mut cart: Option<(Instant, CartesianReference, Time, u32)> = None;
    let mut joint: Option<(Instant, Vec<f64>, Vec<f64>)> = None;
    let mut jog: Option<(Instant, [f64; 6])> = None;
    let mut kin = KinematicsData::new(&model);
    let mut w = 0.0;
    let mut bad_input = Throttle::new(1.0);

    let (cycles, missed) = node.run_at(rate, |now| {
        if let Some(js) = take_latest(&js_sub) {
            match by_joint_name(&name_refs, &js.name, &js.position, "joint_states").and_then(|q| plausible(&model, q)) {
                Ok(q) => {
                    last_state = Some(now);
                    if q_star.is_none() {
                        log::info!("first joint_states: starting from {q:?}");
                        q_star = Some(q.clone());
                    }
                    q_meas = q;
                }
                Err(e) if bad_input.ready() => log::error!("{e}"),
                Err(_) => {}
            }
        }
        let mut newest = take_latest(&cart_sub);
        // While a Cartesian reference streams, wait briefly for this period's sample: that
        // aligns the cycle with the generator's instead of adding up to one period of delay.
        if newest.is_none() && sync_wait > 0.0 && cart.as_ref().is_some_and(|c| now.duration_since(c.0).as_secs_f64() < 2.0 * period) {
            let t = Instant::now();
            while newest.is_none() && t.elapsed().as_secs_f64() < sync_wait {
                std::thread::sleep(std::time::Duration::from_micros(20));
                newest = take_latest(&cart_sub);
            }
        }
        if let Some(r) = newest {
            match frame_from_pose(&r.pose) {
                Ok(pose) if twist_to_array(&r.twist).iter().all(|v| v.is_finite()) => cart = Some((now, CartesianReference { pose, twist: twist_to_array(&r.twist) }, r.header.stamp, r.goal_id)),
                Ok(_) if bad_input.ready() => log::error!("reference/cartesian: non-finite twist ignored"),
                Err(e) if bad_input.ready() => log::error!("reference/cartesian: {e}"),
                _ => {}
            }
        }
        if let Some(r) = take_latest(&joint_sub) {
            let parsed = by_joint_name(&name_refs, &r.name, &r.position, "reference/joint").and_then(|q| Ok((q, by_joint_name(&name_refs, &r.name, &r.velocity, "reference/joint")?)));
            match parsed {
                Ok((q, qd)) => joint = Some((now, q, qd)),
                Err(e) if bad_input.ready() => log::error!("{e}"),
                _ => {}
            }
        }
        let jog_msg = take_latest(&jog_st_sub).map(|t| t.twist).or_else(|| take_latest(&jog_sub));
        if let Some(t) = jog_msg {
            let a = twist_to_array(&t);
            if a.iter().all(|v| v.is_finite()) {
                jog = Some((now, a));
            } else if bad_input.ready() {
                log::error!("cmd_vel: non-finite twist ignored");
            }
        }
        // Integrate over the time that really passed (a stalled cycle must not slow q* down
        // against the real-time reference), bounded to five periods.
        let dt = last_cycle.map_or(period, |t| now.duration_since(t).as_secs_f64().clamp(0.0, 5.0 * period)).max(1e-6);
        last_cycle = Some(now);
        let Some(q) = q_star.as_mut() else { return true };
        let age = |t: Instant| now.duration_since(t).as_secs_f64();
        let state_fresh = last_state.is_some_and(|t| age(t) <= state_timeout);
        // Newest fresh source wins.
        let mut source: Option<(Instant, Source)> = None;
        for (t, s, timeout) in [(cart.as_ref().map(|c| c.0), Source::Cartesian, ref_timeout), (joint.as_ref().map(|j| j.0), Source::Joint, ref_timeout), (jog.as_ref().map(|j| j.0), Source::Jog, jog_timeout)] {
            if let Some(t) = t {
                if age(t) <= timeout && source.is_none_or(|(t0, _)| t > t0) {
                    source = Some((t, s));
                }
            }
        }
        dq.iter_mut().for_each(|v| *v = 0.0);
        let mut code = NodeStatus::OK;
        if !state_fresh {
            // Without measurements the arm's state is unknown: hold q*.
            health.report(NodeStatus::STALE_INPUT, || format!("no joint_states for {state_timeout} s: holding"));
            if !was_stale {
                log::warn!("joint_states stale for {state_timeout} s: holding the joint reference");
                was_stale = true;
            }
        } else {
            // The arm is not where q* is: after stale joint_states (the servo braked, or a new
            // one started elsewhere), or when the servo stopped following (it brakes and holds on
            // a gap in its commands shorter than our state timeout). Restart from the arm.
            let tracking = max_abs_difference(q, &q_meas);
            if was_stale || tracking > max_tracking {
                if was_stale {
                    log::info!("joint_states back: restarting from the measured state {q_meas:?}");
                } else {
                    health.report(NodeStatus::FAULT, || format!("tracking error {tracking:.3} over max_tracking_error {max_tracking}: restarted from the measured state"));
                    if bad_input.ready() {
                        log::warn!("the arm is {tracking:.3} from q* (max_tracking_error {max_tracking}): restarting from the measured state");
                    }
                }
                // Into the limits: a measurement may lie up to the plausibility margin outside.
                for ((qi, &m), j) in q.iter_mut().zip(&q_meas).zip(&model.joints) {
                    *qi = m.clamp(j.lower, j.upper);
                }
                resolver.reset_motion();
                dq_prev.iter_mut().for_each(|v| *v = 0.0);
                was_stale = false;
            }
            match source.map(|s| s.1) {
                Some(Source::Cartesian) | Some(Source::Jog) => {
                    let reference = if source.unwrap().1 == Source::Cartesian {
                        cart.as_ref().unwrap().1
                    } else {
                        // Jogging: the reference pose is where q* is, so only the twist acts.
                        forward_kinematics(&model, &mut kin, q);
                        CartesianReference { pose: kin.tip, twist: jog.unwrap().1 }
                    };
                    let rep = resolver.step(&model, q, &reference, dt);
                    w = rep.manipulability;
                    if rep.status != ResolverStatus::InvalidInput {
                        q.copy_from_slice(resolver.q_next.as_slice());
                        dq.copy_from_slice(resolver.dq.as_slice());
                    }
                    code = match rep.status {
                        ResolverStatus::Ok => NodeStatus::OK,
                        ResolverStatus::NearSingularity => NodeStatus::NEAR_SINGULARITY,
                        ResolverStatus::VelocityLimited => NodeStatus::VELOCITY_LIMITED,
                        ResolverStatus::PositionLimited => NodeStatus::JOINT_LIMIT,
                        ResolverStatus::InvalidInput => NodeStatus::FAULT,
                    };
                }
                Some(Source::Joint) => {
                    let (_, qr, qdr) = joint.as_ref().unwrap();
                    for (i, j) in model.joints.iter().enumerate() {
                        q[i] = qr[i].clamp(j.lower, j.upper);
                        dq[i] = qdr[i].clamp(-j.max_velocity, j.max_velocity);
                    }
                    resolver.set_last_velocity(&dq);
                }
                None => {
                    // No reference (a jog released, a stream ended): come to rest within the
                    // acceleration bound instead of stopping in one cycle.
                    if resolver.decelerate(&model, q, dt) {
                        q.copy_from_slice(resolver.q_next.as_slice());
                        dq.copy_from_slice(resolver.dq.as_slice());
                    }
                }
            }
        }
        for i in 0..n {
            ddq[i] = (dq[i] - dq_prev[i]) / dt;
            dq_prev[i] = dq[i];
        }
        let header = Header { stamp: Time::now(), frame_id: String::new() };
        let (reference_stamp, goal_id) = match (source.map(|s| s.1), cart.as_ref()) {
            (Some(Source::Cartesian), Some(c)) if state_fresh => (c.2, c.3),
            _ => (Time::default(), 0),
        };
        let sent = match &out {
            Output::Reference(pb) => pb.publish(JointReference { header, name: names.clone(), position: q.clone(), velocity: dq.clone(), acceleration: ddq.clone(), goal_id, reference_stamp }).is_ok(),
            Output::Forward(pb, velocity) => pb.publish(Float64MultiArray { data: if *velocity { dq.clone() } else { q.clone() }, ..Default::default() }).is_ok(),
            Output::Trajectory(pb) => pb
                .publish(JointTrajectory {
                    header,
                    joint_names: names.clone(),
                    points: vec![JointTrajectoryPoint { positions: q.clone(), velocities: dq.clone(), accelerations: ddq.clone(), time_from_start: Duration { sec: 0, nanosec: (period * 1e9) as u32 }, ..Default::default() }],
                })
                .is_ok(),
        };
        if !sent && bad_input.ready() {
            log::warn!("joint reference not published");
        }
        health.set_manipulability(w);
        health.report(code, || match code {
            NodeStatus::NEAR_SINGULARITY => format!("inside the regularisation region (w = {w:.4})"),
            NodeStatus::VELOCITY_LIMITED => "joint velocity or acceleration scaled to its limit".into(),
            NodeStatus::JOINT_LIMIT => "step shortened at a joint position limit".into(),
            NodeStatus::FAULT => "invalid reference: holding".into(),
            _ => String::new(),
        });
        health.tick(now);
        true
    });
    log::info!(
        "stopped after {cycles} cycles, {missed} missed, longest cycle interval {:.1} ms",
        node.longest_interval_us() as f64 / 1e3
    );
}

fn stream_pub() -> ros2_client::QosProfile {
    ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 })
}
