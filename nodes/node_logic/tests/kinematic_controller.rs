//! The kinematic controller's source selection, watchdogs and restarts on a fake clock, with the
//! core's real redundancy resolver on the planar 3R.

use manipulator_core::kinematics::{forward_kinematics, KinematicsData};
use manipulator_core::linalg::max_abs_difference;
use manipulator_core::redundancy::CartesianReference;
use manipulator_core::RobotModel;
use node_logic::kinematic_controller::{ControllerInput, KinematicController, Source, StampedReference};
use node_logic::StatusCode;

mod common;
use common::{controller, A_MAX};

const DT: f64 = 1e-3;

fn state(q: &[f64]) -> ControllerInput {
    ControllerInput { joint_state: Some(Ok(q.to_vec())), ..Default::default() }
}

fn tip(model: &RobotModel, q: &[f64]) -> CartesianReference {
    let mut kin = KinematicsData::new(model);
    forward_kinematics(model, &mut kin, q);
    CartesianReference { pose: kin.tip, twist: nalgebra::Vector6::zeros() }
}

const Q0: [f64; 3] = [0.3, 0.5, 0.3];

/// A joint reference stream moving joint 1 at 1 rad/s for `cycles`, measured where commanded;
/// every cycle passes it through.
fn joint_stream(c: &mut KinematicController, t: &mut f64, qr: &mut [f64; 3], cycles: usize) {
    for _ in 0..cycles {
        *t += DT;
        qr[0] += 1.0 * DT;
        let input = ControllerInput {
            joint_state: Some(Ok(qr.to_vec())),
            joint: Some(Ok((qr.to_vec(), vec![1.0, 0.0, 0.0]))),
            ..Default::default()
        };
        let out = c.step(*t, input).unwrap();
        assert_eq!(out.source, Some(Source::Joint));
        assert_eq!(out.position, &qr[..]);
    }
}

#[test]
fn nothing_before_the_first_state_then_it_starts_from_it() {
    let (_, mut c) = controller();
    assert!(c.step(0.0, ControllerInput::default()).is_none());
    let out = c.step(0.001, state(&Q0)).unwrap();
    assert_eq!(out.position, &Q0);
    assert_eq!(out.velocity, &[0.0; 3]);
    assert_eq!(out.source, None);
}

#[test]
fn a_first_state_past_a_limit_starts_q_star_inside_the_limits() {
    let (model, mut c) = controller();
    let upper = model.joints[0].upper;
    let out = c.step(0.0, state(&[upper + 0.004, Q0[1], Q0[2]])).unwrap();
    assert_eq!(out.position, &[upper, Q0[1], Q0[2]]);
}

#[test]
fn a_cartesian_stream_drives_q_star_and_its_stamp_goes_through() {
    let (model, mut c) = controller();
    c.step(0.0, state(&Q0));
    // A reference 1 cm away along x, held: the closed loop (pose_gain 20/s) pulls the tip there.
    let mut goal = tip(&model, &Q0);
    goal.pose.pos.x += 0.01;
    let mut q = Q0.to_vec();
    for k in 1..=400 {
        let t = k as f64 * DT;
        let input = ControllerInput {
            joint_state: Some(Ok(q.clone())),
            cartesian: Some(Ok(StampedReference {
                reference: goal,
                stamp: (k, 7),
                goal_id: 9,
                accel: nalgebra::Vector6::zeros(),
                age: 0.0,
            })),
            ..Default::default()
        };
        let out = c.step(t, input).unwrap();
        assert_eq!(out.source, Some(Source::Cartesian));
        assert_eq!(out.reference, Some(((k, 7), 9)));
        q = out.position.to_vec(); // an ideal servo
    }
    let reached = tip(&model, &q).pose.pos;
    // e(t) = 0.01·exp(−20 t): after 0.4 s, 3.4e-6 m.
    assert!((reached - goal.pose.pos).xy().norm() < 1e-5, "{reached:?}");
}

#[test]
fn the_newest_fresh_source_wins() {
    let (model, mut c) = controller();
    c.step(0.0, state(&Q0));
    // A joint stream moving joint 1 at 1 rad/s, passed through.
    let (mut t, mut qr) = (0.0, Q0);
    joint_stream(&mut c, &mut t, &mut qr, 100);
    // A Cartesian sample arrives later than the last joint sample: it wins.
    t += DT;
    let sample = StampedReference {
        reference: tip(&model, &qr),
        stamp: (1, 0),
        goal_id: 3,
        accel: nalgebra::Vector6::zeros(),
        age: 0.0,
    };
    let input =
        ControllerInput { joint_state: Some(Ok(qr.to_vec())), cartesian: Some(Ok(sample)), ..Default::default() };
    assert_eq!(c.step(t, input).unwrap().source, Some(Source::Cartesian));
    // A joint sample after it wins back.
    t += DT;
    let input = ControllerInput { joint: Some(Ok((qr.to_vec(), vec![0.0; 3]))), ..Default::default() };
    assert_eq!(c.step(t, input).unwrap().source, Some(Source::Joint));
}

#[test]
fn a_lost_stream_decelerates_within_the_acceleration_bound() {
    let (_, mut c) = controller();
    c.step(0.0, state(&Q0));
    let (mut t, mut qr) = (0.0, Q0);
    joint_stream(&mut c, &mut t, &mut qr, 100);
    // Nothing more: the stream stays the source for reference_timeout (50 ms), then dq* comes to
    // rest changing by at most A_MAX·dt per cycle.
    let mut prev = vec![1.0, 0.0, 0.0];
    let mut rest_at = None;
    for k in 1..=200 {
        t += DT;
        let out = c.step(t, state(&qr)).unwrap();
        let change = out.velocity.iter().zip(&prev).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(change <= A_MAX * DT * (1.0 + 1e-9), "Δdq* {change} > {}", A_MAX * DT);
        if out.velocity.iter().all(|v| *v == 0.0) && rest_at.is_none() {
            assert_eq!(out.source, None);
            rest_at = Some(k);
        }
        prev = out.velocity.to_vec();
    }
    // 50 cycles of the held stream (its last q̇* = 1 rad/s), then 1 rad/s at 50 rad/s² = 20 cycles.
    let rest_at = rest_at.expect("came to rest");
    assert!((69..=72).contains(&rest_at), "at rest after {rest_at} cycles");
}

#[test]
fn jogging_moves_the_tip_by_the_twist_and_stops_after_the_jog_timeout() {
    let (model, mut c) = controller();
    c.step(0.0, state(&Q0));
    let start = tip(&model, &Q0).pose.pos;
    let mut q = Q0.to_vec();
    let mut t = 0.0;
    // 0.1 m/s along y for 0.5 s, one twist every cycle.
    for _ in 0..500 {
        t += DT;
        let input = ControllerInput {
            joint_state: Some(Ok(q.clone())),
            jog: Some(Ok([0.0, 0.1, 0.0, 0.0, 0.0, 0.0].into())),
            ..Default::default()
        };
        let out = c.step(t, input).unwrap();
        assert_eq!(out.source, Some(Source::Jog));
        assert_eq!(out.reference, None, "jogging carries no goal stamp");
        q = out.position.to_vec();
    }
    let moved = tip(&model, &q).pose.pos - start;
    // 0.05 m along y, less the acceleration ramp at the start (≤ 2 mm at 50 rad/s²).
    assert!((moved.y - 0.05).abs() < 2e-3 && moved.x.abs() < 1e-3, "{moved:?}");
    // Released: the jog stays the source for jog_timeout (0.1 s), then the arm comes to rest.
    for _ in 0..95 {
        t += DT;
        assert_eq!(c.step(t, state(&q)).unwrap().source, Some(Source::Jog));
    }
    t += 7.0 * DT;
    let out = c.step(t, state(&q)).unwrap();
    assert_eq!(out.source, None);
    let mut last = out.velocity.to_vec();
    for _ in 0..200 {
        t += DT;
        last = c.step(t, state(&q)).unwrap().velocity.to_vec();
    }
    assert_eq!(last, vec![0.0; 3]);
}

#[test]
fn stale_states_hold_q_star_and_their_return_restarts_from_the_measured_state() {
    let (model, mut c) = controller();
    c.step(0.0, state(&Q0));
    c.step(0.001, state(&Q0));
    let mut held: Option<Vec<f64>> = None;
    // No joint_states for 0.6 s (state_timeout 0.5) while a Cartesian goal streams: q* held.
    let mut goal = tip(&model, &Q0);
    goal.pose.pos.x += 0.05;
    let mut codes = Vec::new();
    let mut t = 0.001;
    for k in 0..600 {
        t += DT;
        let sample = StampedReference {
            reference: goal,
            stamp: (0, k),
            goal_id: 1,
            accel: nalgebra::Vector6::zeros(),
            age: 0.0,
        };
        let out = c.step(t, ControllerInput { cartesian: Some(Ok(sample)), ..Default::default() }).unwrap();
        if t > 0.502 {
            let held = held.get_or_insert_with(|| out.position.to_vec());
            assert_eq!(out.position, held.as_slice(), "held at {t}");
            assert_eq!(out.velocity, &[0.0; 3]);
            assert_eq!(out.reference, None, "no goal stamp while the state is unknown");
            // Nothing is sent while the state is unknown: when the link returns, the held q*
            // must not reach the servo before the restarted one.
            assert!(!out.command, "a command sent with stale states at {t}");
        } else if t <= 0.5 {
            assert!(out.command, "a command with fresh states at {t}");
        }
        if let Some(st) = out.status {
            codes.push((st.code, st.message));
        }
    }
    assert!(codes.iter().any(|(c, m)| *c == StatusCode::StaleInput && m.contains("holding")), "{codes:?}");
    assert!(held.is_some());
    // The servo braked elsewhere: the state returns 0.15 away (under max_tracking_error). The
    // next q* starts from the measured state, not from the held q*, and the still-fresh
    // Cartesian stream takes one step from there with no motion left from before: |dq*| within
    // one cycle of the acceleration bound.
    let measured = [Q0[0] + 0.15, Q0[1], Q0[2]];
    t += DT;
    let out = c.step(t, state(&measured)).unwrap();
    assert!(out.command, "the restarted q* is sent at once");
    assert!(out.velocity.iter().all(|v| v.abs() <= A_MAX * DT * (1.0 + 1e-9)), "{:?}", out.velocity);
    let off = out.position.iter().zip(&measured).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(off <= A_MAX * DT * DT * (1.0 + 1e-9), "{off} from the measured state");
}

#[test]
fn a_tracking_error_over_the_bound_restarts_from_the_measured_state_clamped_into_the_limits() {
    let (model, mut c) = controller();
    c.step(0.0, state(&Q0));
    // The measurement is 0.003 past the upper limit of joint 1 (plausible: the wiring accepts
    // up to 0.005) and far from q*.
    let upper = model.joints[0].upper;
    let measured = [upper + 0.003, Q0[1], Q0[2]];
    let out = c.step(0.001, state(&measured)).unwrap();
    assert_eq!(out.position[0], upper);
    assert_eq!(&out.position[1..], &Q0[1..]);
    let st = c.step(0.2, state(&measured)).unwrap().status.unwrap();
    assert_eq!(st.code, StatusCode::Fault);
    assert!(st.message.contains("over max_tracking_error 0.2: restarted from the measured state"), "{st:?}");
}

#[test]
fn the_restart_happens_just_above_max_tracking_error_and_not_below() {
    for (off, restarts) in [(0.15, false), (0.25, true)] {
        let (_, mut c) = controller();
        c.step(0.0, state(&Q0));
        let measured = [Q0[0] + off, Q0[1], Q0[2]];
        let out = c.step(0.001, state(&measured)).unwrap();
        let want = if restarts { measured } else { Q0 };
        assert_eq!(out.position, &want, "measured {off} from q* (max_tracking_error 0.2)");
    }
}

#[test]
fn the_joint_pass_through_is_clamped_and_the_acceleration_is_the_difference_of_dq() {
    let (model, mut c) = controller();
    c.step(0.0, state(&Q0));
    let upper = model.joints[1].upper;
    let vmax = model.joints[2].max_velocity;
    let input = ControllerInput {
        joint_state: Some(Ok(Q0.to_vec())),
        joint: Some(Ok((vec![Q0[0], upper + 1.0, Q0[2]], vec![0.5, 0.0, 2.0 * vmax]))),
        ..Default::default()
    };
    let out = c.step(0.002, input).unwrap();
    assert_eq!(out.position, &[Q0[0], upper, Q0[2]]);
    assert_eq!(out.velocity, &[0.5, 0.0, vmax]);
    // dt is the time that passed (2 ms), bounded to MAX_STEP_PERIODS.
    assert!((out.acceleration[0] - 0.5 / 0.002).abs() < 1e-9, "{:?}", out.acceleration);
    assert!((out.acceleration[2] - vmax / 0.002).abs() < 1e-9);
}

#[test]
fn undecodable_inputs_change_nothing() {
    let (_, mut c) = controller();
    c.step(0.0, state(&Q0));
    let input = ControllerInput {
        joint_state: Some(Err("joint_states outside the joint limits".into())),
        cartesian: Some(Err("quaternion not unit".into())),
        joint: Some(Err("reference/joint: unknown joint 'x'".into())),
        jog: Some(Err("non-finite twist ignored".into())),
        wrench: Some(Err("wrench in frame 'x'".into())),
        force_goal: None,
        goal_wrench: Some(Err("frame_id 'x'".into())),
    };
    let out = c.step(0.001, input).unwrap();
    assert_eq!(out.source, None);
    assert_eq!(out.position, &Q0);
    assert_eq!(out.velocity, &[0.0; 3]);
}

#[test]
fn admittance_yields_to_a_measured_wrench_as_the_chosen_impedance_and_returns() {
    use manipulator_core::force::Admittance;
    use node_logic::wrench::FrameWrench;
    let (model, c) = controller();
    // M* 2 kg, K* 500 N/m, critically damped on x, y (the planar task's rows).
    let (m, k): (f64, f64) = (2.0, 500.0);
    let d = 2.0 * (k * m).sqrt();
    let adm = Admittance::new(&[m; 6], &[d; 6], &[k; 6], DT).unwrap();
    let mut c = c.with_admittance(adm);
    c.step(0.0, state(&Q0));
    let start = tip(&model, &Q0).pose.pos;
    let mut q = Q0.to_vec();
    let mut t = 0.0;
    let push = FrameWrench { wrench: [0.0, 5.0, 0.0, 0.0, 0.0, 0.0].into(), in_tool_frame: false };
    let mut peak: f64 = 0.0;
    for _ in 0..2000 {
        t += DT;
        let input = ControllerInput { joint_state: Some(Ok(q.clone())), wrench: Some(Ok(push)), ..Default::default() };
        q = c.step(t, input).unwrap().position.to_vec();
        peak = peak.max(tip(&model, &q).pose.pos.y - start.y);
    }
    let moved = tip(&model, &q).pose.pos - start;
    let (offset, _) = c.admittance_offset();
    println!(
        "admittance: moved ({:.4}, {:.4}) mm for F/K* = 10 mm, peak {:.4} mm",
        moved.x * 1e3,
        moved.y * 1e3,
        peak * 1e3
    );
    // The offset is the discrete impedance's (F/K* after 2 s, 10 time constants) and the tip
    // follows it through the resolver's loop: no overshoot for a critically damped M*, D*, K*.
    assert!((offset[1] - 5.0 / k).abs() < 1e-6, "offset {:.6}", offset[1]);
    assert!((moved.y - 5.0 / k).abs() < 1e-5 && moved.x.abs() < 1e-5, "moved {moved:?}");
    assert!(peak <= 5.0 / k * 1.001, "overshoot: peak {peak:.6} m");
    // The wrench stops (no new readings): after state_timeout it counts as zero, and the tool
    // returns to where it rested.
    for _ in 0..3000 {
        t += DT;
        q = c.step(t, state(&q)).unwrap().position.to_vec();
    }
    let back = tip(&model, &q).pose.pos - start;
    assert!(back.norm() < 1e-5, "not back: {back:?}");
    // A non-finite reading is refused and moves nothing.
    let before = q.clone();
    let bad = FrameWrench { wrench: [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0].into(), in_tool_frame: false };
    for _ in 0..100 {
        t += DT;
        let input = ControllerInput { joint_state: Some(Ok(q.clone())), wrench: Some(Ok(bad)), ..Default::default() };
        q = c.step(t, input).unwrap().position.to_vec();
    }
    let moved = q.iter().zip(&before).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(moved < 1e-9, "moved {moved:.2e} rad on a non-finite wrench");
}

/// q̇* of every cycle for a line along x at 0.3 m/s from the tip at Q0, with an ideal servo;
/// with `gaps`, cycles 10 to 17 of every 25 get no sample (a late generator).
fn line_with_gaps(gaps: bool) -> Vec<Vec<f64>> {
    let (model, mut c) = controller();
    c.step(0.0, state(&Q0));
    let start = tip(&model, &Q0);
    let mut q = Q0.to_vec();
    let mut out = Vec::new();
    for k in 1..=400u32 {
        let t = k as f64 * DT;
        let mut r = start;
        r.pose.pos.x += 0.3 * t;
        r.twist[0] = 0.3;
        let late = gaps && (10..18).contains(&(k % 25));
        let input = ControllerInput {
            joint_state: Some(Ok(q.clone())),
            cartesian: (!late).then_some(Ok(StampedReference {
                reference: r,
                stamp: (k as i32, 0),
                goal_id: 1,
                accel: nalgebra::Vector6::zeros(),
                age: 0.0,
            })),
            ..Default::default()
        };
        let o = c.step(t, input).unwrap();
        assert_eq!(o.source, Some(Source::Cartesian), "cycle {k}");
        q = o.position.to_vec();
        out.push(o.velocity.to_vec());
    }
    out
}

#[test]
fn cycles_without_a_new_sample_move_the_reference_on_along_its_twist() {
    // On a straight line at constant speed the held sample moved on by its age is the sample that
    // did not come: q̇* is the same as with every sample there.
    let (full, gaps) = (line_with_gaps(false), line_with_gaps(true));
    let diff = full.iter().zip(&gaps).map(|(a, b)| max_abs_difference(a, b)).fold(0.0, f64::max);
    assert!(diff < 1e-9, "q̇* differs by {diff:e} rad/s with the gaps");
    // The line does move the joints (the comparison is not of zeros).
    assert!(full[200].iter().any(|v| v.abs() > 0.1), "{:?}", full[200]);
}

/// (q*, q̇*) of every cycle for the line of [`line_with_gaps`]; with `pause`, the controller is
/// not stepped for cycles 101 to 115 (its process stopped for 15 ms) and its first cycle after
/// takes the sample stamped at cycle 100, which waited in the reader (16 ms old).
fn line_with_pause(pause: bool) -> Vec<(u32, Vec<f64>, Vec<f64>)> {
    let (model, mut c) = controller();
    c.step(0.0, state(&Q0));
    let start = tip(&model, &Q0);
    let mut q = Q0.to_vec();
    let mut out = Vec::new();
    for k in 1..=300u32 {
        if pause && (101..=115).contains(&k) {
            continue;
        }
        let t = k as f64 * DT;
        let stamped = if pause && k == 116 { 100 } else { k };
        let mut r = start;
        r.pose.pos.x += 0.3 * stamped as f64 * DT;
        r.twist[0] = 0.3;
        let age = (k - stamped) as f64 * DT;
        let input = ControllerInput {
            joint_state: Some(Ok(q.clone())),
            cartesian: Some(Ok(StampedReference {
                reference: r,
                stamp: (stamped as i32, 0),
                goal_id: 1,
                accel: nalgebra::Vector6::zeros(),
                age,
            })),
            ..Default::default()
        };
        let o = c.step(t, input).unwrap();
        q = o.position.to_vec();
        out.push((k, q.clone(), o.velocity.to_vec()));
    }
    out
}

#[test]
fn a_paused_controller_resumes_on_the_stream_as_if_its_cycles_had_run() {
    // After 15 ms stopped, the late cycle steps through the periods it stands for, toward the
    // reference of each one's time, counting the stale sample's age from its stamp: q* and q̇*
    // are those of the controller that never stopped (measured: equal bit for bit; the bounds
    // are rounding's). Taking the sample as fresh left q* 3.5 mrad and q̇* 0.18 rad/s off it,
    // one step over the 16 ms instead of 16 left 3.4 mrad and 0.20 rad/s: steps the servo
    // turned into a swerve of the tip.
    let (full, paused) = (line_with_pause(false), line_with_pause(true));
    let (mut dq_err, mut q_err) = (0.0_f64, 0.0_f64);
    for (k, q, dq) in &paused {
        let (_, qf, dqf) = &full[*k as usize - 1];
        if *k >= 116 {
            q_err = q_err.max(max_abs_difference(q, qf));
            dq_err = dq_err.max(max_abs_difference(dq, dqf));
        }
    }
    println!("after the pause: q* within {q_err:.2e} rad, q̇* within {dq_err:.2e} rad/s of the unpaused run");
    assert!(q_err < 1e-9, "q* {q_err:.2e} rad off the unpaused run");
    assert!(dq_err < 1e-6, "q̇* {dq_err:.2e} rad/s off the unpaused run");
    assert!(full[150].2.iter().any(|v| v.abs() > 0.1), "{:?}", full[150]);
}

#[test]
fn the_orientation_is_moved_on_by_the_angular_velocity_in_the_base_frame() {
    use manipulator_core::spatial::axis_angle_matrix;
    use node_logic::kinematic_controller::extrapolated;
    let (model, _) = controller();
    let mut r = tip(&model, &Q0);
    r.pose.rot = axis_angle_matrix(&nalgebra::Vector3::x(), 0.4);
    r.twist = [0.1, -0.2, 0.0, 0.0, 0.0, 2.0].into();
    let e = extrapolated(r, 0.05);
    let want = axis_angle_matrix(&nalgebra::Vector3::z(), 0.1) * r.pose.rot;
    assert!((e.pose.rot - want).norm() < 1e-12, "{}", e.pose.rot);
    assert!((e.pose.pos - r.pose.pos - nalgebra::Vector3::new(0.005, -0.01, 0.0)).norm() < 1e-15);
    // A sample taken this cycle is used as it is.
    assert_eq!(extrapolated(r, 0.0).pose, r.pose);
}

/// Runs `cycles` at rest on `qr` with no source; (sent, moving) per cycle.
fn rest(c: &mut KinematicController, t: &mut f64, qr: &[f64], cycles: usize) -> Vec<(bool, bool)> {
    (0..cycles)
        .map(|_| {
            *t += DT;
            let out = c.step(*t, state(qr)).unwrap();
            let moving = out.source.is_some() || out.velocity.iter().chain(out.acceleration).any(|v| *v != 0.0);
            (out.command, moving)
        })
        .collect()
}

#[test]
fn at_rest_without_a_source_the_command_goes_at_the_idle_rate_and_at_once_when_motion_starts() {
    let (_, mut c) = controller();
    let mut t = 0.0;
    let mut qr = Q0;
    joint_stream(&mut c, &mut t, &mut qr, 100);
    // Released: the stale stream, then the deceleration, are sent every cycle; then rest.
    let run = rest(&mut c, &mut t, &qr, 1500);
    let first_rest = run.iter().position(|(_, moving)| !moving).expect("came to rest");
    assert!(first_rest > 50, "at rest after {first_rest} cycles: the deceleration is missing");
    assert!(run[..first_rest].iter().all(|(sent, _)| *sent), "a cycle in motion was not sent");
    assert!(run[first_rest..].iter().all(|(_, moving)| !moving), "moved again at rest");
    assert!(run[first_rest].0, "the first cycle at rest is sent");
    // The last second at rest: 100 Hz, no gap over 10 cycles.
    let last: Vec<usize> = (run.len() - 1000..run.len()).filter(|&k| run[k].0).collect();
    let gap = last.windows(2).map(|w| w[1] - w[0]).max().unwrap();
    println!("at rest: {} commands in the last 1000 cycles, longest gap {gap} cycles", last.len());
    assert!((99..=101).contains(&last.len()) && gap <= 10, "{} commands, gap {gap}", last.len());
    // A stream starts again: sent on its first cycle.
    t += DT;
    let input = ControllerInput {
        joint_state: Some(Ok(qr.to_vec())),
        joint: Some(Ok((qr.to_vec(), vec![0.0, 0.0, 0.0]))),
        ..Default::default()
    };
    assert!(c.step(t, input).unwrap().command, "the first cycle with a source is sent");
}

#[test]
fn at_rest_the_controller_is_idle_and_its_strided_cycles_each_send_despite_jitter() {
    let (_, mut c) = controller();
    let mut t = 0.0;
    let mut qr = Q0;
    joint_stream(&mut c, &mut t, &mut qr, 100);
    let mut idle_while_moving = 0;
    for _ in 0..1500 {
        t += DT;
        let out = c.step(t, state(&qr)).unwrap();
        let moving = out.source.is_some() || out.velocity.iter().chain(out.acceleration).any(|v| *v != 0.0);
        idle_while_moving += (out.idle && moving) as usize;
    }
    assert_eq!(idle_while_moving, 0, "idle cycles while q* moved");
    assert!(c.step(t + DT, state(&qr)).unwrap().idle, "at rest with no source");
    t += DT;
    // The node then cycles every 10 ms (the idle command period); a cycle that starts late
    // (0.7 ms, more than the half-period slack) must not push the next command a period back.
    let mut sent = 0;
    for k in 0..200 {
        let jitter = if k % 2 == 0 { 0.7e-3 } else { 0.0 };
        let out = c.step(t + 0.01 * (k + 1) as f64 + jitter, state(&qr)).unwrap();
        sent += out.command as usize;
        assert!(out.idle);
    }
    assert_eq!(sent, 200, "{sent} of 200 strided cycles sent their command");
    // A source ends the idling on its first cycle.
    let t = t + 2.1;
    let input = ControllerInput {
        joint_state: Some(Ok(qr.to_vec())),
        joint: Some(Ok((qr.to_vec(), vec![0.5, 0.0, 0.0]))),
        ..Default::default()
    };
    let out = c.step(t, input).unwrap();
    assert!(out.command && !out.idle);
}

#[test]
fn with_an_admittance_the_controller_is_never_idle() {
    use manipulator_core::force::Admittance;
    let (_, c) = controller();
    let adm = Admittance::new(&[2.0; 6], &[63.0; 6], &[500.0; 6], DT).unwrap();
    let mut c = c.with_admittance(adm);
    let mut t = 0.0;
    for _ in 0..500 {
        t += DT;
        let out = c.step(t, state(&Q0)).unwrap();
        assert!(!out.idle, "idle at {t} with an admittance: a push would wait an idle period");
    }
}

#[test]
fn an_idle_command_rate_of_zero_sends_every_cycle_at_rest() {
    let params = node_logic::kinematic_controller::ControllerParams {
        idle_command_rate_hz: 0.0,
        ..common::chain::controller_params()
    };
    let (_, mut c) = common::controller_with(params);
    let mut t = 0.0;
    let run = rest(&mut c, &mut t, &Q0, 200);
    assert!(run.iter().all(|(sent, moving)| *sent && !moving));
}

#[test]
fn a_restart_under_a_moving_joint_reference_keeps_the_acceleration_bound() {
    // A joint reference at 2 rad/s; the states stop for 0.6 s while it goes on, then come back
    // where the arm stopped, 1 rad behind q*: the controller restarts from them (twice: stale,
    // then tracking). The servo takes q̈* as feedforward, so no cycle may pass the bound (the
    // difference quotient after a restart was 2000 rad/s²).
    let (_, mut c) = controller();
    let (mut t, mut qr, mut v) = (0.0, Q0, 0.0);
    c.step(t, state(&Q0));
    let mut worst: f64 = 0.0;
    for k in 0..1000 {
        t += DT;
        // Up to 2 rad/s at 20 rad/s², as a planned reference would, then on.
        v = f64::min(v + 20.0 * DT, 2.0);
        qr[0] += v * DT;
        let measured = if k < 100 {
            Some(Ok(qr.to_vec()))
        } else if k < 700 {
            None
        } else {
            Some(Ok(vec![Q0[0] + 0.2, Q0[1], Q0[2]]))
        };
        let input = ControllerInput {
            joint_state: measured,
            joint: Some(Ok((qr.to_vec(), vec![v, 0.0, 0.0]))),
            ..Default::default()
        };
        // The commands sent: the servo gets only these (none while the states are stale).
        if let Some(out) = c.step(t, input).filter(|o| o.command) {
            worst = out.acceleration.iter().fold(worst, |m, a| m.max(a.abs()));
        }
    }
    assert!(worst <= A_MAX + 1e-9, "largest |q̈*| sent {worst:.1} rad/s² over the bound {A_MAX}");
}

#[test]
fn a_velocity_interface_gets_the_measured_position_fed_back_while_moving_and_nothing_at_rest() {
    let k = 10.0;
    let params = node_logic::kinematic_controller::ControllerParams {
        velocity_feedback_gain: k,
        ..common::chain::controller_params()
    };
    let (model, mut c) = common::controller_with(params);
    c.step(0.0, state(&Q0));
    // The measured arm trails q* by `lag` (the last one past what the bound lets through).
    let lag = [0.001, -0.002, 0.15];
    let bound: Vec<f64> = model.joints.iter().map(|j| 0.1 * j.max_velocity).collect();
    let (mut t, mut qr, mut q_star) = (0.0, Q0, Q0.to_vec());
    for _ in 0..50 {
        t += DT;
        qr[0] += DT;
        let measured: Vec<f64> = q_star.iter().zip(lag).map(|(q, l)| q - l).collect();
        let input = ControllerInput {
            joint_state: Some(Ok(measured)),
            joint: Some(Ok((qr.to_vec(), vec![1.0, 0.0, 0.0]))),
            ..Default::default()
        };
        let out = c.step(t, input).unwrap();
        for i in 0..3 {
            let want = out.velocity[i] + (k * lag[i]).clamp(-bound[i], bound[i]);
            assert!((out.velocity_command[i] - want).abs() < 1e-12, "joint {i}: {:?}", out.velocity_command);
        }
        q_star = out.position.to_vec();
    }
    // The reference ends: once q* is at rest the command is q̇* = 0 whatever the lag.
    let measured: Vec<f64> = q_star.iter().zip(lag).map(|(q, l)| q - l).collect();
    let mut at_rest = None;
    for _ in 0..400 {
        t += DT;
        let out = c.step(t, ControllerInput { joint_state: Some(Ok(measured.clone())), ..Default::default() }).unwrap();
        if out.source.is_none() && out.velocity.iter().all(|v| *v == 0.0) {
            at_rest = Some(out.velocity_command.to_vec());
        }
    }
    assert_eq!(at_rest, Some(vec![0.0; 3]), "at rest a velocity interface must be told to stand still");
}

/// The first command after a late cycle: the measured speed then, q*, q̇*, the measured
/// position then.
type FirstCommand = (f64, Vec<f64>, Vec<f64>, [f64; 3]);

/// After a 60 ms pause (late_restart 50 ms) of a joint stream moving joint 1 at 1 rad/s, the
/// servo brakes it at 10 rad/s²; joint_states every `every` cycles. The first command after the
/// pause, and q* before the pause.
fn first_command_after_a_late_cycle(every: usize) -> (Option<FirstCommand>, [f64; 3]) {
    let (_, mut c) = controller();
    let mut t = 0.0;
    let mut qr = Q0;
    joint_stream(&mut c, &mut t, &mut qr, 100);
    // The first sample after the pause is the one from before it: unchanged over the pause, it
    // must not count as rest.
    t += 0.06;
    assert!(!c.step(t, state(&qr)).unwrap().command, "a command on the first cycle after the pause");
    let mut q = qr;
    for k in 1..=300 {
        t += DT;
        let v = (1.0 - 10.0 * k as f64 * DT).max(0.0);
        q[0] += v * DT;
        let input = if k % every == 0 { state(&q) } else { ControllerInput::default() };
        let out = c.step(t, input).unwrap();
        if out.command {
            return (Some((v, out.position.to_vec(), out.velocity.to_vec(), q)), qr);
        }
    }
    (None, qr)
}

#[test]
fn after_a_cycle_later_than_late_restart_q_star_waits_for_the_arm_at_rest_and_restarts_there() {
    let (model, _) = controller();
    let rest = 0.01 * model.joints[0].max_velocity;
    // joint_states every cycle, and at 25 Hz as some drivers publish them.
    for every in [1, 40] {
        let (first, qr) = first_command_after_a_late_cycle(every);
        let (v, position, velocity, measured) = first.expect("no command once the arm was at rest");
        println!("joint_states every {every} ms: first command after the pause at a measured {v:.4} rad/s");
        assert!(v <= rest, "commanded while the arm still moved at {v} rad/s (rest below {rest})");
        if every == 1 {
            assert!(v > rest - 0.011, "commands resumed only at {v} rad/s, cycles after the arm was at rest");
        }
        assert!(velocity.iter().all(|x| *x == 0.0), "q̇* {velocity:?} at the restart");
        // From where the arm came to rest (it braked 0.05 rad past the pause's q*), not from q*;
        // the sample then can be up to `every` cycles old, taken with the arm at rest.
        let tolerance = if every == 1 { 1e-12 } else { 0.5 * rest * every as f64 * DT };
        assert!(max_abs_difference(&position, &measured) <= tolerance, "q* {position:?}, measured {measured:?}");
        assert!(position[0] > qr[0] + 0.04, "{position:?}");
    }
}

/// Force control through a velocity interface (issue 35 item 2): in contact the measured arm
/// stays off q* by its deflection under the force, so fed back it would be integrated by the
/// driver into a contact force without bound. While force control is engaged (here an
/// admittance) the correction acts on the driver's setpoint as the commands sent integrate it.
#[test]
fn a_velocity_interface_in_contact_does_not_integrate_the_arms_deflection() {
    use manipulator_core::force::Admittance;
    let k = 10.0;
    let params = node_logic::kinematic_controller::ControllerParams {
        velocity_feedback_gain: k,
        ..common::chain::controller_params()
    };
    let (_, c) = common::controller_with(params);
    // Stiff enough that no wrench moves anything: only the mode matters here.
    let adm = Admittance::new(&[1.0; 6], &[10.0; 6], &[1e6; 6], DT).unwrap();
    let mut c = c.with_admittance(adm);
    c.step(0.0, state(&Q0));
    // Held off q* by a constant deflection, as a table holds a pressing tool.
    let deflection = [0.001, -0.002, 0.0005];
    let (mut t, mut qr, mut q_star) = (0.0, Q0, Q0.to_vec());
    let (mut driver, mut worst) = (Q0.to_vec(), 0.0f64);
    for n in 0..1000 {
        t += DT;
        qr[0] += 0.1 * DT;
        let measured: Vec<f64> = q_star.iter().zip(deflection).map(|(q, d)| q - d).collect();
        let input = ControllerInput {
            joint_state: Some(Ok(measured)),
            joint: Some(Ok((qr.to_vec(), vec![0.1, 0.0, 0.0]))),
            ..Default::default()
        };
        let out = c.step(t, input).unwrap();
        for i in 0..3 {
            driver[i] += out.velocity_command[i] * DT;
            if n > 100 {
                worst = worst.max((driver[i] - out.position[i]).abs());
            }
        }
        q_star = out.position.to_vec();
    }
    println!("a velocity interface held off by {deflection:?} rad: the driver's setpoint within {worst:.2e} rad of q*");
    // Measured: 0 (the commands integrate to q* exactly). Fed back measured, the setpoint ran
    // 0.02 rad off in the second, K·deflection per second up to the correction's bound.
    assert!(worst < 1e-9, "the driver's setpoint ran {worst} rad off q*");
}
