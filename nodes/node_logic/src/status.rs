//! A node's health: one code type for the whole suite, ordered by concern, and the latch that
//! keeps the worst report between two status messages so a short event is not lost.

/// Ordered by concern, lowest first: a singularity is worse news than the velocity limit it
/// causes, stale input worse than both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum StatusCode {
    Ok,
    VelocityLimited,
    NearSingularity,
    JointLimit,
    StaleInput,
    Fault,
}

impl StatusCode {
    pub fn name(self) -> &'static str {
        match self {
            StatusCode::Ok => "ok",
            StatusCode::NearSingularity => "near singularity",
            StatusCode::VelocityLimited => "velocity limited",
            StatusCode::JointLimit => "halted at joint limit",
            StatusCode::StaleInput => "stale input",
            StatusCode::Fault => "fault",
        }
    }
}

/// Hz: every node's status topic (servo_status, controller_status, ...) when nothing changes;
/// a change of code goes out at once.
pub const STATUS_RATE_HZ: f64 = 10.0;

/// s: the period of a running goal's feedback (the generator's answers, a force goal's).
pub const FEEDBACK_PERIOD: f64 = 0.05;

/// What a node measures for its status; NaN where it measures nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StatusMeasures {
    /// The last manipulability set.
    pub manipulability: f64,
    /// The smallest time scale of the period.
    pub time_scale: f64,
    /// The largest tracking error of the period.
    pub tracking_error: f64,
    /// The last saturation share set.
    pub saturation: f64,
}

impl StatusMeasures {
    pub const NONE: StatusMeasures = StatusMeasures {
        manipulability: f64::NAN,
        time_scale: f64::NAN,
        tracking_error: f64::NAN,
        saturation: f64::NAN,
    };
}

/// One status message: the worst code reported since the last one, its text, the measures,
/// and whether the code differs from the previous message's.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    pub code: StatusCode,
    pub message: String,
    pub measures: StatusMeasures,
    pub changed: bool,
}

/// Collects every cycle's report and hands out one [`Status`] per period.
#[derive(Debug, Clone)]
pub struct StatusLatch {
    period: f64,
    last_sent: Option<f64>,
    code: StatusCode,
    message: String,
    measures: StatusMeasures,
    last_code: StatusCode,
}

impl StatusLatch {
    pub fn new(rate_hz: f64) -> StatusLatch {
        StatusLatch {
            period: 1.0 / rate_hz,
            last_sent: None,
            code: StatusCode::Ok,
            message: String::new(),
            measures: StatusMeasures::NONE,
            last_code: StatusCode::Ok,
        }
    }

    /// Reports this cycle's state; `message` is built only when the report is kept (the worst
    /// so far, or the first text of a non-ok code).
    pub fn report(&mut self, code: StatusCode, message: impl FnOnce() -> String) {
        if code > self.code || (code != StatusCode::Ok && self.message.is_empty()) {
            self.code = code;
            self.message = message();
        }
    }

    pub fn set_manipulability(&mut self, w: f64) {
        self.measures.manipulability = w;
    }

    /// This cycle's time scale; the status carries the period's smallest.
    pub fn note_time_scale(&mut self, s: f64) {
        let m = &mut self.measures.time_scale;
        *m = if m.is_nan() { s } else { m.min(s) };
    }

    /// This cycle's tracking error; the status carries the period's largest.
    pub fn note_tracking_error(&mut self, e: f64) {
        let m = &mut self.measures.tracking_error;
        *m = if m.is_nan() { e } else { m.max(e) };
    }

    pub fn set_saturation(&mut self, share: f64) {
        self.measures.saturation = share;
    }

    /// The status to publish at `now`, when a period has passed since the last one.
    pub fn due(&mut self, now: f64) -> Option<Status> {
        if self.last_sent.is_some_and(|t| now - t < self.period) {
            return None;
        }
        self.last_sent = Some(now);
        let status = Status {
            code: self.code,
            message: std::mem::take(&mut self.message),
            measures: self.measures,
            changed: self.code != self.last_code,
        };
        self.measures.time_scale = f64::NAN;
        self.measures.tracking_error = f64::NAN;
        self.last_code = self.code;
        self.code = StatusCode::Ok;
        Some(status)
    }
}

/// At most one log line per `period` seconds of the node's time, for errors that can repeat
/// every cycle (a flood of bad messages must not flood the log).
#[derive(Debug, Clone)]
pub struct LogThrottle {
    period: f64,
    last: Option<f64>,
    /// Lines held back since the last one let through.
    pub suppressed: u64,
}

impl LogThrottle {
    pub fn new(period: f64) -> LogThrottle {
        LogThrottle { period, last: None, suppressed: 0 }
    }

    pub fn ready(&mut self, now: f64) -> bool {
        if self.last.is_some_and(|t| now - t < self.period) {
            self.suppressed += 1;
            return false;
        }
        self.last = Some(now);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_worst_report_of_a_period_is_published_once_and_then_cleared() {
        let mut s = StatusLatch::new(10.0);
        assert_eq!(s.due(0.0).unwrap().code, StatusCode::Ok);
        s.report(StatusCode::VelocityLimited, || "v".into());
        s.report(StatusCode::StaleInput, || "stale".into());
        s.report(StatusCode::NearSingularity, || unreachable!("not worse: its text is never built"));
        assert!(s.due(0.05).is_none(), "within the period");
        let st = s.due(0.1).unwrap();
        assert_eq!((st.code, st.message.as_str(), st.changed), (StatusCode::StaleInput, "stale", true));
        let st = s.due(0.2).unwrap();
        assert_eq!((st.code, st.message.as_str(), st.changed), (StatusCode::Ok, "", true));
        assert!(!s.due(0.35).unwrap().changed);
    }

    #[test]
    fn severity_order() {
        use StatusCode::*;
        let mut v = [Fault, Ok, StaleInput, NearSingularity, JointLimit, VelocityLimited];
        v.sort();
        assert_eq!(v, [Ok, VelocityLimited, NearSingularity, JointLimit, StaleInput, Fault]);
    }

    #[test]
    fn throttle_lets_one_line_through_per_period() {
        let mut t = LogThrottle::new(1.0);
        let passed = (0..30).filter(|k| t.ready(*k as f64 * 0.1)).count();
        assert_eq!(passed, 3); // at 0.0, 1.0, 2.0
    }
}
