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
        /// Rows of the tip twist the primary task controls: pose, position, planar (vx, vy, wz), planar_position (vx, vy) or tool_axis (the position and the tool z axis, for an axisymmetric tool; the roll about it is left to the null space).
        task: TaskKind = TaskKind::Pose, "task";
        /// Run the loop, its timeouts and the stamps on /clock (rosgraph_msgs/Clock, as a simulator publishes it) instead of the host clock; set at start-up.
        use_sim_time: bool = false, "use_sim_time";
        /// SCHED_FIFO priority of the loop thread, an integer 1..=99 (0: normal scheduling).
        realtime_priority: f64 = 0.0, "realtime_priority", "an integer in 0..=99", |v| (0.0..=99.0).contains(&v) && v.fract() == 0.0;
        /// Lock the process's memory (mlockall) so the loop never waits for a page fault.
        lock_memory: bool = false, "lock_memory";
        /// CPUs the loop thread may run on (integers from 0); empty: any.
        cpu_affinity: Vec<f64> = Vec::new(), "cpu_affinity", "integers >= 0", |v| v >= 0.0 && v.fract() == 0.0 && v < 1024.0;
    }
}

impl CommonParameters {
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

    /// [`Self::load_model`] for a node that resolves the task: a task with more rows than the
    /// chain has joints has no solution to track (tool_axis on the planar 3R), so it is refused.
    /// `pose`, the default, only warns: the defaults (the planar 3R, pose) are such a pair, and a
    /// node started with no parameters still runs as it did.
    pub fn load_task_model(&self) -> Result<RobotModel, ParamError> {
        let model = self.load_model()?;
        let (m, n) = (self.task_space().dim(), model.nq());
        if m > n && self.task == TaskKind::Pose {
            log::warn!("task 'pose' has {m} rows but the chain has {n} joints: set 'task' to one of at most {n} rows (planar_position for the planar 3R)");
        } else if m > n {
            return Err(ParamError(format!(
                "parameter 'task' is '{}', of {m} rows, but the chain has {n} joints: choose a task of at most {n} rows",
                crate::declare::choice_name(&self.task)
            )));
        }
        Ok(model)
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
