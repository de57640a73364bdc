//! The MoveTo action's bookkeeping on plain data, as the ROS 2 action protocol (rcl_action's
//! goal state machine, action_msgs) defines it: which goals exist, their action status, their
//! results, and what a cancel request covers. The trajectory generator does the motion; this
//! table turns its answers (through each goal's tag) into the action's responses, feedback,
//! status array and results. The node wires the DDS side.
//!
//! - A goal the generator rejects is refused in the goal response (accepted = false); its
//!   result, with the reason, is still served to a client that asks (status unknown, outcome
//!   rejected), since the protocol's goal response has no room for a reason.
//! - A goal preempted by a newer one (from the action or a goal topic) ends aborted.
//! - Ended goals are kept `result_timeout` seconds (as rcl_action's result_timeout), then
//!   forgotten; at most `MAX_ENDED` are kept.

use crate::types::Stamp;
use crate::types::{GoalAnswer, GoalState};

pub type GoalUuid = [u8; 16];

/// action_msgs/GoalStatus codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionStatus {
    Unknown = 0,
    Accepted = 1,
    Executing = 2,
    Canceling = 3,
    Succeeded = 4,
    Canceled = 5,
    Aborted = 6,
}

impl ActionStatus {
    fn ended(self) -> bool {
        matches!(self, ActionStatus::Succeeded | ActionStatus::Canceled | ActionStatus::Aborted)
    }
}

/// action_msgs/CancelGoal return codes.
pub const CANCEL_ERROR_NONE: i8 = 0;
pub const CANCEL_ERROR_REJECTED: i8 = 1;
pub const CANCEL_ERROR_UNKNOWN_GOAL_ID: i8 = 2;
pub const CANCEL_ERROR_GOAL_TERMINATED: i8 = 3;

/// Ended goals kept at most (the oldest are forgotten first).
pub const MAX_ENDED: usize = 64;

/// A goal's end, for its result.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub state: GoalState,
    /// The generator's goal id (0 if it never got one).
    pub goal_id: u32,
    pub error: (f64, f64),
    /// Seconds from acceptance to the end.
    pub elapsed: f64,
    pub reason: String,
}

/// What the node does after an answer of the generator.
#[derive(Debug, Clone, PartialEq)]
pub enum Update {
    /// Send the goal response.
    Respond { uuid: GoalUuid, accepted: bool },
    /// Publish feedback.
    Feedback { uuid: GoalUuid },
    /// The goal ended: answer its waiting result requests.
    Ended { uuid: GoalUuid },
}

/// The answer to a result request.
#[derive(Debug, Clone, PartialEq)]
pub enum ResultAnswer {
    Ready(ActionStatus, Outcome),
    /// The goal runs: answer when it ends.
    Pending,
    Unknown,
}

/// The answer to a cancel request.
#[derive(Debug, Clone, PartialEq)]
pub struct CancelAnswer {
    pub code: i8,
    /// The goals now canceling, with their acceptance stamps.
    pub canceling: Vec<(GoalUuid, Stamp)>,
    /// The generator goal to cancel.
    pub cancel_id: Option<u32>,
}

#[derive(Debug, Clone)]
struct Entry {
    uuid: GoalUuid,
    tag: u64,
    id: u32,
    status: ActionStatus,
    /// Node time and wall stamp of the request.
    received: f64,
    stamp: Stamp,
    /// Refused by the generator (no action status; the result says why).
    refused: bool,
    outcome: Option<Outcome>,
    ended_at: f64,
}

#[derive(Debug)]
pub struct MoveToGoals {
    entries: Vec<Entry>,
    next_tag: u64,
    result_timeout: f64,
    changed: bool,
}

impl MoveToGoals {
    pub fn new(result_timeout: f64) -> Self {
        MoveToGoals { entries: Vec::new(), next_tag: 1, result_timeout, changed: false }
    }

    /// A goal request arrived at node time `now`, wall stamp `stamp`: the tag to give its
    /// GoalRequest. A uuid already known is a client error: `None` (refuse it).
    pub fn new_goal(&mut self, uuid: GoalUuid, now: f64, stamp: Stamp) -> Option<u64> {
        if self.entries.iter().any(|e| e.uuid == uuid) {
            return None;
        }
        let tag = self.next_tag;
        self.next_tag += 1;
        self.entries.push(Entry {
            uuid,
            tag,
            id: 0,
            status: ActionStatus::Unknown,
            received: now,
            stamp,
            refused: false,
            outcome: None,
            ended_at: f64::INFINITY,
        });
        Some(tag)
    }

    /// An answer of the generator; `None` if it is not about an action goal.
    pub fn on_answer(&mut self, now: f64, a: &GoalAnswer) -> Option<Update> {
        if a.tag == 0 {
            return None;
        }
        let e = self.entries.iter_mut().find(|e| e.tag == a.tag)?;
        let outcome = |e: &Entry| Outcome {
            state: a.state,
            goal_id: a.id,
            error: a.error,
            elapsed: now - e.received,
            reason: a.reason.clone(),
        };
        match a.state {
            GoalState::Accepted => {
                e.id = a.id;
                e.status = ActionStatus::Executing;
                self.changed = true;
                Some(Update::Respond { uuid: e.uuid, accepted: true })
            }
            GoalState::Rejected => {
                e.id = a.id;
                e.refused = true;
                e.outcome = Some(outcome(e));
                e.ended_at = now;
                Some(Update::Respond { uuid: e.uuid, accepted: false })
            }
            GoalState::Executing => (!e.status.ended()).then_some(Update::Feedback { uuid: e.uuid }),
            GoalState::Reached | GoalState::Aborted | GoalState::Canceled => {
                if e.status.ended() {
                    return None;
                }
                e.status = match a.state {
                    GoalState::Reached => ActionStatus::Succeeded,
                    GoalState::Canceled => ActionStatus::Canceled,
                    _ => ActionStatus::Aborted,
                };
                e.outcome = Some(outcome(e));
                e.ended_at = now;
                self.changed = true;
                Some(Update::Ended { uuid: e.uuid })
            }
        }
    }

    pub fn result(&self, uuid: &GoalUuid) -> ResultAnswer {
        match self.entries.iter().find(|e| &e.uuid == uuid) {
            None => ResultAnswer::Unknown,
            Some(e) => match &e.outcome {
                Some(o) => ResultAnswer::Ready(if e.refused { ActionStatus::Unknown } else { e.status }, o.clone()),
                None => ResultAnswer::Pending,
            },
        }
    }

    /// A cancel request: `uuid` all zero with `before` None cancels every goal; with `before`,
    /// every goal accepted at or before it; a uuid cancels that goal (and, with `before`, those
    /// accepted at or before it too). `active` is the generator's running goal.
    pub fn cancel(&mut self, uuid: &GoalUuid, before: Option<Stamp>, active: Option<u32>) -> CancelAnswer {
        let all = uuid.iter().all(|b| *b == 0);
        let named = (!all).then(|| self.entries.iter().find(|e| &e.uuid == uuid && !e.refused));
        if let Some(None) = named {
            return CancelAnswer { code: CANCEL_ERROR_UNKNOWN_GOAL_ID, canceling: vec![], cancel_id: None };
        }
        let mut answer = CancelAnswer { code: CANCEL_ERROR_NONE, canceling: vec![], cancel_id: None };
        let mut ended_named = false;
        for e in self.entries.iter_mut().filter(|e| !e.refused) {
            let chosen = (all && before.is_none()) || &e.uuid == uuid || before.is_some_and(|b| e.stamp <= b);
            if !chosen {
                continue;
            }
            let running = matches!(e.status, ActionStatus::Executing | ActionStatus::Accepted);
            if running && active == Some(e.id) {
                e.status = ActionStatus::Canceling;
                answer.cancel_id = Some(e.id);
                answer.canceling.push((e.uuid, e.stamp));
                self.changed = true;
            } else if e.status == ActionStatus::Canceling {
                answer.canceling.push((e.uuid, e.stamp));
            } else if &e.uuid == uuid && e.status.ended() {
                ended_named = true;
            }
        }
        if answer.canceling.is_empty() {
            answer.code = if ended_named { CANCEL_ERROR_GOAL_TERMINATED } else { CANCEL_ERROR_REJECTED };
        }
        answer
    }

    /// The action status of every goal that has one (for the status topic), oldest first.
    pub fn statuses(&self) -> impl Iterator<Item = (GoalUuid, Stamp, ActionStatus)> + '_ {
        self.entries
            .iter()
            .filter(|e| !e.refused && e.status != ActionStatus::Unknown)
            .map(|e| (e.uuid, e.stamp, e.status))
    }

    /// Whether a status changed since the last call.
    pub fn take_changed(&mut self) -> bool {
        std::mem::take(&mut self.changed)
    }

    /// Forgets ended goals older than the result timeout, and the oldest beyond `MAX_ENDED`.
    pub fn expire(&mut self, now: f64) {
        let before = self.entries.len();
        self.entries.retain(|e| now - e.ended_at <= self.result_timeout);
        let ended = self.entries.iter().filter(|e| e.ended_at.is_finite()).count();
        let mut drop = ended.saturating_sub(MAX_ENDED);
        self.entries.retain(|e| {
            let gone = drop > 0 && e.ended_at.is_finite();
            drop -= gone as usize;
            !gone
        });
        if self.entries.len() != before {
            self.changed = true;
        }
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}
