//! `node_logic`: what each node of the suite does, without the middleware (MoveIt Servo's shape:
//! the logic in a struct with one `step`, the node around it only wiring).
//!
//! Every struct is built once from the model and its parameters and stepped by the node's loop as
//! `step(now, inputs) -> outputs`: `now` is the node's monotonic time in seconds, passed in, so the
//! tests drive it with a fake clock. Inputs are already decoded into joint order (a message that
//! could not be decoded arrives as `Err(reason)`, so the logic reports it); outputs are plain
//! slices and a [`status::Status`] when one is due.

pub mod hybrid_force;
pub mod joint_servo;
pub mod kinematic_controller;
pub mod manipulability_monitor;
pub mod move_to;
pub mod status;
pub mod trajectory_generator;
pub mod wrench;

pub use status::{LogThrottle, Status, StatusCode, StatusLatch};
