//! The warm start: a working set given from outside, the data of a new QP
//! on the kept factorization (`w = J~' g`), and settling the multipliers and
//! `x` on the working set.

use super::kernels::{Isa, dot, dot4, gemv_columns};
use super::{ActiveSetSolver, Stop, side_is_finite};
use crate::qp::DenseQp;

impl ActiveSetSolver {
    /// Make the next solve warm from the working set `entries`
    /// (`(constraint, side)`, side `+1` lower, `-1` upper) for the current
    /// rows: factored from `J` in order, leaving out entries whose side is
    /// infinite in `qp`, repeated ones and ones dependent on those before
    /// them. Allocates nothing.
    pub(super) fn start_from(&mut self, qp: &DenseQp, entries: &[(usize, f64)]) {
        self.cold();
        for &(k, side) in entries {
            if self.q >= self.n {
                break;
            }
            let (l, u) = self.limits(qp, k);
            if side_is_finite(l, u, side) && self.state[k] == 0 {
                self.add_if_independent(k, side, l == u, 0.0);
            }
        }
        self.warm = true;
    }

    /// Warm start for the data of `qp`: keep the factorization, recompute `x`
    /// and the multipliers, drop what is no longer consistent.
    pub(super) fn warm_start(&mut self, qp: &DenseQp, iterations: &mut usize) -> Result<(), Stop> {
        // Entries whose side became infinite no longer exist; refresh the
        // equality flags.
        let mut pos = 0;
        while pos < self.q {
            let entry = self.active[pos];
            let (l, u) = self.limits(qp, entry.index);
            if side_is_finite(l, u, entry.side) {
                self.active[pos].equality = l == u;
                pos += 1;
            } else {
                self.drop_constraint(pos);
            }
        }
        self.gradient_coordinates(qp);
        self.settle(qp, iterations)
    }

    isa_dispatch!(
        /// See [`gradient_coordinates_body`](Self::gradient_coordinates_body).
        fn gradient_coordinates => gradient_coordinates_body, gradient_coordinates_avx2(&mut self, qp: &DenseQp)
    );

    /// `w = J~' g`, four columns per pass over `g`, over their row extent.
    #[inline(always)]
    pub(super) fn gradient_coordinates_body(&mut self, qp: &DenseQp) {
        let n = self.n;
        let g = &qp.gradient[..n];
        let mut col = 0;
        while col + 4 <= n {
            let jt = &self.jt[col * n..(col + 4) * n];
            let len = self.jt_len[col..col + 4].iter().copied().max().unwrap_or(n);
            let r = dot4(
                &g[..len],
                [&jt[..n], &jt[n..2 * n], &jt[2 * n..3 * n], &jt[3 * n..]],
            );
            self.w[col..col + 4].copy_from_slice(&r);
            col += 4;
        }
        while col < n {
            self.w[col] = dot(&self.jt[col * n..(col + 1) * n], g);
            col += 1;
        }
    }

    /// With `w = J~' g` current: compute the multipliers of the working set
    /// for the data of `qp`, drop (one at a time, most negative first)
    /// inequality entries with a multiplier below `-dual_tolerance` (relative), then set
    /// `x` to the minimiser on the working set. Recomputing instead of
    /// updating keeps the active constraints satisfied to rounding even when
    /// the multipliers are large (nearly parallel active rows).
    pub(super) fn settle(&mut self, qp: &DenseQp, iterations: &mut usize) -> Result<(), Stop> {
        self.settle_multipliers(qp, iterations)?;
        self.settle_x();
        Ok(())
    }

    /// The multiplier part of [`settle`](Self::settle): the multipliers of
    /// the working set for the data of `qp`, after dropping (one at a time,
    /// most negative first) inequality entries below `-dual_tolerance`
    /// (relative); leaves `y1 = R^{-T} b_A` in `y` for [`settle_x`](Self::settle_x).
    /// Returns whether it dropped an entry.
    pub(super) fn settle_multipliers(
        &mut self,
        qp: &DenseQp,
        iterations: &mut usize,
    ) -> Result<bool, Stop> {
        let n = self.n;
        let mut dropped = false;
        loop {
            let q = self.q;
            for pos in 0..q {
                let e = self.active[pos];
                self.b_a[pos] = self.rhs(qp, e.index, e.side);
            }
            // y1 = R^{-T} b_A (forward substitution, R' lower triangular)
            for i in 0..q {
                let col = &self.r[i * n..i * n + i + 1];
                self.y[i] = (self.b_a[i] - dot(&col[..i], &self.y[..i])) * self.r_inv_diag[i];
            }
            // lambda = R^{-1} (y1 + w1)
            for i in 0..q {
                self.rv[i] = self.y[i] + self.w[i];
            }
            self.solve_r(false);
            let scale = self.rv[..q].iter().fold(1.0f64, |a, v| a.max(v.abs()));
            let mut worst = -self.settings.dual_tolerance * scale;
            let mut worst_pos = None;
            for pos in 0..q {
                let v = self.rv[pos];
                if !v.is_finite() {
                    return Err(Stop::NotFinite);
                }
                if !self.active[pos].equality && v < worst {
                    worst = v;
                    worst_pos = Some(pos);
                }
            }
            match worst_pos {
                Some(pos) => {
                    *iterations += 1;
                    if *iterations > self.settings.max_iterations {
                        return Err(Stop::IterationLimit(*iterations - 1));
                    }
                    self.drop_constraint(pos);
                    dropped = true;
                }
                None => break,
            }
        }
        let q = self.q;
        for pos in 0..q {
            let v = self.rv[pos];
            self.lambda[pos] = if self.active[pos].equality {
                v
            } else {
                v.max(0.0)
            };
        }
        Ok(dropped)
    }

    isa_dispatch!(
        /// See [`settle_x_body`](Self::settle_x_body).
        fn settle_x => settle_x_body, settle_x_avx2(&mut self)
    );

    /// `x` from the factorization: the minimiser on the working set, with
    /// `y1` from [`settle_multipliers`](Self::settle_multipliers).
    #[inline(always)]
    pub(super) fn settle_x_body(&mut self) {
        let (n, q) = (self.n, self.q);
        self.x_moved = false;
        // x = J~ (y1, -w2) = J1 y1 - J2 w2 (the coefficients in `z`)
        self.z[..q].copy_from_slice(&self.y[..q]);
        for col in q..n {
            self.z[col] = -self.w[col];
        }
        gemv_columns(&self.jt, n, &self.jt_len, &self.z[..n], &mut self.x);
    }
}
