//! The QoS of each kind of topic the suite reads or writes (docs/interfaces.md has the table).

use ros2_client::QosProfile;

/// QoS for 1 kHz streams read by our own loops: only the newest sample matters.
pub fn stream_qos() -> QosProfile {
    QosProfile::subscription_default()
}

/// QoS of the 1 kHz streams we publish (joint_states, references, motor signals): reliable,
/// keep last 10, since rclpy tools read them with the default (reliable) QoS.
pub fn stream_pub_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 })
}

/// QoS of services (rmw_qos_profile_services_default): reliable, volatile, keep last 10.
pub fn service_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 })
}

/// QoS of latched topics (/robot_description): reliable, transient local, keep last 1, as
/// robot_state_publisher offers it, so a reader that joins late still gets the value.
pub fn latched_qos() -> QosProfile {
    QosProfile::publisher_default()
        .durability(ros2_client::qos::Durability::TransientLocal)
        .history(ros2_client::qos::History::KeepLast { depth: 1 })
}

/// QoS for messages that must not be lost (goals, status): reliable, keep last 50.
pub fn reliable_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 50 })
}

/// QoS of goals and their answers: reliable, keep last 5000, so a burst of thousands of goals
/// (or a machine stall while they arrive) loses none before the generator takes them.
pub fn goal_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 5000 })
}

/// QoS of goal_status: reliable, keep last 1000 (answers to a burst of goals wait for the
/// acknowledgement of a slow reader; deeper would only hold memory).
pub fn answer_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 1000 })
}

/// A QoS profile in words, as docs/interfaces.md's generated table shows it: reliability,
/// durability, history, then any deadline, lifespan or liveliness lease.
pub fn describe(q: &QosProfile) -> String {
    use ros2_client::qos::{Durability, History, Reliability};
    let mut s = String::from(match q.reliability {
        Reliability::BestEffort => "best effort",
        Reliability::Reliable { .. } => "reliable",
    });
    s += match q.durability {
        Durability::Volatile => ", volatile",
        Durability::TransientLocal => ", transient local",
    };
    match q.history {
        History::KeepLast { depth } => s += &format!(", keep last {depth}"),
        History::KeepAll => s += ", keep all",
    }
    for (what, d) in [("deadline", q.deadline), ("lifespan", q.lifespan), ("liveliness lease", q.liveliness_lease)] {
        if let Some(d) = d {
            s += &format!(", {what} {} s", d.as_secs_f64());
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_in_words() {
        assert_eq!(describe(&stream_qos()), "best effort, volatile, keep last 1");
        assert_eq!(describe(&latched_qos()), "reliable, transient local, keep last 1");
        assert_eq!(describe(&goal_qos()), "reliable, volatile, keep last 5000");
        let q = reliable_qos().deadline(Some(std::time::Duration::from_millis(250)));
        assert_eq!(describe(&q), "reliable, volatile, keep last 50, deadline 0.25 s");
    }
}
