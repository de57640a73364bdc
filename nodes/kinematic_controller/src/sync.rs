//! Cycles on a driver's joint_states (`sync_to_joint_states`): as a ros2_control controller
//! runs inside its driver's update loop, each cycle computes the command of one driver period
//! from that period's state, so a driver whose loop runs at its own rate gets one command per
//! period, not two in one and none in the next.

/// The node polls this many times per period for the next sample: a cycle starts at most
/// 1/(8·rate_hz) after the sample arrived (0.5 ms at 250 Hz).
pub const POLLS_PER_PERIOD: f64 = 8.0;

/// When cycles are due, and the time each one counts as.
pub struct DriverSync {
    period: f64,
    /// The last cycle's time as it counted (in the driver's periods) and its poll's time.
    last: Option<(f64, f64)>,
}

impl DriverSync {
    pub fn new(rate_hz: f64) -> DriverSync {
        DriverSync { period: 1.0 / rate_hz, last: None }
    }

    /// At poll time `t`, with a fresh sample or not: `None`, or the cycle's time. A cycle runs
    /// on each sample, one period after the last (the driver moves its joints one period per
    /// sample however unevenly the samples arrive: integrated over the arrival times q* ran
    /// ahead and behind and the force of a press wavered by 1.2 N); back on `t` when the two
    /// part by more than a period (samples lost, the node paused). Without a sample for 1.5
    /// periods a cycle runs at `t` anyway, so the watchdogs and the hold run as on a timer.
    pub fn due(&mut self, t: f64, fresh: bool) -> Option<f64> {
        let at = match self.last {
            Some((l, _)) if fresh && (l + self.period - t).abs() <= self.period => l + self.period,
            // Timed on the polls: the counted time may run a period behind them.
            Some((_, polled)) if !fresh && t - polled < 1.5 * self.period => return None,
            _ => t,
        };
        self.last = Some((at, t));
        Some(at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cycle ran, counted as `t` (to rounding).
    fn at(due: Option<f64>, t: f64) -> bool {
        due.is_some_and(|d| (d - t).abs() < 1e-12)
    }

    #[test]
    fn a_cycle_runs_on_each_sample_one_period_on_and_after_a_period_and_a_half_without_one() {
        let mut s = DriverSync::new(250.0);
        assert!(at(s.due(0.0, false), 0.0), "the first poll runs a cycle");
        // Samples 3.5 and 4.6 ms apart count as one period each.
        assert!(at(s.due(0.0035, true), 0.004));
        assert!(at(s.due(0.0081, true), 0.008));
        assert_eq!(s.due(0.0090, false), None);
        // None for 1.5 periods after the last poll that ran a cycle (8.1 ms), not after the
        // time it counted as (8 ms): a cycle at the poll's time.
        assert_eq!(s.due(0.0140, false), None);
        assert!(at(s.due(0.0142, false), 0.0142));
        // A sample far from the next period (after a pause): back on the poll's time.
        assert!(at(s.due(0.0300, true), 0.0300));
        assert!(at(s.due(0.0342, true), 0.0340));
        // Samples arriving later and later than the counted time: one cycle each, no extra.
        assert!(at(s.due(0.0388, true), 0.0380));
        assert_eq!(s.due(0.0400, false), None);
        assert!(at(s.due(0.0436, true), 0.0420));
    }
}
