//! Fault injection into the running suite (issue 5, first part): kill -9 of the kinematic
//! controller and of the joint servo in the middle of a motion, judged from /joint_states
//! recorded by an independent ros2-client node.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use manipulator_core::robots::embedded;
use manipulator_msgs::manipulator_msgs::NodeStatus;
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::RosMessage;
use suite_tests::*;

type Samples = Arc<Mutex<Vec<(f64, Vec<f64>, Vec<f64>)>>>;

/// Records (time since start, q, q̇) of every /joint_states sample, and NodeStatus codes.
fn recorder(domain: u16, stop: Arc<AtomicBool>) -> (Samples, Arc<Mutex<Vec<u8>>>, std::thread::JoinHandle<()>) {
    let samples: Samples = Arc::new(Mutex::new(Vec::new()));
    let codes = Arc::new(Mutex::new(Vec::new()));
    let (s2, c2) = (samples.clone(), codes.clone());
    let h = std::thread::spawn(move || {
        let ctx = ros2_client::Context::with_options(ros2_client::ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = ctx.new_node(ros2_client::NodeName::new("/", "fault_recorder").unwrap(), ros2_client::NodeOptions::new()).unwrap();
        let qos = ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 5000 });
        let t_js = node.create_topic(&ros2_client::Name::new("/", "joint_states").unwrap(), JointState::type_name(), &qos).unwrap();
        let t_st = node.create_topic(&ros2_client::Name::new("/", "controller_status").unwrap(), NodeStatus::type_name(), &qos).unwrap();
        let js = node.create_subscription::<JointState>(&t_js, Some(qos.clone())).unwrap();
        let st = node.create_subscription::<NodeStatus>(&t_st, Some(qos)).unwrap();
        let t0 = Instant::now();
        while !stop.load(Ordering::SeqCst) {
            while let Ok(Some((m, _))) = js.take() {
                s2.lock().unwrap().push((t0.elapsed().as_secs_f64(), m.position, m.velocity));
            }
            while let Ok(Some((m, _))) = st.take() {
                c2.lock().unwrap().push(m.code);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    (samples, codes, h)
}

fn within_limits(samples: &[(f64, Vec<f64>, Vec<f64>)]) -> bool {
    let model = embedded("planar3r").unwrap();
    samples.iter().all(|(_, q, _)| model.within_limits(q, 1e-9))
}

#[test]
fn killed_controller_the_servo_brakes_and_holds_and_a_restart_resumes_without_a_jump() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start("kill_controller", "config/planar3r.yaml", 72, &[]);
    let stop = Arc::new(AtomicBool::new(false));
    let (samples, _, rec) = recorder(suite.domain, stop.clone());
    std::thread::sleep(Duration::from_millis(1500));
    let goal = suite.send_goal_background(&["pose", "1.2", "1.2", "0", "--duration", "3"]);
    std::thread::sleep(Duration::from_millis(2200)); // about 1 s into the motion
    let t_kill = samples.lock().unwrap().last().map(|s| s.0).unwrap();
    suite.signal("kinematic_controller", libc::SIGKILL);
    std::thread::sleep(Duration::from_millis(1500));
    let out = goal.join().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    // The arm is at rest within the command timeout plus one braking (|q̇| ≤ 6 rad/s at 10 rad/s²).
    let speed_at_kill;
    let rest_after;
    {
        let s = samples.lock().unwrap();
        speed_at_kill = s.iter().filter(|x| x.0 <= t_kill).last().map(|x| x.2.iter().fold(0.0f64, |a, v| a.max(v.abs()))).unwrap();
        let brake = 0.05 + speed_at_kill / 10.0 + 0.2;
        rest_after = s.iter().filter(|x| x.0 > t_kill + brake).map(|x| x.2.iter().fold(0.0f64, |a, v| a.max(v.abs()))).fold(0.0f64, f64::max);
        assert!(within_limits(&s), "a joint left its limits");
    }
    println!("controller killed at {speed_at_kill:.3} rad/s: after the timeout and one braking the joints move at most {rest_after:.2e} rad/s; generator said: {}", stdout.trim());
    assert!(speed_at_kill > 0.05, "the kill should happen in motion");
    assert!(rest_after < 1e-3, "the servo should hold: {rest_after} rad/s");
    // Restart: the new controller starts from the measured state, so nothing jumps.
    let n_before = samples.lock().unwrap().len();
    suite.restart("kinematic_controller");
    std::thread::sleep(Duration::from_millis(2000));
    let run = suite.send_goal(&["pose", "1.5", "0.8", "0", "--duration", "1.5"]);
    assert_eq!(run.code, 0, "after the restart a new goal is reached: {run:?}");
    stop.store(true, Ordering::SeqCst);
    rec.join().unwrap();
    let s = samples.lock().unwrap();
    let worst_step = s[n_before..].windows(2).map(|w| w[0].1.iter().zip(&w[1].1).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max)).fold(0.0f64, f64::max);
    println!("after the restart the largest change of q between two joint_states samples: {worst_step:.2e} rad");
    // One cycle's motion at the 6 rad/s limit is 6e-3 rad; a jump to another reference would be far more.
    assert!(worst_step < 6.5e-3, "joint reference jumped by {worst_step} rad");
    assert!(within_limits(&s));
}

#[test]
fn killed_servo_the_controller_holds_the_goal_is_aborted_and_a_restarted_servo_serves_again() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut suite = Suite::start("kill_servo", "config/planar3r.yaml", 73, &[]);
    let stop = Arc::new(AtomicBool::new(false));
    let (samples, codes, rec) = recorder(suite.domain, stop.clone());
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
    assert!(codes.lock().unwrap().contains(&NodeStatus::STALE_INPUT), "the controller should report stale input");
    suite.restart("joint_servo");
    std::thread::sleep(Duration::from_millis(1500));
    let run = suite.send_goal(&["pose", "1.5", "0.8", "0", "--duration", "1.5"]);
    stop.store(true, Ordering::SeqCst);
    rec.join().unwrap();
    assert_eq!(run.code, 0, "a restarted servo serves a new goal: {run:?}");
    assert!(within_limits(&samples.lock().unwrap()));
}
