//! Reading and writing topics: taking samples (malformed ones counted, not fatal) and
//! publishing only while someone listens.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use ros2_client::{Publisher, Subscription};

use crate::node::SuiteNode;

/// Counts samples that failed to deserialise; logged at most once a second (a peer sending
/// garbage at a high rate must not flood the log).
static MALFORMED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
static MALFORMED_LOGGED: std::sync::Mutex<Option<Instant>> = std::sync::Mutex::new(None);

fn malformed(e: &dyn std::fmt::Debug) {
    let count = MALFORMED.fetch_add(1, Ordering::Relaxed) + 1;
    let mut last = MALFORMED_LOGGED.lock().unwrap_or_else(|p| p.into_inner());
    if last.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
        *last = Some(Instant::now());
        log::warn!("dropped a malformed message ({count} so far): {e:?}");
    }
}

/// Undecodable samples dropped so far in this process (logged when the node stops).
pub fn malformed_count() -> u64 {
    MALFORMED.load(Ordering::Relaxed)
}

pub(crate) fn cannot_subscribe(name: &str, e: impl std::fmt::Debug) -> String {
    format!("cannot subscribe '{name}': {e:?}")
}

/// Takes every pending sample of `sub`, keeping the newest valid one; counts read errors.
pub fn take_latest<M>(sub: &Subscription<M>) -> Option<M>
where
    M: 'static + serde::de::DeserializeOwned,
{
    let mut last = None;
    loop {
        match sub.take() {
            Ok(Some((m, _))) => last = Some(m),
            Ok(None) => return last,
            Err(e) => {
                malformed(&e);
                return last;
            }
        }
    }
}

/// Takes every pending sample of `sub` in arrival order (for goals: none may be skipped).
pub fn take_all<M>(sub: &Subscription<M>, out: &mut Vec<M>, max: usize)
where
    M: 'static + serde::de::DeserializeOwned,
{
    while out.len() < max {
        match sub.take() {
            Ok(Some((m, _))) => out.push(m),
            Ok(None) => return,
            Err(e) => malformed(&e),
        }
    }
}

/// A stream published only while a subscription reads it (as rclcpp nodes do with
/// `get_subscription_count`): serialising and sending an unread 1 kHz topic is most of an idle
/// servo's CPU (docs/testing.md, idle CPU). The matched readers are looked up every
/// [`ON_DEMAND_CHECK_SECONDS`] of publishes at the given rate, so a reader that joins waits at
/// most that long for its first sample.
pub struct OnDemandPublisher<M: serde::Serialize> {
    publisher: Publisher<M>,
    check_every: u32,
    until_check: u32,
    read: bool,
}

/// Time between two lookups of an [`OnDemandPublisher`]'s readers (s).
pub const ON_DEMAND_CHECK_SECONDS: f64 = 0.1;

impl<M: serde::Serialize> OnDemandPublisher<M> {
    /// For a stream published at `rate_hz`.
    pub fn new(publisher: Publisher<M>, rate_hz: f64) -> Self {
        let check_every = (ON_DEMAND_CHECK_SECONDS * rate_hz).round().max(1.0) as u32;
        OnDemandPublisher { publisher, check_every, until_check: 0, read: false }
    }

    /// Publishes `make()` when the topic has a reader; `make` is not called otherwise.
    pub fn publish(&mut self, node: &SuiteNode, make: impl FnOnce() -> M) {
        if self.until_check == 0 {
            self.read = self.publisher.get_subscription_count(&node.node) > 0;
            self.until_check = self.check_every;
        }
        self.until_check -= 1;
        if self.read {
            // As the other diagnostics: a full writer history drops this sample, not the loop.
            let _ = self.publisher.publish(make());
        }
    }
}
