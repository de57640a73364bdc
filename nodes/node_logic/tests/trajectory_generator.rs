//! The trajectory generator's goal state machine on a fake clock: checks and rejection reasons,
//! acceptance, feedback, reached, preemption, aborts when inputs go silent, the settle timeout.
//! Cartesian goals run through the real controller logic with an ideal servo (q = q*).

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::planning::MotionLimits;
use manipulator_core::robots::embedded;
use manipulator_core::spatial::Frame;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::RobotModel;
use node_logic::kinematic_controller::{ControllerInput, StampedReference};
use node_logic::trajectory_generator::{
    check_reachability, GeneratorInput, GeneratorParams, GoalRequest, GoalTarget, Reference, TrajectoryGenerator,
};
use node_logic::types::{GoalAnswer, GoalState};
use node_logic::StatusCode;

mod common;

const DT: f64 = 1e-3;
const Q0: [f64; 3] = [0.3, 0.5, 0.3];

fn params() -> GeneratorParams {
    let limits = MotionLimits { max_linear_speed: 1.0, max_linear_acceleration: 3.0, ..Default::default() };
    common::chain::generator_params(TaskSpace::of_kind(TaskKind::PlanarPosition), limits)
}

fn generator() -> (RobotModel, TrajectoryGenerator) {
    let model = embedded("planar3r").unwrap();
    let g = TrajectoryGenerator::new(&model, params(), 0.0);
    (model, g)
}

fn joints(q: &[f64], duration: f64) -> GoalRequest {
    GoalRequest { stamp: (5, 6), tag: 0, target: GoalTarget::Joints(Ok(q.to_vec())), duration, reachability: None }
}

fn pose(frame: &str, f: Frame, duration: f64) -> GoalRequest {
    GoalRequest {
        stamp: (1, 2),
        tag: 0,
        target: GoalTarget::Pose { frame_id: frame.into(), pose: Ok(f), joint_space: false },
        duration,
        reachability: None,
    }
}

fn input(q: &[f64], goals: Vec<GoalRequest>) -> GeneratorInput {
    GeneratorInput { joint_state: Some(Ok(q.to_vec())), controller_heard: true, goals, ..Default::default() }
}

/// Steps with `make()`'s input from `t` until the running goal ends (at most until `limit` s);
/// returns its last answer.
fn until_end(g: &mut TrajectoryGenerator, t: &mut f64, limit: f64, make: impl Fn() -> GeneratorInput) -> GoalAnswer {
    while *t < limit {
        *t += DT;
        if let Some(a) = g.step(*t, make()).answers.iter().find(|a| a.state != GoalState::Executing) {
            return a.clone();
        }
    }
    panic!("the goal did not end by {limit} s");
}

/// Runs joint goals with an ideal servo (the measured state is the reference) from `t`; returns
/// every answer until the goal ends or `max_cycles` pass.
fn run_joint(g: &mut TrajectoryGenerator, t: &mut f64, q: &mut Vec<f64>, max_cycles: usize) -> Vec<GoalAnswer> {
    let mut answers = Vec::new();
    for _ in 0..max_cycles {
        *t += DT;
        let out = g.step(*t, input(q, vec![]));
        answers.extend(out.answers.iter().cloned());
        if let Some((Reference::Joint { position, .. }, _)) = out.reference {
            *q = position.to_vec();
        }
        if g.active_goal().is_none() {
            break;
        }
    }
    answers
}

#[test]
fn a_joint_goal_is_accepted_fed_back_and_reached() {
    let (_, mut g) = generator();
    let mut t = 0.0;
    let out = g.step(t, input(&Q0, vec![joints(&[0.5, 0.4, 0.2], 1.0)]));
    assert_eq!(out.answers.len(), 1);
    let a = &out.answers[0];
    assert_eq!((a.id, a.stamp, a.state), (1, (5, 6), GoalState::Accepted));
    let mut q = Q0.to_vec();
    let answers = run_joint(&mut g, &mut t, &mut q, 2000);
    let last = answers.last().unwrap();
    assert_eq!((last.id, last.state, last.progress), (1, GoalState::Reached, 1.0), "{last:?}");
    // Measured one cycle behind the reference (the ideal servo), at the quintic's end: ~2e-9.
    assert!(last.error.0 < 1e-8, "{last:?}");
    // Feedback every 50 ms over the 1 s motion: 19 or 20 executing answers, progress rising.
    let fb: Vec<_> = answers.iter().filter(|a| a.state == GoalState::Executing).collect();
    assert!((19..=20).contains(&fb.len()), "{} feedback answers", fb.len());
    assert!(fb.windows(2).all(|w| w[1].progress > w[0].progress));
    // Ends at the planned duration (to one cycle).
    assert!((t - 1.0).abs() <= 1.5 * DT, "reached at {t}");
}

#[test]
fn the_generator_is_idle_only_while_no_goal_runs() {
    let (_, mut g) = generator();
    let mut t = 0.0;
    assert!(g.step(t, input(&Q0, vec![])).idle, "at rest without a goal");
    // A rejected goal leaves it idle; an accepted one streams from its first cycle on.
    t += DT;
    let out = g.step(t, input(&Q0, vec![joints(&[9.0, 0.4, 0.2], 1.0)]));
    assert_eq!(out.answers[0].state, GoalState::Rejected);
    assert!(out.idle);
    t += DT;
    let out = g.step(t, input(&Q0, vec![joints(&[0.5, 0.4, 0.2], 1.0)]));
    assert_eq!(out.answers[0].state, GoalState::Accepted, "{:?}", out.answers);
    assert!(!out.idle && out.reference.is_some());
    let mut q = Q0.to_vec();
    let mut idle_cycles_while_moving = 0;
    loop {
        t += DT;
        let out = g.step(t, input(&q, vec![]));
        idle_cycles_while_moving += out.idle as usize;
        let ended = out.answers.iter().any(|a| a.state == GoalState::Reached);
        if let Some((Reference::Joint { position, .. }, _)) = out.reference {
            q = position.to_vec();
        }
        // The cycle that reaches the goal still sends its last sample, so it is not idle.
        if ended {
            assert!(!out.idle);
            break;
        }
        assert!(t < 2.0, "the goal did not end");
    }
    assert_eq!(idle_cycles_while_moving, 0);
    t += DT;
    assert!(g.step(t, input(&q, vec![])).idle, "idle again after the goal");
}

#[test]
fn bad_goals_are_rejected_with_their_reason_and_move_nothing() {
    let (model, mut g) = generator();
    let mut kin = KinematicsData::new(&model);
    forward_kinematics(&model, &mut kin, &Q0);
    let here = kin.tip;
    let mut far = here;
    far.pos.x = 10.0;
    let cases: Vec<(GoalRequest, &str)> = vec![
        (joints(&[0.5, 0.4, 0.2], f64::NAN), "duration must be finite and >= 0"),
        (joints(&[0.5, 0.4, 0.2], -1.0), "duration must be finite and >= 0"),
        (pose("world", here, 0.0), "frame_id 'world' is not the base link"),
        (
            GoalRequest {
                stamp: (0, 0),
                tag: 0,
                target: GoalTarget::Pose {
                    frame_id: String::new(),
                    pose: Err("quaternion not unit".into()),
                    joint_space: false,
                },
                duration: 0.0,
                reachability: None,
            },
            "goal pose: quaternion not unit",
        ),
        (pose("", far, 0.0), "outside the workspace"),
        (
            GoalRequest {
                stamp: (0, 0),
                tag: 0,
                target: GoalTarget::Joints(Err("joint goal: unknown joint 'x'".into())),
                duration: 0.0,
                reachability: None,
            },
            "joint goal: unknown joint 'x'",
        ),
        (
            GoalRequest { stamp: (0, 0), tag: 0, target: GoalTarget::Unknown(7), duration: 0.0, reachability: None },
            "unknown goal kind 7",
        ),
        (joints(&[3.0, -3.0, 3.0], 0.1), "too fast for the limits"),
    ];
    let n = cases.len();
    let (goals, reasons): (Vec<_>, Vec<_>) = cases.into_iter().unzip();
    let out = g.step(0.0, input(&Q0, goals));
    assert_eq!(out.answers.len(), n);
    for (k, (a, want)) in out.answers.iter().zip(reasons).enumerate() {
        assert_eq!(a.id, k as u32 + 1, "ids in arrival order");
        assert_eq!(a.state, GoalState::Rejected, "{a:?}");
        assert!(a.reason.contains(want), "case {k}: '{}' should say '{want}'", a.reason);
    }
    assert!(out.reference.is_none(), "nothing moves");
    assert_eq!(g.active_goal(), None);
}

#[test]
fn without_a_start_state_goals_are_rejected() {
    let (_, mut g) = generator();
    let out =
        g.step(0.0, GeneratorInput { goals: vec![joints(&Q0, 0.0)], controller_heard: true, ..Default::default() });
    assert_eq!(out.answers[0].state, GoalState::Rejected);
    assert!(out.answers[0].reason.contains("no joint_states received yet"), "{:?}", out.answers[0]);
}

#[test]
fn a_reachability_verdict_from_off_the_loop_decides_as_the_inline_check_would() {
    // The VP6242 on the full pose task: its joint limits leave poses inside the reach unreachable.
    let model = embedded("vp6242").unwrap();
    let limits = MotionLimits { max_linear_speed: 1.0, max_linear_acceleration: 3.0, ..Default::default() };
    let p = common::chain::generator_params(TaskSpace::of_kind(TaskKind::Pose), limits);
    let make = || TrajectoryGenerator::new(&model, p.clone(), 0.0);
    let q0 = [0.0, 0.3, 1.6, 0.0, 0.9, 0.0]; // config/vp6242.yaml
    let mut kin = KinematicsData::new(&model);
    forward_kinematics(&model, &mut kin, &q0);
    let mut near = kin.tip;
    near.pos.z -= 0.05;
    // Below the base with the tool pointing down: inside the reach sphere, outside the limits.
    let mut below = kin.tip;
    below.pos = nalgebra::Vector3::new(0.0, 0.0, -0.2);
    below.rot = nalgebra::Rotation3::from_euler_angles(std::f64::consts::PI, 0.0, std::f64::consts::PI).into();
    let (ok, bad) = (pose("", near, 0.0), pose("", below, 0.0));
    for goal in [ok.clone(), bad.clone()] {
        // The worker's verdict is the generator's own: the same answer either way.
        let a = make().step(0.0, input(&q0, vec![goal.clone()])).answers[0].clone();
        let verdict = check_reachability(&model, &p, Some(&q0), &goal);
        assert!(verdict.is_some(), "a pose goal gets a verdict");
        let b = make().step(0.0, input(&q0, vec![GoalRequest { reachability: verdict, ..goal }])).answers[0].clone();
        assert_eq!((a.state, &a.reason), (b.state, &b.reason));
    }
    assert_eq!(make().step(0.0, input(&q0, vec![ok.clone()])).answers[0].state, GoalState::Accepted);
    let a = make().step(0.0, input(&q0, vec![bad.clone()])).answers[0].clone();
    assert_eq!(a.state, GoalState::Rejected);
    assert!(a.reason.starts_with("not reachable with every joint inside its limits"), "{a:?}");
    // A verdict given is not checked again: it decides (here against the search's own answer).
    let forced = GoalRequest { reachability: Some(Err("checked off the loop: no".into())), ..ok };
    let a = make().step(0.0, input(&q0, vec![forced])).answers[0].clone();
    assert_eq!((a.state, a.reason.as_str()), (GoalState::Rejected, "checked off the loop: no"));
    let a = make().step(0.0, input(&q0, vec![GoalRequest { reachability: Some(Ok(q0.to_vec())), ..bad }])).answers[0]
        .clone();
    assert_eq!(a.state, GoalState::Accepted, "{a:?}");
    // A joint goal has no reachability verdict.
    assert_eq!(check_reachability(&model, &p, Some(&q0), &joints(&q0, 1.0)), None);
}

#[test]
fn a_new_goal_preempts_the_running_one_and_replans_from_its_reference_state() {
    let (_, mut g) = generator();
    let mut q = Q0.to_vec();
    g.step(0.0, input(&q, vec![joints(&[0.8, 0.5, 0.3], 1.0)]));
    let mut t = 0.0;
    let mut prev = q.clone();
    for _ in 0..500 {
        t += DT;
        let out = g.step(t, input(&q, vec![]));
        if let Some((Reference::Joint { position, .. }, _)) = out.reference {
            prev = q.clone();
            q = position.to_vec();
        }
    }
    let v_before = (q[0] - prev[0]) / DT;
    t += DT;
    let out = g.step(t, input(&q, vec![joints(&[0.3, 0.5, 0.3], 0.0)]));
    let states: Vec<_> = out.answers.iter().map(|a| (a.id, a.state, a.reason.clone())).collect();
    assert_eq!(states[0], (1, GoalState::Aborted, "preempted by goal 2".to_string()));
    assert_eq!((states[1].0, states[1].1), (2, GoalState::Accepted));
    // Re-planned from the running reference at this step's time: position and velocity
    // continue (the position advances by one step at the speed, not zero: no held sample).
    let Some((Reference::Joint { position, velocity, .. }, id)) = out.reference else { panic!("no reference") };
    assert_eq!(id, 2);
    let advance = position[0] - q[0];
    assert!((advance - v_before * DT).abs() < 0.05 * v_before.abs() * DT, "advanced {advance}, v·Δt {}", v_before * DT);
    assert!((velocity[0] - v_before).abs() < 0.05 * v_before.abs(), "{} vs {v_before}", velocity[0]);
}

#[test]
fn a_goal_is_aborted_when_joint_states_stop_and_when_the_controller_goes_silent() {
    // joint_states stop.
    let (_, mut g) = generator();
    g.step(0.0, input(&Q0, vec![joints(&[0.8, 0.5, 0.3], 2.0)]));
    let mut t = 0.0;
    let a = until_end(&mut g, &mut t, 1.0, || GeneratorInput { controller_heard: true, ..Default::default() });
    assert_eq!(a.state, GoalState::Aborted);
    assert!(a.reason.starts_with("no joint_states for 0.5 s"), "{a:?}");
    assert!((t - 0.5).abs() <= 1.5 * DT, "aborted at {t}");
    // The controller goes silent: aborted, and new goals are rejected until it is heard again.
    let (_, mut g) = generator();
    g.step(0.0, input(&Q0, vec![joints(&[0.8, 0.5, 0.3], 2.0)]));
    let mut t = 0.0;
    let a =
        until_end(&mut g, &mut t, 1.0, || GeneratorInput { joint_state: Some(Ok(Q0.to_vec())), ..Default::default() });
    assert_eq!(a.state, GoalState::Aborted);
    assert!(a.reason.starts_with("kinematic_controller silent for 0.5 s"), "{a:?}");
    let out = g.step(
        t + DT,
        GeneratorInput { joint_state: Some(Ok(Q0.to_vec())), goals: vec![joints(&Q0, 0.0)], ..Default::default() },
    );
    assert_eq!(out.answers[0].state, GoalState::Rejected);
    assert!(out.answers[0].reason.contains("not started or gone"));
    let out = g.step(t + 2.0 * DT, input(&Q0, vec![joints(&[0.31, 0.5, 0.3], 0.0)]));
    assert_eq!(out.answers[0].state, GoalState::Accepted, "heard again");
    g.step(t + 0.2, input(&Q0, vec![]));
    let later = g.step(t + 0.35, input(&Q0, vec![])).status;
    assert!(later.is_some_and(|s| s.code == StatusCode::Ok));
}

#[test]
fn a_goal_is_aborted_when_the_servo_has_had_no_commands_for_the_state_timeout() {
    // servo_status says stale input 0.2 s into a 2 s goal (10 Hz, as the servo publishes it),
    // while joint_states and the controller are heard: aborted 0.5 s after the first such status.
    let stale = |t: f64| -> GeneratorInput {
        let servo = ((t * 1e3).round() as u64 % 100 == 0)
            .then(|| (t >= 0.2, if t >= 0.2 { "no joint_command for 0.05 s: holding" } else { "" }.to_string()));
        GeneratorInput { servo_status: servo, ..input(&Q0, vec![]) }
    };
    let (_, mut g) = generator();
    g.step(0.0, input(&Q0, vec![joints(&[0.8, 0.5, 0.3], 2.0)]));
    let mut t = 0.0;
    // A servo that has not had a command yet (stale from the start) ends nothing.
    let unfed = |t: f64| -> GeneratorInput {
        let servo =
            ((t * 1e3).round() as u64 % 100 == 0).then(|| (true, "waiting for joint_command: holding".to_string()));
        GeneratorInput { servo_status: servo, ..input(&Q0, vec![]) }
    };
    while t < 1.0 {
        t += DT;
        let out = g.step(t, unfed(t));
        assert!(out.answers.iter().all(|a| a.state == GoalState::Executing), "{:?}", out.answers);
    }
    let (_, mut g) = generator();
    g.step(0.0, input(&Q0, vec![joints(&[0.8, 0.5, 0.3], 2.0)]));
    let mut t = 0.0;
    let a = loop {
        t += DT;
        if let Some(a) = g.step(t, stale(t)).answers.iter().find(|a| a.state != GoalState::Executing).cloned() {
            break a;
        }
        assert!(t < 3.0, "never aborted");
    };
    println!("{:?} at {t:.3} s: {}", a.state, a.reason);
    assert_eq!(a.state, GoalState::Aborted);
    assert!(
        a.reason.starts_with("joint_servo without joint_command for 0.5 s ('no joint_command for 0.05 s: holding')"),
        "{a:?}"
    );
    assert!((t - 0.7).abs() <= 1.5 * DT, "aborted at {t}");
    // A stale status that clears within the timeout (a machine pause the servo rode out) does
    // not end the goal.
    let brief = |t: f64| -> GeneratorInput {
        let servo = ((t * 1e3).round() as u64 % 100 == 0).then(|| ((0.2..0.6).contains(&t), String::new()));
        GeneratorInput { servo_status: servo, ..input(&Q0, vec![]) }
    };
    let (_, mut g) = generator();
    g.step(0.0, input(&Q0, vec![joints(&[0.8, 0.5, 0.3], 2.0)]));
    let mut t = 0.0;
    while t < 1.5 {
        t += DT;
        let out = g.step(t, brief(t));
        assert!(out.answers.iter().all(|a| a.state == GoalState::Executing), "{:?}", out.answers);
    }
}

#[test]
fn a_goal_not_within_tolerance_after_the_settle_timeout_is_aborted() {
    let (_, mut g) = generator();
    // The arm never moves (a servo that does not follow).
    g.step(0.0, input(&Q0, vec![joints(&[0.5, 0.5, 0.3], 1.0)]));
    let mut t = 0.0;
    let a = until_end(&mut g, &mut t, 6.0, || input(&Q0, vec![]));
    assert_eq!(a.state, GoalState::Aborted);
    assert!(a.reason.starts_with("not within tolerance 3 s after the planned end (error 0.2000 m"), "{a:?}");
    assert!((t - 4.0).abs() <= 1.5 * DT, "aborted at {t}");
}

#[test]
fn a_cancel_while_settling_after_the_planned_end_ends_the_goal_canceled_at_rest() {
    // Settling (τ at the planned duration, not yet within tolerance) → canceling → canceled: the
    // time scale ramps from 1 at time_scale_rate (5/s), so the goal ends 0.2 s after the cancel,
    // before the settle timeout (3 s) would abort it; a second cancel changes nothing.
    let (_, mut g) = generator();
    let id = g.step(0.0, input(&Q0, vec![joints(&[0.5, 0.5, 0.3], 1.0)])).answers[0].id;
    let mut t = 0.0;
    while t < 2.0 {
        t += DT;
        assert!(g.step(t, input(&Q0, vec![])).answers.iter().all(|a| a.state == GoalState::Executing));
    }
    let (cancel_at, mut end) = (t, None);
    while end.is_none() && t < 4.0 {
        t += DT;
        let out = g.step(t, GeneratorInput { cancel: Some(id), ..input(&Q0, vec![]) });
        end = out.answers.iter().find(|a| a.state != GoalState::Executing).cloned();
    }
    let end = end.expect("the goal ends");
    assert_eq!(end.state, GoalState::Canceled, "{end:?}");
    assert!(end.reason.starts_with("at rest on the path at progress 1.000"), "{}", end.reason);
    assert!((t - cancel_at - 0.2).abs() <= 2.0 * DT, "ended {:.4} s after the cancel", t - cancel_at);
}

#[test]
fn while_a_force_goal_runs_a_pose_goal_is_judged_on_its_position_axes_only() {
    use node_logic::trajectory_generator::ForceAxes;
    // The arm never moves and the goal is 5 mm away along y of the base: with y force
    // controlled in a running force goal the goal is reached at its planned end; with the force
    // goal ended (or silent for state_timeout), it is aborted as before.
    let (model, _) = generator();
    let mut kin = KinematicsData::new(&model);
    forward_kinematics(&model, &mut kin, &Q0);
    let mut goal = kin.tip;
    goal.pos.y -= 0.005;
    let axes = |running| ForceAxes {
        frame: nalgebra::Matrix3::identity(),
        position_axes: [true, false, true, true, true, true],
        running,
    };
    for running in [true, false] {
        let (_, mut g) = generator();
        g.step(0.0, input(&Q0, vec![pose("", goal, 0.5)]));
        let mut t = 0.0;
        let a =
            until_end(&mut g, &mut t, 6.0, || GeneratorInput { force_axes: Some(axes(running)), ..input(&Q0, vec![]) });
        println!("force goal running {running}: {:?} at {t:.3} s, error {:.4} m", a.state, a.error.0);
        if running {
            assert_eq!(a.state, GoalState::Reached, "{a:?}");
            assert!((t - 0.5).abs() <= 1.5 * DT && a.error.0 < 1e-12, "at {t}: {a:?}");
        } else {
            assert_eq!(a.state, GoalState::Aborted, "{a:?}");
            assert!((a.error.0 - 0.005).abs() < 1e-9, "{a:?}");
        }
    }
    // A force_status heard once, then silent: after state_timeout (0.5 s) it no longer counts.
    let (_, mut g) = generator();
    g.step(0.0, GeneratorInput { force_axes: Some(axes(true)), ..input(&Q0, vec![pose("", goal, 1.0)]) });
    let mut t = 0.0;
    let a = until_end(&mut g, &mut t, 6.0, || input(&Q0, vec![]));
    assert_eq!(a.state, GoalState::Aborted, "{a:?}");
}

#[test]
fn a_cartesian_goal_reached_through_the_controller_logic() {
    let (model, mut g) = generator();
    let (_, mut c) = common::controller();
    let mut kin = KinematicsData::new(&model);
    forward_kinematics(&model, &mut kin, &Q0);
    let mut goal = kin.tip;
    goal.pos.y -= 0.3;
    let mut q = Q0.to_vec();
    c.step(0.0, ControllerInput { joint_state: Some(Ok(q.clone())), ..Default::default() });
    let out = g.step(0.0, input(&q, vec![pose("/base_link", goal, 0.0)]));
    assert_eq!(out.answers[0].state, GoalState::Accepted, "{:?}", out.answers);
    let mut t = 0.0;
    let mut worst_line = 0.0_f64;
    let mut end = None;
    while end.is_none() && t < 5.0 {
        t += DT;
        let out = g.step(t, input(&q, vec![]));
        end = out.answers.iter().find(|a| a.state != GoalState::Executing).cloned();
        let cart = match out.reference {
            Some((Reference::Cartesian(s), id)) => Some(Ok(StampedReference {
                reference: manipulator_core::redundancy::CartesianReference { pose: s.pose, twist: s.twist },
                stamp: (0, 0),
                goal_id: id,
                accel: s.accel,
                age: 0.0,
            })),
            _ => None,
        };
        let o = c
            .step(t, ControllerInput { joint_state: Some(Ok(q.clone())), cartesian: cart, ..Default::default() })
            .unwrap();
        q = o.position.to_vec();
        forward_kinematics(&model, &mut kin, &q);
        worst_line = worst_line.max((kin.tip.pos.x - goal.pos.x).abs());
    }
    let a = end.expect("ended");
    assert_eq!(a.state, GoalState::Reached, "{a:?}");
    assert!(a.error.0 <= 0.001);
    // The tip goes straight down its line (x constant) to within 0.1 mm with an ideal servo.
    assert!(worst_line < 1e-4, "left the line by {worst_line}");
}

#[test]
fn the_time_scale_follows_the_controller_continuously_and_the_goal_arrives_late() {
    // A 1 s joint goal (ideal servo) while the controller can follow only 30 % of the planned
    // speed from 0.2 s to 0.6 s (it reports its share of the reference it gets, 0.3/scale, as
    // the real one does): the motion's time scale changes by at most time_scale_rate·dt per
    // cycle, the reference's velocity has no jump larger than its acceleration allows, progress
    // counts the slowed time, and the goal is reached late, at its planned motion time.
    let (_, mut g) = generator();
    let mut t = 0.0;
    g.step(t, input(&Q0, vec![joints(&[0.9, 0.1, 0.5], 1.0)]));
    let mut q = Q0.to_vec();
    let (mut last_v, mut worst_dv, mut worst_ds, mut slowest) = (0.0, 0.0f64, 0.0f64, 1.0f64);
    let (mut end, mut scale_now, mut true_min) = (None, 1.0f64, 1.0f64);
    for _ in 0..4000 {
        t += DT;
        let reported = if (0.2..0.6).contains(&t) { Some((0.3 / scale_now).min(1.0)) } else { None };
        let mut inp = input(&q, vec![]);
        inp.time_scale = reported;
        let out = g.step(t, inp);
        worst_ds = worst_ds.max((out.time_scale - scale_now).abs());
        scale_now = out.time_scale;
        true_min = true_min.min(scale_now);
        for a in out.answers {
            if a.state == GoalState::Executing {
                slowest = slowest.min(a.time_scale);
            } else if a.state == GoalState::Reached {
                end = Some((t, a.progress));
            }
        }
        if let Some((Reference::Joint { position, velocity, .. }, _)) = out.reference {
            worst_dv = worst_dv.max((velocity[0] - last_v).abs());
            last_v = velocity[0];
            q = position.to_vec();
        }
        if end.is_some() {
            break;
        }
    }
    let (t_end, progress) = end.expect("reached");
    println!(
        "slowest {slowest:.3}, largest change of the scale per cycle {worst_ds:.2e}, largest Δq̇*₁ per cycle {worst_dv:.2e}, reached at {t_end:.3} s"
    );
    // The controller's 0.3 held for 0.4 s: the scale settles near 0.3 (first order, 20 ms).
    assert!(slowest < 0.32 && slowest > 0.28, "slowest {slowest}");
    // The executing answers (every 50 ms) report the smallest scale since the previous one: the
    // slowest they report is the slowest cycle's.
    assert_eq!(slowest, true_min, "the answers missed the slowest cycle");
    // At most time_scale_rate·dt = 5/s × 1 ms per cycle.
    assert!(worst_ds <= 5e-3 + 1e-12, "time scale jumped by {worst_ds}");
    // Joint 1 moves 0.6 rad in 1 s: peak |q̈| 5.77·0.6 = 3.5 rad/s², plus q̇·ṡ ≤ 1.1·5: a
    // cycle's change stays below 1e-2.
    assert!(worst_dv < 1e-2, "reference velocity jumped by {worst_dv}");
    // 0.4 s at about 0.3 loses about 0.28 s of motion time (less the ramps).
    assert!(t_end > 1.2 && t_end < 1.35, "reached at {t_end}");
    assert_eq!(progress, 1.0);
}

/// (t, q, q̇, q̈) of one cycle's reference.
type Sample = (f64, Vec<f64>, Vec<f64>, Vec<f64>);

/// The joint goal's reference each cycle with an ideal servo, cancelled at `cancel_at` (s) if
/// given: (t, q, q̇, q̈) per cycle and every answer, until the goal ends.
fn joint_run_with_cancel(params: &GeneratorParams, cancel_at: Option<f64>) -> (Vec<Sample>, Vec<GoalAnswer>) {
    let mut g = TrajectoryGenerator::new(&embedded("planar3r").unwrap(), params.clone(), 0.0);
    let mut t = 0.0;
    let id = g.step(t, input(&Q0, vec![joints(&[0.5, 0.4, 0.2], 1.0)])).answers[0].id;
    let (mut q, mut samples, mut answers) = (Q0.to_vec(), Vec::new(), Vec::new());
    while g.active_goal().is_some() && t < 3.0 {
        t += DT;
        let cancel = cancel_at.filter(|c| t >= *c).map(|_| id);
        let out = g.step(t, GeneratorInput { cancel, ..input(&q, vec![]) });
        answers.extend(out.answers.iter().cloned());
        if let Some((Reference::Joint { position, velocity, acceleration }, _)) = out.reference {
            samples.push((t, position.to_vec(), velocity.to_vec(), acceleration.to_vec()));
            q = position.to_vec();
        }
    }
    (samples, answers)
}

fn peak(samples: &[Sample], f: impl Fn(&Sample) -> &Vec<f64>) -> f64 {
    samples.iter().flat_map(|s| f(s).iter().map(|v| v.abs())).fold(0.0, f64::max)
}

#[test]
fn a_cancelled_goal_slows_to_rest_on_its_path_within_the_bounds_and_holds() {
    // time_scale_rate 5/s binds with the default 5 rad/s² limit; a 1.2 rad/s² limit binds instead
    // (the plan's peak is 1.15 rad/s², its speed at the cancel 0.346 rad/s).
    for a_max in [5.0, 1.2] {
        let mut p = params();
        p.limits.max_joint_acceleration = a_max;
        cancelled_run(&p);
    }
    // A cancel of another goal is a no-op.
    let (_, mut g) = generator();
    g.step(0.0, input(&Q0, vec![joints(&[0.5, 0.4, 0.2], 1.0)]));
    let out = g.step(DT, GeneratorInput { cancel: Some(99), ..input(&Q0, vec![]) });
    assert!(out.answers.iter().all(|a| a.state != GoalState::Canceled) && g.active_goal() == Some(1));
}

fn cancelled_run(p: &GeneratorParams) {
    let (planned, _) = joint_run_with_cancel(p, None);
    let (a_plan, v_plan) = (peak(&planned, |s| &s.3), peak(&planned, |s| &s.2));
    let cancel_at = 0.4;
    let (samples, answers) = joint_run_with_cancel(p, Some(cancel_at));
    let before: Vec<Sample> = samples.iter().rfind(|s| s.0 < cancel_at).cloned().into_iter().collect();
    let v_cancel = peak(&before, |s| &s.2);
    let stop_time = (1.0 / p.time_scale_rate).max(v_cancel / p.limits.max_joint_acceleration);
    let end = answers.last().unwrap();
    assert_eq!(end.state, GoalState::Canceled, "{end:?}");
    assert!(end.reason.starts_with("at rest on the path at progress"), "{}", end.reason);
    assert!(end.progress > 0.3 && end.progress < 0.9, "progress {}", end.progress);
    assert!(end.manipulability.is_finite() && end.manipulability > 0.0, "{end:?}");
    // The time scale ramps 1 -> 0 linearly, at 5/s or slower where v·ṡ would pass a_max: at rest
    // max(0.2 s, v/a_max) after the cancel (to two cycles), the last reference still (q̇ = 0).
    let (t_end, last) = (samples.last().unwrap().0, samples.last().unwrap());
    assert!((t_end - cancel_at - stop_time).abs() <= 2.0 * DT, "at rest {:.4} s after the cancel", t_end - cancel_at);
    assert!(last.2.iter().all(|v| *v == 0.0), "still moving: {:?}", last.2);
    // q̈ = s²·q̈_plan + ṡ·q̇_plan with s ≤ 1 and |ṡ·q̇_plan| ≤ min(5·v_plan, a_max): the derived
    // bound (measured: 1.87 against 3.03, and 1.32 against 2.35 rad/s²).
    let stop: Vec<_> = samples.iter().filter(|s| s.0 >= cancel_at).cloned().collect();
    let a_stop = peak(&stop, |s| &s.3);
    let bound = a_plan + (5.0 * v_plan).min(p.limits.max_joint_acceleration);
    assert!(a_stop <= bound + 1e-9, "stop {a_stop:.3} > {bound:.3} rad/s²");
    // On the planned path: a joint quintic moves every joint in proportion, so the stop lies on
    // the segment from Q0 to the goal.
    let (dir, d) = ([0.5 - Q0[0], 0.4 - Q0[1], 0.2 - Q0[2]], |i: usize| last.1[i] - Q0[i]);
    let s = (0..3).map(|i| d(i) * dir[i]).sum::<f64>() / dir.iter().map(|v| v * v).sum::<f64>();
    let off = (0..3).map(|i| (d(i) - s * dir[i]).abs()).fold(0.0, f64::max);
    assert!(off < 1e-12 && s > 0.0 && s < 1.0, "{off:e} off the path at s = {s}");
}

#[test]
fn a_pose_goal_in_joint_space_streams_a_joint_quintic_and_is_judged_on_the_pose() {
    // Seed 000 §5.1: a Cartesian goal reached by a joint-space motion to a configuration solved
    // for it. The stream is a joint reference, the answer's error the tip's (m), and the tip's
    // path bends away from the straight line a Cartesian goal would follow.
    let (model, mut g) = generator();
    let mut kin = KinematicsData::new(&model);
    let goal = Frame { pos: nalgebra::Vector3::new(0.6, 1.5, 0.0), ..Frame::identity() };
    let mut request = pose("", goal, 1.5);
    request.target = GoalTarget::Pose { frame_id: String::new(), pose: Ok(goal), joint_space: true };
    let mut t = 0.0;
    let a = g.step(t, input(&Q0, vec![request])).answers[0].clone();
    assert_eq!(a.state, GoalState::Accepted, "{a:?}");
    forward_kinematics(&model, &mut kin, &Q0);
    let start = kin.tip.pos;
    let (mut q, mut off_line, mut answers) = (Q0.to_vec(), 0.0f64, Vec::new());
    for _ in 0..2000 {
        t += DT;
        let out = g.step(t, input(&q, vec![]));
        answers.extend(out.answers.iter().cloned());
        match out.reference {
            Some((Reference::Joint { position, .. }, _)) => q = position.to_vec(),
            Some((Reference::Cartesian(_), _)) => panic!("a joint-space goal streamed a Cartesian reference"),
            None => {}
        }
        forward_kinematics(&model, &mut kin, &q);
        let (r, d) = (kin.tip.pos - start, goal.pos - start);
        off_line = off_line.max((r - d * (r.dot(&d) / d.norm_squared()).clamp(0.0, 1.0)).norm());
        if g.active_goal().is_none() {
            break;
        }
    }
    let last = answers.last().unwrap();
    assert_eq!(last.state, GoalState::Reached, "{last:?}");
    forward_kinematics(&model, &mut kin, &q);
    let end = (kin.tip.pos - goal.pos).norm();
    println!(
        "joint-space goal: tip {:.3} mm from the goal, {:.1} mm off the straight line on the way",
        end * 1e3,
        off_line * 1e3
    );
    assert!(end <= params().position_tolerance && (last.error.0 - end).abs() < 1e-6, "{last:?}, tip {end} m away");
    assert!(off_line > 0.01, "the tip went straight ({off_line} m): no joint-space motion");
}
