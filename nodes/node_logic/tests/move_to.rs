//! The MoveTo action's bookkeeping against the action protocol: responses, feedback, results,
//! statuses, cancel's four selection rules and return codes, preemption, the result timeout.

use node_logic::move_to::*;
use node_logic::types::{GoalAnswer, GoalState};

fn answer(tag: u64, id: u32, state: GoalState, reason: &str) -> GoalAnswer {
    GoalAnswer {
        id,
        stamp: (0, 0),
        tag,
        state,
        progress: 0.5,
        error: (0.001, 0.002),
        time_scale: 1.0,
        reason: reason.into(),
        manipulability: 0.3,
    }
}

fn uuid(b: u8) -> GoalUuid {
    [b; 16]
}

#[test]
fn a_goal_is_answered_fed_back_and_its_result_served() {
    let mut t = MoveToGoals::new(900.0);
    let tag = t.new_goal(uuid(1), 10.0, (100, 0)).unwrap();
    assert_eq!(t.new_goal(uuid(1), 10.0, (100, 0)), None, "a goal id in use is refused");
    assert_eq!(t.result(&uuid(1)), ResultAnswer::Pending);
    let u = t.on_answer(10.0, &answer(tag, 7, GoalState::Accepted, ""));
    assert_eq!(u, Some(Update::Respond { uuid: uuid(1), accepted: true }));
    assert!(t.take_changed());
    assert_eq!(t.statuses().collect::<Vec<_>>(), vec![(uuid(1), (100, 0), ActionStatus::Executing)]);
    assert_eq!(t.on_answer(10.5, &answer(tag, 7, GoalState::Executing, "")), Some(Update::Feedback { uuid: uuid(1) }));
    assert!(!t.take_changed(), "feedback changes no status");
    assert_eq!(t.on_answer(11.25, &answer(tag, 7, GoalState::Reached, "")), Some(Update::Ended { uuid: uuid(1) }));
    let ResultAnswer::Ready(status, o) = t.result(&uuid(1)) else { panic!() };
    assert_eq!(
        (status, o.state, o.goal_id, o.error, o.elapsed),
        (ActionStatus::Succeeded, GoalState::Reached, 7, (0.001, 0.002), 1.25)
    );
    // A late duplicate end changes nothing; topic goals (tag 0) are not the table's.
    assert_eq!(t.on_answer(12.0, &answer(tag, 7, GoalState::Aborted, "x")), None);
    assert_eq!(t.on_answer(12.0, &answer(0, 8, GoalState::Accepted, "")), None);
}

#[test]
fn a_rejected_goal_is_refused_and_its_reason_served() {
    let mut t = MoveToGoals::new(900.0);
    let tag = t.new_goal(uuid(2), 1.0, (1, 0)).unwrap();
    let u = t.on_answer(1.0, &answer(tag, 3, GoalState::Rejected, "frame_id 'world' is not the base link"));
    assert_eq!(u, Some(Update::Respond { uuid: uuid(2), accepted: false }));
    let ResultAnswer::Ready(status, o) = t.result(&uuid(2)) else { panic!() };
    assert_eq!((status, o.state), (ActionStatus::Unknown, GoalState::Rejected));
    assert!(o.reason.contains("world"));
    assert_eq!(t.statuses().count(), 0, "never an action goal: not in the status array");
    assert_eq!(t.cancel(&uuid(2), None, Some(3)).code, CANCEL_ERROR_UNKNOWN_GOAL_ID);
}

#[test]
fn cancel_follows_the_protocols_selection_and_return_codes() {
    let mut t = MoveToGoals::new(900.0);
    let a = t.new_goal(uuid(1), 0.0, (10, 0)).unwrap();
    t.on_answer(0.0, &answer(a, 1, GoalState::Accepted, ""));
    // Preempted by the next goal: aborted.
    let b = t.new_goal(uuid(2), 1.0, (11, 0)).unwrap();
    assert_eq!(
        t.on_answer(1.0, &answer(a, 1, GoalState::Aborted, "preempted by goal 2")),
        Some(Update::Ended { uuid: uuid(1) })
    );
    t.on_answer(1.0, &answer(b, 2, GoalState::Accepted, ""));
    t.take_changed();
    assert_eq!(t.cancel(&uuid(9), None, Some(2)).code, CANCEL_ERROR_UNKNOWN_GOAL_ID);
    assert_eq!(t.cancel(&uuid(1), None, Some(2)).code, CANCEL_ERROR_GOAL_TERMINATED);
    assert!(!t.take_changed());
    // All goals accepted at or before (10, 5): only the ended one, so nothing to cancel.
    assert_eq!(t.cancel(&[0; 16], Some((10, 5)), Some(2)).code, CANCEL_ERROR_REJECTED);
    // Before (11, 0) includes the running one.
    let c = t.cancel(&[0; 16], Some((11, 0)), Some(2));
    assert_eq!((c.code, c.cancel_id, c.canceling), (CANCEL_ERROR_NONE, Some(2), vec![(uuid(2), (11, 0))]));
    assert!(t.take_changed());
    assert_eq!(t.statuses().last(), Some((uuid(2), (11, 0), ActionStatus::Canceling)));
    // Asked again while canceling: still listed, no new cancel for the generator.
    let c = t.cancel(&[0; 16], None, Some(2));
    assert_eq!((c.code, c.cancel_id, c.canceling.len()), (CANCEL_ERROR_NONE, None, 1));
    t.on_answer(1.2, &answer(b, 2, GoalState::Canceled, "at rest on the path at progress 0.4"));
    let ResultAnswer::Ready(status, o) = t.result(&uuid(2)) else { panic!() };
    assert_eq!((status, o.state), (ActionStatus::Canceled, GoalState::Canceled));
    assert_eq!(t.cancel(&[0; 16], None, None).code, CANCEL_ERROR_REJECTED, "nothing left running");
    // A goal that is not the generator's running one is not canceled (it cannot be running).
    let d = t.new_goal(uuid(3), 2.0, (12, 0)).unwrap();
    t.on_answer(2.0, &answer(d, 4, GoalState::Accepted, ""));
    assert_eq!(t.cancel(&uuid(3), None, Some(5)).code, CANCEL_ERROR_REJECTED);
    assert_eq!(t.cancel(&uuid(3), None, Some(4)).cancel_id, Some(4));
}

#[test]
fn ended_goals_are_forgotten_after_the_result_timeout_and_beyond_the_cap() {
    let mut t = MoveToGoals::new(10.0);
    let a = t.new_goal(uuid(1), 0.0, (1, 0)).unwrap();
    t.on_answer(0.0, &answer(a, 1, GoalState::Accepted, ""));
    t.on_answer(1.0, &answer(a, 1, GoalState::Reached, ""));
    t.expire(11.0);
    assert!(matches!(t.result(&uuid(1)), ResultAnswer::Ready(..)), "kept for 10 s after its end");
    t.expire(11.5);
    assert_eq!(t.result(&uuid(1)), ResultAnswer::Unknown);
    for i in 0..(MAX_ENDED as u64 + 10) {
        let mut u = [0u8; 16];
        u[..8].copy_from_slice(&i.to_le_bytes());
        u[15] = 1;
        let tag = t.new_goal(u, 20.0, (2, 0)).unwrap();
        t.on_answer(20.0, &answer(tag, i as u32, GoalState::Rejected, "no"));
    }
    t.expire(20.0);
    assert_eq!(t.len(), MAX_ENDED);
}
