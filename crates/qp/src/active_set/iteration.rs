//! The dual iterations of Goldfarb–Idnani, the objective and multipliers at
//! the end, and one solve from the warm start to the answer.

use super::kernels::{axpy, dot, gemv_columns};
use super::{ActiveSetSolver, Stop};
use crate::qp::{DenseQp, QpSolveInfo};

impl ActiveSetSolver {
    /// The dual iterations of Goldfarb–Idnani from the current dual feasible
    /// working set.
    pub(super) fn iterate(&mut self, qp: &DenseQp, iterations: &mut usize) -> Result<(), Stop> {
        loop {
            if self.x.iter().any(|v| !v.is_finite()) {
                return Err(Stop::NotFinite);
            }
            let Some((p, side, _)) = self.most_violated(qp) else {
                if self.x_moved {
                    // x was stepped since its last computation from the
                    // factorization: compute it afresh and look again, so
                    // that the answer is as accurate as the factorization
                    self.settle(qp, iterations)?;
                    continue;
                }
                return Ok(());
            };
            self.add_violated(qp, p, side, iterations)?;
        }
    }

    /// The steps of the dual iteration for the violated constraint `p` at
    /// `side`: partial steps (a blocking constraint leaves the working set)
    /// until the full step that adds `p`, or until `p`, numerically
    /// dependent on the working set with nothing blocking, is left out (a
    /// violation within the infeasibility tolerance) or proves the QP
    /// infeasible.
    fn add_violated(
        &mut self,
        qp: &DenseQp,
        p: usize,
        side: f64,
        iterations: &mut usize,
    ) -> Result<(), Stop> {
        let n = self.n;
        let dep_tol2 = self.settings.dependency_tolerance * self.settings.dependency_tolerance;
        let (l, u) = self.limits(qp, p);
        let equality = l == u;
        let b_p = if side > 0.0 { l } else { -u };
        let mut lambda_p = 0.0;
        // `d = J~' a_p`: computed once; a drop below rotates it with the
        // columns of `J~` (O(q) instead of the O(n^2) of `compute_d`).
        self.compute_d(p, side);
        // `z = J2 d2`, the primal direction, once a partial step has
        // computed it
        let mut z_current = false;
        loop {
            *iterations += 1;
            if *iterations > self.settings.max_iterations {
                return Err(Stop::IterationLimit(*iterations - 1));
            }
            let q = self.q;
            let total = dot(&self.d, &self.d);
            let outside = dot(&self.d[q..], &self.d[q..]);
            let dependent = q >= n || outside <= dep_tol2 * total;
            // r = R^{-1} d1
            self.solve_r(true);
            let r_max = self.rv[..q].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let pivot = self.settings.pivot_tolerance * r_max;
            let (t1, k_block) = self.ratio_test(pivot);
            let s_p = side * self.row_dot(p, &self.x) - b_p;
            let t2 = if dependent {
                f64::INFINITY
            } else {
                (-s_p / outside).max(0.0)
            };
            let Some(k) = k_block.filter(|_| t1 < t2) else {
                if t2.is_infinite() {
                    let violation = -s_p * self.inv_norm[p];
                    if violation > self.settings.infeasibility_tolerance {
                        return Err(Stop::Infeasible {
                            index: p,
                            side,
                            violation,
                        });
                    }
                    self.skipped[p] = true;
                    self.n_skipped += 1;
                    // Back to the minimiser of the working set.
                    self.settle(qp, iterations)?;
                    break;
                }
                // Full step: x moves onto constraint p, which joins.
                let t = t2;
                for pos in 0..q {
                    self.lambda[pos] -= t * self.rv[pos];
                }
                lambda_p += t;
                self.add_constraint(p, side, equality, lambda_p);
                // The primal step `x += t z`, `z = J2 d2` of the old
                // `J2`, which is `d[q] J~[:, q]` of the new one: O(n)
                // instead of the O(n^2) of `settle_x`; the multipliers
                // keep their dual step (O(q) instead of the O(q^2) of
                // `settle_multipliers`). Both are settled from the
                // factorization when no violated constraint is left
                // (see above).
                let coef = t * self.d[q];
                axpy(coef, &self.jt[q * n..(q + 1) * n], &mut self.x);
                self.x_moved = true;
                break;
            };
            // Partial step (primal + dual, or dual only when dependent):
            // the blocking constraint k leaves.
            let t = t1;
            if !dependent {
                // x += t z with z = J2 d2
                if !z_current {
                    gemv_columns(
                        &self.jt[q * n..],
                        n,
                        &self.jt_len[q..n],
                        &self.d[q..n],
                        &mut self.z,
                    );
                }
                axpy(t, &self.z, &mut self.x);
                self.x_moved = true;
            }
            for pos in 0..q {
                self.lambda[pos] -= t * self.rv[pos];
            }
            lambda_p += t;
            self.lambda[k] = 0.0;
            self.drop_constraint(k);
            // The drop rotated only columns `k..q` of `J~` (and `d`
            // with them): the new `J2` is the old one with column `q - 1`
            // in front, so `z = J2 d2` gains one term (O(n)).
            let q = self.q;
            if !z_current && dependent {
                continue;
            }
            let coef = self.d[q];
            if coef != 0.0 {
                axpy(coef, &self.jt[q * n..(q + 1) * n], &mut self.z);
            }
            z_current = true;
        }
        Ok(())
    }

    /// The ratio test of the dual step `r = R^{-1} d1` in `rv`: the smallest
    /// `lambda / r` over the inequality entries with `r` above `pivot`
    /// (ties to the lowest position), and that position.
    fn ratio_test(&self, pivot: f64) -> (f64, Option<usize>) {
        let q = self.q;
        let mut t1 = f64::INFINITY;
        let mut k_block = None;
        for pos in 0..q {
            let rp = self.rv[pos];
            if !self.active[pos].equality && rp > pivot && rp > 0.0 {
                let ratio = self.lambda[pos].max(0.0) / rp;
                if ratio < t1 {
                    t1 = ratio;
                    k_block = Some(pos);
                }
            }
        }
        (t1, k_block)
    }

    pub(super) fn finish(&mut self, qp: &DenseQp) -> Result<f64, Stop> {
        for &k in &self.multipliers_set {
            self.multipliers[k] = 0.0;
        }
        self.multipliers_set.clear();
        let mut lambda_b = 0.0;
        for pos in 0..self.q {
            let e = self.active[pos];
            let lam = self.lambda[pos];
            if !lam.is_finite() {
                return Err(Stop::NotFinite);
            }
            self.multipliers[e.index] = e.side * lam;
            self.multipliers_set.push(e.index);
            lambda_b += lam * self.rhs(qp, e.index, e.side);
        }
        if self.x.iter().any(|v| !v.is_finite()) {
            return Err(Stop::NotFinite);
        }
        // At the KKT point x'Hx = sum lambda_i b_i - g'x.
        let gx = dot(&qp.gradient, &self.x);
        Ok(0.5 * (lambda_b + gx))
    }

    pub(super) fn run(&mut self, qp: &DenseQp) -> Result<QpSolveInfo, Stop> {
        let mut iterations = 0;
        if self.n_skipped > 0 {
            self.skipped.fill(false);
            self.n_skipped = 0;
        }
        if self.warm {
            self.warm_solves += 1;
            let interval = self.settings.refactor_interval;
            if interval > 0 && self.warm_solves >= interval {
                self.refactor();
            }
        } else {
            self.cold();
        }
        let result = self.warm_start(qp, &mut iterations).and_then(|()| {
            self.iterate(qp, &mut iterations)?;
            self.finish(qp)
        });
        self.last_iterations = iterations;
        result.map(|objective| QpSolveInfo {
            iterations,
            objective,
        })
    }
}
