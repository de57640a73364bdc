//! The monitor's parameters, declared once.

use suite_ros::declare::Live;

suite_ros::parameters! {
    /// The manipulability monitor's parameters.
    pub struct MonitorParameters {
        /// Publication rate (Hz).
        rate_hz: f64 = 100.0, "rate_hz", "in (0, 10000]", |v| v > 0.0 && v <= 10000.0;
        /// Warn, and report near singularity on monitor_status, when Yoshikawa's w falls below this.
        warn_threshold: Live<f64> = 0.01, "warn_threshold", ">= 0", |v| v >= 0.0;
        /// Seconds without joint_states before monitor_status says stale input.
        state_timeout: f64 = 0.5, "state_timeout", "> 0 (s)", |v| v > 0.0;
        /// joint_states are asked for at most once per this (s): about one a cycle at the default rate (DDS TIME_BASED_FILTER, which the suite's servo honours; 0: every sample).
        state_sample_period: f64 = 0.009, "state_sample_period", "in [0, 0.1] (s)", |v| (0.0..=0.1).contains(&v);
    }
}
