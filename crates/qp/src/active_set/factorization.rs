//! The factorization of the working set: `d = J~' a`, the back substitution
//! with `R`, adding and dropping a constraint (the Givens rotations of `J~`
//! and `R`), the cold start and the refactorization from `J`.

use super::kernels::{Givens, Isa, axpy, dot, dot4, rotate_columns};
use super::{Active, ActiveSetSolver};

impl ActiveSetSolver {
    isa_dispatch!(
        /// See [`compute_d_body`](Self::compute_d_body).
        fn compute_d => compute_d_body, compute_d_avx2(&mut self, k: usize, side: f64)
    );

    /// `d = J~' (side a_k)`.
    #[inline(always)]
    pub(super) fn compute_d_body(&mut self, k: usize, side: f64) {
        let n = self.n;
        if k < n {
            for col in 0..n {
                self.d[col] = side * self.jt[col * n + k];
            }
        } else {
            let i = k - n;
            let runs =
                &self.segments[self.segment_start[i] as usize..self.segment_start[i + 1] as usize];
            let mut col = 0;
            while col + 4 <= n {
                let jt = &self.jt[col * n..(col + 4) * n];
                let c = [
                    &jt[..n],
                    &jt[n..2 * n],
                    &jt[2 * n..3 * n],
                    &jt[3 * n..4 * n],
                ];
                // rows at and beyond the columns' extent are zero in `J~`
                let len = self.jt_len[col..col + 4].iter().copied().max().unwrap_or(n);
                let mut acc = [0.0; 4];
                for run in runs {
                    let (s, o) = (run.start as usize, run.offset as usize);
                    let e = (run.end as usize).min(len);
                    if s >= e {
                        continue;
                    }
                    let r = dot4(
                        &self.packed[o..o + e - s],
                        [&c[0][s..e], &c[1][s..e], &c[2][s..e], &c[3][s..e]],
                    );
                    for t in 0..4 {
                        acc[t] += r[t];
                    }
                }
                for t in 0..4 {
                    self.d[col + t] = side * acc[t];
                }
                col += 4;
            }
            while col < n {
                self.d[col] = side * self.general_dot(i, &self.jt[col * n..(col + 1) * n]);
                col += 1;
            }
        }
    }

    /// `rv = R^{-1} v[0..q]` (back substitution, column oriented).
    pub(super) fn solve_r(&mut self, from_d: bool) {
        let (n, q) = (self.n, self.q);
        if from_d {
            self.rv[..q].copy_from_slice(&self.d[..q]);
        }
        for j in (0..q).rev() {
            let col = &self.r[j * n..j * n + j + 1];
            let v = self.rv[j] * self.r_inv_diag[j];
            self.rv[j] = v;
            axpy(-v, &col[..j], &mut self.rv[..j]);
        }
    }

    isa_dispatch!(
        /// See [`add_constraint_body`](Self::add_constraint_body).
        fn add_constraint => add_constraint_body, add_constraint_avx2(&mut self, index: usize, side: f64, equality: bool, lambda_p: f64)
    );

    /// Add the constraint whose `d = J~' n_p` is in `self.d`, with multiplier
    /// `lambda_p`. The caller has checked that it is independent (`q < n`).
    ///
    /// `d[q+1..]` is zeroed by rotating each column `j > q` of `J~` against
    /// column `q`, in increasing `j`, over the columns' row extent: when the
    /// columns of `J2` are still triangular (after a cold start or a
    /// refactorization) rotation `j` touches `j + 1` rows and leaves column
    /// `j` triangular, and the zero entries of `d` (a bound `e_k` has
    /// `d_j = 0` for `j < k` there) cost nothing.
    #[inline(always)]
    pub(super) fn add_constraint_body(
        &mut self,
        index: usize,
        side: f64,
        equality: bool,
        lambda_p: f64,
    ) {
        let (n, q) = (self.n, self.q);
        for j in q + 1..n {
            let b = self.d[j];
            if b == 0.0 {
                continue;
            }
            let (g, r) = Givens::new(self.d[q], b);
            self.d[q] = r;
            self.d[j] = 0.0;
            let len = self.jt_len[q].max(self.jt_len[j]);
            rotate_columns(&mut self.jt, n, q, j, len, g);
            self.jt_len[q] = len;
            self.jt_len[j] = len;
            let (w0, w1) = g.apply(self.w[q], self.w[j]);
            self.w[q] = w0;
            self.w[j] = w1;
        }
        self.r[q * n..q * n + q + 1].copy_from_slice(&self.d[..q + 1]);
        self.r_inv_diag[q] = 1.0 / self.d[q];
        self.active[q] = Active {
            index,
            side,
            equality,
        };
        self.lambda[q] = lambda_p;
        self.state[index] = if side > 0.0 { 1 } else { -1 };
        self.q = q + 1;
    }

    isa_dispatch!(
        /// See [`drop_constraint_body`](Self::drop_constraint_body).
        fn drop_constraint => drop_constraint_body, drop_constraint_avx2(&mut self, k: usize)
    );

    /// Remove the working-set entry at position `k`; `d` (the `J~' a` of the
    /// constraint being added, if any) is rotated with the columns of `J~`.
    #[inline(always)]
    pub(super) fn drop_constraint_body(&mut self, k: usize) {
        let (n, q) = (self.n, self.q);
        self.state[self.active[k].index] = 0;
        for pos in k..q - 1 {
            self.active[pos] = self.active[pos + 1];
            self.lambda[pos] = self.lambda[pos + 1];
            // column pos+1 (entries 0..=pos+1) moves to column pos
            self.r
                .copy_within((pos + 1) * n..(pos + 1) * n + pos + 2, pos * n);
        }
        for j in k..q - 1 {
            let (g, rr) = Givens::new(self.r[j * n + j], self.r[j * n + j + 1]);
            self.r[j * n + j] = rr;
            self.r_inv_diag[j] = 1.0 / rr;
            self.r[j * n + j + 1] = 0.0;
            for col in j + 1..q - 1 {
                let (a, b) = g.apply(self.r[col * n + j], self.r[col * n + j + 1]);
                self.r[col * n + j] = a;
                self.r[col * n + j + 1] = b;
            }
            let len = self.jt_len[j].max(self.jt_len[j + 1]);
            rotate_columns(&mut self.jt, n, j, j + 1, len, g);
            self.jt_len[j] = len;
            self.jt_len[j + 1] = len;
            let (w0, w1) = g.apply(self.w[j], self.w[j + 1]);
            self.w[j] = w0;
            self.w[j + 1] = w1;
            // `d = J~' a` follows the columns it was computed from
            let (d0, d1) = g.apply(self.d[j], self.d[j + 1]);
            self.d[j] = d0;
            self.d[j + 1] = d1;
        }
        self.q = q - 1;
    }

    /// `J~ = J` (upper triangular: column `j` has `j + 1` rows). Column by
    /// column: the triangle copied, the rows of the old extent below it
    /// zeroed (the rows beyond the extent are zero already), so a `J~`
    /// whose columns are still short costs little.
    pub(super) fn reset_jt(&mut self) {
        let n = self.n;
        for (j, len) in self.jt_len.iter_mut().enumerate() {
            let col = &mut self.jt[j * n..(j + 1) * n];
            col[..=j].copy_from_slice(&self.j0[j * n..j * n + j + 1]);
            if *len > j + 1 {
                col[j + 1..*len].fill(0.0);
            }
            *len = j + 1;
        }
    }

    /// Start cold: `J~ = J`, empty working set.
    pub(super) fn cold(&mut self) {
        self.reset_jt();
        for a in &self.active[..self.q] {
            self.state[a.index] = 0;
        }
        self.q = 0;
        self.warm_solves = 0;
    }

    /// Rebuild `J~`, `R` from `J` for the current working set (dropping any
    /// entry that has become dependent, which cannot happen in exact
    /// arithmetic).
    pub(super) fn refactor(&mut self) {
        let q_old = self.q;
        self.reset_jt();
        self.q = 0;
        for pos in 0..q_old {
            let entry = self.active[pos];
            self.state[entry.index] = 0;
            let lambda = self.lambda[pos];
            if self.q >= self.n {
                continue;
            }
            // `add_constraint` writes position self.q <= pos: entries after
            // pos are read later, so nothing is overwritten early.
            self.add_if_independent(entry.index, entry.side, entry.equality, lambda);
        }
        self.warm_solves = 0;
    }

    /// Add constraint `k` at `side` (multiplier `lambda`) to the working set
    /// unless its normal is numerically in the span of the working set's
    /// (`|d2| <= dependency_tolerance |d|`, or zero); `q < n`.
    pub(super) fn add_if_independent(&mut self, k: usize, side: f64, equality: bool, lambda: f64) {
        let q = self.q;
        self.compute_d(k, side);
        let total = dot(&self.d, &self.d);
        let outside = dot(&self.d[q..], &self.d[q..]);
        let tol = self.settings.dependency_tolerance;
        if outside > tol * tol * total && total > 0.0 {
            self.add_constraint(k, side, equality, lambda);
        }
    }
}
