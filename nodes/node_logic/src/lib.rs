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
pub mod types;
pub mod wrench;

pub use status::{LogThrottle, Status, StatusCode, StatusLatch};

/// A message's age (s, from its stamp to the cycle that took it) if it lies in [0, `bound`],
/// else 0: an age outside is an unset stamp (a tool's zero) or another host's skewed clock
/// rather than a late sample, and such a message counts from the cycle that took it.
pub fn plausible_age(age: f64, bound: f64) -> f64 {
    if (0.0..=bound).contains(&age) {
        age
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_age_outside_its_bound_counts_as_none() {
        assert_eq!(super::plausible_age(0.004, 0.005), 0.004);
        assert_eq!(super::plausible_age(0.005, 0.005), 0.005);
        assert_eq!(super::plausible_age(0.006, 0.005), 0.0); // a skewed clock
        assert_eq!(super::plausible_age(-0.001, 0.005), 0.0); // a stamp from the future
        assert_eq!(super::plausible_age(f64::NAN, 0.005), 0.0);
    }
}
