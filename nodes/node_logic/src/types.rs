//! The vocabulary the nodes share: a message stamp and the answers about a goal. One place each,
//! so the generator, the action server, send_goal's client and the force goals agree.

/// A reference time stamp as (sec, nanosec), carried through to the output.
pub type Stamp = (i32, u32);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalState {
    Accepted,
    Executing,
    Reached,
    Aborted,
    Rejected,
    Canceled,
}

impl GoalState {
    pub fn name(self) -> &'static str {
        match self {
            GoalState::Accepted => "accepted",
            GoalState::Executing => "executing",
            GoalState::Reached => "reached",
            GoalState::Aborted => "aborted",
            GoalState::Rejected => "rejected",
            GoalState::Canceled => "canceled",
        }
    }
}

/// One answer about a goal: its id (given by the generator, in arrival order), the request's
/// stamp, the state, progress in [0, 1], the measured error (m and rad for poses; rad or m and
/// 0 for joints; NaN when unknown) and the reason of an abort or rejection.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalAnswer {
    pub id: u32,
    pub stamp: Stamp,
    /// The request's tag.
    pub tag: u64,
    pub state: GoalState,
    pub progress: f64,
    pub error: (f64, f64),
    /// The motion's time scale when answered (1: on its planned timeline); on an executing
    /// answer the smallest since the previous one.
    pub time_scale: f64,
    pub reason: String,
    /// Yoshikawa w of the task Jacobian at the measured configuration (NaN on the answers that
    /// start or refuse a goal).
    pub manipulability: f64,
}

impl GoalAnswer {
    /// An answer before any motion: progress 0, no error or w known, time scale `time_scale`.
    pub fn at_start(id: u32, stamp: Stamp, tag: u64, state: GoalState, time_scale: f64, reason: String) -> Self {
        GoalAnswer {
            id,
            stamp,
            tag,
            state,
            progress: 0.0,
            error: (f64::NAN, f64::NAN),
            time_scale,
            reason,
            manipulability: f64::NAN,
        }
    }
}
