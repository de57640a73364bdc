//! Hybrid force/position goals (seed 000 §5.4) in the kinematic controller, closed through the
//! servo's DC-motor plant of the VP6242 with a table in its contact world, on a fake clock
//! (`common::table`).

use manipulator_core::joint_control::ControlLaw;
use manipulator_core::plant::DcMotorConfig;
use manipulator_core::redundancy::CartesianReference;
use manipulator_core::spatial::Frame;
use nalgebra::Matrix3;
use node_logic::hybrid_force::{ForceRequest, ForceState};
use node_logic::kinematic_controller::StampedReference;

mod common;

use common::table::{params, tip, Rig, DT, GAP, K_TABLE};

/// The servo of config/scenarios/seed_hybrid_polish.yaml: the seed's PID on voltage, whose
/// integral keeps the arm stiff under the contact force, so the force loop sees the table's
/// stiffness, not the position loop's compliance.
fn pid_voltage(c: &mut DcMotorConfig) {
    c.law = ControlLaw::PidVoltage;
    c.natural_frequency = 80.0;
    c.ki = 400.0;
}

fn press_down(newtons: f64) -> ForceRequest {
    ForceRequest {
        stamp: (1, 0),
        release: false,
        frame: Ok(Matrix3::identity()),
        position_axes: vec![true, true, false, true, true, true],
        wrench: [0.0, 0.0, -newtons, 0.0, 0.0, 0.0].into(),
        contact_timeout: 0.0,
        approach_distance: 0.0,
    }
}

/// A 10 cm quintic slide along −x (towards the base, away from the stretched arm's
/// singularity) from `start` in 5 s (mean 2 cm/s), orientation held.
fn slide(start: &Frame, t: f64) -> StampedReference {
    let (d, period) = (-0.1, 5.0);
    let s = (t / period).clamp(0.0, 1.0);
    let pos = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
    let vel = (30.0 * s.powi(2) - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / period;
    let mut pose = *start;
    pose.pos.x += d * pos;
    let twist = manipulator_core::Twist::new(d * vel, 0.0, 0.0, 0.0, 0.0, 0.0);
    StampedReference {
        reference: CartesianReference { pose, twist },
        stamp: (2, 0),
        goal_id: 7,
        accel: nalgebra::Vector6::zeros(),
        age: 0.0,
    }
}

#[test]
fn pressing_10_n_on_a_table_while_sliding_10_cm_holds_the_force_and_the_path() {
    let mut rig = Rig::new(pid_voltage, Some(K_TABLE));
    for _ in 0..100 {
        rig.step(None, None);
    }
    rig.step(None, Some(press_down(10.0)));
    // Approach at the touch speed 5 mm/s (no approach distance) over the 5 mm gap, then the loop settles.
    let mut contact = None;
    while rig.t < 2.0 {
        rig.step(None, None);
        if contact.is_none() && rig.pressing() > 0.0 {
            contact = Some(rig.t);
        }
    }
    let contact = contact.expect("the tool never touched the table");
    println!("contact at {contact:.3} s (gap {GAP} m at 5 mm/s from 0.1 s), force {:.3} N at 2 s", rig.pressing());
    assert!((contact - 0.1 - GAP / 0.005).abs() < 0.05, "contact at {contact}");
    assert!(rig.states().contains(&ForceState::InContact), "{:?}", rig.states());
    // Slide along x: the force axis (z) stays under force control, so the path may as well be
    // planned 5 mm above the table.
    let mut start = tip(&rig.model, &rig.q);
    start.pos.z += GAP;
    let t0 = rig.t;
    let (mut worst_force, mut worst_path, mut worst_y, mut lowest) = (0.0f64, 0.0f64, 0.0f64, f64::INFINITY);
    while rig.t < t0 + 5.5 {
        let r = slide(&start, rig.t - t0);
        let want = r.reference.pose.pos;
        rig.step(Some(r), None);
        let at = tip(&rig.model, &rig.q);
        let f = rig.pressing();
        worst_force = worst_force.max((f - 10.0).abs());
        lowest = lowest.min(f);
        // The reference is one cycle older than the measurement at each hop: compare with the
        // sample two cycles back along the path (at most 2 ms · 3.75 cm/s = 0.075 mm apart).
        let back = slide(&start, rig.t - t0 - 3.0 * DT).reference.pose.pos;
        worst_path = worst_path.max((at.pos.x - back.x).abs());
        worst_y = worst_y.max((at.pos.y - want.y).abs());
    }
    let end = tip(&rig.model, &rig.q);
    println!(
        "slide: |F − 10 N| ≤ {worst_force:.3} N (lowest {lowest:.3} N), |x − x*| ≤ {:.3} mm, |y| ≤ {:.4} mm, moved {:.2} mm",
        worst_path * 1e3,
        worst_y * 1e3,
        (end.pos.x - start.pos.x) * 1e3
    );
    // Measured 0.011 N, 9.994 N and 0.113 mm on this fake clock (deterministic); the issue asks
    // ±5 % and 1 mm of the real processes (tests/e2e/force.rs), this bounds the loop itself.
    assert!(worst_force < 0.05, "normal force off by {worst_force} N");
    assert!(lowest > 9.95, "contact weakened to {lowest} N");
    assert!(worst_path < 4e-4, "tangential position {worst_path} m off its reference");
    assert!((end.pos.x - start.pos.x + 0.1).abs() < 1e-3);
    // Feedback every 50 ms while in contact, each with the exerted force in {T}.
    let last = &rig.answers.last().unwrap().1;
    assert_eq!(last.state, ForceState::InContact);
    assert!((last.exerted[2] + 10.0).abs() < 0.5 && last.force_error < 0.5, "{last:?}");
    // Release while the slide's stream goes on (its last sample, 5 mm above the table): the
    // force axis holds where it was instead of following the path's z.
    let z = tip(&rig.model, &rig.q).pos.z;
    rig.step(Some(slide(&start, 5.0)), Some(ForceRequest { release: true, ..press_down(0.0) }));
    for _ in 0..500 {
        rig.step(Some(slide(&start, 5.0)), None);
    }
    let dz = tip(&rig.model, &rig.q).pos.z - z;
    println!("released: z moved {dz:.2e} m in 0.5 s, force {:.3} N", rig.pressing());
    assert!(rig.states().contains(&ForceState::Released));
    // Measured 1e-10 m; without the hold the tool rises by the 5 mm to the path.
    assert!(dz.abs() < 1e-6, "z moved {dz} after the release");
}

#[test]
fn a_force_goal_that_touches_nothing_is_aborted_at_its_timeout_and_holds() {
    let mut rig = Rig::new(pid_voltage, None);
    for _ in 0..100 {
        rig.step(None, None);
    }
    let z0 = tip(&rig.model, &rig.q).pos.z;
    rig.step(None, Some(ForceRequest { contact_timeout: 0.5, ..press_down(10.0) }));
    for _ in 0..1500 {
        rig.step(None, None);
    }
    let abort = rig.answers.iter().find(|a| a.1.state == ForceState::Aborted).expect("not aborted");
    let z = tip(&rig.model, &rig.q).pos.z;
    println!("aborted at {:.3} s: {}; descended {:.2} mm", abort.0, abort.1.reason, (z0 - z) * 1e3);
    assert!((abort.0 - 0.6).abs() < 0.01, "aborted at {}", abort.0);
    assert!(abort.1.reason.contains("no contact within 0.5 s"), "{}", abort.1.reason);
    // It went down at the touch speed 5 mm/s for 0.5 s and stopped there: 2.5 mm, not more.
    assert!((z0 - z - 0.0025).abs() < 2.5e-4, "descended {} m", z0 - z);
    let z_later = z;
    for _ in 0..500 {
        rig.step(None, None);
    }
    assert!((tip(&rig.model, &rig.q).pos.z - z_later).abs() < 1e-5);
}

#[test]
fn bad_force_goals_are_rejected_with_their_reason_and_move_nothing() {
    let mut rig = Rig::new(pid_voltage, Some(K_TABLE));
    // The drives settle under gravity first (about 2e-5 rad in the first 50 ms).
    for _ in 0..500 {
        rig.step(None, None);
    }
    let q0 = rig.q.clone();
    let bad = [
        (ForceRequest { position_axes: vec![true; 5], ..press_down(10.0) }, "needs 6 values"),
        (ForceRequest { position_axes: vec![true; 6], ..press_down(0.0) }, "no axis is force controlled"),
        (
            ForceRequest {
                position_axes: vec![true, true, false, false, true, true],
                wrench: [0.0, 0.0, -10.0, 8.0, 0.0, 0.0].into(),
                ..press_down(10.0)
            },
            "over force.max_moment",
        ),
        (
            ForceRequest { wrench: [1.0, 0.0, -10.0, 0.0, 0.0, 0.0].into(), ..press_down(10.0) },
            "position-controlled axis",
        ),
        (press_down(80.0), "over force.max_force"),
        (ForceRequest { frame: Ok(Matrix3::identity() * 2.0), ..press_down(10.0) }, "rotation matrix"),
        (ForceRequest { frame: Err("frame_orientation: not a unit quaternion".into()), ..press_down(10.0) }, "unit"),
        (ForceRequest { wrench: [0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0].into(), ..press_down(10.0) }, "not finite"),
        (ForceRequest { contact_timeout: -1.0, ..press_down(10.0) }, "contact_timeout"),
        (ForceRequest { approach_distance: -0.01, ..press_down(10.0) }, "approach_distance"),
        (ForceRequest { approach_distance: f64::NAN, ..press_down(10.0) }, "approach_distance"),
        (ForceRequest { release: true, ..press_down(0.0) }, "no force goal is running"),
    ];
    for (req, why) in bad {
        rig.answers.clear();
        rig.step(None, Some(req));
        let a = &rig.answers.first().expect("no answer").1;
        assert_eq!(a.state, ForceState::Rejected, "{why}: {a:?}");
        assert!(a.reason.contains(why), "expected '{why}' in '{}'", a.reason);
    }
    for _ in 0..200 {
        rig.step(None, None);
    }
    let moved = rig.q.iter().zip(&q0).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(moved < 1e-6, "moved {moved} rad");
}

// The node asks the servo for every wrench sample only while force control needs them: from the
// cycle a force goal is taken, while it runs, and WRENCH_FULL_RATE_LINGER s after its release.
#[test]
fn every_wrench_sample_is_wanted_while_a_force_goal_runs_and_for_a_while_after() {
    use node_logic::kinematic_controller::WRENCH_FULL_RATE_LINGER;
    let mut rig = Rig::new(pid_voltage, Some(K_TABLE));
    for _ in 0..100 {
        rig.step(None, None);
        assert!(!rig.ctrl.wants_every_wrench(rig.t), "no force goal at {}", rig.t);
    }
    rig.step(None, Some(press_down(10.0)));
    assert!(rig.ctrl.wants_every_wrench(rig.t), "the goal's first cycle");
    while rig.t < 1.0 {
        rig.step(None, None);
        assert!(rig.ctrl.wants_every_wrench(rig.t), "a running goal at {}", rig.t);
    }
    rig.step(None, Some(ForceRequest { release: true, ..press_down(0.0) }));
    let released = rig.t;
    assert!(rig.states().contains(&ForceState::Released));
    // Within a cycle of the linger's end either way (the release is taken inside a step).
    while rig.t < released + WRENCH_FULL_RATE_LINGER + 0.01 {
        let (wanted, since) = (rig.ctrl.wants_every_wrench(rig.t), rig.t - released);
        if since <= WRENCH_FULL_RATE_LINGER - 2.0 * DT {
            assert!(wanted, "not wanted {since} s after the release");
        } else if since > WRENCH_FULL_RATE_LINGER + 2.0 * DT {
            assert!(!wanted, "still wanted {since} s after the release");
        }
        rig.step(None, None);
    }
}

/// In contact, each answer carries the pose the goal holds the tool to: the commanded pose at
/// rest before the goal across the force axis and in orientation (what a slide starts from),
/// the force loop's position along it.
#[test]
fn the_answers_carry_the_held_pose_with_the_force_loops_depth() {
    let mut rig = Rig::new(pid_voltage, Some(K_TABLE));
    for _ in 0..100 {
        rig.step(None, None);
    }
    let commanded = tip(&rig.model, &rig.command.as_ref().unwrap().position);
    rig.step(None, Some(press_down(10.0)));
    while rig.t < 2.0 {
        rig.step(None, None);
    }
    let (_, last) = rig.answers.last().unwrap();
    assert_eq!(last.state, ForceState::InContact);
    let held = last.reference.expect("no reference pose once the goal was applied");
    let turned = nalgebra::UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
        commanded.rot.transpose() * held.rot,
    ));
    let across = (held.pos.xy() - commanded.pos.xy()).norm();
    let depth = commanded.pos.z - held.pos.z;
    println!(
        "held pose: {:.2e} rad, {across:.2e} m across the force axis from the commanded one, {depth:.5} m lower",
        turned.angle()
    );
    assert!(turned.angle() < 1e-9 && across < 1e-9, "held {held:?}, commanded {commanded:?}");
    assert!(depth > GAP, "the force loop's position {depth} m below the start, the table {GAP} m");
}

/// Issue 35 item 7: a live change of the force loop's gains while in contact is bumpless. On a
/// table sloping 5 % along the slide, the loop's integral carries the speed that follows the
/// rising surface (about 1 mm/s); halfway, force.gain is doubled and force.integral_gain made
/// four times larger, as a `ros2 param set` reaches the controller (`apply_live`).
#[test]
fn a_live_change_of_the_force_gains_in_contact_moves_the_force_by_at_most_half_a_newton() {
    let mut rig = Rig::with_table(pid_voltage, Some((K_TABLE, nalgebra::Vector3::new(0.05, 0.0, 1.0))));
    let pi = |gain: f64, integral_gain: f64| node_logic::hybrid_force::ForceParams { gain, integral_gain, ..params() };
    rig.ctrl.force_mut().unwrap().set_params(pi(5e-4, 5e-3));
    for _ in 0..100 {
        rig.step(None, None);
    }
    rig.step(None, Some(press_down(10.0)));
    while rig.t < 2.0 {
        rig.step(None, None);
    }
    let mut start = tip(&rig.model, &rig.q);
    start.pos.z += GAP;
    let t0 = rig.t;
    let (mut before, mut after) = (0.0f64, 0.0f64);
    while rig.t < t0 + 4.0 {
        if (rig.t - t0 - 2.5).abs() < 0.5 * DT {
            rig.ctrl.force_mut().unwrap().set_params(pi(1e-3, 2e-2));
        }
        rig.step(Some(slide(&start, rig.t - t0)), None);
        let e = (rig.pressing() - 10.0).abs();
        if rig.t - t0 > 1.0 && rig.t - t0 < 2.5 {
            before = before.max(e);
        } else if rig.t - t0 >= 2.5 {
            after = after.max(e);
        }
    }
    println!("sloped slide: |F − 10 N| ≤ {before:.3} N before the change, ≤ {after:.3} N in the 1.5 s after it");
    // Measured 0.234 N before and 0.058 N after (deterministic); without keeping k_i·∫e across
    // the change, 3.4 N after. The bound is 0.5 N.
    assert!(before < 0.5, "the force wandered by {before} N before the change");
    assert!(after < 0.15, "the gain change moved the force by {after} N");
}

/// The seed's artificial constraint of zero moment about a rotation axis: with rx force
/// controlled at 0 N·m, a moment about x turns the tool about x through the tool point at
/// K_m·τ (0.1 rad/s/(N·m) × 0.2 N·m = 0.02 rad/s; measured 20.000 mrad after 1 s), and when it
/// ends the tool stays turned; the
/// position and the other rotations hold. Without the goal the same moment turns it by the
/// servo's compliance only.
#[test]
fn a_zero_moment_setpoint_lets_the_tool_turn_with_a_moment_and_hold_after() {
    use node_logic::wrench::FrameWrench;
    let turned = |comply: bool| -> (f64, f64, f64, f64) {
        let mut rig = Rig::new(pid_voltage, None);
        for _ in 0..500 {
            rig.step(None, None);
        }
        if comply {
            let goal = ForceRequest {
                position_axes: vec![true, true, true, false, true, true],
                wrench: nalgebra::Vector6::zeros(),
                ..press_down(0.0)
            };
            rig.step(None, Some(goal));
        }
        let start = tip(&rig.model, &rig.q);
        let (tau, seconds) = (0.2, 1.0);
        let push = FrameWrench { wrench: [0.0, 0.0, 0.0, tau, 0.0, 0.0].into(), in_tool_frame: false };
        for _ in 0..(seconds / DT) as usize {
            rig.servo.push_external_wrench(rig.t, push).unwrap();
            rig.step(None, None);
        }
        let during = tip(&rig.model, &rig.q);
        for _ in 0..1000 {
            rig.step(None, None);
        }
        let end = tip(&rig.model, &rig.q);
        let angle = |f: &Frame| manipulator_core::spatial::rotation_log(&(f.rot * start.rot.transpose()));
        let (a1, a2) = (angle(&during), angle(&end));
        let others = a2[1].abs().max(a2[2].abs());
        (a1[0], a2[0], others, (end.pos - start.pos).norm())
    };
    let (during, after, others, moved) = turned(true);
    let (stiff, _, _, _) = turned(false);
    println!(
        "complying rx: turned {:.3} mrad in 1 s under 0.2 N·m (K_m·τ·t = 20 mrad), {:.3} mrad 1 s after; \
         about y, z {:.4} mrad; the tool point moved {:.4} mm; position controlled: {:.4} mrad",
        during * 1e3,
        after * 1e3,
        others * 1e3,
        moved * 1e3,
        stiff * 1e3
    );
    assert!((during - 0.02).abs() < 0.1 * 0.02, "turned {during} rad");
    // The servo keeps a push for external_wrench_duration (0.1 s) after the last: 2 mrad more.
    assert!((after - 0.022).abs() < 0.05 * 0.02, "after the moment {after} rad");
    assert!(others < 1e-3 && moved < 0.5e-3, "others {others} rad, moved {moved} m");
    assert!(stiff.abs() < 0.05 * during, "position controlled it turned {stiff} rad");
}

/// Issue 35 item 2, stable contact on soft and stiff tables after a fast approach: 10 N pressed
/// on tables of 1e4, 1e5 and 1e6 N/m 20 mm under the tool, approached at 5 cm/s for the goal's
/// 18 mm, then at force.touch_speed 2.5 mm/s, with force.bandwidth ρ = 20/s raising the gain on
/// the soft table (with the gain alone its rate k·K_f is 5/s, still 0.85 N off 0.5 s after the
/// touch). The same goal touching at the full 5 cm/s (its approach distance past the surface)
/// shows why the touch speed is there.
#[test]
fn a_fast_approach_touches_soft_and_stiff_tables_at_the_touch_speed_and_holds_10_n() {
    struct Run {
        fastest: f64,
        at_touch: f64,
        peak: f64,
        settled: f64,
        lost: usize,
    }
    let press = |k: f64, bandwidth: f64, approach: f64| -> Run {
        let mut rig = Rig::with_table_at(pid_voltage, Some((k, nalgebra::Vector3::z())), 0.02);
        let p = node_logic::hybrid_force::ForceParams { bandwidth, max_speed: 0.05, touch_speed: 0.0025, ..params() };
        rig.ctrl.force_mut().unwrap().set_params(p);
        for _ in 0..100 {
            rig.step(None, None);
        }
        let goal = ForceRequest { approach_distance: approach, contact_timeout: 3.0, ..press_down(10.0) };
        rig.step(None, Some(goal));
        let mut z = tip(&rig.model, &rig.q).pos.z;
        let mut run = Run { fastest: 0.0, at_touch: 0.0, peak: 0.0, settled: 0.0, lost: 0 };
        let mut touch = None;
        while rig.t < 4.0 {
            rig.step(None, None);
            let (z_was, f) = (z, rig.pressing());
            z = tip(&rig.model, &rig.q).pos.z;
            let Some(t0) = touch else {
                run.fastest = run.fastest.max((z_was - z) / DT);
                if f > 0.0 {
                    (touch, run.at_touch) = (Some(rig.t), (z_was - z) / DT);
                }
                continue;
            };
            run.peak = run.peak.max(f);
            run.lost += usize::from(f <= 0.0);
            if rig.t > t0 + 0.5 {
                run.settled = run.settled.max((f - 10.0).abs());
            }
        }
        assert!(touch.is_some(), "k {k}: never touched");
        run
    };
    // Measured (deterministic): fastest 54.1 mm/s (the arm overshoots the 50 mm/s command),
    // touching at 2.45-2.49 mm/s; from 0.5 s after the touch within 0.096, 0.014 and 0.123 N;
    // peaks 10.00, 11.60, 13.15 N. Bounds: about three times that, and the 1.5 × 10 N.
    // Touching at 5 mm/s, the 1e6 table threw the tool off for 7 ms.
    for (k, bound) in [(1e4, 0.3), (1e5, 0.05), (1e6, 0.3)] {
        let (run, alone, fast) = (press(k, 20.0, 0.018), press(k, 0.0, 0.018), press(k, 20.0, 0.025));
        println!(
            "k {k:.0e} N/m: fastest {:.1} mm/s, touching at {:.2} mm/s, peak {:.2} N, |F − 10| ≤ {:.3} N from 0.5 s after the touch, {} ms without contact; \
             gain alone {:.3} N; touching at {:.1} mm/s: peak {:.2} N, {} ms without contact",
            run.fastest * 1e3,
            run.at_touch * 1e3,
            run.peak,
            run.settled,
            run.lost,
            alone.settled,
            fast.at_touch * 1e3,
            fast.peak,
            fast.lost
        );
        assert!(run.fastest > 0.045, "k {k}: the approach reached only {} m/s", run.fastest);
        assert!(run.at_touch < 1.2 * 0.0025, "k {k}: touched at {} m/s", run.at_touch);
        assert!(run.settled < bound && run.peak < 15.0, "k {k}: {:.3} N off, peak {:.2} N", run.settled, run.peak);
        assert_eq!(run.lost, 0, "k {k}: the contact was lost after the touch");
    }
}
