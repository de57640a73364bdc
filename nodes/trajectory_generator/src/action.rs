//! The MoveTo action on DDS: goals, cancels and result requests in, goal responses, feedback,
//! the status array and results out. What each means is `node_logic::move_to::MoveToGoals`;
//! this is the wiring around it, polled once per cycle of the generator's loop.

use manipulator_msgs::geometry_msgs::PoseStamped;
use manipulator_msgs::manipulator_msgs::{Goal, MoveToFeedback, MoveToGoal, MoveToResult};
use manipulator_msgs::std_msgs::Header;
use node_logic::move_to::{
    ActionStatus, CancelAnswer, GoalUuid, MoveToGoals, Outcome, ResultAnswer, Update, CANCEL_ERROR_REJECTED,
};
use node_logic::trajectory_generator::GoalRequest;
use node_logic::types::Stamp;
use node_logic::types::{GoalAnswer, GoalState};
use ros2_client::action::{GetResultResponse, SendGoalResponse};
use ros2_client::action_msgs::{
    CancelGoalResponse, CancelGoalResponseEnum, GoalInfo, GoalStatus, GoalStatusArray, GoalStatusEnum,
};
use ros2_client::service::request_id::RmwRequestId;
use suite_ros::action::{cancel_target, goal_id, time, uuid, MoveToServer};

/// Requests of each kind taken per poll, so a flood cannot stall the loop.
const PER_CYCLE: usize = 50;
/// The action's requests are read every this many cycles (100 Hz at 1 kHz): an action client
/// waits for a response anyway, and three empty reads a cycle cost the 1 kHz loop CPU.
const POLL_EVERY: u32 = 10;
/// Seconds an ended goal's result stays available: rclpy's long-standing 900 s, not rcl_action's
/// 10 s since Iron (ros2/rcl#1012), so a slow client still gets it; `MAX_ENDED` bounds the memory.
const RESULT_TIMEOUT: f64 = 900.0;

pub struct MoveToAction {
    server: MoveToServer,
    goals: MoveToGoals,
    /// Goal requests waiting for the generator's answer: tag, request, acceptance stamp.
    responses: Vec<(u64, RmwRequestId, Stamp)>,
    /// Result requests waiting for their goal to end.
    results: Vec<(GoalUuid, RmwRequestId)>,
    cycle: u32,
}

fn status_enum(s: ActionStatus) -> GoalStatusEnum {
    match s {
        ActionStatus::Unknown => GoalStatusEnum::Unknown,
        ActionStatus::Accepted => GoalStatusEnum::Accepted,
        ActionStatus::Executing => GoalStatusEnum::Executing,
        ActionStatus::Canceling => GoalStatusEnum::Canceling,
        ActionStatus::Succeeded => GoalStatusEnum::Succeeded,
        ActionStatus::Canceled => GoalStatusEnum::Canceled,
        ActionStatus::Aborted => GoalStatusEnum::Aborted,
    }
}

/// An ended goal's result; its outcome codes are goal_status's (msgs/tests checks they agree).
fn result(o: &Outcome) -> MoveToResult {
    MoveToResult {
        outcome: crate::messages::state_code(o.state),
        goal_id: o.goal_id,
        position_error: o.error.0,
        orientation_error: o.error.1,
        elapsed: o.elapsed,
        reason: o.reason.clone(),
    }
}

/// The action goal as the goal topic's message, decoded the same way.
fn as_goal(g: MoveToGoal) -> Goal {
    let PoseStamped { header, pose } = g.pose;
    Goal {
        header: Header { stamp: Default::default(), frame_id: header.frame_id },
        kind: g.kind,
        pose,
        joint_names: g.joint_names,
        joint_positions: g.joint_positions,
        duration: g.duration,
    }
}

impl MoveToAction {
    pub fn new(server: MoveToServer) -> Self {
        MoveToAction {
            server,
            goals: MoveToGoals::new(RESULT_TIMEOUT),
            responses: Vec::new(),
            results: Vec::new(),
            cycle: 0,
        }
    }

    /// New goals as the generator's requests (appended to `out`); cancel requests answered; the
    /// goal to cancel, if one is running. `active` is the generator's running goal; `wall` is
    /// the cycle's stamp, which the goals accepted now carry.
    pub fn take(
        &mut self,
        now: f64,
        wall: Stamp,
        names: &[&str],
        active: Option<u32>,
        out: &mut Vec<GoalRequest>,
    ) -> Option<u32> {
        self.cycle = self.cycle.wrapping_add(1);
        if self.cycle % POLL_EVERY != 0 {
            return None;
        }
        for _ in 0..PER_CYCLE {
            let Ok(Some((req_id, req))) = self.server.receive_goal() else { break };
            match self.goals.new_goal(uuid(&req.goal_id), now, wall) {
                Some(tag) => {
                    let mut r = crate::messages::goal(names, as_goal(req.goal));
                    r.tag = tag;
                    out.push(r);
                    self.responses.push((tag, req_id, wall));
                }
                None => {
                    log::warn!("MoveTo goal {} refused: its goal id is already in use", req.goal_id.uuid);
                    self.respond(req_id, false, wall);
                }
            }
        }
        let mut cancel = None;
        for _ in 0..PER_CYCLE {
            let Ok(Some((req_id, req))) = self.server.receive_cancel_request() else { break };
            let answer = match cancel_target(&req) {
                Ok((u, before)) => self.goals.cancel(&u, before, active),
                Err(e) => {
                    log::warn!("MoveTo cancel request not readable: {e}");
                    CancelAnswer { code: CANCEL_ERROR_REJECTED, canceling: vec![], cancel_id: None }
                }
            };
            cancel = cancel.or(answer.cancel_id);
            let return_code = match answer.code {
                0 => CancelGoalResponseEnum::None,
                2 => CancelGoalResponseEnum::UnknownGoal,
                3 => CancelGoalResponseEnum::GoalTerminated,
                _ => CancelGoalResponseEnum::Rejected,
            };
            let goals_canceling =
                answer.canceling.iter().map(|(u, s)| GoalInfo { goal_id: goal_id(u), stamp: time(*s) }).collect();
            if let Err(e) =
                self.server.send_cancel_response(req_id, CancelGoalResponse { return_code, goals_canceling })
            {
                log::warn!("MoveTo cancel response not sent: {e:?}");
            }
        }
        for _ in 0..PER_CYCLE {
            let Ok(Some((req_id, req))) = self.server.receive_result_request() else { break };
            let u = uuid(&req.goal_id);
            match self.goals.result(&u) {
                ResultAnswer::Pending => self.results.push((u, req_id)),
                ResultAnswer::Ready(status, o) => self.send_result(req_id, status, &o),
                ResultAnswer::Unknown => {
                    let o = Outcome {
                        state: GoalState::Rejected,
                        goal_id: 0,
                        error: (f64::NAN, f64::NAN),
                        elapsed: 0.0,
                        reason: "unknown goal id (never sent, or forgotten after the result timeout)".into(),
                    };
                    self.send_result(req_id, ActionStatus::Unknown, &o);
                }
            }
        }
        cancel
    }

    /// The generator's answers of this cycle: goal responses, feedback, results, statuses.
    pub fn answered(&mut self, now: f64, answers: &[GoalAnswer]) {
        for a in answers {
            match self.goals.on_answer(now, a) {
                Some(Update::Respond { accepted, .. }) => {
                    if let Some(i) = self.responses.iter().position(|r| r.0 == a.tag) {
                        let (_, req_id, wall) = self.responses.swap_remove(i);
                        self.respond(req_id, accepted, wall);
                    }
                }
                Some(Update::Feedback { uuid }) => {
                    let f = MoveToFeedback {
                        progress: a.progress,
                        time_scale: a.time_scale,
                        position_error: a.error.0,
                        orientation_error: a.error.1,
                        manipulability: a.manipulability,
                    };
                    if let Err(e) = self.server.send_feedback(goal_id(&uuid), f) {
                        log::warn!("MoveTo feedback not sent: {e:?}");
                    }
                }
                Some(Update::Ended { uuid }) => {
                    if let ResultAnswer::Ready(status, o) = self.goals.result(&uuid) {
                        let waiting: Vec<_> = self.results.iter().filter(|(u, _)| *u == uuid).map(|r| r.1).collect();
                        self.results.retain(|(u, _)| *u != uuid);
                        for req_id in waiting {
                            self.send_result(req_id, status, &o);
                        }
                    }
                }
                None => {}
            }
        }
        if self.cycle % POLL_EVERY == 0 {
            self.goals.expire(now);
        }
        if self.goals.take_changed() {
            let status_list = self
                .goals
                .statuses()
                .map(|(u, s, st)| GoalStatus {
                    goal_info: GoalInfo { goal_id: goal_id(&u), stamp: time(s) },
                    status: status_enum(st),
                })
                .collect();
            if let Err(e) = self.server.send_goal_statuses(GoalStatusArray { status_list }) {
                log::warn!("MoveTo status not sent: {e:?}");
            }
        }
    }

    fn respond(&self, req_id: RmwRequestId, accepted: bool, s: Stamp) {
        if let Err(e) = self.server.send_goal_response(req_id, SendGoalResponse { accepted, stamp: time(s) }) {
            log::warn!("MoveTo goal response not sent: {e:?}");
        }
    }

    fn send_result(&self, req_id: RmwRequestId, status: ActionStatus, o: &Outcome) {
        let resp = GetResultResponse { status: status_enum(status), result: result(o) };
        if let Err(e) = self.server.send_result(req_id, resp) {
            log::warn!("MoveTo result not sent: {e:?}");
        }
    }
}
