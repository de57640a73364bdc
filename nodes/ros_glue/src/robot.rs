//! Which robot and task a node works on: the parameters common to every node of the suite.

use manipulator_core::robots::ROBOTS;
use manipulator_core::task::{TaskKind, TaskSpace};
use manipulator_core::RobotModel;

use crate::params::ParamError;

crate::parameters! {
    /// The parameters every node of the suite reads.
    pub struct CommonParameters {
        /// An embedded robot: planar3r, vp6242 or panda.
        robot: String = "planar3r", "robot";
        /// A URDF file to load instead of the embedded robot (empty: the embedded one).
        urdf_file: String = "", "urdf_file";
        /// Root link of the chain (empty: the robot's own, for example base_link or panda_link0).
        base_link: String = "", "base_link";
        /// Tip link of the chain (empty: the robot's own, for example tool0 or panda_link8).
        tip_link: String = "", "tip_link";
        /// Rows of the tip twist the primary task controls: pose, position, planar (vx, vy, wz) or planar_position (vx, vy).
        task: TaskKind = TaskKind::Pose, "task";
        /// Run the loop, its timeouts and the stamps on /clock (rosgraph_msgs/Clock, as a simulator publishes it) instead of the host clock; set at start-up.
        use_sim_time: bool = false, "use_sim_time";
        /// SCHED_FIFO priority of the loop thread, an integer 1..=99 (0: normal scheduling).
        realtime_priority: f64 = 0.0, "realtime_priority", "an integer in 0..=99", |v| (0.0..=99.0).contains(&v) && v.fract() == 0.0;
        /// Lock the process's memory (mlockall) so the loop never waits for a page fault.
        lock_memory: bool = false, "lock_memory";
        /// CPUs the loop thread may run on (integers from 0); empty: any.
        cpu_affinity: Vec<f64> = Vec::new(), "cpu_affinity", "integers >= 0", |v| v >= 0.0 && v.fract() == 0.0 && v < 1024.0;
        /// Largest sample (bytes) reassembled from DDS fragments; a larger one is dropped with a warning (docs/wire_limits.md).
        dds_max_sample_bytes: f64 = 1048576.0, "dds.max_sample_bytes", "an integer in 65536..=1073741824", |v| whole_in(v, 65536.0, 1073741824.0);
        /// Bytes of all unfinished fragment reassemblies of the node; a fragmented sample that does not fit is dropped until others finish or expire.
        dds_max_reassembly_bytes: f64 = 8388608.0, "dds.max_reassembly_bytes", "an integer in 65536..=4294967296", |v| whole_in(v, 65536.0, 4294967296.0);
        /// Remote DDS participants the node keeps; an announcement of one more is ignored (logged once a second) until one leaves.
        dds_max_remote_participants: f64 = 256.0, "dds.max_remote_participants", "an integer in 1..=100000", |v| whole_in(v, 1.0, 100000.0);
        /// Readers and writers kept of one remote participant; a further announcement of it is ignored.
        dds_max_endpoints_per_participant: f64 = 1024.0, "dds.max_endpoints_per_participant", "an integer in 1..=100000", |v| whole_in(v, 1.0, 100000.0);
    }
}

fn whole_in(v: f64, lo: f64, hi: f64) -> bool {
    (lo..=hi).contains(&v) && v.fract() == 0.0
}

impl CommonParameters {
    /// What remote DDS peers can make this node hold (set before its participant is made).
    pub fn wire_limits(&self) -> ros2_client::dds::rustdds::WireLimits {
        ros2_client::dds::rustdds::WireLimits {
            max_sample_bytes: self.dds_max_sample_bytes as usize,
            max_reassembly_bytes: self.dds_max_reassembly_bytes as usize,
            max_remote_participants: self.dds_max_remote_participants as usize,
            max_endpoints_per_participant: self.dds_max_endpoints_per_participant as usize,
        }
    }

    pub fn task_space(&self) -> TaskSpace {
        TaskSpace::of_kind(self.task)
    }

    fn embedded(
        &self,
    ) -> Result<Option<&'static (&'static str, &'static str, &'static str, &'static str)>, ParamError> {
        let found = ROBOTS.iter().find(|r| r.0 == self.robot);
        if self.urdf_file.is_empty() && found.is_none() {
            let names: Vec<&str> = ROBOTS.iter().map(|r| r.0).collect();
            return Err(ParamError(format!(
                "parameter 'robot' must be one of {names:?} (or set 'urdf_file'), got '{}'",
                self.robot
            )));
        }
        Ok(found)
    }

    /// The kinematic chain from `base_link` to `tip_link` of the configured robot.
    pub fn load_model(&self) -> Result<RobotModel, ParamError> {
        let defaults = self.embedded()?;
        let or = |given: &str, default: &str| if given.is_empty() { default.to_string() } else { given.to_string() };
        let base = or(&self.base_link, defaults.map_or("base_link", |d| d.2));
        let tip = or(&self.tip_link, defaults.map_or("tool0", |d| d.3));
        let model = match defaults {
            Some((_, urdf, _, _)) if self.urdf_file.is_empty() => RobotModel::from_urdf_str(urdf, &base, &tip),
            _ => RobotModel::from_urdf_file(std::path::Path::new(&self.urdf_file), &base, &tip),
        };
        let what = if self.urdf_file.is_empty() { &self.robot } else { &self.urdf_file };
        model.map_err(|e| ParamError(format!("robot model ({what}): {e}")))
    }

    /// The URDF text of the configured robot (for /robot_description).
    pub fn urdf_text(&self) -> Result<String, ParamError> {
        match self.embedded()? {
            Some((_, urdf, _, _)) if self.urdf_file.is_empty() => Ok(urdf.to_string()),
            _ => std::fs::read_to_string(&self.urdf_file)
                .map_err(|e| ParamError(format!("urdf_file '{}': {e}", self.urdf_file))),
        }
    }
}
