//! Saturation in the null space: the joint boxes met with the primary task kept exact where
//! the remaining joints allow, scaled down along its direction where they do not.

use super::*;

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
        let n = self.dq.len();
        let m = self.v1.len();
        let j = &self.manip.jt;
        let sns = &mut self.sns;
        // n̂: the first of q̇_N0, q̇_last and the unit vectors whose null-space part is not zero.
        sns.b.fill(0.0);
        if n > m {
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
                    weighted_solve(
                        j,
                        &sns.w_all,
                        delta.max(1e-9),
                        &mut sns.jw,
                        &mut sns.gram,
                        &mut sns.rhs,
                        &mut sns.b,
                    );
                }
                sns.b.axpy(1.0, &sns.a, -1.0);
                let pn = sns.b.norm();
                if pn > 1e-6 * norm {
                    sns.b /= pn;
                    break;
                }
                sns.b.fill(0.0);
            }
        }
        let (a, nh) = (&sns.a0, &sns.b);
        // At scale s: the t-range the boxes allow and the feasibility margin, the smallest slack
        // of any constraint (negative when none fits). The margin is a minimum of functions
        // linear in s minus a maximum of such, so it is concave in s.
        let range = |s: f64| {
            let (mut lo_t, mut hi_t, mut margin) = (f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY);
            for i in 0..n {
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
            // The t-range's width in joint-speed units of the steepest joint, so it compares
            // with the s-only slacks.
            let scale = nh.amax().max(1e-12);
            (lo_t, hi_t, margin.min((hi_t - lo_t) * scale))
        };
        let tol = 1e-12 * sns.hi.amax().max(sns.lo.amax()).max(1.0);
        // The feasible s, exactly: every pair of a lower bound t ≥ p_i + q_i·s and an upper
        // bound t ≤ r_k + u_k·s must hold together, (r_k − p_i) + (u_k − q_i)·s ≥ 0, and the
        // joints n̂ does not move need lo ≤ s·a ≤ hi; each such line bounds s on one side.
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
        for i in 0..n {
            if nh[i].abs() <= 1e-12 {
                bound(-sns.lo[i], a[i]);
                bound(sns.hi[i], -a[i]);
                continue;
            }
            let (lower_i, _) = if nh[i] > 0.0 { (sns.lo[i], sns.hi[i]) } else { (sns.hi[i], sns.lo[i]) };
            let (p, q) = line(i, lower_i);
            for k in 0..n {
                if nh[k].abs() <= 1e-12 {
                    continue;
                }
                let upper_k = if nh[k] > 0.0 { sns.hi[k] } else { sns.lo[k] };
                let (r, u) = line(k, upper_k);
                bound(r - p, u - q);
            }
        }
        let mut s = s_hi;
        if s_lo > s_hi + 1e-12 || range(s_hi).2 < -tol {
            // Nothing fits: the scale with the largest margin (it is concave in s), by a
            // ternary search; the joints are clamped below.
            let (mut x0, mut x1) = (0.0, 1.0);
            for _ in 0..60 {
                let (m0, m1) = (x0 + (x1 - x0) / 3.0, x1 - (x1 - x0) / 3.0);
                if range(m0).2 < range(m1).2 {
                    x0 = m0;
                } else {
                    x1 = m1;
                }
            }
            s = 0.5 * (x0 + x1);
        }
        let (l, h, margin) = range(s);
        let clamped = margin < -tol;
        let t_des = nh.dot(&sns.n0);
        let t = if l <= h { t_des.clamp(l, h) } else { 0.5 * (l + h) };
        self.dq.copy_from(a);
        self.dq *= s;
        self.dq.axpy(t, nh, 1.0);
        let mut saturated = 0;
        for i in 0..n {
            let tol = 1e-9 * sns.hi[i].abs().max(sns.lo[i].abs()).max(1.0);
            // Into the box: rounding (within tol) or, when clamped, no scale fitted.
            self.dq[i] = self.dq[i].clamp(sns.lo[i], sns.hi[i]);
            if self.dq[i] >= sns.hi[i] - tol || self.dq[i] <= sns.lo[i] + tol {
                saturated += 1;
            }
        }
        (s, saturated, clamped)
    }

    /// Saturation in the null space (Flacco, De Luca, Khatib, IEEE T-RO 31(3), 2015, Algorithm
    /// 1): while a joint of q̇ = q̇_N + (JW)#(s·V1 − J·q̇_N) leaves its box, the most critical
    /// joint is taken out of the task (W_jj = 0) and held at its bound in q̇_N, so the null-space
    /// contribution gives way first and the primary task stays exact (s = 1) while the remaining
    /// joints can carry it. When they cannot, the largest task scale s found on the way is used:
    /// J·q̇ = s·V1, the direction kept. `self.dq` holds the unbounded solution on entry and the
    /// bounded one on return. Returns (s, saturated joints, clamped).
    pub(super) fn saturate_in_null_space(&mut self, delta: f64) -> (f64, usize, bool) {
        let n = self.dq.len();
        let m = self.v1.len();
        let sns = &mut self.sns;
        let tol = |b: f64| 1e-12 * b.abs().max(1.0);
        let outside = |dq: &DVector<f64>, sns: &SnsData| {
            (0..n).any(|i| dq[i] > sns.hi[i] + tol(sns.hi[i]) || dq[i] < sns.lo[i] - tol(sns.lo[i]))
        };
        if !outside(&self.dq, sns) {
            return (1.0, 0, false);
        }
        let j = &self.manip.jt;
        // q̇_N = q̇ − J#·V1: what the secondary tasks and criteria added.
        sns.w.fill(true);
        sns.rhs.copy_from(&self.v1);
        weighted_solve(j, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.a);
        sns.dq_n.copy_from(&self.dq);
        sns.dq_n -= &sns.a;
        sns.a0.copy_from(&sns.a);
        sns.n0.copy_from(&sns.dq_n);
        if self.secondary.is_empty() {
            // One lower level: the projected criterion (solve_efficient does not split it out).
            sns.levels.column_mut(0).copy_from(&sns.n0);
        }
        if n <= m + 1 {
            return self.saturate_one_dof(delta);
        }
        let s = 1.0;
        let mut saturated = 0;
        let mut scale = 1.0;
        let mut s_best: f64 = -1.0;
        loop {
            // q̇ = q̇_N + (JW)#(s·V1 − J·q̇_N)
            sns.rhs.copy_from(&self.v1);
            sns.rhs *= s;
            sns.rhs.gemv(-1.0, j, &sns.dq_n, 1.0);
            let ok = weighted_solve(j, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut self.dq);
            self.dq += &sns.dq_n;
            if ok && !outside(&self.dq, sns) {
                break;
            }
            let free = sns.w.iter().filter(|&&x| x).count();
            // The joint to take out: the one whose bound limits the task scale most, or, when
            // the task alone fits (a joint of the null-space contribution is outside), the
            // farthest outside.
            let mut critical = None;
            if ok {
                sns.rhs.copy_from(&self.v1);
                weighted_solve(j, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.a);
                sns.b.copy_from(&self.dq);
                sns.b.axpy(-s, &sns.a, 1.0);
                let (sc, joint) = task_scaling_factor(&sns.a, &sns.b, &sns.lo, &sns.hi);
                // A scale of 0 is also what an infeasible box returns: only a positive one counts.
                if sc > s_best.max(0.0) {
                    s_best = sc;
                    sns.w_best.copy_from_slice(&sns.w);
                    sns.dq_n_best.copy_from(&sns.dq_n);
                }
                if sc < s {
                    critical = joint;
                }
                if critical.is_none() {
                    let mut worst = 0.0;
                    for i in (0..n).filter(|&i| sns.w[i]) {
                        let over = (self.dq[i] - sns.hi[i]).max(sns.lo[i] - self.dq[i]);
                        if over > worst {
                            worst = over;
                            critical = Some(i);
                        }
                    }
                }
            }
            match critical {
                Some(c) if free > m => {
                    // Held at the bound it meets: the one it is past, else the one a moves it to.
                    let up = if self.dq[c] > sns.hi[c] {
                        true
                    } else if self.dq[c] < sns.lo[c] {
                        false
                    } else {
                        sns.a[c] > 0.0
                    };
                    sns.w[c] = false;
                    sns.dq_n[c] = if up { sns.hi[c] } else { sns.lo[c] };
                    saturated += 1;
                }
                _ => {
                    // No joint left to give way. Start from the last q̇ moved onto the task,
                    // p = s·J#V1 + (I − J#J)·q̇_last (inside the box for a smooth reference: the
                    // acceleration bound is centred on q̇_last), with s = 1 if that fits, else
                    // the largest that does; then go from p toward the unbounded solution
                    // q̇_d = J#V1 + q̇_N0 as far as the box allows. Both meet J·q̇ = s·V1, so
                    // every point between does.
                    sns.rhs.gemv(1.0, j, &self.dq_last, 0.0);
                    weighted_solve(j, &sns.w_all, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut sns.b);
                    sns.b.axpy(1.0, &self.dq_last, -1.0);
                    let scale_from = |b: &DVector<f64>, sns: &SnsData| {
                        if within(&sns.a0, 1.0, b, sns) {
                            1.0
                        } else {
                            let s = task_scaling_factor(&sns.a0, b, &sns.lo, &sns.hi).0;
                            if within(&sns.a0, s, b, sns) {
                                s
                            } else {
                                -1.0
                            }
                        }
                    };
                    let mut s1 = scale_from(&sns.b, sns);
                    // Without an acceleration bound the last q̇'s null-space part can itself be
                    // outside the box: then from zero null motion.
                    let s0 = scale_from(&sns.z, sns);
                    if s0 > s1 {
                        sns.b.fill(0.0);
                        s1 = s0;
                    }
                    let s1 = s1.max(0.0);
                    sns.b.axpy(s1, &sns.a0, 1.0);
                    if s1 >= 1.0 {
                        // The secondary levels in priority order: from p toward J#V1 plus the
                        // first level's contribution as far as the box allows, then, only if
                        // that level was met in full, toward the next one's, and so on.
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
                                break;
                            }
                        }
                    }
                    self.dq.copy_from(&sns.b);
                    scale = s1;
                    if s_best > s1 || (s_best >= 0.0 && !within(&self.dq, 1.0, &sns.z, sns)) {
                        // Flacco's answer: the W and q̇_N of the largest task scale seen.
                        scale = s_best.max(0.0);
                        sns.w.copy_from_slice(&sns.w_best);
                        sns.dq_n.copy_from(&sns.dq_n_best);
                        sns.rhs.copy_from(&self.v1);
                        sns.rhs *= scale;
                        sns.rhs.gemv(-1.0, j, &sns.dq_n, 1.0);
                        weighted_solve(j, &sns.w, delta, &mut sns.jw, &mut sns.gram, &mut sns.rhs, &mut self.dq);
                        self.dq += &sns.dq_n;
                    }
                    saturated = (0..n)
                        .filter(|&i| {
                            self.dq[i] >= sns.hi[i] - tol(sns.hi[i]) || self.dq[i] <= sns.lo[i] + tol(sns.lo[i])
                        })
                        .count();
                    break;
                }
            }
        }
        let s = scale;
        // Rounding, or a box the task cannot be scaled into (it must slow down faster than the
        // acceleration bound allows): clamp, the bounds are physical.
        let clamped = outside(&self.dq, sns);
        for i in 0..n {
            self.dq[i] = self.dq[i].clamp(sns.lo[i], sns.hi[i]);
        }
        (s, saturated, clamped)
    }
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
