//! Small dense linear algebra that works in preallocated buffers, for the hot path.
//!
//! nalgebra's decompositions of dynamically sized matrices allocate their results; these
//! routines do the same jobs in place: Cholesky for the regularised solve of seed 000's
//! "Considerações Computacionais", and a one-sided Jacobi SVD (Hestenes) for singular values,
//! singular vectors and the pseudo-inverse. One-sided Jacobi computes small singular values to
//! full relative accuracy, which matters near singular configurations.

use nalgebra::{DMatrix, DVector};

/// In-place Cholesky A = L Lᵀ of the leading `m x m` block of `a` (lower triangle written, upper
/// untouched). Returns false if the matrix is not numerically positive definite.
pub fn cholesky_in_place(a: &mut DMatrix<f64>, m: usize) -> bool {
    for j in 0..m {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !d.is_finite() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..m {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Solves L Lᵀ x = b in place (`b` becomes x), with the factor from [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, m: usize, b: &mut [f64]) {
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

/// Solves L Lᵀ X = B in place for the first `cols` columns of `b` (column-major, `ld` values per
/// column, the first `m` of each used). One reciprocal per pivot serves every column and the
/// columns are independent chains: for several right-hand sides it is several times faster than
/// [`cholesky_solve_in_place`] per column, whose divisions form one dependent chain.
pub fn cholesky_solve_many_in_place(l: &DMatrix<f64>, m: usize, b: &mut [f64], ld: usize, cols: usize) {
    let r = l.nrows();
    let s = l.as_slice();
    for k in 0..m {
        let ck = &s[k * r..k * r + m];
        let inv = 1.0 / ck[k];
        for c in 0..cols {
            let bc = &mut b[c * ld..c * ld + m];
            let yk = bc[k] * inv;
            bc[k] = yk;
            for (x, &lik) in bc[k + 1..].iter_mut().zip(&ck[k + 1..]) {
                *x -= lik * yk;
            }
        }
    }
    for i in (0..m).rev() {
        let ci = &s[i * r..i * r + m];
        let inv = 1.0 / ci[i];
        for c in 0..cols {
            let bc = &mut b[c * ld..c * ld + m];
            let t: f64 = ci[i + 1..].iter().zip(&bc[i + 1..]).map(|(a, x)| a * x).sum();
            bc[i] = (bc[i] - t) * inv;
        }
    }
}

/// Thin SVD `A = U diag(s) Vᵀ` of an `r x c` matrix, with every buffer sized at construction.
/// With k = min(r, c): U is r x k, V is c x k, singular values sorted in decreasing order.
#[derive(Debug, Clone)]
pub struct JacobiSvd {
    /// Work matrix: the tall orientation of A (rows >= cols), columns orthogonalised in place.
    work: DMatrix<f64>,
    /// Accumulated right rotations (k x k).
    rot: DMatrix<f64>,
    order: Vec<usize>,
    pub u: DMatrix<f64>,
    pub v: DMatrix<f64>,
    pub s: DVector<f64>,
    rows: usize,
    cols: usize,
    /// Sweeps used by the last decomposition.
    pub sweeps: usize,
}

impl JacobiSvd {
    pub fn new(rows: usize, cols: usize) -> Self {
        let (tall_r, k) = (rows.max(cols), rows.min(cols));
        JacobiSvd {
            work: DMatrix::zeros(tall_r, k),
            rot: DMatrix::identity(k, k),
            order: (0..k).collect(),
            u: DMatrix::zeros(rows, k),
            v: DMatrix::zeros(cols, k),
            s: DVector::zeros(k),
            rows,
            cols,
            sweeps: 0,
        }
    }

    /// Decomposes `a` (must be `rows x cols`). Allocation-free.
    pub fn compute(&mut self, a: &DMatrix<f64>) {
        assert_eq!((a.nrows(), a.ncols()), (self.rows, self.cols), "JacobiSvd: wrong matrix shape");
        let transposed = self.rows < self.cols;
        if transposed {
            a.transpose_to(&mut self.work);
        } else {
            self.work.copy_from(a);
        }
        self.rot.fill_with_identity();
        self.sweeps = 0;
        for _ in 0..60 {
            self.sweeps += 1;
            if !self.sweep() {
                break;
            }
        }
        self.sort_by_singular_value();
        self.write_factors(transposed);
    }

    /// One cyclic sweep of one-sided Jacobi rotations over every column pair; false when no
    /// pair needed one (the columns are orthogonal to working precision).
    fn sweep(&mut self) -> bool {
        let k = self.work.ncols();
        let mut rotated = false;
        for p in 0..k {
            for q in p + 1..k {
                rotated |= self.rotate_pair(p, q);
            }
        }
        rotated
    }

    /// Rotates columns p and q of the work matrix (and of the accumulated rotation) so that
    /// they become orthogonal; false when they already are.
    fn rotate_pair(&mut self, p: usize, q: usize) -> bool {
        let (n, k) = (self.work.nrows(), self.work.ncols());
        let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
        for r in 0..n {
            let (x, y) = (self.work[(r, p)], self.work[(r, q)]);
            alpha += x * x;
            beta += y * y;
            gamma += x * y;
        }
        if gamma == 0.0 || gamma.abs() <= f64::EPSILON * (alpha * beta).sqrt() {
            return false;
        }
        let zeta = (beta - alpha) / (2.0 * gamma);
        let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
        let t = if zeta == 0.0 { 1.0 } else { t };
        let c = 1.0 / (1.0 + t * t).sqrt();
        let s = c * t;
        for r in 0..n {
            let (x, y) = (self.work[(r, p)], self.work[(r, q)]);
            self.work[(r, p)] = c * x - s * y;
            self.work[(r, q)] = s * x + c * y;
        }
        for r in 0..k {
            let (x, y) = (self.rot[(r, p)], self.rot[(r, q)]);
            self.rot[(r, p)] = c * x - s * y;
            self.rot[(r, q)] = s * x + c * y;
        }
        true
    }

    /// Column norms are the singular values: `order` lists the columns by decreasing norm
    /// (insertion sort; k is at most a few tens).
    fn sort_by_singular_value(&mut self) {
        let k = self.work.ncols();
        for i in 0..k {
            self.order[i] = i;
        }
        let work = &self.work;
        let norm = |c: usize| work.column(c).norm();
        for i in 1..k {
            let mut j = i;
            while j > 0 && norm(self.order[j - 1]) < norm(self.order[j]) {
                self.order.swap(j - 1, j);
                j -= 1;
            }
        }
    }

    /// work * rot = Ũ Σ.  Untransposed: A = Ũ Σ rotᵀ; transposed: A = rot Σ Ũᵀ.
    fn write_factors(&mut self, transposed: bool) {
        let (n, k) = (self.work.nrows(), self.work.ncols());
        for (dst, &src) in self.order.iter().enumerate() {
            let sigma = self.work.column(src).norm();
            self.s[dst] = sigma;
            let (tall, small) = if transposed { (&mut self.v, &mut self.u) } else { (&mut self.u, &mut self.v) };
            for r in 0..n {
                tall[(r, dst)] = if sigma > 0.0 { self.work[(r, src)] / sigma } else { 0.0 };
            }
            for r in 0..k {
                small[(r, dst)] = self.rot[(r, src)];
            }
        }
    }

    /// Numerical rank: singular values above `tol * s_max`.
    pub fn rank(&self, rel_tol: f64) -> usize {
        let smax = if self.s.is_empty() { 0.0 } else { self.s[0] };
        self.s.iter().filter(|&&s| s > rel_tol * smax && s > 0.0).count()
    }

    /// Moore–Penrose pseudo-inverse V Σ⁺ Uᵀ into `out` (cols x rows); singular values at or
    /// below `rel_tol * s_max` are treated as zero.
    pub fn pseudo_inverse_into(&self, rel_tol: f64, out: &mut DMatrix<f64>) {
        out.fill(0.0);
        let smax = if self.s.is_empty() { 0.0 } else { self.s[0] };
        for i in 0..self.s.len() {
            let s = self.s[i];
            if s > rel_tol * smax && s > 0.0 {
                for r in 0..self.cols {
                    let vr = self.v[(r, i)] / s;
                    for c in 0..self.rows {
                        out[(r, c)] += vr * self.u[(c, i)];
                    }
                }
            }
        }
    }
}

/// Relative tolerance below which a singular value counts as zero in pseudo-inverses.
pub const PINV_RTOL: f64 = 1e-10;

/// Pseudo-inverse by SVD (allocating convenience for tools and tests).
pub fn pseudo_inverse(a: &DMatrix<f64>) -> DMatrix<f64> {
    let mut svd = JacobiSvd::new(a.nrows(), a.ncols());
    svd.compute(a);
    let mut out = DMatrix::zeros(a.ncols(), a.nrows());
    svd.pseudo_inverse_into(PINV_RTOL, &mut out);
    out
}

/// out = A Aᵀ (rows x rows) without allocating; the Gram matrix of the rows of A.
pub fn gram_rows(a: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let (m, n) = (a.nrows(), a.ncols());
    debug_assert_eq!((out.nrows(), out.ncols()), (m, m));
    for i in 0..m {
        for k in 0..=i {
            let mut s = 0.0;
            for c in 0..n {
                s += a[(i, c)] * a[(k, c)];
            }
            out[(i, k)] = s;
            out[(k, i)] = s;
        }
    }
}

/// out = alpha · A B + beta · out, in plain loops (nalgebra's dynamic gemm allocates a
/// temporary; these matrices are at most a few tens wide).
pub fn gemm_into(out: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    debug_assert_eq!(b.nrows(), k);
    debug_assert_eq!((out.nrows(), out.ncols()), (m, n));
    for j in 0..n {
        for i in 0..m {
            let mut s = 0.0;
            for p in 0..k {
                s += a[(i, p)] * b[(p, j)];
            }
            out[(i, j)] = alpha * s + beta * out[(i, j)];
        }
    }
}

/// max_i |a_i − b_i| (the ∞-norm of a − b), over the shorter of the two.
pub fn max_abs_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}
