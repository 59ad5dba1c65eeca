//! The clarabel interior-point backend: the reference solver.
//!
//! A [`DenseQp`] becomes clarabel's cone form `min 1/2 x'Px + q'x` subject to
//! `A x + s = b`, `s` in a product of cones:
//!
//! * every simple bound and general row with `lower == upper` (finite) is one
//!   row of a `ZeroConeT` (`a'x = l`);
//! * every finite lower side is a `NonnegativeConeT` row `-a'x + s = -l`,
//!   every finite upper side a `NonnegativeConeT` row `a'x + s = u`;
//! * infinite sides are dropped.
//!
//! The cone structure follows the pattern of finite sides and equalities of
//! the QP. [`QpSolver::prepare`] builds the clarabel solver once (presolve,
//! zero dropping and chordal decomposition off, so data updates are allowed);
//! [`QpSolver::solve`] then only overwrites `q` and `b` through clarabel's
//! `update_q` / `update_b`. If a solve sees a different pattern (a side
//! becomes infinite or finite, a row becomes or stops being an equality), the
//! clarabel solver is rebuilt for that solve — this allocates, as does
//! clarabel's own solve: this backend is the reference, not the real-time
//! path. Clarabel is an interior-point method and has no warm start.
//!
//! Status mapping: `Solved` is success; `AlmostSolved` is success only with
//! [`ClarabelSettings::accept_almost_solved`] (otherwise
//! [`QpError::Inaccurate`]); `PrimalInfeasible` and `AlmostPrimalInfeasible`
//! give [`QpError::Infeasible`]; `DualInfeasible` / `AlmostDualInfeasible`
//! (an unbounded QP, impossible with a positive definite `H`) give
//! [`QpError::NotConvex`]; `MaxIterations` gives [`QpError::IterationLimit`];
//! `NumericalError`, `InsufficientProgress`, `MaxTime`, `CallbackTerminated`
//! and `Unsolved` give [`QpError::Numerical`] naming the status.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolution, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};
use faer::linalg::solvers::Solve;
use serde::{Deserialize, Serialize};

use crate::qp::{DenseQp, QpError, QpSolveInfo, QpSolver};

const NAME: &str = "clarabel";

/// Settings of the clarabel backend.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClarabelSettings {
    /// Interior-point iteration cap. Default `200`.
    pub max_iterations: u32,
    /// Absolute and relative duality-gap tolerance and feasibility tolerance
    /// (clarabel's `tol_gap_abs`, `tol_gap_rel`, `tol_feas`). Default `1e-9`.
    pub tolerance: f64,
    /// Accept clarabel's `AlmostSolved` status (reduced accuracy, around
    /// `1e-5`) as a solution instead of [`QpError::Inaccurate`]. Default `false`.
    pub accept_almost_solved: bool,
    /// Polish a `Solved` point: take the constraints clarabel finds active
    /// (equalities, and inequalities whose dual exceeds their slack), solve
    /// the equality-constrained QP on them exactly (dense KKT system, full
    /// pivoting LU, one step of iterative refinement), correct the guess
    /// (drop the most negative multiplier, add the violated constraints; at
    /// most 20 rounds) and keep the first point that is feasible (every
    /// violation at most `polish_tolerance` per unit row norm) with
    /// multipliers of the right sign (at least
    /// `-polish_tolerance * max(1, max |mu|)`): the KKT point. Otherwise
    /// clarabel's point is kept ([`ClarabelSolver::polished`] is `false`).
    /// Default `false`.
    pub polish: bool,
    /// Feasibility and dual-sign tolerance of the polish. Default `1e-9`.
    pub polish_tolerance: f64,
}

impl Default for ClarabelSettings {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            tolerance: 1e-9,
            accept_almost_solved: false,
            polish: false,
            polish_tolerance: 1e-9,
        }
    }
}

impl ClarabelSettings {
    /// Check the settings: at least one iteration, a tolerance in `(0, 1)`.
    pub fn validate(&self) -> Result<(), QpError> {
        if self.max_iterations == 0 {
            return Err(QpError::Settings {
                solver: NAME,
                detail: "max_iterations must be at least 1".into(),
            });
        }
        if !(self.polish_tolerance > 0.0 && self.polish_tolerance < 1.0) {
            return Err(QpError::Settings {
                solver: NAME,
                detail: format!(
                    "polish_tolerance must be in (0, 1), got {}",
                    self.polish_tolerance
                ),
            });
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(QpError::Settings {
                solver: NAME,
                detail: format!("tolerance must be in (0, 1), got {}", self.tolerance),
            });
        }
        Ok(())
    }
}

/// Which sides of one constraint (bound or row) enter the cone form.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sides {
    None,
    Equality,
    Lower,
    Upper,
    Both,
}

fn sides(lower: f64, upper: f64) -> Sides {
    match (lower.is_finite(), upper.is_finite()) {
        (true, true) if lower == upper => Sides::Equality,
        (true, true) => Sides::Both,
        (true, false) => Sides::Lower,
        (false, true) => Sides::Upper,
        (false, false) => Sides::None,
    }
}

/// The clarabel backend (see the module documentation).
#[derive(Default)]
pub struct ClarabelSolver {
    settings: ClarabelSettings,
    n: usize,
    m: usize,
    /// Upper triangle of `H` (CSC).
    p: Option<CscMatrix<f64>>,
    /// Side pattern of bounds (first n) and rows the current solver was built for.
    pattern: Vec<Sides>,
    solver: Option<DefaultSolver<f64>>,
    q: Vec<f64>,
    b: Vec<f64>,
    /// Copy of the general rows (row-major) for rebuilding `A`.
    rows: Vec<f64>,
    x: Vec<f64>,
    prepared: bool,
    setups: usize,
    polished: bool,
}

impl ClarabelSolver {
    /// A clarabel backend with `settings` (checked).
    pub fn new(settings: ClarabelSettings) -> Result<Self, QpError> {
        settings.validate()?;
        Ok(Self {
            settings,
            n: 0,
            m: 0,
            p: None,
            pattern: Vec::new(),
            solver: None,
            q: Vec::new(),
            b: Vec::new(),
            rows: Vec::new(),
            x: Vec::new(),
            prepared: false,
            setups: 0,
            polished: false,
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &ClarabelSettings {
        &self.settings
    }

    /// How many times a clarabel solver was set up (once per `prepare`, plus
    /// once per solve whose pattern of finite sides or equalities changed).
    pub fn setups(&self) -> usize {
        self.setups
    }

    /// Whether the last successful solve's point is the polished one (see
    /// [`ClarabelSettings::polish`]).
    pub fn polished(&self) -> bool {
        self.polished
    }

    /// The cone rows in order: `(constraint, sign, equality)` with the row
    /// `sign a_k' x (+ s) = b` (see [`Self::fill_b`]).
    fn cone_rows(&self) -> Vec<(usize, f64, bool)> {
        let mut out = Vec::new();
        for (k, s) in self.pattern.iter().enumerate() {
            if *s == Sides::Equality {
                out.push((k, 1.0, true));
            }
        }
        for (k, s) in self.pattern.iter().enumerate() {
            match s {
                Sides::Lower => out.push((k, -1.0, false)),
                Sides::Upper => out.push((k, 1.0, false)),
                Sides::Both => {
                    out.push((k, -1.0, false));
                    out.push((k, 1.0, false));
                }
                Sides::None | Sides::Equality => {}
            }
        }
        out
    }

    /// `a_k' x` for constraint `k` (bound or row).
    fn constraint_dot(&self, k: usize, x: &[f64]) -> f64 {
        let n = self.n;
        if k < n {
            x[k]
        } else {
            let row = &self.rows[(k - n) * n..(k - n + 1) * n];
            row.iter().zip(x).map(|(a, b)| a * b).sum()
        }
    }

    /// The polished point for clarabel's duals `z` and slacks `s` (cone row
    /// order), or `None` when no feasible, dual-feasible point is found.
    ///
    /// Starts from the cone rows with `z > s` (and the equalities), solves the
    /// equality-constrained QP on them, then corrects the guess a few times:
    /// the most negative inequality multiplier leaves, else every violated
    /// cone row joins (constraints active with a tiny multiplier, where
    /// clarabel's `z` and `s` are both near 0, are the usual misses).
    fn polish(&self, qp: &DenseQp, z: &[f64], s: &[f64]) -> Option<Vec<f64>> {
        const ROUNDS: usize = 20;
        let n = self.n;
        let rows = self.cone_rows();
        if rows.len() != z.len() || rows.len() != s.len() || rows.len() != self.b.len() {
            return None;
        }
        let mut in_set: Vec<bool> = (0..rows.len()).map(|r| rows[r].2 || z[r] > s[r]).collect();
        let tol = self.settings.polish_tolerance;
        let norms: Vec<f64> = (0..n + self.m)
            .map(|k| {
                if k < n {
                    1.0
                } else {
                    let row = &self.rows[(k - n) * n..(k - n + 1) * n];
                    row.iter()
                        .map(|v| v * v)
                        .sum::<f64>()
                        .sqrt()
                        .max(f64::MIN_POSITIVE)
                }
            })
            .collect();
        for _ in 0..ROUNDS {
            let active: Vec<usize> = (0..rows.len()).filter(|&r| in_set[r]).collect();
            let (x, mu) = self.solve_kkt(qp, &rows, &active)?;
            // dual signs
            let mu_scale = 1.0;
            let mut worst: Option<(usize, f64)> = None;
            for (pos, &r) in active.iter().enumerate() {
                if !rows[r].2 && mu[pos] < -tol * mu_scale && worst.is_none_or(|w| mu[pos] < w.1) {
                    worst = Some((r, mu[pos]));
                }
            }
            if let Some((r, _)) = worst {
                in_set[r] = false;
                continue;
            }
            // primal feasibility of every cone row
            let mut violated = false;
            for (r, &(k, sign, _)) in rows.iter().enumerate() {
                let v = sign * self.constraint_dot(k, &x) - self.b[r];
                if v / norms[k] > tol && !in_set[r] {
                    in_set[r] = true;
                    violated = true;
                }
            }
            if !violated {
                return Some(x);
            }
        }
        None
    }

    /// Solve `[H N'; N 0] [x; mu] = [-g; b_A]` for the signed normals `N` of
    /// the cone rows `active` (full pivoting LU, one refinement step).
    fn solve_kkt(
        &self,
        qp: &DenseQp,
        rows: &[(usize, f64, bool)],
        active: &[usize],
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let n = self.n;
        let a = active.len();
        let dim = n + a;
        let mut kkt = faer::Mat::<f64>::zeros(dim, dim);
        for j in 0..n {
            for i in 0..n {
                kkt[(i, j)] = qp.hessian[(i, j)];
            }
        }
        for (pos, &r) in active.iter().enumerate() {
            let (k, sign, _) = rows[r];
            for j in 0..n {
                let v = if k < n {
                    if j == k { sign } else { 0.0 }
                } else {
                    sign * self.rows[(k - n) * n + j]
                };
                kkt[(n + pos, j)] = v;
                kkt[(j, n + pos)] = v;
            }
        }
        let mut rhs = faer::Mat::<f64>::zeros(dim, 1);
        for i in 0..n {
            rhs[(i, 0)] = -qp.gradient[i];
        }
        for (pos, &r) in active.iter().enumerate() {
            rhs[(n + pos, 0)] = self.b[r];
        }
        let lu = kkt.full_piv_lu();
        let mut sol = rhs.clone();
        lu.solve_in_place(sol.as_mut());
        let mut residual = rhs;
        for j in 0..dim {
            let v = sol[(j, 0)];
            if v != 0.0 {
                for i in 0..dim {
                    residual[(i, 0)] -= kkt[(i, j)] * v;
                }
            }
        }
        lu.solve_in_place(residual.as_mut());
        for i in 0..dim {
            sol[(i, 0)] += residual[(i, 0)];
        }
        let x: Vec<f64> = (0..n).map(|i| sol[(i, 0)]).collect();
        let mu: Vec<f64> = (n..dim).map(|i| sol[(i, 0)]).collect();
        if x.iter().chain(&mu).all(|v| v.is_finite()) {
            Some((x, mu))
        } else {
            None
        }
    }

    fn clarabel_settings(&self) -> DefaultSettings<f64> {
        DefaultSettings {
            verbose: false,
            max_iter: self.settings.max_iterations,
            tol_gap_abs: self.settings.tolerance,
            tol_gap_rel: self.settings.tolerance,
            tol_feas: self.settings.tolerance,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            ..DefaultSettings::default()
        }
    }

    fn pattern_of(qp: &DenseQp, k: usize) -> Sides {
        let n = qp.n();
        if k < n {
            sides(qp.bounds_lower[k], qp.bounds_upper[k])
        } else {
            sides(qp.lower[k - n], qp.upper[k - n])
        }
    }

    /// Fill `b` in the row order of the cone form for the stored pattern.
    fn fill_b(&mut self, qp: &DenseQp) {
        let n = self.n;
        self.b.clear();
        let value = |k: usize| {
            if k < n {
                (qp.bounds_lower[k], qp.bounds_upper[k])
            } else {
                (qp.lower[k - n], qp.upper[k - n])
            }
        };
        for (k, s) in self.pattern.iter().enumerate() {
            if *s == Sides::Equality {
                self.b.push(value(k).0);
            }
        }
        for (k, s) in self.pattern.iter().enumerate() {
            let (l, u) = value(k);
            match s {
                Sides::Lower => self.b.push(-l),
                Sides::Upper => self.b.push(u),
                Sides::Both => {
                    self.b.push(-l);
                    self.b.push(u);
                }
                Sides::None | Sides::Equality => {}
            }
        }
    }

    /// Build the clarabel solver for the pattern of `qp`.
    fn build(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        let (n, m) = (self.n, self.m);
        self.pattern.clear();
        self.pattern
            .extend((0..n + m).map(|k| Self::pattern_of(qp, k)));
        // A in triplets: equality rows first, then the one-sided rows.
        let mut ti = Vec::new();
        let mut tj = Vec::new();
        let mut tv = Vec::new();
        let mut row = 0usize;
        let mut push_row = |k: usize, sign: f64, row: &mut usize| {
            if k < n {
                ti.push(*row);
                tj.push(k);
                tv.push(sign);
            } else {
                for j in 0..n {
                    let v = self.rows[(k - n) * n + j];
                    if v != 0.0 {
                        ti.push(*row);
                        tj.push(j);
                        tv.push(sign * v);
                    }
                }
            }
            *row += 1;
        };
        let mut n_eq = 0usize;
        for (k, s) in self.pattern.iter().enumerate() {
            if *s == Sides::Equality {
                push_row(k, 1.0, &mut row);
                n_eq += 1;
            }
        }
        for (k, s) in self.pattern.iter().enumerate() {
            match s {
                Sides::Lower => push_row(k, -1.0, &mut row),
                Sides::Upper => push_row(k, 1.0, &mut row),
                Sides::Both => {
                    push_row(k, -1.0, &mut row);
                    push_row(k, 1.0, &mut row);
                }
                Sides::None | Sides::Equality => {}
            }
        }
        let n_rows = row;
        let a = CscMatrix::new_from_triplets(n_rows, n, ti, tj, tv);
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        if n_eq > 0 {
            cones.push(ZeroConeT(n_eq));
        }
        if n_rows > n_eq {
            cones.push(NonnegativeConeT(n_rows - n_eq));
        }
        self.q.clear();
        self.q.extend_from_slice(&qp.gradient);
        self.fill_b(qp);
        let p = self.p.as_ref().ok_or(QpError::Numerical {
            solver: NAME,
            detail: "solve called before prepare".into(),
        })?;
        let solver = DefaultSolver::new(p, &self.q, &a, &self.b, &cones, self.clarabel_settings())
            .map_err(|e| QpError::Numerical {
                solver: NAME,
                detail: format!("setup failed: {e}"),
            })?;
        self.solver = Some(solver);
        self.setups += 1;
        Ok(())
    }
}

impl ClarabelSolver {
    /// `solve`'s checks of `qp` against the prepared one: dimensions, finite
    /// vectors, uncrossed limits.
    fn check_data(&self, qp: &DenseQp) -> Result<(), QpError> {
        if !self.prepared {
            return Err(QpError::InvalidData {
                solver: NAME,
                detail: "solve called before a successful prepare".into(),
            });
        }
        if qp.n() != self.n
            || qp.m() != self.m
            || qp.bounds_lower.len() != self.n
            || qp.bounds_upper.len() != self.n
            || qp.upper.len() != self.m
        {
            return Err(QpError::InvalidData {
                solver: NAME,
                detail: format!(
                    "QP has n = {}, m = {}, prepared for n = {}, m = {}",
                    qp.n(),
                    qp.m(),
                    self.n,
                    self.m
                ),
            });
        }
        qp.check_vectors(NAME)?;
        for k in 0..self.n + self.m {
            let (l, u, what) = if k < self.n {
                (qp.bounds_lower[k], qp.bounds_upper[k], "bound")
            } else {
                (qp.lower[k - self.n], qp.upper[k - self.n], "row")
            };
            if l > u {
                let index = if k < self.n { k } else { k - self.n };
                return Err(QpError::Infeasible {
                    solver: NAME,
                    detail: format!("{what} {index}: lower {l} > upper {u}"),
                });
            }
        }
        Ok(())
    }

    /// Hand `g` and the limits of `qp` to clarabel: updated in place when
    /// the pattern of finite sides is the prepared one, rebuilt otherwise.
    fn load_data(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        let same_pattern = self
            .pattern
            .iter()
            .enumerate()
            .all(|(k, s)| *s == Self::pattern_of(qp, k));
        let updated = same_pattern && {
            self.q.clear();
            self.q.extend_from_slice(&qp.gradient);
            self.fill_b(qp);
            match self.solver.as_mut() {
                Some(solver) => {
                    solver.update_q(&self.q).is_ok() && solver.update_b(&self.b).is_ok()
                }
                None => false,
            }
        };
        if !updated {
            self.build(qp)?;
        }
        Ok(())
    }
}

/// The residuals of clarabel's last solve, for error messages.
fn residuals(sol: &DefaultSolution<f64>) -> String {
    format!(
        "status {:?} after {} iterations, primal residual {:.3e}, dual residual {:.3e}",
        sol.status, sol.iterations, sol.r_prim, sol.r_dual
    )
}

/// The error for clarabel's status after a solve (`Ok` when the solution is
/// accepted: solved, or almost solved when `accept_almost_solved`).
fn check_status(sol: &DefaultSolution<f64>, accept_almost_solved: bool) -> Result<(), QpError> {
    let iterations = sol.iterations as usize;
    let residuals = || residuals(sol);
    let accept = match sol.status {
        SolverStatus::Solved => true,
        SolverStatus::AlmostSolved if accept_almost_solved => true,
        SolverStatus::AlmostSolved => {
            return Err(QpError::Inaccurate {
                solver: NAME,
                detail: residuals(),
            });
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return Err(QpError::Infeasible {
                solver: NAME,
                detail: residuals(),
            });
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            return Err(QpError::NotConvex {
                solver: NAME,
                detail: format!("unbounded (dual infeasible): {}", residuals()),
            });
        }
        SolverStatus::MaxIterations => {
            return Err(QpError::IterationLimit {
                solver: NAME,
                iterations,
            });
        }
        SolverStatus::NumericalError
        | SolverStatus::InsufficientProgress
        | SolverStatus::MaxTime
        | SolverStatus::CallbackTerminated
        | SolverStatus::Unsolved => {
            return Err(QpError::Numerical {
                solver: NAME,
                detail: residuals(),
            });
        }
    };
    debug_assert!(accept);
    Ok(())
}

impl QpSolver for ClarabelSolver {
    fn name(&self) -> &'static str {
        NAME
    }

    fn prepare(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        self.prepared = false;
        self.solver = None;
        qp.check(NAME)?;
        let (n, m) = (qp.n(), qp.m());
        self.n = n;
        self.m = m;
        // Upper triangle of H, column by column.
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for j in 0..n {
            for i in 0..=j {
                let v = 0.5 * (qp.hessian[(i, j)] + qp.hessian[(j, i)]);
                if v != 0.0 || i == j {
                    rowval.push(i);
                    nzval.push(v);
                }
            }
            colptr.push(rowval.len());
        }
        self.p = Some(CscMatrix::new(n, n, colptr, rowval, nzval));
        self.rows.clear();
        for i in 0..m {
            self.rows.extend((0..n).map(|j| qp.constraints[(i, j)]));
        }
        self.x.clear();
        self.x.resize(n, 0.0);
        self.build(qp)?;
        self.prepared = true;
        Ok(())
    }

    fn solve(&mut self, qp: &DenseQp) -> Result<QpSolveInfo, QpError> {
        self.check_data(qp)?;
        self.load_data(qp)?;
        let Some(solver) = self.solver.as_mut() else {
            return Err(QpError::Numerical {
                solver: NAME,
                detail: "no clarabel solver after setup".into(),
            });
        };
        solver.solve();
        let sol = &solver.solution;
        let iterations = sol.iterations as usize;
        check_status(sol, self.settings.accept_almost_solved)?;
        if sol.x.len() != self.n || sol.x.iter().any(|v| !v.is_finite()) {
            return Err(QpError::Numerical {
                solver: NAME,
                detail: format!("non-finite solution ({})", residuals(sol)),
            });
        }
        self.x.copy_from_slice(&sol.x);
        self.polished = false;
        if self.settings.polish && sol.status == SolverStatus::Solved {
            let (z, s) = (sol.z.clone(), sol.s.clone());
            if let Some(x) = self.polish(qp, &z, &s) {
                self.x = x;
                self.polished = true;
            }
        }
        Ok(QpSolveInfo {
            iterations,
            objective: qp.objective(&self.x),
        })
    }

    fn solution(&self) -> &[f64] {
        &self.x
    }

    fn reset_warm_start(&mut self) {
        // An interior-point method starts cold at every solve.
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn diag_qp() -> DenseQp {
        // min (x0 - 1)^2 + (x1 + 2)^2 = x'x - 2 x0 + 4 x1 + const, H = 2 I
        let mut qp = DenseQp::zeros(2, 1);
        qp.hessian = Mat::from_fn(2, 2, |i, j| if i == j { 2.0 } else { 0.0 });
        qp.gradient = vec![-2.0, 4.0];
        qp
    }

    #[test]
    fn unconstrained_minimum() {
        let qp = diag_qp();
        let mut s = ClarabelSolver::default();
        s.prepare(&qp).unwrap();
        let info = s.solve(&qp).unwrap();
        assert!((s.solution()[0] - 1.0).abs() < 1e-7);
        assert!((s.solution()[1] + 2.0).abs() < 1e-7);
        assert!((info.objective + 5.0).abs() < 1e-7);
    }

    #[test]
    fn one_sided_and_equality_rows_and_pattern_change() {
        // x0 + x1 <= 0: minimiser of (x0-1)^2 + (x1+2)^2 is unconstrained (-1 <= 0).
        // With x0 + x1 >= 1 the projection of (1,-2) onto x0+x1 = 1 is (2,-1).
        let mut qp = diag_qp();
        qp.constraints = Mat::from_fn(1, 2, |_, _| 1.0);
        qp.upper = vec![0.0];
        let mut s = ClarabelSolver::default();
        s.prepare(&qp).unwrap();
        s.solve(&qp).unwrap();
        assert!((s.solution()[0] - 1.0).abs() < 1e-7);
        assert_eq!(s.setups(), 1);
        // Same pattern (upper only): update path, no new setup.
        qp.upper = vec![-3.0];
        s.solve(&qp).unwrap();
        assert_eq!(s.setups(), 1);
        // projection of (1,-2) onto x0+x1 = -3: (1,-2) - 0 * ... = (0, -3)
        assert!((s.solution()[0] - 0.0).abs() < 1e-6, "{:?}", s.solution());
        assert!((s.solution()[1] + 3.0).abs() < 1e-6);
        // Pattern change: equality row (rebuild path).
        qp.lower = vec![1.0];
        qp.upper = vec![1.0];
        s.solve(&qp).unwrap();
        assert_eq!(s.setups(), 2);
        assert!((s.solution()[0] - 2.0).abs() < 1e-6, "{:?}", s.solution());
        assert!((s.solution()[1] + 1.0).abs() < 1e-6);
    }

    #[test]
    fn infeasible_bounds_and_rows() {
        let mut qp = diag_qp();
        qp.constraints = Mat::from_fn(1, 2, |_, j| if j == 0 { 1.0 } else { 0.0 });
        qp.lower = vec![2.0];
        qp.bounds_upper = vec![1.0, f64::INFINITY];
        let mut s = ClarabelSolver::default();
        s.prepare(&qp).unwrap();
        assert!(matches!(s.solve(&qp), Err(QpError::Infeasible { .. })));
        qp.lower = vec![3.0];
        qp.upper = vec![2.0];
        assert!(matches!(s.solve(&qp), Err(QpError::Infeasible { .. })));
    }

    #[test]
    fn polish_gives_the_exact_vertex() {
        // min 1/2 |x - p|^2, p = (2, 1), s.t. x0 + 2 x1 <= 1, x1 >= -0.1:
        // projection onto the row: (1.4, -0.2) violates x1 >= -0.1, so both
        // are active: x1 = -0.1, x0 = 1.2; multipliers from H x + g = -N' mu
        // with N = [[1, 2], [0, -1]]: mu1 = 0.8, mu2 = 2 mu1 - 1.1 = 0.5 > 0.
        let mut qp = DenseQp::zeros(2, 1);
        qp.hessian = faer::Mat::identity(2, 2);
        qp.gradient = vec![-2.0, -1.0];
        qp.constraints = faer::Mat::from_fn(1, 2, |_, j| [1.0, 2.0][j]);
        qp.upper = vec![1.0];
        qp.bounds_lower = vec![f64::NEG_INFINITY, -0.1];
        let mut s = ClarabelSolver::new(ClarabelSettings {
            polish: true,
            ..ClarabelSettings::default()
        })
        .unwrap();
        s.prepare(&qp).unwrap();
        s.solve(&qp).unwrap();
        assert!(s.polished());
        assert!((s.solution()[0] - 1.2).abs() < 1e-14, "{:?}", s.solution());
        assert!((s.solution()[1] + 0.1).abs() < 1e-14, "{:?}", s.solution());
        // without polish: clarabel's own accuracy
        let mut plain = ClarabelSolver::default();
        plain.prepare(&qp).unwrap();
        plain.solve(&qp).unwrap();
        assert!(!plain.polished());
        assert!((plain.solution()[0] - 1.2).abs() < 1e-6);
        let bad = ClarabelSettings {
            polish_tolerance: 0.0,
            ..ClarabelSettings::default()
        };
        assert!(matches!(bad.validate(), Err(QpError::Settings { .. })));
    }

    #[test]
    fn settings_validate_and_serde() {
        assert!(ClarabelSettings::default().validate().is_ok());
        let bad = ClarabelSettings {
            tolerance: 0.0,
            ..ClarabelSettings::default()
        };
        assert!(matches!(bad.validate(), Err(QpError::Settings { .. })));
        let s: ClarabelSettings = serde_json::from_str(r#"{"max_iterations": 50}"#).unwrap();
        assert_eq!(s.max_iterations, 50);
        assert_eq!(s.tolerance, 1e-9);
        assert!(serde_json::from_str::<ClarabelSettings>(r#"{"tol": 1}"#).is_err());
    }

    #[test]
    fn solve_before_prepare_is_an_error() {
        let qp = diag_qp();
        let mut s = ClarabelSolver::default();
        assert!(matches!(s.solve(&qp), Err(QpError::InvalidData { .. })));
    }
}
