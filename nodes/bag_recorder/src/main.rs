//! bag_recorder: records the suite's topics into a rosbag2 bag with MCAP storage, so
//! `ros2 bag info`, `ros2 bag play` and Foxglove read it: `<output>/<name>_0.mcap` (profile
//! ros2, one `ros2msg` schema with the full message definition per type, CDR messages with
//! their encapsulation header, log time = receive time) and `<output>/metadata.yaml` beside it.
//!
//!   bag_recorder --ros-args -p output:=runs/obstacle [-p duration:=10.0]
//!
//! Parameters: `output` (folder to create; it must not exist), `duration` (s; 0 records until
//! SIGINT/SIGTERM). Records /joint_states, /joint_command, /reference/cartesian,
//! /reference/joint, /goal, /goal_pose, /goal_status, /manipulability, the four *_status topics
//! and /motor/voltage, /motor/current, /wrench (the wrist sensor), subscribing reliably (the
//! suite publishes them reliably).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use manipulator_msgs::definitions::ros2msg_schema;
use manipulator_msgs::geometry_msgs::{PoseStamped, WrenchStamped};
use manipulator_msgs::manipulator_msgs::{
    CartesianReference, ForceGoal, ForceStatus, Goal, GoalStatus, JointReference, NodeStatus,
};
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::{Float64, Float64MultiArray};
use manipulator_msgs::RosMessage;
use suite_ros::node::NodeSetup;
use suite_ros::{fail, SuiteNode};

type McapWriter = mcap::Writer<BufWriter<File>>;

/// One recorded topic: its MCAP channel and a function that serialises what has arrived.
struct Channel {
    id: u16,
    topic: String,
    type_name: String,
    count: u64,
    take: TakeFn,
}

/// Moves what has arrived on a channel's subscription, serialised, into the buffer.
type TakeFn = Box<dyn FnMut(&mut Vec<Vec<u8>>)>;

/// CDR little-endian with the 4-byte encapsulation header (0x00 0x01 0x00 0x00), as on the wire.
fn cdr<M: serde::Serialize>(m: &M) -> Result<Vec<u8>, String> {
    let body = cdr_encoding::to_vec::<M, byteorder::LittleEndian>(m).map_err(|e| format!("{e:?}"))?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

fn channel<M>(node: &mut SuiteNode, writer: &mut McapWriter, topic: &str) -> Result<Channel, String>
where
    M: RosMessage + serde::Serialize + serde::de::DeserializeOwned,
{
    let short = format!("{}/{}", M::PACKAGE, M::NAME);
    let type_name = format!("{}/msg/{}", M::PACKAGE, M::NAME);
    let schema =
        writer.add_schema(&type_name, "ros2msg", ros2msg_schema(&short)?.as_bytes()).map_err(|e| format!("{e}"))?;
    let full = node.resolve(topic);
    let id = writer.add_channel(schema, &full, "cdr", &BTreeMap::new()).map_err(|e| format!("{e}"))?;
    let qos = ros2_client::QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 2000 });
    let sub = node.subscription::<M>(topic, qos)?;
    let name = full.clone();
    let take = Box::new(move |out: &mut Vec<Vec<u8>>| loop {
        match sub.take() {
            Ok(Some((m, _))) => match cdr(&m) {
                Ok(b) => out.push(b),
                Err(e) => log::error!("{name}: cannot serialise: {e}"),
            },
            Ok(None) => return,
            Err(e) => log::warn!("{name}: dropped a malformed message: {e:?}"),
        }
    });
    Ok(Channel { id, topic: full, type_name, count: 0, take })
}

fn now_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

/// rosbag2's metadata.yaml (version 5, which Jazzy's `ros2 bag` and the `rosbags` reader take).
fn metadata(file: &str, channels: &[Channel], start: u64, end: u64) -> String {
    let total: u64 = channels.iter().map(|c| c.count).sum();
    let mut s = format!(
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n  duration:\n    nanoseconds: {}\n  starting_time:\n    nanoseconds_since_epoch: {start}\n  message_count: {total}\n  topics_with_message_count:\n",
        end - start
    );
    for c in channels {
        s += &format!(
            "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        offered_qos_profiles: \"\"\n      message_count: {}\n",
            c.topic, c.type_name, c.count
        );
    }
    s += &format!(
        "  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - {file}\n  files:\n    - path: {file}\n      starting_time:\n        nanoseconds_since_epoch: {start}\n      duration:\n        nanoseconds: {}\n      message_count: {total}\n",
        end - start
    );
    s
}

fn main() {
    let mut setup = NodeSetup::from_env("bag_recorder").unwrap_or_else(|e| fail(e));
    setup.not_mine::<suite_ros::actuator::ActuatorParameters>();
    let p = &mut setup.params;
    let cfg = (|| -> Result<_, suite_ros::ParamError> {
        let output = p.string("output", "")?;
        let duration = p.f64_where("duration", 0.0, ">= 0 (s; 0: until SIGINT)", |v| v >= 0.0)?;
        Ok((output, duration))
    })();
    let (output, duration) = cfg.unwrap_or_else(|e| fail(e));
    if output.is_empty() {
        fail("parameter 'output' (the bag folder to create) is required");
    }
    let dir = PathBuf::from(&output);
    if dir.exists() {
        fail(format!("parameter 'output': {} exists already (rosbag2 does not overwrite a bag)", dir.display()));
    }
    std::fs::create_dir_all(&dir)
        .unwrap_or_else(|e| fail(format!("parameter 'output': cannot create {}: {e}", dir.display())));
    let stem = dir.file_name().map_or("bag".into(), |n| n.to_string_lossy().to_string());
    let file_name = format!("{stem}_0.mcap");
    let file =
        File::create(dir.join(&file_name)).unwrap_or_else(|e| fail(format!("{}: {e}", dir.join(&file_name).display())));
    let options = mcap::WriteOptions::new().profile("ros2").library("manipulator_suite bag_recorder").compression(None);
    let mut writer =
        mcap::Writer::with_options(BufWriter::new(file), options).unwrap_or_else(|e| fail(format!("mcap: {e}")));

    let mut node = setup.create_node().unwrap_or_else(|e| fail(e));
    let w = &mut writer;
    let made: Result<Vec<Channel>, String> = (|| {
        Ok(vec![
            channel::<JointState>(&mut node, w, "joint_states")?,
            channel::<JointReference>(&mut node, w, "joint_command")?,
            channel::<CartesianReference>(&mut node, w, "reference/cartesian")?,
            channel::<JointReference>(&mut node, w, "reference/joint")?,
            channel::<Goal>(&mut node, w, "goal")?,
            channel::<PoseStamped>(&mut node, w, "goal_pose")?,
            channel::<GoalStatus>(&mut node, w, "goal_status")?,
            channel::<Float64>(&mut node, w, "manipulability")?,
            channel::<NodeStatus>(&mut node, w, "controller_status")?,
            channel::<NodeStatus>(&mut node, w, "servo_status")?,
            channel::<NodeStatus>(&mut node, w, "generator_status")?,
            channel::<NodeStatus>(&mut node, w, "monitor_status")?,
            channel::<Float64MultiArray>(&mut node, w, "motor/voltage")?,
            channel::<Float64MultiArray>(&mut node, w, "motor/current")?,
            channel::<WrenchStamped>(&mut node, w, "wrench")?,
            channel::<ForceGoal>(&mut node, w, "force_goal")?,
            channel::<WrenchStamped>(&mut node, w, "goal_wrench")?,
            channel::<ForceStatus>(&mut node, w, "force_status")?,
        ])
    })();
    let mut channels = made.unwrap_or_else(|e| fail(e));
    log::info!("recording {} topics into {}", channels.len(), dir.join(&file_name).display());

    let (t0, start) = (Instant::now(), now_ns());
    let mut buf = Vec::new();
    let mut failed: Option<String> = None;
    let mut sequence = 0u32;
    node.run_at(200.0, |_| {
        for c in channels.iter_mut() {
            buf.clear();
            (c.take)(&mut buf);
            for data in buf.drain(..) {
                let t = now_ns();
                sequence = sequence.wrapping_add(1);
                let header = mcap::records::MessageHeader { channel_id: c.id, sequence, log_time: t, publish_time: t };
                if let Err(e) = writer.write_to_known_channel(&header, &data) {
                    failed = Some(format!("writing {}: {e}", c.topic));
                    return false;
                }
                c.count += 1;
            }
        }
        !(duration > 0.0 && t0.elapsed().as_secs_f64() >= duration)
    });
    let end = now_ns().max(start);
    if let Err(e) = writer.finish() {
        failed.get_or_insert(format!("closing the mcap file: {e}"));
    }
    if let Err(e) = std::fs::write(Path::new(&dir).join("metadata.yaml"), metadata(&file_name, &channels, start, end)) {
        failed.get_or_insert(format!("metadata.yaml: {e}"));
    }
    let counts: Vec<String> =
        channels.iter().filter(|c| c.count > 0).map(|c| format!("{} {}", c.topic, c.count)).collect();
    log::info!("bag closed: {}", counts.join(", "));
    if let Some(e) = failed {
        fail(e);
    }
}
