//! What the MoveTo action's server (trajectory_generator) and client (send_goal) share: the
//! action's name and type, its QoS as rclcpp_action sets it, and conversions of goal ids and
//! stamps between ros2-client's types and the logic's plain ones.

use manipulator_msgs::manipulator_msgs::{move_to_type, MoveToFeedback, MoveToGoal, MoveToResult};
use node_logic::move_to::GoalUuid;
use node_logic::types::Stamp;
use ros2_client::action::{ActionClientQosPolicies, ActionServerQosPolicies};
use ros2_client::action_msgs::{CancelGoalRequest, GoalId, GoalInfo};
use ros2_client::qos::{Durability, History, QosProfile};
use ros2_client::service::ServiceMapping;
use ros2_client::{ActionClient, ActionServer};

use crate::SuiteNode;

/// The action's default (relative) name: `move_to` under the node's namespace.
pub const MOVE_TO: &str = "move_to";

pub type MoveToServer = ActionServer<MoveToGoal, MoveToResult, MoveToFeedback>;
pub type MoveToClient = ActionClient<MoveToGoal, MoveToResult, MoveToFeedback>;

/// Services and feedback: reliable, volatile, keep last 10 (rmw_qos_profile_services_default and
/// the default publisher profile); status: reliable, transient local, keep last 1
/// (rcl_action_qos_profile_status_default), so a client that joins late sees the goals' states.
fn qos() -> (QosProfile, QosProfile) {
    let services = crate::qos::service_qos();
    let status = services.clone().durability(Durability::TransientLocal).history(History::KeepLast { depth: 1 });
    (services, status)
}

pub fn server(node: &mut SuiteNode, name: &str) -> Result<MoveToServer, String> {
    let (s, status) = qos();
    let qos = ActionServerQosPolicies {
        goal_service: s.clone(),
        result_service: s.clone(),
        cancel_service: s.clone(),
        feedback_publisher: s,
        status_publisher: status,
    };
    let n = node.name(name)?;
    node.node
        .create_action_server(ServiceMapping::Enhanced, &n, &move_to_type(), qos)
        .map_err(|e| format!("cannot serve action '{name}': {e:?}"))
}

pub fn client(node: &mut SuiteNode, name: &str) -> Result<MoveToClient, String> {
    let (s, status) = qos();
    let qos = ActionClientQosPolicies {
        goal_service: s.clone(),
        result_service: s.clone(),
        cancel_service: s.clone(),
        feedback_subscription: s,
        status_subscription: status,
    };
    let n = node.name(name)?;
    node.node
        .create_action_client(ServiceMapping::Enhanced, &n, &move_to_type(), qos)
        .map_err(|e| format!("cannot use action '{name}': {e:?}"))
}

pub fn uuid(id: &GoalId) -> GoalUuid {
    *id.uuid.as_bytes()
}

pub fn goal_id(uuid: &GoalUuid) -> GoalId {
    GoalId { uuid: uuid::Uuid::from_bytes(*uuid) }
}

pub fn stamp(t: ros2_client::builtin_interfaces::Time) -> Stamp {
    let n = t.to_nanos();
    (n.div_euclid(1_000_000_000) as i32, n.rem_euclid(1_000_000_000) as u32)
}

pub fn time(s: Stamp) -> ros2_client::builtin_interfaces::Time {
    ros2_client::builtin_interfaces::Time::new(s.0, s.1)
}

/// The goal a cancel request names and its stamp (`None` when zero). ros2-client 0.12 keeps the
/// request's field private to the crate, so it is read back through the request's own CDR form
/// (the same bytes the client sent).
pub fn cancel_target(req: &CancelGoalRequest) -> Result<(GoalUuid, Option<Stamp>), String> {
    let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(req).map_err(|e| format!("{e:?}"))?;
    let (info, _) =
        cdr_encoding::from_bytes::<GoalInfo, byteorder::LittleEndian>(&bytes).map_err(|e| format!("{e:?}"))?;
    let s = stamp(info.stamp);
    Ok((uuid(&info.goal_id), (s != (0, 0)).then_some(s)))
}
