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
//! [`prepare`](crate::QpSolver::prepare)) and `J = L^{-T}` (so `J' H J = I`), the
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

use crate::qp::{DenseQp, QpError};
use kernels::Isa;
use rows::{Block, Run};

pub use settings::ActiveSetSettings;

const NAME: &str = "active-set";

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
    /// The packed entries in column order, for a reload of new values.
    gather: gather::GatherMap,
    /// The bases of turned rows over the packed entries (see `turned`).
    turned: turned::TurnedBases,
    /// The layout of the widest pattern of turned rows, when tabulated (see
    /// `wide`).
    wide: Option<Box<wide::WideLayout>>,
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
    /// [`ActiveSetSettings::max_iterations`] as configured (the settings'
    /// value is the cap in effect, [`QpSolver::set_iteration_cap`]).
    configured_max_iterations: usize,
    /// The entries of `multipliers` the last solve set (the others are
    /// zero), cleared by the next one instead of all `n + m`; capacity `n`.
    multipliers_set: Vec<usize>,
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
        pub(super) fn $name(&mut self $(, $arg: $ty)*) $(-> $ret)? {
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

mod factorization;
mod gather;
mod iteration;
mod rows;
mod screening;
mod settings;
mod solver;
mod turned;
mod warm;
mod wide;

#[cfg(test)]
mod tests;

impl ActiveSetSolver {
    /// A solver with `settings` (checked).
    pub fn new(settings: ActiveSetSettings) -> Result<Self, QpError> {
        settings.validate()?;
        Ok(Self {
            configured_max_iterations: settings.max_iterations,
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
}
