//! Fault injection into the running suite (issue 5, first part): kill -9 of the kinematic
//! controller and of the joint servo in the middle of a motion, stops, network cuts. What the
//! arm did is judged from /joint_states recorded by the independent judge (Cyclone DDS,
//! Pinocchio, the URDF's limits); the ros2-client recorders only say when motion started and
//! which status codes came.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use manipulator_msgs::manipulator_msgs::NodeStatus;
use suite_tests::*;

/// (|q̇| at the fault, largest |q̇| after the command timeout plus one braking plus 0.2 s of
/// settling, until `until`; NaN when nothing is left to judge). Times are stamps. Counted in servo cycles (one joint_states sample per 1 ms of simulated time), not in
/// wall time: when the VM pauses, the simulated plant falls behind the clock, so a wall-time
/// window would judge the arm while it is still braking.
fn braked(samples: &[(f64, Vec<f64>, Vec<f64>)], t_fault: f64, until: f64) -> (f64, f64) {
    let k = samples.iter().rposition(|x| x.0 <= t_fault).unwrap();
    let v = speed(&samples[k]);
    let cycles = 50 + (v / 10.0 * 1000.0).ceil() as usize + 200; // 50 ms timeout, 10 rad/s², settling
    let after: Vec<f64> = samples.iter().skip(k + cycles).take_while(|x| x.0 <= until).map(speed).collect();
    (v, if after.is_empty() { f64::NAN } else { after.into_iter().fold(0.0f64, f64::max) })
}

/// The first 50 commands the servo was sent after `t` against the position it held then (the
/// last measured state before the first of them): how many there were and their largest
/// difference from it (NaN when there were none).
fn first_commands_off_hold(commands: &Commands, states: &[(f64, Vec<f64>, Vec<f64>)], t: f64) -> (usize, f64) {
    let cmds = commands.lock().unwrap();
    let after: Vec<&(f64, Vec<f64>)> = cmds.iter().filter(|c| c.0 > t).take(50).collect();
    let Some(first) = after.first() else { return (0, f64::NAN) };
    let Some(held) = states.iter().rev().find(|x| x.0 < first.0) else { return (after.len(), f64::NAN) };
    let jump = after.iter().flat_map(|c| c.1.iter().zip(&held.1).map(|(a, b)| (a - b).abs())).fold(0.0, f64::max);
    (after.len(), jump)
}

/// Where a jump would show: the first 50 commands the servo was sent after `t` (on [`epoch`])
/// against the position it held (the last measured state before them), and the servo never in
/// fault after `t`. Measured 0: q* restarts from a measured state of the arm at rest, so the
/// bound is rounding.
fn assert_resumed_at_hold(
    what: &str,
    commands: &Commands,
    states: &[(f64, Vec<f64>, Vec<f64>)],
    servo_codes: &StatusCodes,
    t: f64,
) {
    let (sent, first_jump) = first_commands_off_hold(commands, states, stamp_of(t));
    assert!(sent == 50, "{what}: {sent} commands reached the servo");
    assert!(first_jump.is_finite(), "{what}: no state before the commands");
    let faults = faults_after(servo_codes, t);
    println!(
        "{what}: the first 50 commands are within {first_jump:.2e} rad of the held position; servo faults: {faults}"
    );
    assert!(first_jump < 1e-12, "{what}: the controller commanded {first_jump} rad away from the held position");
    assert_eq!(faults, 0, "{what}: servo_status reported a fault");
}

/// FAULT codes reported after `t`.
fn faults_after(codes: &StatusCodes, t: f64) -> usize {
    codes.lock().unwrap().iter().filter(|c| c.0 > t && c.1 == NodeStatus::FAULT).count()
}

/// The planar 3R with limits a motion can reach (±2.6 rad), so that the limit checks can fail;
/// otherwise config/planar3r.yaml. The judge reads the same URDF.
const CONFIG: &str = "config/scenarios/planar3r_joint_limits.yaml";
const URDF: &str = "planar3r_limited";

/// The judge saw no joint past its URDF position limit and none over its velocity limit.
fn assert_limits_kept(judged: &Recording, what: &str) {
    let (speed, past) = judged.limits_kept();
    println!("{what}: the judge's {} samples: no joint past a limit by more than {past:.1e} rad, fastest at {speed:.3} of its limit", judged.rows.len());
    assert!(past <= 0.0, "{what}: a joint {past} rad past its limit");
    assert!(speed <= 1.01, "{what}: a joint at {speed:.3} of its velocity limit");
}

/// The index of the judge's first sample stamped after `t` (on [`epoch`]).
fn first_after(samples: &[(f64, Vec<f64>, Vec<f64>)], t: f64) -> usize {
    let stamp = stamp_of(t);
    samples.partition_point(|x| x.0 <= stamp)
}

#[test]
fn killed_controller_the_servo_brakes_and_holds_and_a_restart_resumes_without_a_jump() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start("kill_controller", CONFIG, domain::KILL_CONTROLLER, &[]);
    let stop = Arc::new(AtomicBool::new(false));
    let judge = Judge::start("kill_controller", suite.domain, URDF);
    let (_, servo_codes, rec_servo) = recorder(suite.domain, "servo_status", None, stop.clone());
    let (commands, rec_cmd) = command_recorder(suite.domain, None, stop.clone());
    std::thread::sleep(Duration::from_millis(1500));
    let goal = suite.send_goal_background(&["pose", "1.2", "1.2", "0", "--duration", "3"]);
    std::thread::sleep(Duration::from_millis(2200)); // about 1 s into the motion
    let t_kill = epoch().elapsed().as_secs_f64();
    suite.signal("kinematic_controller", libc::SIGKILL);
    std::thread::sleep(Duration::from_millis(1500));
    let out = goal.join().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    // The generator notices the silent controller and ends the goal with the reason.
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("aborted") && stdout.contains("kinematic_controller silent"), "{stdout}");
    // Restart: the new controller starts from the measured state, so nothing jumps.
    let t_restart = epoch().elapsed().as_secs_f64();
    suite.restart("kinematic_controller");
    std::thread::sleep(Duration::from_millis(2000));
    let run = suite.send_goal(&["pose", "1.5", "0.8", "0", "--duration", "1.5"]);
    assert_eq!(run.code, 0, "after the restart a new goal is reached: {run:?}");
    let judged = judge.finish();
    stop.store(true, Ordering::SeqCst);
    for h in [rec_servo, rec_cmd] {
        h.join().unwrap();
    }
    let s = judged.samples();
    // The arm is at rest within the command timeout plus one braking (|q̇| ≤ 6 rad/s at 10 rad/s²).
    let (speed_at_kill, rest_after) = braked(&s, stamp_of(t_kill), stamp_of(t_restart));
    println!("controller killed at {speed_at_kill:.3} rad/s: after the timeout and one braking the joints move at most {rest_after:.2e} rad/s; generator said: {}", stdout.trim());
    assert!(speed_at_kill > 0.05, "the kill should happen in motion");
    // At rest as judged: bound 4e-5 rad/s, measured 6.3e-7 to 8.5e-6 (docs/testing.md).
    assert!(rest_after < 4e-5, "the servo should hold: {rest_after} rad/s");
    let worst_step = worst_step(&s[first_after(&s, t_restart)..]);
    println!("after the restart the largest change of q between two joint_states samples: {worst_step:.2e} rad");
    assert_limits_kept(&judged, "kill_controller");
    assert_resumed_at_hold("after the controller's restart", &commands, &s, &servo_codes, t_restart);
}

#[test]
fn killed_servo_the_controller_holds_the_goal_is_aborted_and_a_restarted_servo_serves_again() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start("kill_servo", CONFIG, domain::KILL_SERVO, &[]);
    let stop = Arc::new(AtomicBool::new(false));
    let judge = Judge::start("kill_servo", suite.domain, URDF);
    let (_, codes, rec) = recorder(suite.domain, "controller_status", None, stop.clone());
    std::thread::sleep(Duration::from_millis(1500));
    let goal = suite.send_goal_background(&["pose", "1.2", "1.2", "0", "--duration", "3"]);
    std::thread::sleep(Duration::from_millis(2200));
    codes.lock().unwrap().clear();
    suite.signal("joint_servo", libc::SIGKILL);
    let t = Instant::now();
    let out = goal.join().unwrap();
    let answered = t.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    println!("servo killed: send_goal answered after {answered:.2} s: {}", stdout.trim());
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("aborted") && stdout.contains("no joint_states"), "{stdout}");
    assert!(answered < 2.0, "the abort must come within the generator's state timeout (0.5 s) plus margin");
    std::thread::sleep(Duration::from_millis(700));
    assert!(
        codes.lock().unwrap().iter().any(|c| c.1 == NodeStatus::STALE_INPUT),
        "the controller should report stale input"
    );
    suite.restart("joint_servo");
    std::thread::sleep(Duration::from_millis(1500));
    let run = suite.send_goal(&["pose", "1.5", "0.8", "0", "--duration", "1.5"]);
    let judged = judge.finish();
    stop.store(true, Ordering::SeqCst);
    rec.join().unwrap();
    assert_eq!(run.code, 0, "a restarted servo serves a new goal: {run:?}");
    assert_limits_kept(&judged, "kill_servo");
}

#[test]
fn every_node_stopped_and_continued_talks_again_and_the_next_goal_is_reached() {
    // SIGSTOP then SIGCONT, as Ctrl-Z and `fg` in the node's terminal or a debugger's attach:
    // epoll_wait returns EINTR on the continue, and RustDDS's event loop and discovery thread
    // took that for a fatal error and ended, leaving the node running but deaf and mute for
    // good (the vendored fix polls again).
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start("stop_continue", CONFIG, domain::STOP_CONTINUE, &[]);
    let judge = Judge::start("stop_continue", suite.domain, URDF);
    std::thread::sleep(Duration::from_millis(1500));
    for node in NODES {
        suite.signal(node, libc::SIGSTOP);
        std::thread::sleep(Duration::from_millis(300));
        suite.signal(node, libc::SIGCONT);
        std::thread::sleep(Duration::from_millis(300));
    }
    // The watchdogs that fired while a node was stopped (stale commands, stale states) clear.
    std::thread::sleep(Duration::from_millis(1500));
    suite.assert_alive();
    // Each node's own status topic talks again (10 Hz each): counted from a new reader made after
    // the stops, over its first 2 s (measured 17-19 each).
    let ctx = ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(suite.domain)).unwrap();
    let mut probe = ctx
        .new_node(ros2_client::NodeName::new("/", "status_probe").unwrap(), ros2_client::NodeOptions::new())
        .unwrap();
    let qos = ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 100 });
    let topics = ["servo_status", "controller_status", "generator_status", "monitor_status"];
    let subs: Vec<_> = topics.iter().map(|t| subscribe::<NodeStatus>(&mut probe, t, &qos)).collect();
    std::thread::sleep(Duration::from_millis(1000));
    let mut heard = [0usize; 4];
    let t = Instant::now();
    while t.elapsed() < Duration::from_millis(1000) {
        for (n, sub) in heard.iter_mut().zip(&subs) {
            while let Ok(Some(_)) = sub.take() {
                *n += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    println!("status messages in 2 s after the stops: {:?}", topics.iter().zip(heard).collect::<Vec<_>>());
    for (topic, n) in topics.iter().zip(heard) {
        assert!(n >= 5, "{topic}: {n} messages in 2 s after SIGSTOP/SIGCONT (10 Hz expected)");
    }
    let target = [0.9, 0.2, -0.3];
    let run = suite.send_goal(&["joints", "0.9", "0.2", "-0.3", "--duration", "1"]);
    std::thread::sleep(Duration::from_millis(300));
    let judged = judge.finish();
    let s = judged.samples();
    let last = &s.last().expect("joint_states recorded").1;
    let err = last.iter().zip(target).map(|(q, t)| (q - t).abs()).fold(0.0, f64::max);
    println!("after SIGSTOP/SIGCONT of every node: {} (measured {err:.2e} rad from the target)", run.stdout.trim());
    assert_eq!(run.code, 0, "the goal after the stops: {run:?}");
    // Far tighter than the generator's joint_tolerance (1 mrad): the servo tracks the planned
    // quintic with its feedforward, and 300 ms after the answer measured 1.7e-9 to 3.3e-9 rad.
    assert!(err < 1e-8, "measured {err} rad from the target (bound 1e-8): {last:?}");
    assert_limits_kept(&judged, "stop_continue");
}

/// Two network namespaces joined by a veth pair, made by the test and removed on drop.
///
/// Addresses: RFC 2544's benchmarking block 198.18.0.0/15, inside namespaces whose only link is
/// the veth, so nothing leaves the machine. Not 127.0.0.0/8: RustDDS takes every 127.x locator
/// for loopback and sends to it only for peers it has seen on the same host, so two namespaces
/// addressed from 127/8 do not exchange user data (tried: joint_states never reached the
/// controller).
struct NetPair {
    a: String,
    b: String,
}

fn ip(args: &[&str]) {
    let out = std::process::Command::new("ip").args(args).output().expect("iproute2's ip command");
    assert!(out.status.success(), "ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr));
}

impl NetPair {
    fn new(tag: &str) -> NetPair {
        let (a, b) = (format!("{tag}_a{}", std::process::id()), format!("{tag}_b{}", std::process::id()));
        let _ = std::process::Command::new("ip").args(["netns", "del", &a]).output();
        let _ = std::process::Command::new("ip").args(["netns", "del", &b]).output();
        ip(&["netns", "add", &a]);
        ip(&["netns", "add", &b]);
        let pair = NetPair { a, b };
        ip(&["link", "add", "mc_va", "netns", &pair.a, "type", "veth", "peer", "name", "mc_vb", "netns", &pair.b]);
        for (ns, dev, addr) in [(&pair.a, "mc_va", "198.18.0.1/24"), (&pair.b, "mc_vb", "198.18.0.2/24")] {
            ip(&["-n", ns, "link", "set", "lo", "up"]);
            ip(&["-n", ns, "addr", "add", addr, "dev", dev]);
        }
        pair.link(true);
        pair
    }

    /// Drops every packet leaving namespace A (`from_a`) or B toward the other, or stops
    /// dropping: a one-way cut. A `pfifo` queue of length 0 on that end of the veth (this
    /// machine's kernel has no netem; pfifo with no room drops what it is given).
    fn drop_leaving(&self, from_a: bool, drop: bool) {
        let (ns, dev) = if from_a { (&self.a, "mc_va") } else { (&self.b, "mc_vb") };
        if drop {
            let out = std::process::Command::new("tc")
                .args(["-n", ns, "qdisc", "replace", "dev", dev, "root", "pfifo", "limit", "0"])
                .output()
                .expect("iproute2's tc command");
            assert!(out.status.success(), "tc: {}", String::from_utf8_lossy(&out.stderr));
        } else {
            let _ = std::process::Command::new("tc").args(["-n", ns, "qdisc", "del", "dev", dev, "root"]).output();
        }
    }

    /// Brings the veth up (with the multicast route DDS discovery needs) or down.
    fn link(&self, up: bool) {
        for (ns, dev) in [(&self.a, "mc_va"), (&self.b, "mc_vb")] {
            ip(&["-n", ns, "link", "set", dev, if up { "up" } else { "down" }]);
            if up {
                // The route goes with the link; put it back each time.
                ip(&["-n", ns, "route", "replace", "224.0.0.0/4", "dev", dev]);
            }
        }
    }
}

impl Drop for NetPair {
    fn drop(&mut self) {
        for ns in [&self.a, &self.b] {
            let _ = std::process::Command::new("ip").args(["netns", "del", ns]).output();
        }
    }
}

/// The suite split across the two namespaces of `net`: the servo (the robot side) in B, the
/// controller, generator and monitor in A. B records the arm, servo_status and the commands the
/// servo is sent; A records controller_status. Returns once joint_states cross the veth.
struct SplitSuite {
    suite: Suite,
    judge: Option<Judge>,
    stop: Arc<AtomicBool>,
    arm: Samples,
    servo_codes: StatusCodes,
    ctrl_codes: StatusCodes,
    commands: Commands,
    recorders: Vec<std::thread::JoinHandle<()>>,
}

impl SplitSuite {
    fn start(tag: &str, net: &NetPair, domain: u16) -> SplitSuite {
        let (a, b) = (net.a.as_str(), net.b.as_str());
        let placement = [
            ("joint_servo", b),
            ("kinematic_controller", a),
            ("trajectory_generator", a),
            ("manipulability_monitor", a),
        ];
        let suite = Suite::start_in(tag, CONFIG, domain, &[], &placement);
        let judge = Some(Judge::start_in(tag, domain, URDF, Some(b)));
        let stop = Arc::new(AtomicBool::new(false));
        let (arm, servo_codes, rec_b) = recorder(suite.domain, "servo_status", Some(b), stop.clone());
        let (seen_by_a, ctrl_codes, rec_a) = recorder(suite.domain, "controller_status", Some(a), stop.clone());
        let (commands, rec_cmd) = command_recorder(suite.domain, Some(b), stop.clone());
        std::thread::sleep(Duration::from_millis(2500));
        assert!(!seen_by_a.lock().unwrap().is_empty(), "joint_states should cross the veth");
        SplitSuite {
            suite,
            judge,
            stop,
            arm,
            servo_codes,
            ctrl_codes,
            commands,
            recorders: vec![rec_a, rec_b, rec_cmd],
        }
    }

    /// Stops and joins the recorders; what the judge recorded on the servo's side.
    fn stop_recording(&mut self) -> Recording {
        let judged = self.judge.take().expect("recording once").finish();
        self.stop.store(true, Ordering::SeqCst);
        for h in self.recorders.drain(..) {
            h.join().unwrap();
        }
        judged
    }
}

#[test]
fn network_cut_between_servo_and_controller_both_sides_fail_safe_and_recover() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let net = NetPair::new("mc");
    let a = net.a.clone();
    let mut split = SplitSuite::start("netcut", &net, domain::NETCUT);
    let (servo_codes, ctrl_codes, commands) =
        (split.servo_codes.clone(), split.ctrl_codes.clone(), split.commands.clone());
    let goal = split.suite.send_goal_background_in(&a, &["pose", "1.2", "1.2", "0", "--duration", "3"]);
    std::thread::sleep(Duration::from_millis(2200)); // about 1 s into the motion
    let t_cut = epoch().elapsed().as_secs_f64();
    net.link(false);
    let out = goal.join().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    std::thread::sleep(Duration::from_millis(1000));
    let t_held = epoch().elapsed().as_secs_f64();
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("aborted") && stdout.contains("no joint_states"), "{stdout}");
    assert!(
        servo_codes.lock().unwrap().iter().any(|c| c.0 > t_cut && c.1 == NodeStatus::STALE_INPUT),
        "servo_status should report stale input"
    );
    assert!(
        ctrl_codes.lock().unwrap().iter().any(|c| c.1 == NodeStatus::STALE_INPUT),
        "controller_status should report stale input"
    );
    // Link back: the controller restarts from the measured (braked) state, so the servo takes
    // its commands without a jump, and a new goal crosses the link and is reached.
    let t_up = epoch().elapsed().as_secs_f64();
    net.link(true);
    std::thread::sleep(Duration::from_millis(2500));
    let run =
        split.suite.send_goal_background_in(&a, &["pose", "1.5", "0.8", "0", "--duration", "2.5"]).join().unwrap();
    let run_out = String::from_utf8_lossy(&run.stdout).to_string();
    let judged = split.stop_recording();
    split.suite.assert_alive();
    let s = judged.samples();
    let (speed_at_cut, rest_after) = braked(&s, stamp_of(t_cut), stamp_of(t_held));
    println!("link down at {speed_at_cut:.3} rad/s: on the servo's side the joints move at most {rest_after:.2e} rad/s after the timeout and one braking; the generator's side said: {}", stdout.trim());
    assert!(speed_at_cut > 0.05, "the cut should happen in motion");
    // At rest as judged: bound 4e-5 rad/s, measured 6.3e-7 to 8.5e-6 (docs/testing.md).
    assert!(rest_after < 4e-5, "the servo should brake and hold: {rest_after} rad/s");
    let step = worst_step(&s[first_after(&s, t_held)..]);
    println!(
        "after the link came back: largest change of q between two samples {step:.2e} rad; new goal: {}",
        run_out.trim()
    );
    assert_eq!(run.status.code(), Some(0), "a goal after the link returns is reached: {run_out}");
    assert_limits_kept(&judged, "netcut");
    assert_resumed_at_hold("after the link returned", &commands, &s, &servo_codes, t_up);
}

/// Drives the arm through a singular configuration: (largest |q̇|/limit, largest tip distance
/// from the straight line start–goal, smallest w, controller status codes, send_goal's run).
fn drive_through(
    tag: &str,
    config: &str,
    domain: u16,
    extra: &[&str],
    goal: &[&str],
) -> (f64, f64, f64, Vec<u8>, GoalRun) {
    let robot = if config.contains("vp6242") { "vp6242" } else { "planar3r" };
    // On the lockstep clock: no machine pause is part of this test.
    let mut suite = Suite::start_lockstep(tag, config, domain, extra);
    let stop = Arc::new(AtomicBool::new(false));
    let judge = Judge::start(tag, domain, robot);
    let (_, codes, rec) = recorder(domain, "controller_status", None, stop.clone());
    std::thread::sleep(Duration::from_millis(1000));
    let csv = log_dir().join(format!("{tag}.csv"));
    let mut args: Vec<&str> = goal.to_vec();
    let csv_s = csv.display().to_string();
    args.extend(["--record", &csv_s]);
    let run = suite.send_goal_with(&args, extra);
    suite.sleep_clock(0.3);
    let judged = judge.finish();
    stop.store(true, Ordering::SeqCst);
    rec.join().unwrap();
    let clock = suite.finish_clock().unwrap();
    assert_eq!(clock.servo_timeouts, 0, "{tag}: {clock:?}");
    // Speeds and the line from the judge; w from send_goal's record (the monitor's measure).
    let (speed_ratio, past) = judged.limits_kept();
    assert!(past <= 0.0, "{tag}: a joint {past} rad past its limit");
    let line = off_segment(&judged);
    let r = Recording::read(&csv);
    let w_min = r.rows.iter().map(|row| row[r.col("w")]).fold(f64::INFINITY, f64::min);
    let codes = codes.lock().unwrap().iter().map(|c| c.1).collect();
    (speed_ratio, line, w_min, codes, run)
}

#[test]
fn driving_through_singular_configurations_keeps_speeds_within_limits_and_reports_it() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // The VP6242's wrist (q5 = 0: axes 4 and 6 align) from q5 = 0.3 to the pose of q5 = -0.3,
    // its elbow toward the stretched arm (w falls as q3 nears its lower limit), and the planar
    // 3R to the edge of its workspace (all links nearly aligned, w = 0.03 at the goal). The
    // seed's fold (q2 = 180°) is not a singularity of the 2x3 position Jacobian: joint 3 still
    // moves the tip (w stays above 0.09 there), so it is not one of these cases.
    // Each case must reach the region the regularisation treats as singular (w below the
    // config's regularisation.w0), or it drove through nothing: measured min w 3.1e-6, 3.4e-4
    // and 0.028 against w0 = 0.002, 0.002 and 0.05.
    // The last figure of each case is its bound off the straight line (m); docs/testing.md has
    // the measured figures.
    type Case<'a> = (&'a str, &'a str, u16, Vec<&'a str>, Vec<&'a str>, f64, f64);
    let cases: [Case; 3] = [
        (
            "sing_wrist",
            "config/vp6242.yaml",
            domain::SING_WRIST,
            vec!["-p", "initial_positions:=[0.0, 0.3, 1.6, 0.0, 0.3, 0.0]"],
            vec!["pose", "0.354999", "0.0", "0.481658", "--rpy", "3.141593", "1.541593", "3.141593", "--duration", "2"],
            0.002,
            0.008e-3,
        ),
        (
            "sing_elbow",
            "config/vp6242.yaml",
            domain::SING_ELBOW,
            vec!["-p", "initial_positions:=[0.0, 0.3, 1.0, 0.0, 0.9, 0.0]"],
            vec!["pose", "0.209952", "0.0", "0.687510", "--rpy", "3.141593", "1.541593", "3.141593", "--duration", "2"],
            0.002,
            0.15e-3,
        ),
        (
            "sing_stretch",
            "config/planar3r.yaml",
            domain::SING_STRETCH,
            vec![],
            vec!["pose", "2.285281", "0.258436", "0", "--duration", "3"],
            0.05,
            0.1e-3,
        ),
    ];
    for (tag, config, domain, extra, goal, w0, line_bound) in cases {
        let (speed, line, w_min, codes, run) = drive_through(tag, config, domain, &extra, &goal);
        let near = codes.iter().filter(|&&c| c == NodeStatus::NEAR_SINGULARITY).count();
        println!("{tag}: outcome {}, min w {w_min:.2e}, peak |q̇|/limit {speed:.3}, tip off the line by at most {:.4} mm, {near} of {} controller_status messages near singularity", run.stdout.trim(), line * 1e3, codes.len());
        assert!(speed <= 1.01, "{tag}: a joint exceeded its velocity limit ({speed:.3} of it)");
        assert!(near > 0, "{tag}: controller_status never reported the singularity: {codes:?}");
        assert!(w_min < w0, "{tag}: min w {w_min:.2e} never went below w0 = {w0}: no singular region was crossed");
        assert!(line < line_bound, "{tag}: tip {:.4} mm off the line (bound {line_bound} m)", line * 1e3);
        assert_eq!(run.code, 0, "{tag}: the goal must be reached, not aborted: {run:?}");
    }
}

/// The largest distance of the recorded tip from the segment between its first and last sample.
fn off_segment(r: &Recording) -> f64 {
    line_deviation(r, &r.tip(r.rows.last().unwrap()))
}

#[test]
fn short_pauses_of_the_controller_in_motion_leave_the_tip_on_its_line() {
    // A loaded machine delays a healthy controller's commands by tens of ms, and a stall of the
    // whole machine by more (docs/testing.md has the measured gaps). Made here on purpose: the controller
    // stopped (SIGSTOP, SIGCONT) three times in a 1.5 s Cartesian line, for 15 ms, then in a
    // second line for 40 ms and a third for 90 ms.
    // - 15 ms: the servo goes on along the last command (HOLD_PERIODS), the controller steps
    //   through the periods it missed and counts the stale sample's age from its stamp, and the
    //   servo takes the next command as it comes. Bound 0.5 mm.
    // - 40 ms: past the hold the servo brakes along the path, then rejoins with all joints
    //   together. Bound 0.6 mm.
    // - 90 ms, past the servo's command_timeout: the servo brakes to rest on its own; the
    //   controller (late_restart) waits for the arm at rest and restarts q* there. Bound 2 mm.
    // docs/testing.md has the measured figures, and those of the builds before.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (pause_ms, domain, bound) in
        [(15, domain::PAUSE_15_MS, 0.5e-3), (40, domain::PAUSE_40_MS, 0.6e-3), (90, domain::PAUSE_90_MS, 2.0e-3)]
    {
        let tag = format!("pause_ctrl_{pause_ms}");
        let mut suite = Suite::start(&tag, CONFIG, domain, &[]);
        let stop = Arc::new(AtomicBool::new(false));
        let judge = Judge::start(&tag, suite.domain, URDF);
        let (arm, _codes, rec) = recorder(suite.domain, "controller_status", None, stop.clone());
        std::thread::sleep(Duration::from_millis(1000));
        let goal = suite.send_goal_background(&["pose", "1.2", "1.2", "0", "--duration", "1.5"]);
        wait_until_moving(&arm, Duration::from_secs(5));
        let mut paused = Vec::new();
        for _ in 0..3 {
            std::thread::sleep(Duration::from_millis(350));
            let t = Instant::now();
            suite.signal("kinematic_controller", libc::SIGSTOP);
            std::thread::sleep(Duration::from_millis(pause_ms));
            suite.signal("kinematic_controller", libc::SIGCONT);
            paused.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let out = goal.join().unwrap();
        std::thread::sleep(Duration::from_millis(200));
        let judged = judge.finish();
        stop.store(true, Ordering::SeqCst);
        rec.join().unwrap();
        drop(suite);
        let stdout = String::from_utf8_lossy(&out.stdout).to_string();
        let line = off_segment(&judged);
        let (speed, past) = judged.limits_kept();
        let gap = std::fs::read_to_string(log_dir().join(format!("{tag}-joint_servo.log")))
            .unwrap_or_default()
            .lines()
            .find_map(|l| l.split("longest gap between joint commands ").nth(1)?.split(' ').next()?.parse::<f64>().ok())
            .unwrap_or(0.0);
        println!(
            "controller paused {paused:.1?} ms; the servo's longest gap between commands {gap} ms; {} | tip within {:.3} mm of the line, fastest joint at {speed:.3} of its URDF speed",
            stdout.trim(),
            line * 1e3
        );
        // The fault happened: the servo saw a gap at least as long as the pause (measured 17.0
        // and 42.0 ms for 15 and 40).
        assert!(gap >= pause_ms as f64, "{pause_ms} ms pauses: the servo's longest gap was {gap} ms");
        assert!(out.status.success(), "{pause_ms} ms pauses: the goal must be reached: {stdout}");
        assert!(
            line < bound,
            "{pause_ms} ms pauses: the tip left the line by {:.3} mm (bound {} mm)",
            line * 1e3,
            bound * 1e3
        );
        assert!(speed <= 1.01, "{pause_ms} ms pauses: a joint at {speed:.3} of its URDF speed limit");
        assert!(past <= 0.0, "{pause_ms} ms pauses: a joint {past} past its position limit");
    }
}

#[test]
fn one_way_cuts_between_servo_and_controller_fail_safe_and_recover() {
    // The servo in namespace B, controller, generator and monitor in A, as in the network-cut
    // test; each direction cut alone in the middle of a motion, then restored.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let net = NetPair::new("ow");
    let a = net.a.clone();
    let mut split = SplitSuite::start("oneway", &net, domain::ONEWAY);
    let (arm, servo_codes, ctrl_codes, commands) =
        (split.arm.clone(), split.servo_codes.clone(), split.ctrl_codes.clone(), split.commands.clone());
    // (cut, what, when the servo's timeout starts, when the link was restored), judged at the end.
    let mut cuts = Vec::new();
    for (from_a, what) in [(true, "commands lost, states arriving"), (false, "states lost, commands arriving")] {
        let goal = split.suite.send_goal_background_in(&a, &["pose", "1.2", "1.2", "0", "--duration", "3"]);
        // Cut 1.5 s into the 3 s motion (from its measured start, not from send_goal's launch),
        // so the controller's reference then ends far (> resume_tolerance) from where the servo
        // brakes.
        wait_until_moving(&arm, Duration::from_secs(5));
        std::thread::sleep(Duration::from_millis(1500));
        let t_cut = epoch().elapsed().as_secs_f64();
        net.drop_leaving(from_a, true);
        let out = goal.join().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).to_string();
        std::thread::sleep(Duration::from_millis(1000));
        // Commands lost: the servo's command timeout starts at the cut. States lost: the
        // controller goes on commanding its open-loop q* until its state_timeout (0.5 s), then
        // sends nothing, and the servo's timeout starts there.
        let t_fault = if from_a { t_cut } else { t_cut + 0.5 };
        let stale = servo_codes.lock().unwrap().iter().any(|c| c.0 > t_cut && c.1 == NodeStatus::STALE_INPUT);
        println!("{what}: servo stale input: {stale}; the goal: {}", stdout.trim());
        assert!(stale, "{what}: servo_status should report stale input");
        // The goal is not reached: aborted with the reason this side can see.
        assert_eq!(out.status.code(), Some(1), "{what}: {stdout}");
        // Commands lost: servo_status says stale input for state_timeout while its joint_states
        // still arrive (before, the arm was seen falling behind: halted, not within tolerance at
        // the planned end, or no joint_states after the servo's lease, whichever came first).
        // States lost: the states.
        let reason = if from_a { "joint_servo without joint_command for 0.5 s" } else { "no joint_states for 0.5 s" };
        assert!(stdout.contains("aborted") && stdout.contains(reason), "{what}: expected '{reason}': {stdout}");
        if !from_a {
            assert!(
                ctrl_codes.lock().unwrap().iter().any(|c| c.0 > t_cut && c.1 == NodeStatus::STALE_INPUT),
                "{what}: controller_status should report stale input"
            );
        }
        // Restored: what reaches the servo first is where it holds, or approached from there
        // at resume_speed; a new goal is reached.
        let t_up = epoch().elapsed().as_secs_f64();
        net.drop_leaving(from_a, false);
        std::thread::sleep(Duration::from_millis(2500));
        let run =
            split.suite.send_goal_background_in(&a, &["pose", "1.5", "0.8", "0", "--duration", "2.5"]).join().unwrap();
        let run_out = String::from_utf8_lossy(&run.stdout).to_string();
        println!("{what}, restored: new goal: {}", run_out.trim());
        assert_eq!(run.status.code(), Some(0), "{what}: a goal after the restore is reached: {run_out}");
        cuts.push((from_a, what, t_fault, t_up));
    }
    let judged = split.stop_recording();
    split.suite.assert_alive();
    assert_limits_kept(&judged, "oneway");
    let s = judged.samples();
    for (from_a, what, t_fault, t_up) in cuts {
        let (speed_at_cut, rest_after) = braked(&s, stamp_of(t_fault), stamp_of(t_up));
        let (up, end) = (stamp_of(t_up), stamp_of(t_up + 2.4));
        let fastest = s.iter().filter(|x| x.0 > up && x.0 < end).map(speed).fold(0.0f64, f64::max);
        let (_, first_jump) = first_commands_off_hold(&commands, &s, up);
        println!(
            "{what}: cut at {speed_at_cut:.3} rad/s; the servo's joints then move at most {rest_after:.2e} rad/s; restored: first 50 commands within {first_jump:.2e} rad of the held position, fastest joint {fastest:.3} rad/s before the new goal"
        );
        assert!(speed_at_cut > 0.05, "{what}: the cut should happen in motion");
        // Either way the servo gets no command it can use: it brakes and holds.
        // At rest as judged: bound 4e-5 rad/s, measured 6.3e-7 to 8.5e-6 (docs/testing.md).
        assert!(rest_after < 4e-5, "{what}: the servo should brake and hold: {rest_after} rad/s");
        // The servo approaches a far command at resume_speed (1 rad/s): a critically damped loop
        // meeting a velocity step v peaks at v·(1 + e⁻²) = 1.135 v (at t = 2/ωn); measured
        // 1.03–1.15 on the DC-motor plant, bound 15 % over the ideal loop's peak.
        assert!(fastest <= 1.135 * 1.15, "{what}: the arm moved at {fastest} rad/s after the restore");
        if !from_a {
            // The controller restarted from the measured state: the first commands are the hold.
            assert!(first_jump < 1e-12, "{what}: commanded {first_jump} rad away from the held position");
        }
    }
}

#[test]
fn killed_generator_and_monitor_the_arm_rests_and_restarted_ones_serve_again() {
    // Issue 32 item 8: the generator's and the monitor's restarts had no test. The generator
    // killed 1 s into a 3 s line: its Cartesian stream ends, the controller brings q* to rest
    // (reference_timeout, within its acceleration bound), send_goal hears no end (exit 3 at its
    // --timeout); a restarted generator serves the next goal. The monitor killed and restarted:
    // its status topic talks again.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start("kill_generator", CONFIG, domain::KILL_GENERATOR, &[]);
    let stop = Arc::new(AtomicBool::new(false));
    let judge = Judge::start("kill_generator", suite.domain, URDF);
    let (samples, _, rec) = recorder(suite.domain, "controller_status", None, stop.clone());
    let (_, monitor_codes, rec_monitor) = recorder(suite.domain, "monitor_status", None, stop.clone());
    std::thread::sleep(Duration::from_millis(1500));
    let goal = suite.send_goal_background(&["pose", "1.2", "1.2", "0", "--duration", "3", "--timeout", "4"]);
    wait_until_moving(&samples, Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(1000));
    let t_kill = epoch().elapsed().as_secs_f64();
    suite.signal("trajectory_generator", libc::SIGKILL);
    let out = goal.join().unwrap();
    let t_answered = epoch().elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    println!("generator killed: send_goal: {} (exit {:?})", stdout.trim(), out.status.code());
    assert_eq!(out.status.code(), Some(3), "{stdout}");
    suite.restart("trajectory_generator");
    std::thread::sleep(Duration::from_millis(1500));
    let run = suite.send_goal(&["pose", "1.5", "0.8", "0", "--duration", "1.5"]);
    println!("restarted generator: {}", run.stdout.trim());
    assert_eq!(run.code, 0, "a restarted generator serves a new goal: {run:?}");

    suite.signal("manipulability_monitor", libc::SIGKILL);
    std::thread::sleep(Duration::from_millis(500));
    let t_restart = epoch().elapsed().as_secs_f64();
    suite.restart("manipulability_monitor");
    std::thread::sleep(Duration::from_millis(2000));
    let judged = judge.finish();
    stop.store(true, Ordering::SeqCst);
    for h in [rec, rec_monitor] {
        h.join().unwrap();
    }
    let heard = monitor_codes.lock().unwrap().iter().filter(|c| c.0 > t_restart).count();
    println!("restarted monitor: {heard} monitor_status messages in its first 2 s");
    assert!(heard >= 5, "the restarted monitor's status: {heard} messages in 2 s (10 Hz expected)");
    let (speed_at_kill, rest_after) = braked(&judged.samples(), stamp_of(t_kill), stamp_of(t_answered));
    println!("generator killed at {speed_at_kill:.3} rad/s: the joints then move at most {rest_after:.2e} rad/s");
    assert!(speed_at_kill > 0.05, "the kill should happen in motion");
    // The settling tail as judged: measured 8.8e-6 to 2.6e-5 rad/s (docs/testing.md).
    assert!(rest_after < 1e-4, "the arm should come to rest without its reference: {rest_after} rad/s");
    assert_limits_kept(&judged, "kill_generator");
}
