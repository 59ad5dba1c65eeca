//! A real-time dense dual active-set QP solver (Goldfarb–Idnani).
//!
//! Every simple bound and general row is one constraint `a_k' x` in
//! `[l_k, u_k]` (a bound is the unit row `e_j`, never stored as a row). A
//! constraint in the working set is active at one side `sigma = +1` (lower,
//! normal `a_k`, right-hand side `l_k`) or `sigma = -1` (upper, normal `-a_k`,
//! right-hand side `-u_k`); written `n' x >= b` with a multiplier
//! `lambda >= 0`. Rows with `l_k == u_k` are equalities: their multiplier has
//! free sign and they are never dropped.
//!
//! With the Cholesky factor `H = L L'` (faer, once in
//! [`prepare`](QpSolver::prepare)) and `J = L^{-T}` (so `J' H J = I`), the
//! solver keeps `J~ = J Q` and an upper triangular `R` with
//! `J~' N_A = [R; 0]` for the normals `N_A` of the `q` working-set
//! constraints. Then, with `J~ = [J1 J2]`,
//!
//! * the minimiser on the working set is `x = J1 R^{-T} b_A - J2 J2' g` and its
//!   multipliers are `lambda = R^{-1} (R^{-T} b_A + J1' g)`;
//! * for a violated constraint `n_p`, with `d = J~' n_p`, the primal step
//!   direction is `z = J2 d2` and the dual one `r = R^{-1} d1`;
//! * adding a constraint zeroes `d[q+1..]` by Givens rotations of the columns
//!   of `J~`, `O(n (n - q))`; dropping one restores the triangle of `R` by
//!   Givens rotations, `O(n (q - k))`.
//!
//! `J~` and `R` depend on `H`, `C` and the working set only, not on `g`, `l`,
//! `u`: they are the warm start. A solve recomputes `x` and `lambda` for the
//! new data from the kept factorization (`O(n^2)`), drops constraints whose
//! side became infinite and then, one at a time, inequality constraints with a
//! negative multiplier, and continues with the dual iterations from that dual
//! feasible point. Every [`ActiveSetSettings::refactor_interval`] warm solves
//! the factorization is rebuilt from `J` for the kept working set, bounding
//! the drift of the rotations.
//!
//! Degeneracy: a violated constraint whose normal is (numerically) in the span
//! of the working set (`||d2|| <= dependency_tolerance * ||d||`) is never
//! added; the solver takes the pure dual step that drops a blocking
//! constraint, or, when no inequality multiplier blocks, reports
//! [`QpError::Infeasible`] (the violated constraint is a nonnegative
//! combination of active ones) — provided the violation exceeds
//! [`ActiveSetSettings::infeasibility_tolerance`]; a smaller violation of a
//! dependent constraint is rounding error of an ill-conditioned working set
//! (nearly parallel active rows) and that constraint is left out for the rest
//! of the solve ([`ActiveSetSolver::skipped_constraints`]). Between
//! additions `x` and the multipliers take their primal and dual steps; when
//! no violated constraint is left they are recomputed from the factorization
//! and the search runs once more, so active constraints stay satisfied to
//! rounding even with large multipliers. Ties in the ratio test go to the lowest
//! working-set position, ties in the choice of the violated constraint to the
//! lowest index, so solves are deterministic. Every add/drop step counts
//! against [`ActiveSetSettings::max_iterations`]
//! ([`QpError::IterationLimit`]); a non-finite iterate gives
//! [`QpError::Numerical`]. After any error the next solve starts cold.
//!
//! All buffers are sized in `prepare`; a successful `solve` allocates nothing
//! (error messages do allocate their text).
//!
//! A QP with slack variables (bound `[0, inf)`, decoupled in `H`) is solved
//! through its hard problem first: slacks removed, exact-negative row pairs
//! merged into two-sided rows; the softened QP is solved only when the hard
//! answer is not its optimum ([`ActiveSetSettings::eliminate_slacks`],
//! [`ActiveSetSolver::slack_elimination`]).
//!
//! ```
//! use faer::Mat;
//! use omnimpc_qp::{ActiveSetSolver, DenseQp, QpSolver};
//! // min x0^2 + x1^2 - 2 x0 - 2 x1  s.t.  x0 + x1 <= 1   ->  x = (0.5, 0.5)
//! let mut qp = DenseQp::zeros(2, 1);
//! qp.hessian = Mat::from_fn(2, 2, |i, j| if i == j { 2.0 } else { 0.0 });
//! qp.gradient = vec![-2.0, -2.0];
//! qp.constraints = Mat::from_fn(1, 2, |_, _| 1.0);
//! qp.upper = vec![1.0];
//! let mut solver = ActiveSetSolver::default();
//! solver.prepare(&qp)?;
//! solver.solve(&qp)?;
//! assert!((solver.solution()[0] - 0.5).abs() < 1e-12);
//! // multiplier of the row, negative at an upper side: H x + g = C' y
//! assert!((solver.multipliers()[2] + 1.0).abs() < 1e-12);
//! # Ok::<(), omnimpc_qp::QpError>(())
//! ```

mod elastic;
mod kernels;

use faer::Side;
use faer::linalg::solvers::Llt;
use serde::{Deserialize, Serialize};

use crate::qp::{DenseQp, QpError, QpSolveInfo, QpSolver};
use kernels::{Givens, Isa, axpy, dot, dot4, gemv_columns, interleaved_dot4, rotate_columns};

const NAME: &str = "active-set";

/// Relative safety of the row screening in `most_violated` against rounding in
/// the path length and the products.
const SCREEN_SAFETY: f64 = 1.0 + 1e-9;

/// Every this many scans `most_violated` recomputes every row product (and
/// restarts the path length, which bounds its rounding).
const FULL_SCAN_INTERVAL: u32 = 256;

/// Settings of the active-set solver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActiveSetSettings {
    /// Cap on add/drop steps per solve, giving [`QpError::IterationLimit`].
    /// Default `1000`.
    pub max_iterations: usize,
    /// A constraint counts as violated when `(l - a'x) / ||a||` (or
    /// `(a'x - u) / ||a||`) exceeds this. Default `1e-9`.
    pub primal_tolerance: f64,
    /// A working-set multiplier below `-dual_tolerance * max(1, max |lambda|)`
    /// is dropped when the working set is settled (warm start, and when no
    /// violated constraint is left); above that and below 0 it is set to 0. Default `1e-13`:
    /// zeroing a multiplier `-t` leaves `t` in the stationarity, and along the
    /// lightly weighted jerks (`H` eigenvalues near 1e-4) next to slack
    /// multipliers of 1e3..1e5 the former default 1e-10 moved the solution by
    /// up to 1e-5 (ramp, against the polished clarabel reference).
    pub dual_tolerance: f64,
    /// A violated constraint is treated as linearly dependent on the working
    /// set when `||d2|| <= dependency_tolerance * ||d||` (the part of its
    /// normal outside the working set's span, in the metric of `H^{-1}`).
    /// Default `1e-10`.
    pub dependency_tolerance: f64,
    /// A violated constraint that is numerically dependent on the working set
    /// with no blocking multiplier proves infeasibility only when its scaled
    /// violation exceeds this; a smaller violation is rounding (nearly
    /// parallel active rows) and the constraint is left out for the rest of
    /// the solve, so it may end violated by at most this. Default `1e-6`.
    pub infeasibility_tolerance: f64,
    /// Entries of the dual direction `r` at most this (relative to
    /// `max |r|`) do not block the step. Default `1e-13`.
    pub pivot_tolerance: f64,
    /// Rebuild the factorization of the working set from `J` after this many
    /// warm-started solves (0 = never). Default `1000`.
    pub refactor_interval: usize,
    /// Solve the hard problem first when the QP has slack variables
    /// (bound `[0, inf)`, decoupled in `H`): the slacks are removed, rows that
    /// are exact negatives of each other on the other variables are merged
    /// into two-sided rows, and the hard solution is used when it is the
    /// softened problem's optimum (checked through the slacks' multipliers);
    /// otherwise the full problem is solved. Same answer, less work (see
    /// docs/solver.md, "Slack elimination"). Default `true`.
    pub eliminate_slacks: bool,
    /// Screen the rows before recomputing `C x` in the search for a violated
    /// constraint: a row whose distance to its limits exceeds what the moves
    /// of `x` since its last product can have changed (Cauchy–Schwarz) is
    /// skipped. Same choices, fewer products (see docs/solver.md, "Row
    /// screening"); `false` recomputes every product at every scan.
    /// Default `true`.
    pub screen_rows: bool,
    /// Let the dense kernels (the rotations of `J~`, its products with
    /// vectors, `C x`) use AVX2 when the CPU has it (x86_64, detected at
    /// `prepare`). The results are bit-identical either way (the same IEEE
    /// operations in the same order, no fused multiply-add), so a log replays
    /// bit for bit on any x86_64; `false` forces the baseline code.
    /// Default `true`.
    pub vector_extensions: bool,
}

impl Default for ActiveSetSettings {
    fn default() -> Self {
        Self {
            max_iterations: 1000,
            primal_tolerance: 1e-9,
            dual_tolerance: 1e-13,
            dependency_tolerance: 1e-10,
            infeasibility_tolerance: 1e-6,
            pivot_tolerance: 1e-13,
            refactor_interval: 1000,
            eliminate_slacks: true,
            screen_rows: true,
            vector_extensions: true,
        }
    }
}

impl ActiveSetSettings {
    /// Check the settings: at least one iteration, tolerances finite and in
    /// `[0, 1)` (the primal and dependency tolerances strictly positive).
    pub fn validate(&self) -> Result<(), QpError> {
        let bad = |detail: String| QpError::Settings {
            solver: NAME,
            detail,
        };
        if self.max_iterations == 0 {
            return Err(bad("max_iterations must be at least 1".into()));
        }
        for (name, value, strict) in [
            ("primal_tolerance", self.primal_tolerance, true),
            ("dual_tolerance", self.dual_tolerance, false),
            ("dependency_tolerance", self.dependency_tolerance, true),
            (
                "infeasibility_tolerance",
                self.infeasibility_tolerance,
                true,
            ),
            ("pivot_tolerance", self.pivot_tolerance, false),
        ] {
            let low_ok = if strict { value > 0.0 } else { value >= 0.0 };
            if !(low_ok && value < 1.0) {
                return Err(bad(format!(
                    "{name} must be in {}0, 1), got {value}",
                    if strict { "(" } else { "[" }
                )));
            }
        }
        Ok(())
    }
}

/// A run of (mostly) nonzero entries of a general row: columns
/// `start..end`, values at `packed[offset..offset + end - start]`.
#[derive(Clone, Copy, Debug, Default)]
struct Run {
    start: u32,
    end: u32,
    offset: u32,
}

/// Up to four consecutive general rows with the same nonzero runs
/// (`first..first + count`), their entries interleaved four to a column at
/// `interleaved[offset..]` (run after run; unused lanes zero), so that `C x`
/// reads `x` once for the block with eight independent sums in flight.
#[derive(Clone, Copy, Debug, Default)]
struct Block {
    first: u32,
    count: u32,
    offset: u32,
}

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

/// One working-set entry.
#[derive(Clone, Copy, Debug, Default)]
struct Active {
    /// Constraint index: `0..n` bounds, `n..n+m` rows.
    index: usize,
    /// `+1` lower side, `-1` upper side.
    side: f64,
    /// `l == u`: free-sign multiplier, never dropped.
    equality: bool,
}

/// The dense dual active-set solver (see the module documentation).
#[derive(Clone, Default)]
pub struct ActiveSetSolver {
    settings: ActiveSetSettings,
    prepared: bool,
    n: usize,
    m: usize,
    /// `J = L^{-T}`, column-major n x n.
    j0: Vec<f64>,
    /// `J~ = J Q`, column-major n x n.
    jt: Vec<f64>,
    /// Row extent of the columns of `J~`: rows `jt_len[j]..n` of column `j`
    /// are exactly zero. `J` is upper triangular (`j + 1`); a rotation of two
    /// columns gives both the larger extent. Rotations run over the extent
    /// only, so additions right after a cold start or a refactorization
    /// (columns of `J2` still triangular) cost about half; `J~' g`, `J~ v`
    /// and `d = J~' a` skip the zero rows too (bit-identical results).
    jt_len: Vec<usize>,
    /// `R`, column-major n x n, upper triangle of the leading q x q block.
    r: Vec<f64>,
    /// The vector instructions of the dense kernels (from
    /// [`ActiveSetSettings::vector_extensions`] and the CPU, at `prepare`).
    isa: Isa,
    /// `1 / R[j, j]` for `j < q`: the substitutions multiply instead of
    /// dividing (a division's latency is on their dependency chain).
    r_inv_diag: Vec<f64>,
    /// Nonzero masks of the rows, `ceil(n / 64)` words per row, word-major
    /// (see `mask_rows`).
    masks: Vec<u64>,
    /// Nonzero runs of the rows: row `i` is zero outside the column ranges
    /// `segments[segment_start[i]..segment_start[i + 1]]`. The formulation's
    /// rows are sparse (a row of sample `k` touches the jerks `0..=k` of some
    /// axes): products with `C` cost its nonzeros, not `m n`.
    segments: Vec<Run>,
    /// The entries of all runs, contiguous (row after row, run after run).
    packed: Vec<f64>,
    /// Offsets into `segments`, length `m + 1`.
    segment_start: Vec<u32>,
    /// The rows grouped for `C x` (see [`Block`]), `0..n_blocks` used.
    blocks: Vec<Block>,
    n_blocks: usize,
    /// The blocks' entries, interleaved.
    interleaved: Vec<f64>,
    /// `1 / ||a_k||` per constraint (1 for zero rows and for bounds).
    inv_norm: Vec<f64>,
    /// `1 / ||J' a_k||` per constraint (1 for zero rows).
    inv_dual_norm: Vec<f64>,
    /// Working set, positions `0..q`.
    active: Vec<Active>,
    /// Multipliers of the working set, positions `0..q`.
    lambda: Vec<f64>,
    q: usize,
    /// Per constraint: 0 inactive, +1 active at lower, -1 active at upper.
    state: Vec<i8>,
    /// Per constraint: left out of this solve (violation within the
    /// infeasibility tolerance but numerically dependent).
    skipped: Vec<bool>,
    /// Constraints left out in the last solve.
    n_skipped: usize,
    x: Vec<f64>,
    cx: Vec<f64>,
    /// Screening of the row products (see `most_violated`): `x` at the last
    /// scan, the path length of `x` over the scans since the last full one,
    /// whether `cx` belongs to the current rows, the scans since the last
    /// full one, and per row the path length at its last exact product
    /// (`||c_i||` is `1 / inv_norm`).
    scan_x: Vec<f64>,
    scan_path: f64,
    scan_valid: bool,
    scans_since_full: u32,
    row_path: Vec<f64>,
    /// Scratch of a scan, one bit per row (`i % 64` of word `i / 64`): its
    /// product must be recomputed.
    open_rows: Vec<u64>,
    /// Per row, the index of its block in `blocks`.
    block_of_row: Vec<u32>,
    d: Vec<f64>,
    z: Vec<f64>,
    rv: Vec<f64>,
    w: Vec<f64>,
    y: Vec<f64>,
    b_a: Vec<f64>,
    /// `x` was stepped (`x += t z`) since it was last computed from the
    /// factorization.
    x_moved: bool,
    multipliers: Vec<f64>,
    warm: bool,
    warm_solves: usize,
    /// Add/drop steps of the last solve, also when it failed.
    last_iterations: usize,
    /// Set when the prepared QP has slack variables and
    /// [`ActiveSetSettings::eliminate_slacks`] is on: the solves go through
    /// it (and the fields above are unused).
    elastic: Option<Box<elastic::SlackElimination>>,
}

/// The first bit `>= from` set in a bit set of `words` words of 64 bits
/// (`word(w)` is word `w`, bit `i % 64` of word `i / 64` stands for `i`);
/// `usize::MAX` if none.
#[inline(always)]
fn first_set_bit(words: usize, word: impl Fn(usize) -> u64, from: usize) -> usize {
    let mut w = from / 64;
    if w >= words {
        return usize::MAX;
    }
    let mut bits = word(w) & (!0u64 << (from % 64));
    loop {
        if bits != 0 {
            return w * 64 + bits.trailing_zeros() as usize;
        }
        w += 1;
        if w >= words {
            return usize::MAX;
        }
        bits = word(w);
    }
}

/// The first row `>= from` whose bit is set in `words` (`usize::MAX` if
/// none; the caller compares with `m`).
#[inline(always)]
fn next_open_row(words: &[u64], from: usize) -> usize {
    first_set_bit(words.len(), |w| words[w], from)
}

/// What the slack elimination did (see [`ActiveSetSettings::eliminate_slacks`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SlackEliminationReport {
    /// Slack variables removed in the hard problem.
    pub slacks: usize,
    /// General rows of the hard problem (after merging exact negatives).
    pub hard_rows: usize,
    /// Solves answered by the hard problem since `prepare`.
    pub hard_solves: u64,
    /// Solves answered by the softened problem since `prepare`.
    pub soft_solves: u64,
}

/// How a solve ended inside the iteration (before mapping to [`QpError`]).
enum Stop {
    Infeasible {
        index: usize,
        side: f64,
        violation: f64,
    },
    IterationLimit(usize),
    NotFinite,
}

/// Whether the limit of `[l, u]` at `side` (`+1` lower, `-1` upper) exists.
fn side_is_finite(l: f64, u: f64, side: f64) -> bool {
    if side > 0.0 {
        l.is_finite()
    } else {
        u.is_finite()
    }
}

/// Defines the method `$name(&mut self, ..)` that runs `$body` compiled for
/// the target's baseline or, when `self.isa` is [`Isa::Avx2`], for AVX2 (as
/// `$avx2`). `$body` is `#[inline(always)]`, and so are the kernels it calls,
/// so each build holds its own copy of the whole loop nest.
macro_rules! isa_dispatch {
    ($(#[$doc:meta])* fn $name:ident => $body:ident, $avx2:ident (&mut self $(, $arg:ident: $ty:ty)*) $(-> $ret:ty)?) => {
        $(#[$doc])*
        #[inline]
        fn $name(&mut self $(, $arg: $ty)*) $(-> $ret)? {
            match self.isa {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: `Isa::Avx2` is only made by `Isa::detect`, after
                // `is_x86_feature_detected!("avx2")` returned true.
                Isa::Avx2 => unsafe { self.$avx2($($arg),*) },
                Isa::Baseline => self.$body($($arg),*),
            }
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $avx2(&mut self $(, $arg: $ty)*) $(-> $ret)? {
            self.$body($($arg),*)
        }
    };
}

impl ActiveSetSolver {
    /// A solver with `settings` (checked).
    pub fn new(settings: ActiveSetSettings) -> Result<Self, QpError> {
        settings.validate()?;
        Ok(Self {
            settings,
            ..Self::default()
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &ActiveSetSettings {
        &self.settings
    }

    /// Whether the last `prepare` chose the AVX2 build of the hot methods
    /// ([`ActiveSetSettings::vector_extensions`] on and a CPU that has
    /// AVX2). The results do not depend on it.
    pub fn uses_avx2(&self) -> bool {
        self.isa != Isa::Baseline
    }

    /// Multipliers of the last solve, length `n + m` (bounds first, then
    /// rows), signed so that `H x + g = y_bounds + C' y_rows`: positive at an
    /// active lower side, negative at an active upper side, zero when inactive.
    pub fn multipliers(&self) -> &[f64] {
        match &self.elastic {
            Some(e) => e.multipliers(),
            None => &self.multipliers,
        }
    }

    /// The slack elimination's sizes and counts, when the prepared QP has
    /// slack variables and [`ActiveSetSettings::eliminate_slacks`] is on.
    pub fn slack_elimination(&self) -> Option<SlackEliminationReport> {
        self.elastic.as_ref().map(|e| e.report())
    }

    /// Number of violated constraints the last solve left out as numerically
    /// dependent on the working set with a violation within
    /// [`ActiveSetSettings::infeasibility_tolerance`] (0 in well-conditioned
    /// problems).
    pub fn skipped_constraints(&self) -> usize {
        match &self.elastic {
            Some(e) => e.skipped_constraints(),
            None => self.n_skipped,
        }
    }

    /// Number of constraints in the working set after the last solve.
    pub fn active_set_size(&self) -> usize {
        match &self.elastic {
            Some(e) => e.active_set_size(),
            None => self.q,
        }
    }

    /// Lower and upper value of constraint `k` in `qp`.
    #[inline]
    fn limits(&self, qp: &DenseQp, k: usize) -> (f64, f64) {
        if k < self.n {
            (qp.bounds_lower[k], qp.bounds_upper[k])
        } else {
            (qp.lower[k - self.n], qp.upper[k - self.n])
        }
    }

    /// Right-hand side `b` of constraint `k` at `side`.
    #[inline]
    fn rhs(&self, qp: &DenseQp, k: usize, side: f64) -> f64 {
        let (l, u) = self.limits(qp, k);
        if side > 0.0 { l } else { -u }
    }

    /// `a_k' v`.
    #[inline(always)]
    fn row_dot(&self, k: usize, v: &[f64]) -> f64 {
        let n = self.n;
        if k < n {
            v[k]
        } else {
            self.general_dot(k - n, v)
        }
    }

    /// `c_i' v` for general row `i`, over its nonzero runs.
    #[inline(always)]
    fn general_dot(&self, i: usize, v: &[f64]) -> f64 {
        let runs =
            &self.segments[self.segment_start[i] as usize..self.segment_start[i + 1] as usize];
        let mut sum = 0.0;
        for run in runs {
            let (s, e, o) = (run.start as usize, run.end as usize, run.offset as usize);
            sum += dot(&self.packed[o..o + e - s], &v[s..e]);
        }
        sum
    }

    isa_dispatch!(
        /// See [`compute_d_body`](Self::compute_d_body).
        fn compute_d => compute_d_body, compute_d_avx2(&mut self, k: usize, side: f64)
    );

    /// `d = J~' (side a_k)`.
    #[inline(always)]
    fn compute_d_body(&mut self, k: usize, side: f64) {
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
    fn solve_r(&mut self, from_d: bool) {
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
    fn add_constraint_body(&mut self, index: usize, side: f64, equality: bool, lambda_p: f64) {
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
    fn drop_constraint_body(&mut self, k: usize) {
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

    /// `J~ = J` (upper triangular: column `j` has `j + 1` rows).
    fn reset_jt(&mut self) {
        self.jt.copy_from_slice(&self.j0);
        for (j, len) in self.jt_len.iter_mut().enumerate() {
            *len = j + 1;
        }
    }

    /// Start cold: `J~ = J`, empty working set.
    fn cold(&mut self) {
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
    fn refactor(&mut self) {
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
    fn add_if_independent(&mut self, k: usize, side: f64, equality: bool, lambda: f64) {
        let q = self.q;
        self.compute_d(k, side);
        let total = dot(&self.d, &self.d);
        let outside = dot(&self.d[q..], &self.d[q..]);
        let tol = self.settings.dependency_tolerance;
        if outside > tol * tol * total && total > 0.0 {
            self.add_constraint(k, side, equality, lambda);
        }
    }

    /// Make the next solve warm from the working set `entries`
    /// (`(constraint, side)`, side `+1` lower, `-1` upper) for the current
    /// rows: factored from `J` in order, leaving out entries whose side is
    /// infinite in `qp`, repeated ones and ones dependent on those before
    /// them. Allocates nothing.
    fn start_from(&mut self, qp: &DenseQp, entries: &[(usize, f64)]) {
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
    fn warm_start(&mut self, qp: &DenseQp, iterations: &mut usize) -> Result<(), Stop> {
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
    fn gradient_coordinates_body(&mut self, qp: &DenseQp) {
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
    fn settle(&mut self, qp: &DenseQp, iterations: &mut usize) -> Result<(), Stop> {
        self.settle_multipliers(qp, iterations)?;
        self.settle_x();
        Ok(())
    }

    /// The multiplier part of [`settle`](Self::settle): the multipliers of
    /// the working set for the data of `qp`, after dropping (one at a time,
    /// most negative first) inequality entries below `-dual_tolerance`
    /// (relative); leaves `y1 = R^{-T} b_A` in `y` for [`settle_x`](Self::settle_x).
    /// Returns whether it dropped an entry.
    fn settle_multipliers(&mut self, qp: &DenseQp, iterations: &mut usize) -> Result<bool, Stop> {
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
    fn settle_x_body(&mut self) {
        let (n, q) = (self.n, self.q);
        self.x_moved = false;
        // x = J~ (y1, -w2) = J1 y1 - J2 w2 (the coefficients in `z`)
        self.z[..q].copy_from_slice(&self.y[..q]);
        for col in q..n {
            self.z[col] = -self.w[col];
        }
        gemv_columns(&self.jt, n, &self.jt_len, &self.z[..n], &mut self.x);
    }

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
    fn most_violated_body(&mut self, qp: &DenseQp) -> Option<(usize, f64, f64)> {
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

    /// `cx` of a block of two to four rows.
    #[inline(always)]
    fn block_dot(&mut self, b: Block) {
        let first = b.first as usize;
        let runs = &self.segments
            [self.segment_start[first] as usize..self.segment_start[first + 1] as usize];
        let mut acc = [0.0; 4];
        let mut offset = b.offset as usize;
        for run in runs {
            let (s, e) = (run.start as usize, run.end as usize);
            let len = e - s;
            let r = interleaved_dot4(&self.interleaved[offset..offset + 4 * len], &self.x[s..e]);
            for t in 0..4 {
                acc[t] += r[t];
            }
            offset += 4 * len;
        }
        let count = b.count as usize;
        self.cx[first..first + count].copy_from_slice(&acc[..count]);
    }

    /// The dual iterations of Goldfarb–Idnani from the current dual feasible
    /// working set.
    fn iterate(&mut self, qp: &DenseQp, iterations: &mut usize) -> Result<(), Stop> {
        let n = self.n;
        let dep_tol2 = self.settings.dependency_tolerance * self.settings.dependency_tolerance;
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
        }
    }

    fn finish(&mut self, qp: &DenseQp) -> Result<f64, Stop> {
        self.multipliers.fill(0.0);
        let mut lambda_b = 0.0;
        for pos in 0..self.q {
            let e = self.active[pos];
            let lam = self.lambda[pos];
            if !lam.is_finite() {
                return Err(Stop::NotFinite);
            }
            self.multipliers[e.index] = e.side * lam;
            lambda_b += lam * self.rhs(qp, e.index, e.side);
        }
        if self.x.iter().any(|v| !v.is_finite()) {
            return Err(Stop::NotFinite);
        }
        // At the KKT point x'Hx = sum lambda_i b_i - g'x.
        let gx = dot(&qp.gradient, &self.x);
        Ok(0.5 * (lambda_b + gx))
    }

    fn run(&mut self, qp: &DenseQp) -> Result<QpSolveInfo, Stop> {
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

impl QpSolver for ActiveSetSolver {
    fn name(&self) -> &'static str {
        NAME
    }

    fn prepare(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        self.prepared = false;
        self.warm = false;
        self.isa = Isa::detect(self.settings.vector_extensions);
        qp.check(NAME)?;
        let (n, m) = (qp.n(), qp.m());
        // H must be symmetric to 1e-10 of its largest entry; the Cholesky
        // factorization reads the lower triangle.
        let mut h_max = 0.0f64;
        for j in 0..n {
            for i in 0..n {
                h_max = h_max.max(qp.hessian[(i, j)].abs());
            }
        }
        for i in 0..n {
            for j in 0..i {
                let (a, b) = (qp.hessian[(i, j)], qp.hessian[(j, i)]);
                if (a - b).abs() > 1e-10 * h_max {
                    return Err(QpError::InvalidData {
                        solver: NAME,
                        detail: format!("hessian is not symmetric at ({i}, {j}): {a} vs {b}"),
                    });
                }
            }
        }
        self.elastic = None;
        if self.settings.eliminate_slacks {
            let slacks = elastic::find_slacks(qp);
            if !slacks.is_empty() && slacks.len() < n {
                self.elastic = Some(Box::new(elastic::SlackElimination::new(qp, slacks, self)?));
                self.n = n;
                self.m = m;
                self.prepared = true;
                return Ok(());
            }
        }
        let llt = Llt::new(qp.hessian.as_ref(), Side::Lower).map_err(|e| QpError::NotConvex {
            solver: NAME,
            detail: format!("Cholesky factorization failed: {e:?}"),
        })?;
        let l = llt.L();
        // J = L^{-T}: solve L' J = I column by column (J upper triangular).
        self.j0.clear();
        self.j0.resize(n * n, 0.0);
        for col in 0..n {
            // back substitution: L' is upper triangular with (L')[i][k] = L[k][i]
            for i in (0..=col).rev() {
                let mut s = if i == col { 1.0 } else { 0.0 };
                for k in i + 1..=col {
                    s -= l[(k, i)] * self.j0[col * n + k];
                }
                self.j0[col * n + i] = s / l[(i, i)];
            }
        }
        if self.j0.iter().any(|v| !v.is_finite()) {
            return Err(QpError::NotConvex {
                solver: NAME,
                detail: "inverse Cholesky factor is not finite".into(),
            });
        }
        self.n = n;
        self.m = m;
        if !self.load_constraints(qp, true) {
            // `qp.check` above rejected non-finite entries already
            return Err(QpError::InvalidData {
                solver: NAME,
                detail: "constraints are not finite".into(),
            });
        }
        let vec_n = |v: &mut Vec<f64>| {
            v.clear();
            v.resize(n, 0.0);
        };
        self.jt.clear();
        self.jt.resize(n * n, 0.0);
        self.jt_len.clear();
        self.jt_len.resize(n, n);
        self.r.clear();
        self.r.resize(n * n, 0.0);
        self.active.clear();
        self.active.resize(n, Active::default());
        for v in [
            &mut self.lambda,
            &mut self.x,
            &mut self.d,
            &mut self.z,
            &mut self.rv,
            &mut self.w,
            &mut self.y,
            &mut self.b_a,
            &mut self.r_inv_diag,
        ] {
            vec_n(v);
        }
        self.cx.clear();
        self.cx.resize(m, 0.0);
        vec_n(&mut self.scan_x);
        self.multipliers.clear();
        self.multipliers.resize(n + m, 0.0);
        self.state.clear();
        self.state.resize(n + m, 0);
        self.skipped.clear();
        self.skipped.resize(n + m, false);
        self.n_skipped = 0;
        self.q = 0;
        self.warm_solves = 0;
        self.prepared = true;
        Ok(())
    }

    /// Keeps the Cholesky factor of `H` and the warm start (the working set
    /// is refactored for the new rows); allocates nothing.
    fn update_constraints(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        if !self.prepared || qp.n() != self.n || qp.m() != self.m {
            return self.prepare(qp);
        }
        // `H` is not read (its factor is kept): check the rest; the entries
        // of `C` are checked while they are copied.
        qp.check_dimensions(NAME)?;
        qp.check_vectors(NAME)?;
        if let Some(e) = self.elastic.as_mut() {
            let result = e.update_constraints(qp);
            if result.is_err() {
                self.prepared = false;
            }
            return result;
        }
        if !self.load_constraints(qp, false) {
            self.prepared = false;
            self.warm = false;
            return Err(QpError::InvalidData {
                solver: NAME,
                detail: "constraints have a non-finite entry".into(),
            });
        }
        if self.warm {
            // Keep the working set: rebuild its factorization for the new
            // normals (the same path as the periodic refactorization).
            self.refactor();
        } else {
            self.cold();
        }
        Ok(())
    }

    fn solve(&mut self, qp: &DenseQp) -> Result<QpSolveInfo, QpError> {
        if !self.prepared {
            return Err(QpError::InvalidData {
                solver: NAME,
                detail: "solve called before a successful prepare".into(),
            });
        }
        let (n, m) = (self.n, self.m);
        if qp.gradient.len() != n
            || qp.bounds_lower.len() != n
            || qp.bounds_upper.len() != n
            || qp.lower.len() != m
            || qp.upper.len() != m
        {
            return Err(QpError::InvalidData {
                solver: NAME,
                detail: format!(
                    "QP has n = {}, m = {}, prepared for n = {n}, m = {m}",
                    qp.n(),
                    qp.m()
                ),
            });
        }
        qp.check_vectors(NAME)?;
        // branch-free scan first (it vectorizes); the index only on failure
        let crossed = |lower: &[f64], upper: &[f64]| {
            lower
                .iter()
                .zip(upper)
                .fold(false, |bad, (l, u)| bad | (l > u))
        };
        let any_crossed =
            crossed(&qp.bounds_lower, &qp.bounds_upper) | crossed(&qp.lower, &qp.upper);
        for k in (0..n + m).filter(|_| any_crossed) {
            let (l, u) = self.limits(qp, k);
            if l > u {
                let (what, index) = if k < n { ("bound", k) } else { ("row", k - n) };
                self.warm = false;
                return Err(QpError::Infeasible {
                    solver: NAME,
                    detail: format!("{what} {index}: lower {l} > upper {u}"),
                });
            }
        }
        match self.elastic.as_mut() {
            Some(e) => e.solve(qp),
            None => self.solve_checked(qp).map_err(|stop| self.stop_error(stop)),
        }
    }

    fn solution(&self) -> &[f64] {
        match &self.elastic {
            Some(e) => e.solution(),
            None => &self.x,
        }
    }

    fn reset_warm_start(&mut self) {
        self.warm = false;
        if let Some(e) = self.elastic.as_mut() {
            e.reset_warm_start();
        }
    }
}

impl ActiveSetSolver {
    /// Solve `qp` after `solve`'s checks (dimensions, finite vectors,
    /// uncrossed limits), keeping the warm start on success. Allocates
    /// nothing, also on failure.
    fn solve_checked(&mut self, qp: &DenseQp) -> Result<QpSolveInfo, Stop> {
        match self.run(qp) {
            Ok(info) => {
                self.warm = true;
                Ok(info)
            }
            Err(stop) => {
                self.warm = false;
                Err(stop)
            }
        }
    }

    /// The error for a failed solve (allocates its message).
    fn stop_error(&self, stop: Stop) -> QpError {
        let n = self.n;
        match stop {
            Stop::Infeasible {
                index,
                side,
                violation,
            } => {
                let (what, i) = if index < n {
                    ("bound", index)
                } else {
                    ("row", index - n)
                };
                QpError::Infeasible {
                    solver: NAME,
                    detail: format!(
                        "{what} {i} ({} side) is violated by {violation:.3e} and its \
                                 normal is a nonnegative combination of the active constraints",
                        if side > 0.0 { "lower" } else { "upper" }
                    ),
                }
            }
            Stop::IterationLimit(iterations) => QpError::IterationLimit {
                solver: NAME,
                iterations,
            },
            Stop::NotFinite => QpError::Numerical {
                solver: NAME,
                detail: "non-finite iterate (solution or multiplier)".into(),
            },
        }
    }
}

impl ActiveSetSolver {
    /// At most this many nonzero runs are kept per row (more are merged), so
    /// the run buffer has a fixed size `m * MAX_RUNS` and
    /// `update_constraints` never allocates.
    const MAX_RUNS: usize = 8;
    /// Runs separated by fewer zeros than this are merged (a short loop over
    /// zeros is cheaper than another run).
    const RUN_GAP: usize = 4;

    /// Size the row buffers for `n`, `m` (allocates only when the sizes
    /// change, i.e. in `prepare`).
    fn size_row_buffers(&mut self) {
        let (n, m) = (self.n, self.m);
        let words = n.div_ceil(64);
        fn size<T: Clone + Default>(v: &mut Vec<T>, len: usize) {
            if v.len() != len {
                v.clear();
                v.resize(len, T::default());
            }
        }
        size(&mut self.masks, m * words);
        size(&mut self.segments, m * Self::MAX_RUNS);
        size(&mut self.segment_start, m + 1);
        size(&mut self.packed, m * n);
        size(&mut self.blocks, m);
        size(&mut self.interleaved, 2 * m * n);
        size(&mut self.row_path, m);
        size(&mut self.open_rows, m.div_ceil(64));
        size(&mut self.block_of_row, m);
    }

    /// Find the rows' nonzero masks of `C` (column-major, as faer stores
    /// it): bit `j % 64` of `masks[(j / 64) m + i]` is set when
    /// `C[i, j] != 0` (NaN included). One pass over the rows per eight
    /// columns (a compare per entry, no branches, one mask update per row
    /// and group); `C` itself is not copied (the runs are packed from it).
    fn mask_rows(&mut self, qp: &DenseQp) {
        let (n, m) = (self.n, self.m);
        if m == 0 {
            return;
        }
        let c = &qp.constraints;
        self.masks.fill(0);
        let mut j = 0;
        while j < n {
            // groups of eight start at multiples of 8: one mask word each
            let word = j / 64;
            let shift = j % 64;
            let mask = &mut self.masks[word * m..(word + 1) * m];
            let width = (n - j).min(8);
            if width == 8 {
                let col = |t: usize| &c.col_as_slice(j + t)[..m];
                let (c0, c1, c2, c3) = (col(0), col(1), col(2), col(3));
                let (c4, c5, c6, c7) = (col(4), col(5), col(6), col(7));
                for (i, mk) in mask.iter_mut().enumerate() {
                    let bits = (c0[i] != 0.0) as u64
                        | ((c1[i] != 0.0) as u64) << 1
                        | ((c2[i] != 0.0) as u64) << 2
                        | ((c3[i] != 0.0) as u64) << 3
                        | ((c4[i] != 0.0) as u64) << 4
                        | ((c5[i] != 0.0) as u64) << 5
                        | ((c6[i] != 0.0) as u64) << 6
                        | ((c7[i] != 0.0) as u64) << 7;
                    *mk |= bits << shift;
                }
            } else {
                for t in 0..width {
                    let column = &c.col_as_slice(j + t)[..m];
                    let bit = 1u64 << (shift + t);
                    for (mk, &v) in mask.iter_mut().zip(column) {
                        *mk |= if v != 0.0 { bit } else { 0 };
                    }
                }
            }
            j += width;
        }
    }

    /// First column `>= from` whose bit in row `i`'s mask is `one` (`n` if
    /// none).
    #[inline]
    fn next_bit(&self, i: usize, from: usize, one: bool) -> usize {
        let (n, m) = (self.n, self.m);
        let word = |w: usize| {
            let bits = self.masks[w * m + i];
            if one { bits } else { !bits }
        };
        first_set_bit(n.div_ceil(64), word, from).min(n)
    }

    /// The nonzero runs of every row (from the masks) into `segments`, their
    /// entries packed into `packed`, the row norms; then the blocks. Works on
    /// runs, not entries, except for the gather of the nonzero entries.
    ///
    /// Returns `false` when an entry is not finite.
    fn find_segments(&mut self, qp: &DenseQp) -> bool {
        let (n, m) = (self.n, self.m);
        let mut n_runs = 0usize;
        let mut n_packed = 0usize;
        self.segment_start[0] = 0;
        for i in 0..m {
            let first = n_runs;
            let first_packed = n_packed;
            let mut j = self.next_bit(i, 0, true);
            while j < n {
                let start = j;
                let end = self.next_bit(i, start, false);
                let count = n_runs - first;
                if count > 0
                    && (start - (self.segments[n_runs - 1].end as usize) < Self::RUN_GAP
                        || count == Self::MAX_RUNS)
                {
                    self.segments[n_runs - 1].end = end as u32;
                } else {
                    self.segments[n_runs] = Run {
                        start: start as u32,
                        end: end as u32,
                        offset: 0,
                    };
                    n_runs += 1;
                }
                j = self.next_bit(i, end, true);
            }
            self.segment_start[i + 1] = n_runs as u32;
            // gather the runs' entries from the columns of `C`
            let mut sq = 0.0;
            for run in &mut self.segments[first..n_runs] {
                let (s, e) = (run.start as usize, run.end as usize);
                run.offset = n_packed as u32;
                let dst = &mut self.packed[n_packed..n_packed + e - s];
                for (d, col) in dst.iter_mut().zip(s..e) {
                    *d = qp.constraints.col_as_slice(col)[i];
                }
                sq += dot(dst, dst);
                n_packed += e - s;
            }
            if !sq.is_finite() {
                // an infinite or NaN entry (zeros are finite: only the
                // packed entries can be), or an overflowing square
                let row = &self.packed[first_packed..n_packed];
                if !row.iter().all(|v| v.is_finite()) {
                    return false;
                }
            }
            let norm = sq.sqrt();
            self.inv_norm[n + i] = if norm > 0.0 { 1.0 / norm } else { 1.0 };
        }
        self.find_blocks();
        true
    }

    /// Group consecutive rows with identical runs, four at most, and
    /// interleave the entries of the groups of two or more (at most
    /// `2 m n` values: a group of `c >= 2` rows stores `4 / c` times its
    /// entries).
    fn find_blocks(&mut self) {
        let m = self.m;
        let mut n_blocks = 0usize;
        let mut n_inter = 0usize;
        fn runs_of(s: &ActiveSetSolver, i: usize) -> &[Run] {
            &s.segments[s.segment_start[i] as usize..s.segment_start[i + 1] as usize]
        }
        let mut i = 0;
        while i < m {
            let mut count = 1;
            while count < 4 && i + count < m {
                let (a, b) = (runs_of(self, i), runs_of(self, i + count));
                let same = a.len() == b.len()
                    && a.iter()
                        .zip(b)
                        .all(|(x, y)| x.start == y.start && x.end == y.end);
                if !same {
                    break;
                }
                count += 1;
            }
            let offset = n_inter as u32;
            if count > 1 {
                let first_runs = self.segment_start[i] as usize..self.segment_start[i + 1] as usize;
                for (r, run) in first_runs.enumerate() {
                    let len = (self.segments[run].end - self.segments[run].start) as usize;
                    let dst = &mut self.interleaved[n_inter..n_inter + 4 * len];
                    // lane t: row i + t's packed entries of this run
                    for t in 0..4 {
                        if t < count {
                            let seg = self.segments[self.segment_start[i + t] as usize + r];
                            let o = seg.offset as usize;
                            for (d, &v) in
                                dst[t..].iter_mut().step_by(4).zip(&self.packed[o..o + len])
                            {
                                *d = v;
                            }
                        } else {
                            for d in dst[t..].iter_mut().step_by(4) {
                                *d = 0.0;
                            }
                        }
                    }
                    n_inter += 4 * len;
                }
            }
            self.blocks[n_blocks] = Block {
                first: i as u32,
                count: count as u32,
                offset,
            };
            self.block_of_row[i..i + count].fill(n_blocks as u32);
            n_blocks += 1;
            i += count;
        }
        self.n_blocks = n_blocks;
    }

    /// Copy `C` and its row norms (needs `j0`, `n`, `m` set); no allocation
    /// when the buffers already have the right sizes.
    ///
    /// `dual_norms`: also recompute the rows' `|J' a|` used to rank violated
    /// constraints (`O(m n^2)`); `update_constraints` keeps the previous ones,
    /// which only steer the choice of the next constraint, never the answer.
    ///
    /// Returns `false` (the row data is then unusable) when `C` has a
    /// non-finite entry.
    fn load_constraints(&mut self, qp: &DenseQp, dual_norms: bool) -> bool {
        let (n, m) = (self.n, self.m);
        // new rows: the next scan recomputes every product
        self.scan_valid = false;
        self.size_row_buffers();
        if self.inv_norm.len() != n + m {
            self.inv_norm.clear();
            self.inv_norm.resize(n + m, 1.0);
        }
        self.mask_rows(qp);
        if !self.find_segments(qp) {
            return false;
        }
        if !dual_norms && self.inv_dual_norm.len() == n + m {
            return true;
        }
        // |J' a_k| = sqrt(a_k' H^{-1} a_k): bounds from the rows of J, rows
        // from J' a (O(m n^2), once).
        self.inv_dual_norm.clear();
        self.inv_dual_norm.resize(n + m, 1.0);
        for k in 0..n {
            let mut sq = 0.0;
            for col in 0..n {
                let v = self.j0[col * n + k];
                sq += v * v;
            }
            if sq > 0.0 {
                self.inv_dual_norm[k] = 1.0 / sq.sqrt();
            }
        }
        for i in 0..m {
            let mut sq = 0.0;
            for col in 0..n {
                let v = self.general_dot(i, &self.j0[col * n..(col + 1) * n]);
                sq += v * v;
            }
            if sq > 0.0 {
                self.inv_dual_norm[n + i] = 1.0 / sq.sqrt();
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn spd(n: usize) -> Mat<f64> {
        // A fixed SPD matrix: tridiagonal 4 on the diagonal, 1 off it.
        Mat::from_fn(n, n, |i, j| {
            if i == j {
                4.0
            } else if i.abs_diff(j) == 1 {
                1.0
            } else {
                0.0
            }
        })
    }

    fn solve(qp: &DenseQp) -> (ActiveSetSolver, Result<QpSolveInfo, QpError>) {
        let mut s = ActiveSetSolver::default();
        s.prepare(qp).unwrap();
        let r = s.solve(qp);
        (s, r)
    }

    #[test]
    fn unconstrained_minimum_is_minus_h_inverse_g() {
        let n = 5;
        let mut qp = DenseQp::zeros(n, 0);
        qp.hessian = spd(n);
        let xs = [1.0, -2.0, 0.5, 3.0, -1.0];
        // g = -H x*  so that x* = -H^{-1} g
        qp.gradient = (0..n)
            .map(|i| -(0..n).map(|j| qp.hessian[(i, j)] * xs[j]).sum::<f64>())
            .collect();
        let (s, r) = solve(&qp);
        let info = r.unwrap();
        for i in 0..n {
            assert!((s.solution()[i] - xs[i]).abs() < 1e-12, "{i}");
        }
        assert!((info.objective - qp.objective(&xs)).abs() < 1e-10);
        assert_eq!(info.iterations, 0);
    }

    #[test]
    fn one_active_row_by_hand() {
        // min 1/2 |x - p|^2, p = (2, 1), s.t. x0 + 2 x1 <= 1.
        // Projection: x = p - t (1, 2), t = (p0 + 2 p1 - 1) / 5 = 3/5.
        let mut qp = DenseQp::zeros(2, 1);
        qp.hessian = Mat::identity(2, 2);
        qp.gradient = vec![-2.0, -1.0];
        qp.constraints = Mat::from_fn(1, 2, |_, j| [1.0, 2.0][j]);
        qp.upper = vec![1.0];
        let (s, r) = solve(&qp);
        r.unwrap();
        assert!((s.solution()[0] - (2.0 - 0.6)).abs() < 1e-12);
        assert!((s.solution()[1] - (1.0 - 1.2)).abs() < 1e-12);
        assert!((s.multipliers()[2] + 0.6).abs() < 1e-12);
        // The same row as a lower side with the opposite sign gives the same x.
        qp.constraints = Mat::from_fn(1, 2, |_, j| [-1.0, -2.0][j]);
        qp.upper = vec![f64::INFINITY];
        qp.lower = vec![-1.0];
        let (s, r) = solve(&qp);
        r.unwrap();
        assert!((s.solution()[1] - (1.0 - 1.2)).abs() < 1e-12);
        assert!((s.multipliers()[2] - 0.6).abs() < 1e-12);
    }

    #[test]
    fn box_qp_with_diagonal_hessian_is_a_clamp() {
        let n = 6;
        let mut qp = DenseQp::zeros(n, 0);
        let h = [1.0, 2.0, 0.5, 3.0, 1.5, 4.0];
        qp.hessian = Mat::from_fn(n, n, |i, j| if i == j { h[i] } else { 0.0 });
        qp.gradient = vec![-3.0, 4.0, 0.1, -0.3, 6.0, 0.0];
        qp.bounds_lower = vec![-1.0; n];
        qp.bounds_upper = vec![1.0, 1.0, 1.0, 1.0, f64::INFINITY, 1.0];
        qp.bounds_lower[4] = -10.0;
        let (s, r) = solve(&qp);
        r.unwrap();
        for i in 0..n {
            let free = -qp.gradient[i] / h[i];
            let expect = free.clamp(qp.bounds_lower[i], qp.bounds_upper[i]);
            assert!((s.solution()[i] - expect).abs() < 1e-12, "{i}");
        }
    }

    #[test]
    fn equality_row_and_two_sided_rows() {
        // min 1/2|x|^2 - x0 s.t. x0 + x1 + x2 = 3 (equality), 0 <= x1 - x2 <= 0.5
        // Without the two-sided row: x = p - t 1 with p = (1,0,0), t = -2/3
        // -> (5/3, 2/3, 2/3): x1 - x2 = 0 inside [0, 0.5].
        let mut qp = DenseQp::zeros(3, 2);
        qp.hessian = Mat::identity(3, 3);
        qp.gradient = vec![-1.0, 0.0, 0.0];
        qp.constraints = Mat::from_fn(2, 3, |i, j| [[1.0, 1.0, 1.0], [0.0, 1.0, -1.0]][i][j]);
        qp.lower = vec![3.0, 0.0];
        qp.upper = vec![3.0, 0.5];
        let (mut s, r) = solve(&qp);
        r.unwrap();
        let x = s.solution().to_vec();
        assert!((x[0] - 5.0 / 3.0).abs() < 1e-12 && (x[1] - 2.0 / 3.0).abs() < 1e-12);
        // Push x1 up: gradient -2 on x1 -> unconstrained in the plane would
        // give x1 - x2 = 2 > 0.5: the upper side becomes active.
        qp.gradient = vec![-1.0, -2.0, 0.0];
        s.solve(&qp).unwrap();
        let x = s.solution();
        assert!((x[0] + x[1] + x[2] - 3.0).abs() < 1e-12);
        assert!((x[1] - x[2] - 0.5).abs() < 1e-12);
        // closed form: minimise with both rows as equalities; stationarity
        // x = p + a e + b f, e = (1,1,1), f = (0,1,-1), p = (1,2,0):
        // e.x = 3 -> 3 + 3a = 3 -> a = 0; f.x = 0.5 -> 2 + 2b = 0.5 -> b = -0.75
        assert!((x[0] - 1.0).abs() < 1e-12);
        assert!((x[1] - 1.25).abs() < 1e-12);
        assert!((s.multipliers()[4] + 0.75).abs() < 1e-12);
    }

    #[test]
    fn contradictory_rows_are_infeasible() {
        let mut qp = DenseQp::zeros(2, 2);
        qp.hessian = Mat::identity(2, 2);
        qp.constraints = Mat::from_fn(2, 2, |i, _| if i == 0 { 1.0 } else { 2.0 });
        qp.lower = vec![1.0, f64::NEG_INFINITY];
        qp.upper = vec![f64::INFINITY, 1.0]; // x0+x1 >= 1 and 2(x0+x1) <= 1
        let (_, r) = solve(&qp);
        assert!(matches!(r, Err(QpError::Infeasible { .. })), "{r:?}");
        // l > u directly
        qp.lower = vec![1.0, 2.0];
        qp.upper = vec![f64::INFINITY, 1.0];
        let (_, r) = solve(&qp);
        assert!(matches!(r, Err(QpError::Infeasible { .. })), "{r:?}");
    }

    #[test]
    fn contradiction_below_the_infeasibility_tolerance_is_skipped() {
        // x0 + x1 >= 2 and x0 + x1 <= 2 - gap, H = I, g = 0.
        let make = |gap: f64| {
            let mut qp = DenseQp::zeros(2, 2);
            qp.hessian = Mat::identity(2, 2);
            qp.constraints = Mat::from_fn(2, 2, |_, _| 1.0);
            qp.lower = vec![2.0, f64::NEG_INFINITY];
            qp.upper = vec![f64::INFINITY, 2.0 - gap];
            qp
        };
        let gap = 1e-8 * 2f64.sqrt(); // scaled violation 1e-8 < 1e-6
        let (s, r) = solve(&make(gap));
        r.unwrap();
        assert_eq!(s.skipped_constraints(), 1);
        assert!((s.solution()[0] - 1.0).abs() < 1e-12);
        let (s, r) = solve(&make(1e-3));
        assert!(matches!(r, Err(QpError::Infeasible { .. })), "{r:?}");
        assert_eq!(s.skipped_constraints(), 0);
    }

    #[test]
    fn duplicated_row_is_handled_by_the_dual_step() {
        // The same row three times (degenerate): x0 + x1 >= 2 with H = I, g = 0.
        let mut qp = DenseQp::zeros(2, 3);
        qp.hessian = Mat::identity(2, 2);
        qp.constraints = Mat::from_fn(3, 2, |i, _| 1.0 + i as f64);
        qp.lower = vec![2.0, 4.0, 6.0];
        let (s, r) = solve(&qp);
        r.unwrap();
        assert!((s.solution()[0] - 1.0).abs() < 1e-12);
        assert!((s.solution()[1] - 1.0).abs() < 1e-12);
        assert_eq!(s.active_set_size(), 1);
    }

    #[test]
    fn iteration_cap_and_not_convex_and_bad_dimensions() {
        let mut qp = DenseQp::zeros(3, 0);
        qp.hessian = Mat::identity(3, 3);
        qp.gradient = vec![-5.0; 3];
        qp.bounds_upper = vec![1.0; 3];
        let mut s = ActiveSetSolver::new(ActiveSetSettings {
            max_iterations: 2,
            ..ActiveSetSettings::default()
        })
        .unwrap();
        s.prepare(&qp).unwrap();
        assert!(matches!(
            s.solve(&qp),
            Err(QpError::IterationLimit { iterations: 2, .. })
        ));
        let mut asym = qp.clone();
        asym.hessian[(0, 1)] = 1e-3;
        assert!(matches!(s.prepare(&asym), Err(QpError::InvalidData { .. })));
        let mut bad = qp.clone();
        bad.hessian[(2, 2)] = -1.0;
        assert!(matches!(s.prepare(&bad), Err(QpError::NotConvex { .. })));
        // after a failed prepare, solve is refused
        assert!(matches!(s.solve(&qp), Err(QpError::InvalidData { .. })));
        s.prepare(&qp).unwrap();
        let mut short = qp.clone();
        short.gradient.pop();
        assert!(matches!(s.solve(&short), Err(QpError::InvalidData { .. })));
        let mut nan = qp.clone();
        nan.bounds_upper[1] = f64::NAN;
        assert!(matches!(s.solve(&nan), Err(QpError::InvalidData { .. })));
    }

    #[test]
    fn settings_validate_and_serde_defaults() {
        assert!(ActiveSetSettings::default().validate().is_ok());
        for bad in [
            ActiveSetSettings {
                max_iterations: 0,
                ..Default::default()
            },
            ActiveSetSettings {
                primal_tolerance: 0.0,
                ..Default::default()
            },
            ActiveSetSettings {
                dual_tolerance: f64::NAN,
                ..Default::default()
            },
        ] {
            assert!(matches!(bad.validate(), Err(QpError::Settings { .. })));
            assert!(ActiveSetSolver::new(bad).is_err());
        }
        let s: ActiveSetSettings = serde_json::from_str(r#"{"max_iterations": 7}"#).unwrap();
        assert_eq!(s.max_iterations, 7);
        assert_eq!(s.refactor_interval, 1000);
        assert!(serde_json::from_str::<ActiveSetSettings>(r#"{"max_iter": 7}"#).is_err());
    }

    #[test]
    fn refactor_keeps_the_answer() {
        let n = 4;
        let mut qp = DenseQp::zeros(n, 2);
        qp.hessian = spd(n);
        qp.gradient = vec![-3.0, -1.0, 2.0, -4.0];
        qp.constraints = Mat::from_fn(2, n, |i, j| ((i + 1) * (j + 2)) as f64 * 0.1 + 0.3);
        qp.upper = vec![0.2, 0.1];
        qp.bounds_lower = vec![-0.5; n];
        let mut every = ActiveSetSolver::new(ActiveSetSettings {
            refactor_interval: 1,
            ..Default::default()
        })
        .unwrap();
        let mut never = ActiveSetSolver::new(ActiveSetSettings {
            refactor_interval: 0,
            ..Default::default()
        })
        .unwrap();
        every.prepare(&qp).unwrap();
        never.prepare(&qp).unwrap();
        for step in 0..5 {
            qp.gradient[0] += 0.3 * step as f64;
            qp.upper[1] -= 0.05;
            every.solve(&qp).unwrap();
            never.solve(&qp).unwrap();
            for i in 0..n {
                assert!((every.solution()[i] - never.solution()[i]).abs() < 1e-10);
            }
        }
    }

    #[test]
    fn next_open_row_matches_a_plain_search() {
        // words with bits at word edges, an empty word and a full one
        let words = [1u64 << 63 | 1, 0, !0, 1 << 17];
        let set = |i: usize| words[i / 64] >> (i % 64) & 1 == 1;
        for from in 0..4 * 64 + 3 {
            let expect = (from..4 * 64).find(|&i| set(i)).unwrap_or(usize::MAX);
            assert_eq!(next_open_row(&words, from), expect, "from {from}");
        }
        assert_eq!(next_open_row(&[], 0), usize::MAX);
    }

    /// The runs, packed entries, norms and blocks equal those of a plain
    /// row scan (the previous implementation), for rows over more than one
    /// mask word, with short gaps (merged), more than `MAX_RUNS` runs, zero
    /// rows and groups of equal rows; a non-finite entry is refused.
    #[test]
    fn row_runs_match_a_plain_row_scan() {
        let (n, m) = (150, 40);
        let entry = |i: usize, j: usize| -> f64 {
            let v = 0.5 + ((i * 7 + j * 13) % 11) as f64;
            match i % 8 {
                0 => 0.0, // zero row
                1 => {
                    if j.is_multiple_of(9) {
                        v
                    } else {
                        0.0
                    }
                } // 17 runs
                2 => {
                    if j.is_multiple_of(3) {
                        v
                    } else {
                        0.0
                    }
                } // gaps of 2
                3 | 4 => {
                    if (60..70).contains(&j) || j > 140 {
                        1.0 + j as f64
                    } else {
                        0.0
                    }
                }
                5 => {
                    if j == 63 || j == 64 || j == 149 {
                        v
                    } else {
                        0.0
                    }
                }
                6 => v, // dense
                _ => {
                    if j <= i {
                        v
                    } else {
                        0.0
                    }
                }
            }
        };
        let mut qp = DenseQp::zeros(n, m);
        qp.hessian = spd(n);
        qp.constraints = Mat::from_fn(m, n, entry);
        let mut s = ActiveSetSolver::default();
        s.prepare(&qp).unwrap();
        // reference: the previous row scan
        let mut count_blocks = 0;
        let mut i = 0;
        while i < m {
            let row: Vec<f64> = (0..n).map(|j| entry(i, j)).collect();
            let mut runs: Vec<(usize, usize)> = Vec::new();
            let mut j = 0;
            while j < n {
                if row[j] == 0.0 {
                    j += 1;
                    continue;
                }
                let start = j;
                while j < n && row[j] != 0.0 {
                    j += 1;
                }
                let full = runs.len() == ActiveSetSolver::MAX_RUNS;
                match runs.last_mut() {
                    Some(last) if start - last.1 < ActiveSetSolver::RUN_GAP || full => last.1 = j,
                    _ => runs.push((start, j)),
                }
            }
            let got = &s.segments[s.segment_start[i] as usize..s.segment_start[i + 1] as usize];
            assert_eq!(got.len(), runs.len(), "row {i}");
            let mut sq = 0.0;
            for (run, &(a, b)) in got.iter().zip(&runs) {
                assert_eq!((run.start as usize, run.end as usize), (a, b), "row {i}");
                let o = run.offset as usize;
                assert_eq!(&s.packed[o..o + b - a], &row[a..b], "row {i}");
                sq += dot(&row[a..b], &row[a..b]);
            }
            let inv = if sq > 0.0 { 1.0 / sq.sqrt() } else { 1.0 };
            assert_eq!(s.inv_norm[n + i], inv, "row {i}");
            // blocks: rows 3 and 4 of every 8 share their runs
            let b = s.blocks[count_blocks];
            assert_eq!(b.first as usize, i);
            let expect = if i % 8 == 3 { 2 } else { 1 };
            assert_eq!(b.count as usize, expect, "row {i}");
            for r in i..i + expect {
                assert_eq!(s.block_of_row[r] as usize, count_blocks, "row {r}");
            }
            count_blocks += 1;
            i += expect;
        }
        assert_eq!(s.n_blocks, count_blocks);
        // C x over blocks and runs equals the dense product
        s.x = (0..n).map(|j| 0.1 * j as f64 - 3.0).collect();
        s.scan_valid = false;
        s.most_violated(&qp);
        for i in 0..m {
            let dense: f64 = (0..n).map(|j| entry(i, j) * s.x[j]).sum();
            assert!(
                (s.cx[i] - dense).abs() <= 1e-9 * (1.0 + dense.abs()),
                "row {i}"
            );
        }
        for bad in [f64::NAN, f64::INFINITY] {
            let mut q2 = qp.clone();
            q2.constraints[(5, 77)] = bad;
            assert!(matches!(
                s.update_constraints(&q2),
                Err(QpError::InvalidData { .. })
            ));
            s.prepare(&qp).unwrap();
        }
    }

    #[test]
    fn update_constraints_matches_a_fresh_solve() {
        // A box of rows around a shifted target; rotating some rows (as a
        // yaw replan does) keeps the working set (refactored for the new
        // rows) and must give the same answer as a solver prepared from
        // scratch.
        let n = 8;
        let m = 12;
        let mut qp = DenseQp::zeros(n, m);
        qp.hessian = spd(n);
        qp.gradient = (0..n).map(|i| -3.0 + 0.7 * i as f64).collect();
        let row = |i: usize, angle: f64, j: usize| -> f64 {
            let (s, c) = angle.sin_cos();
            match (j + i) % 4 {
                0 => c,
                1 => s,
                2 => -s * 0.5,
                _ => {
                    if j <= i % n {
                        0.25
                    } else {
                        0.0
                    }
                }
            }
        };
        qp.constraints = Mat::from_fn(m, n, |i, j| row(i, 0.0, j));
        qp.upper = (0..m).map(|i| 0.1 + 0.05 * i as f64).collect();
        qp.bounds_lower = vec![-0.4; n];
        qp.bounds_upper = vec![0.6; n];
        let mut warm = ActiveSetSolver::default();
        warm.prepare(&qp).unwrap();
        warm.solve(&qp).unwrap();
        assert!(warm.active_set_size() >= 3, "{}", warm.active_set_size());
        for step in 1..6 {
            let angle = 0.15 * step as f64;
            // only the even rows turn
            qp.constraints =
                Mat::from_fn(m, n, |i, j| row(i, if i % 2 == 0 { angle } else { 0.0 }, j));
            qp.gradient[step] += 0.2;
            warm.update_constraints(&qp).unwrap();
            let info = warm.solve(&qp).unwrap();
            let mut fresh = ActiveSetSolver::default();
            fresh.prepare(&qp).unwrap();
            let cold = fresh.solve(&qp).unwrap();
            assert!(
                (info.objective - cold.objective).abs() <= 1e-10 * cold.objective.abs().max(1.0),
                "step {step}: {} vs {}",
                info.objective,
                cold.objective
            );
            for i in 0..n {
                assert!(
                    (warm.solution()[i] - fresh.solution()[i]).abs() < 1e-9,
                    "step {step} x[{i}]"
                );
            }
        }
    }
}
