//! The generator's parameters, declared once.

use manipulator_core::planning::MotionLimits;
use manipulator_core::trajectory::Profile;
use node_logic::status::{FEEDBACK_PERIOD, STATUS_RATE_HZ};
use node_logic::trajectory_generator::GeneratorParams;
use suite_ros::declare::Live;
use suite_ros::robot::CommonParameters;

suite_ros::parameters! {
    /// The trajectory generator's parameters.
    pub struct GeneratorParameters {
        /// Reference rate (Hz).
        rate_hz: f64 = 1000.0, "rate_hz", "in (0, 10000]", |v| v > 0.0 && v <= 10000.0;
        /// Loop rate while no goal runs and none is being planned (Hz; 0 or rate_hz and above: every cycle). A goal then waits at most one such period before it is planned.
        idle_rate_hz: f64 = 100.0, "idle_rate_hz", ">= 0 (Hz)", |v| v >= 0.0;
        /// Fixed duration of every goal that gives none (s); 0 derives it from the limits.
        duration: Live<f64> = 0.0, "duration", ">= 0 (s)", |v| v >= 0.0;
        /// Shortest derived duration (s).
        min_duration: Live<f64> = 0.5, "min_duration", "> 0 (s)", |v| v > 0.0;
        /// Peak tip speed (m/s); a goal whose fixed duration needs more is rejected.
        max_linear_speed: Live<f64> = 0.25, "max_linear_speed", "> 0 (m/s)", |v| v > 0.0;
        /// Peak tip angular speed (rad/s), likewise.
        max_angular_speed: Live<f64> = 1.0, "max_angular_speed", "> 0 (rad/s)", |v| v > 0.0;
        /// Peak tip acceleration (m/s²), likewise.
        max_linear_acceleration: Live<f64> = 1.0, "max_linear_acceleration", "> 0 (m/s²)", |v| v > 0.0;
        /// Peak tip angular acceleration (rad/s²), likewise.
        max_angular_acceleration: Live<f64> = 4.0, "max_angular_acceleration", "> 0 (rad/s²)", |v| v > 0.0;
        /// Share of the URDF joint speed a derived joint goal uses at its peak (a fixed duration may use all of it).
        joint_speed_fraction: Live<f64> = 0.5, "joint_speed_fraction", "in (0, 1]", |v| v > 0.0 && v <= 1.0;
        /// Peak joint acceleration of joint goals (rad/s²).
        max_joint_acceleration: Live<f64> = 5.0, "max_joint_acceleration", "> 0 (rad/s²)", |v| v > 0.0;
        /// A pose goal is reached when the tip is this close on the task's position rows (m).
        position_tolerance: Live<f64> = 0.001, "position_tolerance", "> 0 (m)", |v| v > 0.0;
        /// ... and this close on its orientation rows (rad).
        orientation_tolerance: Live<f64> = 0.01, "orientation_tolerance", "> 0 (rad)", |v| v > 0.0;
        /// A joint goal is reached when every joint is this close (rad or m).
        joint_tolerance: Live<f64> = 0.001, "joint_tolerance", "> 0 (rad)", |v| v > 0.0;
        /// Seconds after the planned end before a goal not within tolerance is aborted.
        settle_timeout: Live<f64> = 3.0, "settle_timeout", "> 0 (s)", |v| v > 0.0;
        /// Seconds without joint_states before a goal is aborted.
        state_timeout: Live<f64> = 0.5, "state_timeout", "> 0 (s)", |v| v > 0.0;
        /// joint_states are asked for at most once per this (s): the generator needs the measured arm for starts, settling and watchdogs, not each servo period (DDS TIME_BASED_FILTER, which the suite's servo honours; 0: every sample).
        state_sample_period: f64 = 0.01, "state_sample_period", "in [0, 0.1] (s)", |v| (0.0..=0.1).contains(&v);
        /// Seconds without controller_status before a goal is aborted and new ones rejected; 0: do not watch.
        controller_timeout: Live<f64> = 0.5, "controller_timeout", ">= 0 (s)", |v| v >= 0.0;
        /// Reject Cartesian goals that no configuration inside the joint limits reaches.
        check_reachability: Live<bool> = true, "check_reachability";
        /// The time law of Cartesian goals: quintic (rest to rest, the acceleration continuous) or cubic (seed 000 §5.2's examples, y0·(1 − 3t² + 2t³): the acceleration jumps at both ends); joint goals are quintic.
        cartesian_profile: Profile = Profile::Quintic, "cartesian_profile";
        /// Largest rate of change of the motion's time scale (1/s) when it follows the controller's time_scale.
        time_scale_rate: Live<f64> = 5.0, "time_scale_rate", "> 0 (1/s)", |v| v > 0.0;
    }
}

impl GeneratorParameters {
    pub fn logic(&self, common: &CommonParameters) -> GeneratorParams {
        GeneratorParams {
            task: common.task_space(),
            limits: MotionLimits {
                duration: self.duration.0,
                min_duration: self.min_duration.0,
                max_linear_speed: self.max_linear_speed.0,
                max_angular_speed: self.max_angular_speed.0,
                max_linear_acceleration: self.max_linear_acceleration.0,
                max_angular_acceleration: self.max_angular_acceleration.0,
                joint_speed_fraction: self.joint_speed_fraction.0,
                max_joint_acceleration: self.max_joint_acceleration.0,
                profile: self.cartesian_profile,
            },
            position_tolerance: self.position_tolerance.0,
            orientation_tolerance: self.orientation_tolerance.0,
            joint_tolerance: self.joint_tolerance.0,
            settle_timeout: self.settle_timeout.0,
            state_timeout: self.state_timeout.0,
            controller_timeout: self.controller_timeout.0,
            check_reachability: self.check_reachability.0,
            status_rate_hz: STATUS_RATE_HZ,
            feedback_period: FEEDBACK_PERIOD,
            time_scale_rate: self.time_scale_rate.0,
        }
    }
}
