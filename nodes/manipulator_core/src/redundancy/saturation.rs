//! Saturation in the null space: the joint boxes met with the primary task kept exact where
//! the remaining joints allow, scaled down along its direction where they do not.

use super::*;

/// The slack allowed past a bound `b` for rounding.
fn slack(b: f64) -> f64 {
    1e-12 * b.abs().max(1.0)
}

/// Whether a joint of `dq` is outside its box (beyond rounding).
fn outside(dq: &DVector<f64>, sns: &SnsData) -> bool {
    (0..dq.len()).any(|i| dq[i] > sns.hi[i] + slack(sns.hi[i]) || dq[i] < sns.lo[i] - slack(sns.lo[i]))
}

impl RedundancyResolver {
    /// The bounded solution when the primary task leaves at most one degree of freedom (the
    /// planar 3R on (x, y), a 7-joint arm on the full pose, or none): every q̇ with J·q̇ = s·J·a
    /// is s·a + t·n̂ with n̂ spanning the null space, so the problem of the saturation in the
    /// null space (the largest s, then the secondary motion closest to what it asked for) is a
    /// linear programme in (s, t), solved exactly here: s by bisection on the interval where
    /// the t-range allowed by the joint boxes is not empty, then t = the desired t clamped into
    /// that range. It takes the place of Flacco et al.'s joint-by-joint search, which for one
    /// degree of freedom can saturate the wrong joint when the box is set by the acceleration
    /// bound. `sns.a0` = J#·V1 and `sns.n0` = the null-space contribution on entry.
    pub(super) fn saturate_one_dof(&mut self, delta: f64) -> (f64, usize, bool) {
        self.null_direction(delta);
        let sns = &self.sns;
        let tol = 1e-12 * sns.hi.amax().max(sns.lo.amax()).max(1.0);
        let (s_lo, s_hi) = feasible_scales(sns, tol);
        let mut s = s_hi;
        if s_lo > s_hi + 1e-12 || t_range(sns, s_hi).2 < -tol {
            // Nothing fits: the scale with the largest margin; the joints are clamped below.
            s = widest_margin(|s| t_range(sns, s).2);
        }
        let (l, h, margin) = t_range(sns, s);
        let clamped = margin < -tol;
        let nh = &sns.b;
        let t_des = nh.dot(&sns.n0);
        let t = if l <= h { t_des.clamp(l, h) } else { 0.5 * (l + h) };
        self.dq.copy_from(&sns.a0);
        self.dq *= s;
        self.dq.axpy(t, nh, 1.0);
        let mut saturated = 0;
        for i in 0..self.dq.len() {
            let tol = 1e-9 * sns.hi[i].abs().max(sns.lo[i].abs()).max(1.0);
            // Into the box: rounding (within tol) or, when clamped, no scale fitted.
            self.dq[i] = self.dq[i].clamp(sns.lo[i], sns.hi[i]);
            if self.dq[i] >= sns.hi[i] - tol || self.dq[i] <= sns.lo[i] + tol {
                saturated += 1;
            }
        }
        (s, saturated, clamped)
    }

    /// n̂ into `sns.b`: the null-space part of the first of q̇_N0, q̇_last and the unit vectors
    /// whose null-space part is not zero, normalised (zero when the task leaves no freedom).
    fn null_direction(&mut self, delta: f64) {
        let (n, m) = (self.dq.len(), self.v1.len());
        let j = &self.manip.jt;
        let sns = &mut self.sns;
        sns.b.fill(0.0);
        if n <= m {
            return;
        }
        for k in 0..n + 2 {
            match k {
                0 => sns.a.copy_from(&sns.n0),
                1 => sns.a.copy_from(&self.dq_last),
                _ => {
                    sns.a.fill(0.0);
                    sns.a[k - 2] = 1.0;
                }
            }
            let norm = sns.a.norm();
            if norm == 0.0 {
                continue;
            }
            sns.rhs.gemv(1.0, j, &sns.a, 0.0);
            if !weighted_solve(j, &sns.w_all, 0.0, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.b) {
                sns.rhs.gemv(1.0, j, &sns.a, 0.0);
                let d = delta.max(1e-9);
                weighted_solve(j, &sns.w_all, d, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.b);
            }
            sns.b.axpy(1.0, &sns.a, -1.0);
            let pn = sns.b.norm();
            if pn > 1e-6 * norm {
                sns.b /= pn;
                return;
            }
            sns.b.fill(0.0);
        }
    }

    /// Saturation in the null space (Flacco, De Luca, Khatib, IEEE T-RO 31(3), 2015, Algorithm
    /// 1): while a joint of q̇ = q̇_N + (JW)#(s·V1 − J·q̇_N) leaves its box, the most critical
    /// joint is taken out of the task (W_jj = 0) and held at its bound in q̇_N, so the null-space
    /// contribution gives way first and the primary task stays exact (s = 1) while the remaining
    /// joints can carry it. When they cannot, the largest task scale s found on the way is used:
    /// J·q̇ = s·V1, the direction kept. `self.dq` holds the unbounded solution on entry and the
    /// bounded one on return. Returns (s, saturated joints, clamped).
    pub(super) fn saturate_in_null_space(&mut self, delta: f64) -> (f64, usize, bool) {
        if !outside(&self.dq, &self.sns) {
            return (1.0, 0, false);
        }
        self.split_task_part(delta);
        if self.dq.len() <= self.v1.len() + 1 {
            return self.saturate_one_dof(delta);
        }
        let (s, saturated) = self.saturate_joint_by_joint(delta);
        // Rounding, or a box the task cannot be scaled into (it must slow down faster than the
        // acceleration bound allows): clamp, the bounds are physical.
        let sns = &self.sns;
        let clamped = outside(&self.dq, sns);
        for i in 0..self.dq.len() {
            self.dq[i] = self.dq[i].clamp(sns.lo[i], sns.hi[i]);
        }
        (s, saturated, clamped)
    }

    /// Splits the unbounded `self.dq` into the task's part `sns.a0` = J#·V1 and what the
    /// secondary tasks and criteria added, q̇_N = `sns.n0` = `sns.dq_n`; all joints in the task.
    fn split_task_part(&mut self, delta: f64) {
        let sns = &mut self.sns;
        sns.w.fill(true);
        sns.rhs.copy_from(&self.v1);
        weighted_solve(&self.manip.jt, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.a);
        sns.dq_n.copy_from(&self.dq);
        sns.dq_n -= &sns.a;
        sns.a0.copy_from(&sns.a);
        sns.n0.copy_from(&sns.dq_n);
        if self.secondary.is_empty() {
            // One lower level: the projected criterion (solve_efficient does not split it out).
            sns.levels.column_mut(0).copy_from(&sns.n0);
        }
    }

    /// Flacco et al.'s loop: joints taken out one at a time until q̇ fits, or the last resort
    /// when no joint is left to give way. Returns (s, saturated joints).
    fn saturate_joint_by_joint(&mut self, delta: f64) -> (f64, usize) {
        let m = self.v1.len();
        let s = 1.0;
        let mut saturated = 0;
        let mut s_best: f64 = -1.0;
        loop {
            let ok = self.solve_around_held(s, delta);
            if ok && !outside(&self.dq, &self.sns) {
                return (1.0, saturated);
            }
            let free = self.sns.w.iter().filter(|&&x| x).count();
            let critical = if ok { self.critical_joint(s, delta, &mut s_best) } else { None };
            match critical {
                Some(c) if free > m => {
                    self.hold_at_bound(c);
                    saturated += 1;
                }
                _ => return self.last_resort(delta, s_best),
            }
        }
    }

    /// q̇ = q̇_N + (JW)#(s·V1 − J·q̇_N) into `self.dq`; false when JW lost rank.
    fn solve_around_held(&mut self, s: f64, delta: f64) -> bool {
        let sns = &mut self.sns;
        let j = &self.manip.jt;
        sns.rhs.copy_from(&self.v1);
        sns.rhs *= s;
        sns.rhs.gemv(-1.0, j, &sns.dq_n, 1.0);
        let ok = weighted_solve(j, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut self.dq);
        self.dq += &sns.dq_n;
        ok
    }

    /// The joint to take out: the one whose bound limits the task scale most, or, when the
    /// task alone fits (a joint of the null-space contribution is outside), the farthest
    /// outside. Keeps W and q̇_N of the largest positive task scale seen in `sns.*_best`.
    fn critical_joint(&mut self, s: f64, delta: f64, s_best: &mut f64) -> Option<usize> {
        let sns = &mut self.sns;
        sns.rhs.copy_from(&self.v1);
        weighted_solve(&self.manip.jt, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.a);
        sns.b.copy_from(&self.dq);
        sns.b.axpy(-s, &sns.a, 1.0);
        let (sc, joint) = task_scaling_factor(&sns.a, &sns.b, &sns.lo, &sns.hi);
        // A scale of 0 is also what an infeasible box returns: only a positive one counts.
        if sc > s_best.max(0.0) {
            *s_best = sc;
            sns.w_best.copy_from_slice(&sns.w);
            sns.dq_n_best.copy_from(&sns.dq_n);
        }
        if sc < s {
            if let Some(c) = joint {
                return Some(c);
            }
        }
        let mut critical = None;
        let mut worst = 0.0;
        for i in (0..sns.w.len()).filter(|&i| sns.w[i]) {
            let over = (self.dq[i] - sns.hi[i]).max(sns.lo[i] - self.dq[i]);
            if over > worst {
                worst = over;
                critical = Some(i);
            }
        }
        critical
    }

    /// Takes joint `c` out of the task, held in q̇_N at the bound it meets: the one it is past,
    /// else the one a moves it to.
    fn hold_at_bound(&mut self, c: usize) {
        let sns = &mut self.sns;
        let up = if self.dq[c] > sns.hi[c] {
            true
        } else if self.dq[c] < sns.lo[c] {
            false
        } else {
            sns.a[c] > 0.0
        };
        sns.w[c] = false;
        sns.dq_n[c] = if up { sns.hi[c] } else { sns.lo[c] };
    }

    /// No joint left to give way: from a point p on the task toward the unbounded solution as
    /// far as the box allows, or Flacco's answer (the W and q̇_N of the largest task scale seen)
    /// when that scale is larger. Returns (s, joints at a bound).
    fn last_resort(&mut self, delta: f64, s_best: f64) -> (f64, usize) {
        let s1 = self.start_on_task(delta);
        if s1 >= 1.0 {
            toward_levels(&mut self.sns);
        }
        self.dq.copy_from(&self.sns.b);
        let mut scale = s1;
        if s_best > s1 || (s_best >= 0.0 && !within(&self.dq, 1.0, &self.sns.z, &self.sns)) {
            scale = s_best.max(0.0);
            let sns = &mut self.sns;
            sns.w.copy_from_slice(&sns.w_best);
            sns.dq_n.copy_from(&sns.dq_n_best);
            self.solve_around_held(scale, delta);
        }
        let sns = &self.sns;
        let saturated = (0..self.dq.len())
            .filter(|&i| self.dq[i] >= sns.hi[i] - slack(sns.hi[i]) || self.dq[i] <= sns.lo[i] + slack(sns.lo[i]))
            .count();
        (scale, saturated)
    }

    /// p = s·J#V1 + (I − J#J)·q̇_last into `sns.b`, with s = 1 if that fits, else the largest
    /// that does (inside the box for a smooth reference: the acceleration bound is centred on
    /// q̇_last); from zero null motion when that allows a larger s (without an acceleration
    /// bound q̇_last's null-space part can itself be outside). Returns s.
    fn start_on_task(&mut self, delta: f64) -> f64 {
        let sns = &mut self.sns;
        let j = &self.manip.jt;
        sns.rhs.gemv(1.0, j, &self.dq_last, 0.0);
        weighted_solve(j, &sns.w_all, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.b);
        sns.b.axpy(1.0, &self.dq_last, -1.0);
        let mut s1 = start_scale(sns, &sns.b);
        let s0 = start_scale(sns, &sns.z);
        if s0 > s1 {
            sns.b.fill(0.0);
            s1 = s0;
        }
        let s1 = s1.max(0.0);
        sns.b.axpy(s1, &sns.a0, 1.0);
        s1
    }
}

/// The scale s of J#V1 that fits the box with null motion `b`: 1, the largest below, or −1
/// when none.
fn start_scale(sns: &SnsData, b: &DVector<f64>) -> f64 {
    if within(&sns.a0, 1.0, b, sns) {
        return 1.0;
    }
    let s = task_scaling_factor(&sns.a0, b, &sns.lo, &sns.hi).0;
    if within(&sns.a0, s, b, sns) {
        s
    } else {
        -1.0
    }
}

/// The secondary levels in priority order, from p (`sns.b`, on the task at s = 1): toward
/// J#V1 plus the first level's contribution as far as the box allows, then, only if that level
/// was met in full, toward the next one's, and so on. Both ends meet J·q̇ = V1, so every point
/// between does.
fn toward_levels(sns: &mut SnsData) {
    sns.dq_n.copy_from(&sns.a0);
    for l in 0..sns.levels.ncols() {
        sns.dq_n += &sns.levels.column(l);
        sns.a.copy_from(&sns.dq_n);
        sns.a -= &sns.b;
        if within(&sns.a, 1.0, &sns.b, sns) {
            sns.b.copy_from(&sns.dq_n);
        } else {
            let k = task_scaling_factor(&sns.a, &sns.b, &sns.lo, &sns.hi).0;
            sns.b.axpy(k, &sns.a, 1.0);
            return;
        }
    }
}

/// At scale s, with q̇ = s·a0 + t·n̂ (`sns.a0`, `sns.b`): the t-range the boxes allow and the
/// feasibility margin, the smallest slack of any constraint (negative when none fits). The
/// margin is a minimum of functions linear in s minus a maximum of such, so it is concave in s.
fn t_range(sns: &SnsData, s: f64) -> (f64, f64, f64) {
    let (a, nh) = (&sns.a0, &sns.b);
    let (mut lo_t, mut hi_t, mut margin) = (f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY);
    for i in 0..a.len() {
        let (l, h) = (sns.lo[i] - s * a[i], sns.hi[i] - s * a[i]);
        if nh[i].abs() > 1e-12 {
            let (mut x, mut y) = (l / nh[i], h / nh[i]);
            if x > y {
                std::mem::swap(&mut x, &mut y);
            }
            lo_t = lo_t.max(x);
            hi_t = hi_t.min(y);
        } else {
            margin = margin.min(-l).min(h);
        }
    }
    // The t-range's width in joint-speed units of the steepest joint, so it compares with the
    // s-only slacks.
    let scale = nh.amax().max(1e-12);
    (lo_t, hi_t, margin.min((hi_t - lo_t) * scale))
}

/// The feasible s ∈ [0, 1] as (lowest, highest), exactly: every pair of a lower bound
/// t ≥ p_i + q_i·s and an upper bound t ≤ r_k + u_k·s must hold together,
/// (r_k − p_i) + (u_k − q_i)·s ≥ 0, and the joints n̂ does not move need lo ≤ s·a ≤ hi; each
/// such line bounds s on one side.
fn feasible_scales(sns: &SnsData, tol: f64) -> (f64, f64) {
    let (a, nh) = (&sns.a0, &sns.b);
    let (mut s_lo, mut s_hi) = (0.0f64, 1.0f64);
    let mut bound = |c: f64, d: f64| {
        if d > 1e-15 {
            s_lo = s_lo.max(-c / d);
        } else if d < -1e-15 {
            s_hi = s_hi.min(c / -d);
        } else if c < -tol {
            s_hi = f64::NEG_INFINITY;
        }
    };
    // t-line of joint i's bound `b` at slope: t = (b − s·a_i)/n_i.
    let line = |i: usize, b: f64| (b / nh[i], -a[i] / nh[i]);
    let moved = |i: usize| nh[i].abs() > 1e-12;
    for i in 0..a.len() {
        if !moved(i) {
            bound(-sns.lo[i], a[i]);
            bound(sns.hi[i], -a[i]);
            continue;
        }
        let (p, q) = line(i, if nh[i] > 0.0 { sns.lo[i] } else { sns.hi[i] });
        for k in (0..a.len()).filter(|&k| moved(k)) {
            let (r, u) = line(k, if nh[k] > 0.0 { sns.hi[k] } else { sns.lo[k] });
            bound(r - p, u - q);
        }
    }
    (s_lo, s_hi)
}

/// The s ∈ [0, 1] with the largest `margin(s)`, a concave function, by a ternary search.
fn widest_margin(margin: impl Fn(f64) -> f64) -> f64 {
    let (mut x0, mut x1) = (0.0, 1.0);
    for _ in 0..60 {
        let (m0, m1) = (x0 + (x1 - x0) / 3.0, x1 - (x1 - x0) / 3.0);
        if margin(m0) < margin(m1) {
            x0 = m0;
        } else {
            x1 = m1;
        }
    }
    0.5 * (x0 + x1)
}

/// Whether s·a + b is inside the bounds for every joint.
pub(super) fn within(a: &DVector<f64>, s: f64, b: &DVector<f64>, sns: &SnsData) -> bool {
    (0..a.len()).all(|i| {
        let v = s * a[i] + b[i];
        v <= sns.hi[i] + 1e-12 * sns.hi[i].abs().max(1.0) && v >= sns.lo[i] - 1e-12 * sns.lo[i].abs().max(1.0)
    })
}

/// Flacco et al.'s task scaling factor: the largest s ∈ [0, 1] with lo ≤ s·a + b ≤ hi for every
/// joint, and the joint whose bound gives it (the most critical one). 0 when no s ≥ 0 fits.
pub(super) fn task_scaling_factor(
    a: &DVector<f64>,
    b: &DVector<f64>,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
) -> (f64, Option<usize>) {
    let (mut smax, mut smin, mut joint) = (f64::INFINITY, f64::NEG_INFINITY, None);
    let mut stuck = false;
    for i in 0..a.len() {
        if a[i].abs() < 1e-12 {
            // s does not move this joint: it fits at every s or at none.
            stuck |= b[i] > hi[i] + 1e-12 * hi[i].abs().max(1.0) || b[i] < lo[i] - 1e-12 * lo[i].abs().max(1.0);
            continue;
        }
        let (mut l, mut h) = ((lo[i] - b[i]) / a[i], (hi[i] - b[i]) / a[i]);
        if l > h {
            std::mem::swap(&mut l, &mut h);
        }
        if h < smax {
            smax = h;
            joint = Some(i);
        }
        smin = smin.max(l);
    }
    if stuck || smin > smax || smax < 0.0 || smin > 1.0 {
        (0.0, joint)
    } else {
        (smax.min(1.0), joint)
    }
}
