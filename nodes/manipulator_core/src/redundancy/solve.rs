//! The linear solves of the resolver: the efficient form, the regularised inverse, strict task
//! priority and the computed acceleration.

use super::*;

impl RedundancyResolver {
    /// dq = J⁺ V + (I − J⁺J) K without forming J⁺ (seed 000 "Considerações Computacionais"):
    /// solve (J Jᵀ + δI) x = V − J K, then dq = Jᵀ x + K.
    ///
    /// The seed prints the right-hand side as V* + J·K; expanding J⁺V + (I − J⁺J)K with
    /// J⁺ = Jᵀ(JJᵀ)⁻¹ gives Jᵀ(JJᵀ)⁻¹(V − JK) + K, so the sign of J·K must be minus.
    pub(super) fn solve_efficient(&mut self, delta: f64) {
        let m = self.v1.len();
        let j = &self.manip.jt;
        self.x.copy_from(&self.v1);
        self.x.gemv(-1.0, j, &self.criterion, 1.0);
        gram_rows(j, &mut self.a);
        for i in 0..m {
            self.a[(i, i)] += delta;
        }
        if cholesky_in_place(&mut self.a, m) {
            cholesky_solve_in_place(&self.a, m, self.x.as_mut_slice());
            self.dq.copy_from(&self.criterion);
            self.dq.gemv_tr(1.0, j, &self.x, 1.0);
        } else {
            // Exactly singular with δ = 0: fall back to the SVD pseudo-inverse.
            self.svd1.compute(j);
            self.svd1.pseudo_inverse_into(PINV_RTOL, &mut self.j1_pinv);
            self.dq.copy_from(&self.criterion);
            self.dq.gemv(1.0, &self.j1_pinv, &self.x, 1.0);
        }
    }

    /// J1# = Jᵀ(J Jᵀ + δI)⁻¹, or the SVD pseudo-inverse if that system is singular.
    pub(super) fn primary_inverse(&mut self, delta: f64) {
        let m = self.v1.len();
        let j = &self.manip.jt;
        gram_rows(j, &mut self.a);
        for i in 0..m {
            self.a[(i, i)] += delta;
        }
        if cholesky_in_place(&mut self.a, m) {
            // Column c of J1# is Jᵀ (A⁻¹ e_c).
            for c in 0..m {
                self.x.fill(0.0);
                self.x[c] = 1.0;
                cholesky_solve_in_place(&self.a, m, self.x.as_mut_slice());
                let mut col = self.j1_pinv.column_mut(c);
                col.gemv_tr(1.0, j, &self.x, 0.0);
            }
        } else {
            self.svd1.compute(j);
            self.svd1.pseudo_inverse_into(PINV_RTOL, &mut self.j1_pinv);
        }
    }

    /// Strict task priority (seed 000, "sub-tarefa menos prioritária por uma trajetória"):
    /// dq = J1⁺V1; P = I − J1⁺J1; then for each lower task k, J̃ = J_k P,
    /// dq += J̃⁺(V_k** − J_k dq), P −= J̃⁺J̃; finally dq += P K. For two tasks this is the seed's
    /// dq = J1⁺V1 + J̃⁺(V2 − J2 J1⁺ V1) + (I − J1⁺J1 − J̃⁺J̃) K2.
    pub(super) fn solve_task_priority(&mut self, model: &RobotModel, q: &[f64], delta: f64) {
        let n = model.nq();
        self.primary_inverse(delta);
        self.dq.gemv(1.0, &self.j1_pinv, &self.v1, 0.0);
        self.projector.fill_with_identity();
        gemm_into(&mut self.projector, -1.0, &self.j1_pinv, &self.manip.jt, 1.0);
        // Each level's contribution is kept (`sns.levels`, the criterion last) so that the
        // bounds can give way level by level, the lowest first.
        let mut level = 0;
        for (task, slot) in self.config.secondary.iter().zip(self.secondary.iter_mut()) {
            match task {
                SecondaryTask::JointPosition { gain } => {
                    slot.jk.fill_with_identity();
                    for i in 0..n {
                        slot.vk[i] = slot.target_velocity[i] + gain[i] * (slot.target[i] - q[i]);
                    }
                }
                SecondaryTask::PointPosition { joint, point, axes, gain } => {
                    let p = self.kin.frames[*joint].transform_point(point);
                    frame_jacobian(model, &mut self.kin, *joint, &p);
                    let mut r = 0;
                    for (a, &on) in axes.iter().enumerate() {
                        if on {
                            slot.jk.row_mut(r).copy_from(&self.kin.frame_jacobian.row(a));
                            slot.vk[r] = slot.target_velocity[r] + gain * (slot.target[r] - p[a]);
                            r += 1;
                        }
                    }
                }
            }
            gemm_into(&mut slot.jtilde, 1.0, &slot.jk, &self.projector, 0.0);
            slot.vk.gemv(-1.0, &slot.jk, &self.dq, 1.0);
            slot.svd.compute(&slot.jtilde);
            slot.svd.pseudo_inverse_into(PINV_RTOL, &mut slot.pinv);
            self.tmp_n.gemv(1.0, &slot.pinv, &slot.vk, 0.0);
            self.dq += &self.tmp_n;
            self.sns.levels.column_mut(level).copy_from(&self.tmp_n);
            level += 1;
            gemm_into(&mut self.tmp_nn, 1.0, &slot.pinv, &slot.jtilde, 0.0);
            self.projector -= &self.tmp_nn;
        }
        self.tmp_n.gemv(1.0, &self.projector, &self.criterion, 0.0);
        self.dq += &self.tmp_n;
        self.sns.levels.column_mut(level).copy_from(&self.tmp_n);
    }

    /// Computed acceleration (seed 000): d²q* = J⁺ [V'* − J̇ q̇] on the task rows, with the same
    /// regularised inverse as the velocity law. Result in `self.ddq`.
    pub fn computed_acceleration(
        &mut self,
        model: &RobotModel,
        q: &[f64],
        qd: &[f64],
        accel: &nalgebra::Vector6<f64>,
    ) -> Result<(), ConfigError> {
        let n = model.nq();
        if self.config.task.is_tool_axis() {
            // Its rows turn with the tool: J̇ would need the rotation's term too.
            return Err(ConfigError::range("computed_acceleration: the task", "not tool_axis", "tool_axis"));
        }
        if q.len() != n || qd.len() != n {
            return Err(ConfigError::WrongLength {
                what: "computed_acceleration: q and q̇".into(),
                expected: n,
                got: q.len().min(qd.len()),
            });
        }
        if !q.iter().chain(qd).chain(accel).all(|v| v.is_finite()) {
            return Err(ConfigError::range(
                "computed_acceleration: q, q̇ and the acceleration",
                "finite",
                (q, qd, accel),
            ));
        }
        fk_and_jacobian(model, &mut self.kin, q);
        compute_hessian(model, &mut self.kin);
        jacobian_derivative(model, &mut self.kin, qd);
        self.manip.load_task_jacobian(&self.kin);
        let w = self.manip.yoshikawa();
        let delta = self.config.regularisation.delta(w);
        let rows = self.config.task;
        for (i, &row) in rows.rows().iter().enumerate() {
            let jdq: f64 = (0..n).map(|c| self.kin.jacobian_dot[(row, c)] * qd[c]).sum();
            self.v1[i] = accel[row] - jdq;
        }
        self.primary_inverse(delta);
        self.ddq.gemv(1.0, &self.j1_pinv, &self.v1, 0.0);
        Ok(())
    }
}

/// out = (JW)#·rhs with W = diag(w), (JW)# = W·Jᵀ(J·W·Jᵀ + δI)⁻¹ (W² = W). `rhs` is overwritten.
/// False when J·W·Jᵀ + δI is not positive definite (JW lost rank with δ = 0); `out` is then zero.
pub(super) fn weighted_solve(
    j: &DMatrix<f64>,
    w: &[bool],
    delta: f64,
    jw: &mut DMatrix<f64>,
    gram: &mut DMatrix<f64>,
    rhs: &mut DVector<f64>,
    out: &mut DVector<f64>,
) -> bool {
    let m = j.nrows();
    jw.copy_from(j);
    for (c, &on) in w.iter().enumerate() {
        if !on {
            jw.column_mut(c).fill(0.0);
        }
    }
    gram_rows(jw, gram);
    let scale = (0..m).map(|i| gram[(i, i)]).fold(0.0, f64::max);
    for i in 0..m {
        gram[(i, i)] += delta;
    }
    let pd = cholesky_in_place(gram, m) && (0..m).all(|i| gram[(i, i)] * gram[(i, i)] > 1e-12 * scale);
    if !pd {
        out.fill(0.0);
        return false;
    }
    cholesky_solve_in_place(gram, m, rhs.as_mut_slice());
    out.gemv_tr(1.0, jw, rhs, 0.0);
    true
}
