//! The time a node's loop runs on, as rclcpp's ROS clock: the monotonic clock of the host, or
//! with `use_sim_time` the `/clock` a simulator publishes (rosgraph_msgs/msg/Clock).
//!
//! Under sim time a cycle is due when /clock passes its deadline, so a clock at half speed runs
//! the loops at half rate and a paused clock pauses them (and with them every watchdog: no
//! time passes). Like an rcl timer, a clock step longer than a period runs one cycle, not a
//! burst, and the schedule moves on from there.

use std::time::Instant;

use manipulator_msgs::builtin_interfaces::Time;

/// One cycle of a node's loop.
#[derive(Clone, Copy, Debug)]
pub struct Tick {
    /// Host monotonic instant the cycle started (for waits that are about the wall clock).
    pub instant: Instant,
    /// The node's time in seconds, what the logic structs are stepped with: monotonic seconds
    /// since the node started, or /clock's seconds under sim time.
    pub t: f64,
    /// Stamp of what the cycle publishes: the host's system time read at the cycle's start
    /// (with `t`, so a sample's stamp is the time it was computed for), or /clock's time.
    pub stamp: Time,
    /// The node runs on /clock.
    pub sim: bool,
}

impl Tick {
    /// The time now on the node's clock: the host's system time as it is read (for a stamp of
    /// when a message leaves, such as a command's), or under sim time the cycle's /clock time.
    pub fn now_stamp(&self) -> Time {
        if self.sim {
            self.stamp
        } else {
            Time::now()
        }
    }
}

/// Nanoseconds as a ROS Time.
pub fn time_of_nanos(ns: i64) -> Time {
    let ns = ns.max(0);
    Time { sec: (ns / 1_000_000_000) as i32, nanosec: (ns % 1_000_000_000) as u32 }
}

/// When cycles are due on a clock that only moves when /clock says so.
#[derive(Debug)]
pub struct SimSchedule {
    period_ns: i64,
    next: Option<i64>,
    last: i64,
    /// Clock steps that skipped one period or more (a coarse /clock or a jump).
    pub skipped: u64,
    /// Times the clock went back (a simulator reset); the schedule restarts from there.
    pub went_back: u64,
}

impl SimSchedule {
    pub fn new(rate_hz: f64) -> SimSchedule {
        SimSchedule { period_ns: (1e9 / rate_hz).round() as i64, next: None, last: 0, skipped: 0, went_back: 0 }
    }

    /// Whether a cycle is due at clock time `now_ns`. The clock at 0 has not started (rclcpp's
    /// sim clock before the first /clock message); the first cycle runs at the first non-zero time.
    pub fn due(&mut self, now_ns: i64) -> bool {
        if now_ns <= 0 {
            return false;
        }
        if now_ns < self.last {
            self.went_back += 1;
            self.next = None;
        }
        self.last = now_ns;
        match self.next {
            Some(next) if now_ns < next => false,
            Some(next) => {
                if now_ns - next >= self.period_ns {
                    self.skipped += 1;
                    self.next = Some(now_ns + self.period_ns);
                } else {
                    self.next = Some(next + self.period_ns);
                }
                true
            }
            None => {
                self.next = Some(now_ns + self.period_ns);
                true
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycles_follow_the_clock_one_per_period() {
        let mut s = SimSchedule::new(1000.0);
        assert!(!s.due(0), "no cycle before the clock starts");
        // A clock in 0.25 ms steps: one cycle per millisecond of clock time.
        let runs: Vec<i64> = (1..=40).map(|k| k * 250_000).filter(|&t| s.due(t)).collect();
        assert_eq!(
            runs,
            vec![
                250_000, 1_250_000, 2_250_000, 3_250_000, 4_250_000, 5_250_000, 6_250_000, 7_250_000, 8_250_000,
                9_250_000
            ]
        );
        assert_eq!(s.skipped, 0);
    }

    #[test]
    fn a_coarse_clock_runs_one_cycle_per_step_and_a_reset_restarts() {
        let mut s = SimSchedule::new(1000.0);
        // 2.5 ms steps: every step runs one cycle (not a burst of two or three).
        let runs = (1..=8).filter(|&k| s.due(k * 2_500_000)).count();
        assert_eq!(runs, 8);
        assert!(s.skipped >= 6, "{}", s.skipped);
        // A paused clock (the same time again) runs nothing.
        assert!(!s.due(20_000_000));
        // Back to the start: counted, and cycles resume from the new time.
        assert!(s.due(1_000_000));
        assert_eq!(s.went_back, 1);
        assert!(!s.due(1_500_000));
        assert!(s.due(2_000_000));
    }

    #[test]
    fn nanoseconds_to_time() {
        assert_eq!(time_of_nanos(12_345_678_901), Time { sec: 12, nanosec: 345_678_901 });
        assert_eq!(time_of_nanos(-5), Time { sec: 0, nanosec: 0 });
    }
}
