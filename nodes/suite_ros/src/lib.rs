//! The ROS 2 plumbing every node of the suite shares, written once: the `--ros-args` command
//! line, ROS 2 parameter files, remapping and namespaces, `ROS_DOMAIN_ID`, logging to stderr and
//! `/rosout`, and a fixed-rate loop. ros2-client does not parse any of these itself.

pub mod action;
pub mod actuator;
pub mod args;
pub mod clock;
pub mod convert;
pub mod declare;
pub mod io;
pub mod logging;
pub mod memory;
pub mod node;
pub mod param_services;
pub mod params;
pub mod qos;
pub mod realtime;
pub mod robot;
pub mod security;
pub mod status;

pub use args::RosArgs;
pub use declare::{Declaration, PerJoint};
pub use node::SuiteNode;
pub use params::{ParamError, Params};

/// Prints a start-up error naming its cause and exits non-zero (ROS tools read exit codes).
/// A stderr nobody reads any more does not change the exit code (eprintln! would panic: 101).
pub fn fail(msg: impl std::fmt::Display) -> ! {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "error: {msg}");
    log::logger().flush();
    std::process::exit(2)
}
