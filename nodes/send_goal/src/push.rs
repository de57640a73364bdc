//! `send_goal push`: a push on the simulated tool, streamed on `external_wrench` (base frame)
//! at 100 Hz for `--duration` seconds (each message pushes for the servo's
//! external_wrench_duration), then `--settle` seconds more of recording while the arm returns.

use std::time::{Duration, Instant};

use manipulator_msgs::geometry_msgs::WrenchStamped;
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::Header;
use suite_ros::convert::wrench_to_msg;
use suite_ros::io::take_all;
use suite_ros::node::SuiteNode;
use suite_ros::qos::{reliable_qos, stream_qos};

use crate::record::Recorder;

pub struct Push {
    /// `[f; m]` in the base frame (N, N·m).
    pub wrench: manipulator_core::Wrench,
    pub seconds: f64,
    pub settle: f64,
    pub timeout: f64,
}

/// Runs the push; returns the exit code and the line to print.
pub fn run(node: &mut SuiteNode, base: &str, p: Push, mut record: Option<&mut Recorder>) -> (i32, String) {
    if !(p.wrench.iter().all(|v| v.is_finite()) && p.seconds.is_finite() && p.seconds > 0.0) {
        return (
            2,
            format!("error: push {:?} for {} s: a finite wrench for a duration > 0", p.wrench.as_slice(), p.seconds),
        );
    }
    let fail = |e: String| -> (i32, String) { (2, format!("error: {e}")) };
    // Every endpoint or none, the error named.
    let made = (|| -> Result<_, String> {
        Ok((
            node.publisher::<WrenchStamped>("external_wrench", reliable_qos())?,
            node.subscription::<JointState>("joint_states", stream_qos())?,
        ))
    })();
    let (push_pub, js_sub) = match made {
        Ok(e) => e,
        Err(e) => return fail(e),
    };
    let t_wait = Instant::now();
    while push_pub.get_subscription_count(&node.node) == 0 {
        if t_wait.elapsed().as_secs_f64() > p.timeout || node.stopped() {
            return (3, format!("error: no joint_servo reading {}", node.resolve("external_wrench")));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    let msg = WrenchStamped {
        header: Header { frame_id: base.to_string(), ..Default::default() },
        wrench: wrench_to_msg(&p.wrench),
    };
    // Times on the node's clock (under use_sim_time, /clock's), from the first cycle.
    let (mut states, mut sent, mut last_sent, mut t0) = (Vec::new(), 0u64, None::<f64>, None::<f64>);
    node.run_at(1000.0, |tick| {
        let now = tick.t;
        let t = now - *t0.get_or_insert(now);
        if t < p.seconds && last_sent.is_none_or(|l| now - l >= 0.01) {
            if push_pub.publish(msg.clone()).is_ok() {
                sent += 1;
            }
            last_sent = Some(now);
        }
        states.clear();
        take_all(&js_sub, &mut states, 1000);
        if let Some(r) = record.as_deref_mut() {
            r.joint_states(&states, tick.stamp.seconds());
        }
        t < p.seconds + p.settle
    });
    if let Some(r) = record {
        r.flush();
    }
    (
        0,
        format!(
            "pushed {:?} (base frame) for {} s: {sent} messages on external_wrench",
            p.wrench.as_slice(),
            p.seconds
        ),
    )
}
