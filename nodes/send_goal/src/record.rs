//! `--record FILE.csv`: t, q, q̇, the tip pose, w and the wrist sensor's wrench (base frame; NaN
//! until a `wrench` arrives) of every `joint_states` sample, for plot_run.

use std::io::Write;

use manipulator_core::kinematics::{fk_and_jacobian, KinematicsData};
use manipulator_core::manipulability::ManipulabilityWorkspace;
use manipulator_core::spatial::rotate;
use manipulator_core::{RobotModel, TaskSpace, Wrench};
use manipulator_msgs::geometry_msgs::WrenchStamped;
use manipulator_msgs::sensor_msgs::JointState;
use ros2_client::Subscription;
use suite_ros::convert::{by_joint_name, pose_from_frame, wrench_from_msg};
use suite_ros::io::take_latest;
use suite_ros::node::SuiteNode;
use suite_ros::qos::stream_qos;

pub struct Recorder<'a> {
    model: &'a RobotModel,
    out: std::io::BufWriter<std::fs::File>,
    kin: KinematicsData,
    ws: ManipulabilityWorkspace,
    /// The wrist sensor's topic, and its newest wrench `[f; m]` with whether it is in the tool
    /// (tip link) frame.
    wrench_sub: Subscription<WrenchStamped>,
    wrench: Option<(Wrench, bool)>,
    /// The node's time of the first rows, where the recording's t starts.
    origin: Option<f64>,
}

impl<'a> Recorder<'a> {
    /// Writes `path`'s header and subscribes to `wrench` on `node`.
    pub fn create(
        path: &str,
        model: &'a RobotModel,
        task: TaskSpace,
        node: &mut SuiteNode,
    ) -> Result<Recorder<'a>, String> {
        let wrench_sub = node.subscription::<WrenchStamped>("wrench", stream_qos())?;
        let f = std::fs::File::create(path).map_err(|e| format!("cannot write {path}: {e}"))?;
        let mut out = std::io::BufWriter::new(f);
        let names: Vec<&str> = model.joint_names().collect();
        let mut head = vec!["t".to_string()];
        head.extend(names.iter().map(|n| format!("q_{n}")));
        head.extend(names.iter().map(|n| format!("qd_{n}")));
        head.extend(
            [
                "tip_x", "tip_y", "tip_z", "tip_qx", "tip_qy", "tip_qz", "tip_qw", "w", "f_x", "f_y", "f_z", "m_x",
                "m_y", "m_z",
            ]
            .map(String::from),
        );
        writeln!(out, "{}", head.join(",")).map_err(|e| format!("cannot write {path}: {e}"))?;
        Ok(Recorder {
            model,
            out,
            kin: KinematicsData::new(model),
            ws: ManipulabilityWorkspace::new(model, task),
            wrench_sub,
            wrench: None,
            origin: None,
        })
    }

    /// One row per joint state, at its header stamp, or at `now` for a state stamped zero, less
    /// the `now` of the first call (seconds on the node's clock: under use_sim_time /clock's);
    /// with the newest wrench from the wrist sensor (its frame_id the tip link or the base).
    pub fn joint_states(&mut self, states: &[JointState], now: f64) {
        let t0 = *self.origin.get_or_insert(now);
        if let Some(w) = take_latest(&self.wrench_sub) {
            let in_tool = w.header.frame_id.trim_start_matches('/') == self.model.tip_link;
            self.wrench = Some((wrench_from_msg(&w.wrench), in_tool));
        }
        let refs: Vec<&str> = self.model.joint_names().collect();
        for js in states {
            let (Ok(q), Ok(qd)) = (
                by_joint_name(&refs, &js.name, &js.position, "joint_states"),
                by_joint_name(&refs, &js.name, &js.velocity, "joint_states"),
            ) else {
                continue;
            };
            fk_and_jacobian(self.model, &mut self.kin, &q);
            self.ws.load_task_jacobian(&self.kin);
            let pose = pose_from_frame(&self.kin.tip);
            let o = pose.orientation;
            let stamp = js.header.stamp.seconds();
            let mut row = vec![if stamp > 0.0 { stamp } else { now } - t0];
            row.extend(&q);
            row.extend(&qd);
            row.extend([pose.position.x, pose.position.y, pose.position.z, o.x, o.y, o.z, o.w, self.ws.yoshikawa()]);
            let w = match self.wrench {
                Some((w, true)) => rotate(&self.kin.tip.rot, &w),
                Some((w, false)) => w,
                None => Wrench::repeat(f64::NAN),
            };
            row.extend(w.iter());
            let line: Vec<String> = row.iter().map(|v| format!("{v:.9}")).collect();
            let _ = writeln!(self.out, "{}", line.join(","));
        }
    }

    pub fn flush(&mut self) {
        let _ = self.out.flush();
    }
}
