//! The search for the most violated constraint, with the screening of the
//! row products (a row that cannot be violated after the moves of `x` since
//! its last product is not recomputed) and the bits of the rows to open.

use super::ActiveSetSolver;
use super::kernels::Isa;
use super::rows::first_set_bit;
use crate::qp::DenseQp;

/// Relative safety of the row screening in `most_violated` against rounding in
/// the path length and the products.
const SCREEN_SAFETY: f64 = 1.0 + 1e-9;

/// Every this many scans `most_violated` recomputes every row product (and
/// restarts the path length, which bounds its rounding).
const FULL_SCAN_INTERVAL: u32 = 256;

/// The running choice of the most violated constraint (see
/// `ActiveSetSolver::most_violated`).
struct Choice {
    tolerance: f64,
    score: f64,
    best: Option<(usize, f64, f64)>,
}

impl Choice {
    fn new(tolerance: f64) -> Self {
        Self {
            tolerance,
            score: 0.0,
            best: None,
        }
    }

    /// Constraint `k` with value `v` in `[l, u]`, `1 / |a|` = `s`,
    /// `1 / |J' a|` = `w`; the lower side first, a strictly larger score
    /// replaces the choice.
    #[inline]
    fn consider(&mut self, k: usize, v: f64, l: f64, u: f64, s: f64, w: f64) {
        let low = l - v;
        if low * s > self.tolerance && low * w > self.score {
            self.score = low * w;
            self.best = Some((k, 1.0, low * s));
        }
        let up = v - u;
        if up * s > self.tolerance && up * w > self.score {
            self.score = up * w;
            self.best = Some((k, -1.0, up * s));
        }
    }
}

/// The first row `>= from` whose bit is set in `words` (`usize::MAX` if
/// none; the caller compares with `m`).
#[inline(always)]
pub(super) fn next_open_row(words: &[u64], from: usize) -> usize {
    first_set_bit(words.len(), |w| words[w], from)
}

impl ActiveSetSolver {
    isa_dispatch!(
        /// See [`most_violated_body`](Self::most_violated_body).
        fn most_violated => most_violated_body, most_violated_avx2(&mut self, qp: &DenseQp) -> Option<(usize, f64, f64)>
    );

    /// The most violated inactive constraint: `(index, side, scaled violation)`,
    /// with `cx = C x` brought up to date first.
    ///
    /// A constraint counts as violated when its violation divided by `|a|`
    /// exceeds `primal_tolerance`; among those the one with the largest
    /// violation divided by `|J' a| = sqrt(a' H^{-1} a)` is chosen (the
    /// largest increase of the dual objective for a full step from an empty
    /// working set), which keeps the iteration count low when `H` is badly
    /// scaled (heavily weighted slack variables next to lightly weighted
    /// jerks). Ties go to the lowest index.
    ///
    /// The row products are screened: `|c_i' x - c_i' x_old| <= ||c_i||
    /// ||x - x_old||` (Cauchy–Schwarz), so with `v_i = c_i' x_old` from the
    /// row's last exact product, a row with `min(v_i - l_i, u_i - v_i)`
    /// (the current limits) above `||c_i||` times the path length of `x`
    /// since that product cannot be violated now: its product is not
    /// recomputed and it is not examined. The path length is summed over
    /// the scans, across solves (a warm solve's new `g`, `l`, `u` move `x`
    /// and the limits, both accounted for); new rows (`prepare`,
    /// `update_constraints`) and every [`FULL_SCAN_INTERVAL`]-th scan
    /// recompute every product. The choice is the same as with every
    /// product recomputed.
    #[inline(always)]
    pub(super) fn most_violated_body(&mut self, qp: &DenseQp) -> Option<(usize, f64, f64)> {
        let n = self.n;
        let full = !self.settings.screen_rows
            || !self.scan_valid
            || self.scans_since_full >= FULL_SCAN_INTERVAL;
        if full {
            self.scan_path = 0.0;
            self.scan_valid = true;
            self.scans_since_full = 0;
        } else {
            self.scans_since_full += 1;
            let step: f64 = self.x[..n]
                .iter()
                .zip(&self.scan_x)
                .map(|(a, b)| (a - b) * (a - b))
                .sum();
            self.scan_path += step.sqrt();
        }
        self.scan_x.copy_from_slice(&self.x[..n]);
        let path = self.scan_path;
        let mut best = Choice::new(self.settings.primal_tolerance);
        for k in 0..n {
            if self.state[k] == 0 && !self.skipped[k] {
                best.consider(
                    k,
                    self.x[k],
                    qp.bounds_lower[k],
                    qp.bounds_upper[k],
                    self.inv_norm[k],
                    self.inv_dual_norm[k],
                );
            }
        }
        let m = self.m;
        let words = m.div_ceil(64);
        if full {
            self.open_rows[..words].fill(!0);
        } else {
            // one branch-free pass: which rows may be violated now, 64 per
            // word.
            //
            // margin / ||c_i|| against the path length (a zero row, with
            // `inv_norm` 1, is only recomputed more often than needed). A
            // row in the working set is not a candidate: its product waits
            // (its margin is about 0, so it would be recomputed at every
            // scan); the bound above stays valid for it, since the path
            // length counts every move since its last product.
            for (w, word) in self.open_rows[..words].iter_mut().enumerate() {
                let (start, end) = (w * 64, (w * 64 + 64).min(m));
                let rows = self.cx[start..end]
                    .iter()
                    .zip(&qp.lower[start..end])
                    .zip(&qp.upper[start..end])
                    .zip(
                        self.row_path[start..end]
                            .iter()
                            .zip(&self.inv_norm[n + start..n + end]),
                    )
                    .zip(&self.state[n + start..n + end]);
                let mut bits = 0u64;
                for (t, ((((&v, &l), &u), (&p, &inv)), &state)) in rows.enumerate() {
                    let may_move = !((v - l).min(u - v) * inv > (path - p) * SCREEN_SAFETY);
                    bits |= (((state == 0) & may_move) as u64) << t;
                }
                *word = bits;
            }
        }
        // the blocks with an open row, in order
        let mut i = next_open_row(&self.open_rows[..words], 0);
        while i < m {
            let b = self.blocks[self.block_of_row[i] as usize];
            let first = b.first as usize;
            let count = b.count as usize;
            if count == 1 {
                self.cx[first] = self.general_dot(first, &self.x);
            } else {
                self.block_dot(b);
            }
            for i in first..first + count {
                self.row_path[i] = path;
                let k = n + i;
                if self.state[k] == 0 && !self.skipped[k] {
                    let (v, l, u) = (self.cx[i], qp.lower[i], qp.upper[i]);
                    best.consider(k, v, l, u, self.inv_norm[k], self.inv_dual_norm[k]);
                }
            }
            i = next_open_row(&self.open_rows[..words], first + count);
        }
        best.best
    }
}
