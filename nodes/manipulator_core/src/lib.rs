//! `manipulator_core`: the middleware-free mathematics of the suite.
//!
//! Layout follows Pinocchio's split: a constant [`RobotModel`] built once from a URDF, and
//! preallocated workspaces (`*Data`, `*Workspace`) that every algorithm writes into, so that the
//! 1 kHz hot path never touches the heap. The redundancy resolver follows MoveIt Servo's shape:
//! one `step` function, state and command in, joint velocity and a status out.
//!
//! Conventions: twists and Jacobian rows are `[vx, vy, vz, wx, wy, wz]` in the base frame, the
//! linear part taken at the tip origin (the seeds' geometric Jacobian).

pub mod actuator;
pub mod contact;
pub mod dynamics;
pub mod error;
pub mod force;
pub mod joint_control;
pub mod kinematics;
pub mod linalg;
pub mod manipulability;
pub mod model;
pub mod motor;
pub mod payload;
pub mod planning;
pub mod plant;
pub mod redundancy;
pub mod robots;
pub mod seed_examples;
pub mod spatial;
pub mod task;
pub mod trajectory;

pub use error::{ConfigError, PlanError};
pub use kinematics::KinematicsData;
pub use model::{JointKind, ModelError, RobotModel};
pub use spatial::{Frame, Twist, Wrench};
pub use task::TaskSpace;
