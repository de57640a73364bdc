//! The core's typed errors for configurations and plans (the model has [`crate::ModelError`],
//! trajectories [`crate::trajectory::TrajectoryError`]). Each displays the sentence the nodes
//! log and answer goals with.

use std::fmt;

use crate::trajectory::TrajectoryError;

/// Why a configuration (gains, motor data, tasks, initial state) cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigError {
    /// `what` must be `rule`; `value` is what was given.
    OutOfRange { what: String, rule: &'static str, value: String },
    /// `what` needs `expected` values, `got` were given.
    WrongLength { what: String, expected: usize, got: usize },
    /// No item `index` of `what` exists.
    NoSuch { what: &'static str, index: usize },
    /// The seed's PD design needs a negative KD: ωn is below what the motor's own damping gives.
    BelowMotorDamping { wn: f64, kd: f64 },
    /// An error in the data of one joint.
    Joint { joint: String, error: Box<ConfigError> },
}

impl ConfigError {
    pub fn range(what: impl Into<String>, rule: &'static str, value: impl fmt::Debug) -> ConfigError {
        ConfigError::OutOfRange { what: what.into(), rule, value: format!("{value:?}") }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::OutOfRange { what, rule, value } => write!(f, "{what} must be {rule}, got {value}"),
            ConfigError::WrongLength { what, expected, got } => write!(f, "{what} needs {expected} values, got {got}"),
            ConfigError::NoSuch { what, index } => write!(f, "no {what} {index}"),
            ConfigError::BelowMotorDamping { wn, kd } => write!(
                f,
                "ωn = {wn} is below what the motor's own damping gives (KD would be {kd:.4} < 0): raise ωn or ξ"
            ),
            ConfigError::Joint { joint, error } => write!(f, "joint '{joint}': {error}"),
        }
    }
}

impl std::error::Error for ConfigError {}

/// Why a goal cannot be planned within the limits.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanError {
    /// A fixed `duration` needs more than `limit` allows; `needed` would do.
    TooFast {
        limit: String,
        duration: f64,
        needed: f64,
    },
    /// Stretching time found no duration within the limits: the start state alone breaks `limit`.
    NoDuration {
        limit: String,
    },
    /// The goal has `expected` joint values, not the given number.
    WrongLength {
        expected: usize,
    },
    /// A joint goal outside its position limits.
    OutsideJointLimits {
        joint: String,
        value: f64,
        lower: f64,
        upper: f64,
    },
    /// A pose goal beyond the reach bound.
    OutsideWorkspace {
        distance: f64,
        reach: f64,
    },
    Trajectory(TrajectoryError),
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlanError::TooFast { limit, duration, needed } => {
                write!(f, "too fast for the limits: {limit} in {duration} s; at least {needed:.3} s needed")
            }
            PlanError::NoDuration { limit } => {
                write!(f, "no duration keeps the motion within the limits (the start state already needs {limit})")
            }
            PlanError::WrongLength { expected } => write!(f, "joint goal needs {expected} values"),
            PlanError::OutsideJointLimits { joint, value, lower, upper } => {
                write!(f, "joint '{joint}' goal {value:.4} is outside its limits [{lower:.4}, {upper:.4}]")
            }
            PlanError::OutsideWorkspace { distance, reach } => {
                write!(f, "goal is outside the workspace: {distance:.3} m from the first joint, reach {reach:.3} m")
            }
            PlanError::Trajectory(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for PlanError {}

impl From<TrajectoryError> for PlanError {
    fn from(e: TrajectoryError) -> PlanError {
        PlanError::Trajectory(e)
    }
}
