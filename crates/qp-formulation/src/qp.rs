//! The dense QP exchanged between the formulation and the solvers.
//!
//! ```text
//! minimise    1/2 x' H x + g' x
//! subject to  bounds_lower <= x <= bounds_upper          (simple bounds, n rows)
//!             lower <= C x <= upper                      (general rows, m rows)
//! ```
//! Infinite entries of the bounds mean "no bound". `H` and `C` are fixed per
//! mode (a solver factors them once in [`QpSolver::prepare`]); every cycle
//! changes only `g`, the bounds, `lower` and `upper`.

use faer::Mat;

/// A dense convex QP with simple bounds and two-sided general rows.
#[derive(Clone, Debug)]
pub struct DenseQp {
    /// Hessian `H` (n x n, symmetric positive definite).
    pub hessian: Mat<f64>,
    /// Linear term `g` (n).
    pub gradient: Vec<f64>,
    /// Lower simple bounds on `x` (n; `-inf` = none).
    pub bounds_lower: Vec<f64>,
    /// Upper simple bounds on `x` (n; `+inf` = none).
    pub bounds_upper: Vec<f64>,
    /// General constraint matrix `C` (m x n).
    pub constraints: Mat<f64>,
    /// Lower bounds of `C x` (m; `-inf` = none).
    pub lower: Vec<f64>,
    /// Upper bounds of `C x` (m; `+inf` = none).
    pub upper: Vec<f64>,
}

impl DenseQp {
    /// An unconstrained-by-default QP of `n` variables and `m` general rows:
    /// zero `H`, `g`, `C`, infinite bounds.
    pub fn zeros(n: usize, m: usize) -> Self {
        Self {
            hessian: Mat::zeros(n, n),
            gradient: vec![0.0; n],
            bounds_lower: vec![f64::NEG_INFINITY; n],
            bounds_upper: vec![f64::INFINITY; n],
            constraints: Mat::zeros(m, n),
            lower: vec![f64::NEG_INFINITY; m],
            upper: vec![f64::INFINITY; m],
        }
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.gradient.len()
    }

    /// Number of general rows.
    pub fn m(&self) -> usize {
        self.lower.len()
    }
}

/// What a solve reports besides the solution.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QpSolveInfo {
    /// Iterations (active-set changes, or interior-point iterations).
    pub iterations: usize,
    /// Objective `1/2 x'Hx + g'x` at the solution.
    pub objective: f64,
}

/// Why a QP was not solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// The constraints admit no point.
    #[error("QP infeasible ({solver}): {detail}")]
    Infeasible {
        /// Solver name.
        solver: &'static str,
        /// Which constraint or what evidence.
        detail: String,
    },
    /// The iteration cap was reached.
    #[error("QP not solved in {iterations} iterations ({solver})")]
    IterationLimit {
        /// Solver name.
        solver: &'static str,
        /// Iterations done.
        iterations: usize,
    },
    /// `H` is not positive definite (factorization failed).
    #[error("QP Hessian is not positive definite ({solver}): {detail}")]
    NotConvex {
        /// Solver name.
        solver: &'static str,
        /// Where the factorization failed.
        detail: String,
    },
    /// Dimensions of the data disagree, or a value is NaN.
    #[error("invalid QP data ({solver}): {detail}")]
    InvalidData {
        /// Solver name.
        solver: &'static str,
        /// What is wrong.
        detail: String,
    },
    /// Any other non-solved status of the backend.
    #[error("QP solver {solver} failed: {detail}")]
    Numerical {
        /// Solver name.
        solver: &'static str,
        /// The backend's status.
        detail: String,
    },
}

/// A QP solver: prepared once per (H, C), then solved every cycle.
pub trait QpSolver {
    /// Short backend name for diagnostics (`"active-set"`, `"clarabel"`).
    fn name(&self) -> &'static str;
    /// Take `qp`'s `H` and `C` (factor, allocate workspace). Called at
    /// construction or on a mode change, never in the per-cycle path.
    fn prepare(&mut self, qp: &DenseQp) -> Result<(), QpError>;
    /// Solve `qp` with its current `g`, bounds, `lower`, `upper` and the `H`, `C`
    /// given to [`prepare`](Self::prepare); warm-started from the previous solve.
    fn solve(&mut self, qp: &DenseQp) -> Result<QpSolveInfo, QpError>;
    /// The last solution (length n).
    fn solution(&self) -> &[f64];
    /// Forget the warm start: the next solve starts cold.
    fn reset_warm_start(&mut self);
}
