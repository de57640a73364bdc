//! Cycles on a driver's joint_states (`sync_to_joint_states`): as a ros2_control controller
//! runs inside its driver's update loop, each cycle computes the command of one driver period
//! from that period's state, so a driver whose loop runs at its own rate gets one command per
//! period, not two in one and none in the next.

/// The node polls this many times per period for the next sample: a cycle starts at most
/// 1/(8·rate_hz) after the sample arrived (0.5 ms at 250 Hz).
pub const POLLS_PER_PERIOD: f64 = 8.0;

/// Periods without a sample after which a cycle runs anyway. A sample up to a period and a half
/// late still gets its own cycle: one run on the poll's time before it added a period of motion,
/// which the driver then took as a double step (a force spike in contact).
pub const FALLBACK_PERIODS: f64 = 2.5;

/// When cycles are due, and the time each one counts as.
pub struct DriverSync {
    period: f64,
    last: Option<Last>,
}

#[derive(Debug, Clone, Copy)]
struct Last {
    /// The last cycle's time as it counted (in the driver's periods).
    at: f64,
    /// The poll that ran it.
    polled: f64,
    /// The driver's stamp of its sample (`None`: a cycle without one).
    stamp: Option<f64>,
}

impl DriverSync {
    pub fn new(rate_hz: f64) -> DriverSync {
        DriverSync { period: 1.0 / rate_hz, last: None }
    }

    /// At poll time `t`, with the stamp of a fresh sample or none: `None`, or the cycle's time.
    /// A cycle runs on each sample, as many periods after the last as the driver's stamps are
    /// apart (the driver moves its joints one period per sample however unevenly the samples
    /// arrive: integrated over the arrival times q* ran ahead and behind and the force of a
    /// press wavered by 1.2 N; a late sample counted from its arrival added a period); back on
    /// `t` when that parts from `t` by more than two periods (the node paused, the driver
    /// restarted). Without a sample for [`FALLBACK_PERIODS`] a cycle runs at `t` anyway, so the
    /// watchdogs and the hold run as on a timer.
    pub fn due(&mut self, t: f64, sample: Option<f64>) -> Option<f64> {
        let p = self.period;
        let at = match (self.last, sample) {
            (Some(Last { at, stamp: Some(s0), .. }), Some(s)) => {
                let counted = at + p * ((s - s0) / p).round().max(1.0);
                if s > s0 && (counted - t).abs() <= 2.0 * p {
                    counted
                } else {
                    t
                }
            }
            (Some(Last { polled, .. }), None) if t - polled < FALLBACK_PERIODS * p => return None,
            _ => t,
        };
        // After a cycle without a sample the next one is timed on its poll: counted from the
        // stamps it would add the periods that cycle already ran.
        self.last = Some(Last { at, polled: t, stamp: sample });
        Some(at)
    }
}

/// A command that leaves later than this before a driver period begins is taken a period later:
/// the command's own way to the driver.
pub const DELIVERY_MARGIN: f64 = 0.00025;

/// A driver period moves the driver's target at most 1 + 1/CATCH_UP times q*'s own step: what
/// a held period leaves behind is caught up over about CATCH_UP periods.
pub const CATCH_UP: f64 = 4.0;

/// Steps below this (rad, m) are never held back: the force loop's creep and rounding.
pub const STEP_FLOOR: f64 = 1e-6;

/// A position driver takes the newest command at each of its periods. When a period gets none
/// (its command came too late, or its state was skipped because two arrived at once) the driver
/// holds its target, and the next command would move it two steps at once: pressed into a
/// surface that position step is a force spike. So each command is kept within
/// (1 + 1/[`CATCH_UP`])·|q̇*|·T of the target the driver holds when it takes it (the newest
/// command sent [`DELIVERY_MARGIN`] before that period began), and q* is caught up over the
/// next periods. Judged on the driver's stamps, so they must be on this node's clock (one host,
/// or PTP).
pub struct StepBound {
    period: f64,
    /// The last commands sent, oldest first, with their send times.
    sent: [(f64, Vec<f64>); 3],
}

impl StepBound {
    pub fn new(rate_hz: f64, joints: usize) -> StepBound {
        let none = || (f64::NEG_INFINITY, vec![0.0; joints]);
        StepBound { period: 1.0 / rate_hz, sent: [none(), none(), none()] }
    }

    /// The command for `q_star` (speed `dq_star`) into `out`, for the driver period after the one
    /// that began at `stamp` (its state's stamp; `None`: unbounded).
    pub fn command(&self, q_star: &[f64], dq_star: &[f64], stamp: Option<f64>, out: &mut [f64]) {
        out.copy_from_slice(q_star);
        let Some(stamp) = stamp else { return };
        // The target the driver holds when it takes this command: the newest sent before `stamp`.
        let taken = |(t, _): &&(f64, Vec<f64>)| t.is_finite() && *t < stamp - DELIVERY_MARGIN;
        let Some((_, held)) = self.sent.iter().rev().find(taken) else { return };
        let scale = (1.0 + 1.0 / CATCH_UP) * self.period;
        for i in 0..out.len() {
            let room = scale * dq_star[i].abs() + STEP_FLOOR;
            out[i] = q_star[i].clamp(held[i] - room, held[i] + room);
        }
    }

    /// `command` was sent at `at` (s, the driver's clock).
    pub fn sent(&mut self, command: &[f64], at: f64) {
        self.sent.rotate_left(1);
        let last = &mut self.sent[2];
        last.0 = at;
        last.1.copy_from_slice(command);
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
    fn a_cycle_runs_on_each_sample_counted_by_its_stamp_and_after_two_and_a_half_periods_without_one() {
        let mut s = DriverSync::new(250.0);
        assert!(at(s.due(0.0, None), 0.0), "the first poll runs a cycle");
        // The first sample: on the poll's time; then samples arriving 3.5 and 4.6 ms apart,
        // stamped a period apart, count as one period each.
        assert!(at(s.due(0.0003, Some(10.000)), 0.0003));
        assert!(at(s.due(0.0038, Some(10.004)), 0.0043));
        assert!(at(s.due(0.0084, Some(10.008)), 0.0083));
        // A sample 3.9 ms late (a stalled delivery), the next one on time: one period each.
        assert!(at(s.due(0.0162, Some(10.012)), 0.0123));
        assert!(at(s.due(0.0164, Some(10.016)), 0.0163));
        // A lost sample: two periods by the stamps.
        assert!(at(s.due(0.0243, Some(10.024)), 0.0243));
        // None for 2.5 periods after the last poll that ran a cycle, then a cycle at the poll's
        // time; the sample after it is timed on its poll too.
        assert_eq!(s.due(0.0250, None), None);
        assert_eq!(s.due(0.0342, None), None);
        assert!(at(s.due(0.0344, None), 0.0344));
        assert!(at(s.due(0.0365, Some(10.036)), 0.0365));
        assert!(at(s.due(0.0404, Some(10.040)), 0.0405));
        // Far from the poll's time (the node paused), or a stamp back (a restart): on `t`.
        assert!(at(s.due(0.0600, Some(10.044)), 0.0600));
        assert!(at(s.due(0.0640, Some(9.0)), 0.0640));
        assert!(at(s.due(0.0680, Some(9.004)), 0.0680));
    }

    /// A stand-in position driver: each period it moves its target to the newest command sent
    /// before the period began; q* moves one step a period, and cycle 10's command leaves 3.9 ms
    /// after its state (so the driver holds period 11), while cycle 20's state is skipped (its
    /// cycle does not run: the driver holds period 21 and the next cycle's q* is two steps on).
    /// The largest step of the driver's target per period, in q*'s steps.
    fn largest_step(bound: bool) -> f64 {
        let (rate, step) = (250.0, 1e-4);
        let mut b = StepBound::new(rate, 1);
        let (mut target, mut queue, mut largest) = (0.0f64, Vec::<(f64, f64)>::new(), 0.0f64);
        let mut out = [0.0];
        for k in 0..60 {
            let stamp = k as f64 / rate;
            // The driver's period k begins: the newest command sent before it.
            if let Some(&(_, c)) = queue.iter().rev().find(|(t, _)| *t < stamp - DELIVERY_MARGIN) {
                largest = largest.max((c - target).abs() / step);
                target = c;
            }
            queue.retain(|(t, _)| *t >= stamp - DELIVERY_MARGIN);
            if k == 20 {
                continue;
            }
            let q_star = [step * k as f64];
            let sent = stamp + if k == 10 { 0.0039 } else { 0.0004 };
            if bound {
                b.command(&q_star, &[step * rate], Some(stamp), &mut out);
                b.sent(&out, sent);
            } else {
                out = q_star;
            }
            queue.push((sent, out[0]));
        }
        largest
    }

    #[test]
    fn after_a_held_driver_period_no_period_moves_more_than_a_quarter_step_extra() {
        let (bounded, unbounded) = (largest_step(true), largest_step(false));
        println!("largest step per driver period: {bounded:.3} steps bounded, {unbounded:.3} unbounded");
        assert!(bounded <= 1.0 + 1.0 / CATCH_UP + 0.011, "bounded: {bounded}");
        assert!(unbounded >= 1.99, "the stand-in driver never doubled: {unbounded}");
    }
}
