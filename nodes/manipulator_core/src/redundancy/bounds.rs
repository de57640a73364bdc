//! Each joint's box of q̇ for one step, from its velocity, acceleration and position limits.

use super::*;

impl RedundancyResolver {
    /// The box every joint's q̇ must stay in this step: its velocity limit, the change the
    /// acceleration bound allows from the last q̇ (`with_acceleration`), and what keeps it inside
    /// its position limits (this step, and the braking distance v²/2a whenever an acceleration
    /// bound is configured).
    pub(super) fn joint_bounds(&mut self, model: &RobotModel, q: &[f64], dt: f64, with_acceleration: bool) {
        let cfg = &self.config;
        let sns = &mut self.sns;
        for (i, j) in model.joints.iter().enumerate() {
            let (mut lo, mut hi, mut lk, mut hk) = (f64::NEG_INFINITY, f64::INFINITY, Bound::Velocity, Bound::Velocity);
            if cfg.limit_velocity {
                (lo, hi) = (-j.max_velocity, j.max_velocity);
            }
            let acc = cfg.max_acceleration.get(i).copied().filter(|_| with_acceleration);
            if cfg.limit_position {
                let (up, down) = ((j.upper - q[i]).max(0.0), (q[i] - j.lower).max(0.0));
                let (mut ph, mut pl) = (up / dt, -down / dt);
                // The braking distance is part of the position limit: it stays when the
                // acceleration bound is relaxed for a cycle (else q* ran into the limit at speed).
                let braking = cfg.max_acceleration.get(i).copied();
                if let Some(a) = braking.map(|a| a * cfg.limit_braking_share) {
                    ph = ph.min((2.0 * a * up).sqrt());
                    pl = pl.max(-(2.0 * a * down).sqrt());
                }
                if ph < hi {
                    (hi, hk) = (ph, Bound::Position);
                }
                if pl > lo {
                    (lo, lk) = (pl, Bound::Position);
                }
            }
            if let Some(a) = acc {
                let (al, ah) = (self.dq_last[i] - a * dt, self.dq_last[i] + a * dt);
                if lo > ah || hi < al {
                    // The other bounds cannot be met within the acceleration bound this step:
                    // as close to them as it allows.
                    let v = if lo > ah { ah } else { al };
                    (lo, hi, lk, hk) = (v, v, Bound::Acceleration, Bound::Acceleration);
                } else {
                    if ah < hi {
                        (hi, hk) = (ah, Bound::Acceleration);
                    }
                    if al > lo {
                        (lo, lk) = (al, Bound::Acceleration);
                    }
                }
            }
            sns.lo[i] = lo;
            sns.hi[i] = hi;
            sns.lo_kind[i] = lk;
            sns.hi_kind[i] = hk;
        }
    }
}
