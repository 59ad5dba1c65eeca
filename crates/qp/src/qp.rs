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
use serde::{Deserialize, Serialize};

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

    /// Objective `1/2 x'Hx + g'x` at `x` (length n; extra entries are
    /// ignored, missing ones read as zero).
    pub fn objective(&self, x: &[f64]) -> f64 {
        let n = self.n().min(x.len()).min(self.hessian.nrows());
        let mut value = 0.0;
        for j in 0..n {
            let mut hx = 0.0;
            for i in 0..n {
                hx += self.hessian[(i, j)] * x[i];
            }
            value += x[j] * (0.5 * hx + self.gradient[j]);
        }
        value
    }

    /// The value `C[i, :] x` of constraint row `i` at `x` (length n).
    pub fn row_activity(&self, i: usize, x: &[f64]) -> f64 {
        (0..self.n()).map(|j| self.constraints[(i, j)] * x[j]).sum()
    }

    /// The Euclidean norm of constraint row `i`, floored at 1e-300 so that it
    /// can divide a violation.
    pub fn row_norm(&self, i: usize) -> f64 {
        (0..self.n())
            .map(|j| self.constraints[(i, j)].powi(2))
            .sum::<f64>()
            .sqrt()
            .max(1e-300)
    }

    /// Residual `(H x + g - y_b - C' y_r)[i]` of the stationarity condition
    /// for variable `i`, with `y` the multipliers of the simple bounds first
    /// (length n) and of the rows after them (length m), positive at a lower
    /// side.
    pub fn stationarity_residual(&self, i: usize, x: &[f64], y: &[f64]) -> f64 {
        let (n, m) = (self.n(), self.m());
        let mut r = self.gradient[i] - y[i];
        for j in 0..n {
            r += self.hessian[(i, j)] * x[j];
        }
        for k in 0..m {
            r -= self.constraints[(k, i)] * y[n + k];
        }
        r
    }

    /// Check that all dimensions agree and that no entry is NaN (infinite
    /// entries are allowed only in the bounds, `lower` and `upper`).
    /// `solver` names the caller in the error.
    pub fn check(&self, solver: &'static str) -> Result<(), QpError> {
        self.check_dimensions(solver)?;
        let n = self.n();
        let m = self.m();
        let bad = |detail: String| QpError::InvalidData { solver, detail };
        for j in 0..n {
            for i in 0..n {
                if !self.hessian[(i, j)].is_finite() {
                    return Err(bad(format!("hessian[({i}, {j})] is not finite")));
                }
            }
        }
        for j in 0..n {
            for i in 0..m {
                if !self.constraints[(i, j)].is_finite() {
                    return Err(bad(format!("constraints[({i}, {j})] is not finite")));
                }
            }
        }
        self.check_vectors(solver)
    }

    /// The dimension checks of [`check`](Self::check) alone (no entry is read).
    pub fn check_dimensions(&self, solver: &'static str) -> Result<(), QpError> {
        let n = self.n();
        let m = self.m();
        let bad = |detail: String| QpError::InvalidData { solver, detail };
        if self.hessian.nrows() != n || self.hessian.ncols() != n {
            return Err(bad(format!(
                "hessian is {}x{}, gradient has length {n}",
                self.hessian.nrows(),
                self.hessian.ncols()
            )));
        }
        if self.bounds_lower.len() != n || self.bounds_upper.len() != n {
            return Err(bad(format!(
                "bounds have lengths {}/{}, expected {n}",
                self.bounds_lower.len(),
                self.bounds_upper.len()
            )));
        }
        if self.constraints.nrows() != m || self.constraints.ncols() != n || self.upper.len() != m {
            return Err(bad(format!(
                "constraints are {}x{}, lower/upper have lengths {m}/{}, expected {m}x{n}",
                self.constraints.nrows(),
                self.constraints.ncols(),
                self.upper.len()
            )));
        }
        Ok(())
    }

    /// The per-cycle part of [`check`](Self::check): `g` finite, no NaN in the
    /// bounds, `lower`, `upper` (lengths assumed checked). Allocates only when
    /// it returns an error.
    pub fn check_vectors(&self, solver: &'static str) -> Result<(), QpError> {
        // Branch-free scans first (they vectorize); the index only on failure.
        let all_finite = |v: &[f64]| v.iter().fold(true, |ok, x| ok & x.is_finite());
        let no_nan = |v: &[f64]| v.iter().fold(true, |ok, x| ok & !x.is_nan());
        let vectors = [
            ("bounds_lower", &self.bounds_lower),
            ("bounds_upper", &self.bounds_upper),
            ("lower", &self.lower),
            ("upper", &self.upper),
        ];
        if all_finite(&self.gradient) && vectors.iter().all(|(_, v)| no_nan(v)) {
            return Ok(());
        }
        let bad = |detail: String| QpError::InvalidData { solver, detail };
        if let Some(j) = self.gradient.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!("gradient[{j}] is not finite")));
        }
        for (name, v) in vectors {
            if let Some(j) = v.iter().position(|v| v.is_nan()) {
                return Err(bad(format!("{name}[{j}] is NaN")));
            }
        }
        Ok(())
    }

    /// Read the JSON export format
    /// `{"n", "m", "H" (row-major n*n), "g", "C" (row-major m*n), "l", "u"}`
    /// where `null` in `l`/`u` stands for `-inf`/`+inf`. The format has no
    /// simple bounds: they come back infinite.
    ///
    /// ```
    /// use omnimpc_qp::DenseQp;
    /// let qp = DenseQp::from_json_str(
    ///     r#"{"n":1,"m":1,"H":[2.0],"g":[-1.0],"C":[1.0],"l":[null],"u":[0.25]}"#,
    /// )?;
    /// assert_eq!(qp.upper, vec![0.25]);
    /// assert!(qp.lower[0].is_infinite());
    /// # Ok::<(), omnimpc_qp::QpError>(())
    /// ```
    pub fn from_json_str(text: &str) -> Result<Self, QpError> {
        let raw: QpJson = serde_json::from_str(text).map_err(|e| QpError::Json {
            detail: e.to_string(),
        })?;
        let (n, m) = (raw.n, raw.m);
        let len = |field: &str, got: usize, want: usize| {
            if got == want {
                Ok(())
            } else {
                Err(QpError::Json {
                    detail: format!("field {field:?} has {got} entries, expected {want}"),
                })
            }
        };
        let nn = n.checked_mul(n).ok_or_else(|| QpError::Json {
            detail: format!("n = {n} is too large"),
        })?;
        let mn = m.checked_mul(n).ok_or_else(|| QpError::Json {
            detail: format!("m = {m} times n = {n} is too large"),
        })?;
        len("H", raw.h.len(), nn)?;
        len("g", raw.g.len(), n)?;
        len("C", raw.c.len(), mn)?;
        len("l", raw.l.len(), m)?;
        len("u", raw.u.len(), m)?;
        let mut qp = DenseQp::zeros(n, m);
        qp.hessian = Mat::from_fn(n, n, |i, j| raw.h[i * n + j]);
        qp.gradient = raw.g;
        qp.constraints = Mat::from_fn(m, n, |i, j| raw.c[i * n + j]);
        qp.lower = raw
            .l
            .iter()
            .map(|v| v.unwrap_or(f64::NEG_INFINITY))
            .collect();
        qp.upper = raw.u.iter().map(|v| v.unwrap_or(f64::INFINITY)).collect();
        Ok(qp)
    }

    /// Write the JSON export format of [`from_json_str`](Self::from_json_str).
    /// Finite simple bounds are appended as unit rows of `C` (after the
    /// general rows, in variable order), so the exported QP has the same
    /// solution. Fails on non-finite `H`, `g` or `C` entries.
    pub fn to_json_string(&self) -> Result<String, QpError> {
        self.check("json").map_err(|e| QpError::Json {
            detail: e.to_string(),
        })?;
        let n = self.n();
        let bounded: Vec<usize> = (0..n)
            .filter(|&j| self.bounds_lower[j].is_finite() || self.bounds_upper[j].is_finite())
            .collect();
        let m = self.m() + bounded.len();
        let opt = |v: f64| if v.is_finite() { Some(v) } else { None };
        let mut c = Vec::with_capacity(m * n);
        for i in 0..self.m() {
            c.extend((0..n).map(|j| self.constraints[(i, j)]));
        }
        for &k in &bounded {
            c.extend((0..n).map(|j| if j == k { 1.0 } else { 0.0 }));
        }
        let raw = QpJson {
            n,
            m,
            h: (0..n * n)
                .map(|k| self.hessian[(k / n.max(1), k % n.max(1))])
                .collect(),
            g: self.gradient.clone(),
            c,
            l: self
                .lower
                .iter()
                .copied()
                .chain(bounded.iter().map(|&j| self.bounds_lower[j]))
                .map(opt)
                .collect(),
            u: self
                .upper
                .iter()
                .copied()
                .chain(bounded.iter().map(|&j| self.bounds_upper[j]))
                .map(opt)
                .collect(),
        };
        serde_json::to_string(&raw).map_err(|e| QpError::Json {
            detail: e.to_string(),
        })
    }
}

/// The JSON export format (field names as exported).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct QpJson {
    n: usize,
    m: usize,
    #[serde(rename = "H")]
    h: Vec<f64>,
    g: Vec<f64>,
    #[serde(rename = "C")]
    c: Vec<f64>,
    l: Vec<Option<f64>>,
    u: Vec<Option<f64>>,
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
    /// The backend stopped with a solution of reduced accuracy (clarabel's
    /// "almost solved" statuses) and the settings do not accept it.
    #[error("QP solved only to reduced accuracy ({solver}): {detail}")]
    Inaccurate {
        /// Solver name.
        solver: &'static str,
        /// The backend's status and residuals.
        detail: String,
    },
    /// A solver setting is out of range.
    #[error("invalid settings ({solver}): {detail}")]
    Settings {
        /// Solver name.
        solver: &'static str,
        /// Which setting and why.
        detail: String,
    },
    /// The JSON export format could not be read or written.
    #[error("QP JSON export format: {detail}")]
    Json {
        /// What is wrong, with the field name.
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
    /// Cap the iterations of the following solves at `cap` (never above the
    /// configured limit; `None`: the configured limit again), e.g. so that a
    /// solve ends before a deadline. A solve that reaches the cap fails as
    /// one at the configured limit does. Allocates nothing. The default
    /// ignores the cap (a backend without an iteration count to bound).
    fn set_iteration_cap(&mut self, cap: Option<usize>) {
        let _ = cap;
    }
    /// Take a new `C` (same dimensions, same `H` as the last
    /// [`prepare`](Self::prepare)), e.g. when the planned yaw rotates the CoP
    /// rows. The default prepares again; a backend that can keep its `H`
    /// factorization overrides it to avoid allocating in the control loop.
    fn update_constraints(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        self.prepare(qp)
    }
    /// Take new values of `C` whose nonzero pattern (which entries are
    /// exactly zero) is that of the `C` of the last
    /// [`prepare`](Self::prepare) or [`update_constraints`](Self::update_constraints)
    /// (or of this call since): e.g. the rows turned by a new yaw plan, with
    /// no entry crossing zero. The caller guarantees the pattern; a backend
    /// may rely on it to skip finding the rows' structure again, with the
    /// same result as [`update_constraints`](Self::update_constraints). The
    /// default calls that.
    fn update_constraint_values(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        self.update_constraints(qp)
    }
    /// Take new values of `C` written by `turn`'s [`apply`](crate::RowTurn::apply)
    /// (its turned columns; the other columns unchanged since the last
    /// update), the nonzero pattern that of the last update as for
    /// [`update_constraint_values`](Self::update_constraint_values). A
    /// backend may compute its copy of the rows from `turn`'s bases instead
    /// of reading `C`. The default calls
    /// [`update_constraint_values`](Self::update_constraint_values).
    fn update_turned_rows(
        &mut self,
        qp: &DenseQp,
        turn: &crate::turn::RowTurn,
    ) -> Result<(), QpError> {
        let _ = turn;
        self.update_constraint_values(qp)
    }
    /// Take a new `C` as [`update_constraints`](Self::update_constraints)
    /// does (any nonzero pattern), written by `turn`'s
    /// [`apply`](crate::RowTurn::apply): a backend may keep `turn`'s bases
    /// over its new rows, so that the next
    /// [`update_turned_rows`](Self::update_turned_rows) with `turn` computes
    /// the rows from them at once. The default calls
    /// [`update_constraints`](Self::update_constraints).
    fn load_turned_rows(
        &mut self,
        qp: &DenseQp,
        turn: &crate::turn::RowTurn,
    ) -> Result<(), QpError> {
        let _ = turn;
        self.update_constraints(qp)
    }
    /// Tabulate, outside the control cycle (after
    /// [`prepare`](Self::prepare); allocates), what a later
    /// [`load_turned_rows`](Self::load_turned_rows) with `turn` needs when
    /// the new pattern is the widest `turn`'s bases allow (every entry with a
    /// nonzero basis nonzero, as once every row is turned off the axes): a
    /// backend may then take that pattern's row structure from the table and
    /// compute the rows from the bases instead of reading `C`, the same rows
    /// bit for bit. The default does nothing.
    fn tabulate_turned_pattern(&mut self, turn: &crate::turn::RowTurn) {
        let _ = turn;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> DenseQp {
        let mut qp = DenseQp::zeros(2, 2);
        qp.hessian = Mat::from_fn(2, 2, |i, j| [[2.0, 0.5], [0.5, 1.0]][i][j]);
        qp.gradient = vec![-1.0, 0.1 + 0.2];
        qp.constraints = Mat::from_fn(2, 2, |i, j| [[1.0, -1.0], [0.3, 0.7]][i][j]);
        qp.lower = vec![f64::NEG_INFINITY, -2.0];
        qp.upper = vec![1.0, f64::INFINITY];
        qp
    }

    #[test]
    fn json_round_trip_is_exact_with_null_infinities() {
        let qp = sample();
        let text = qp.to_json_string().unwrap();
        assert!(text.contains("null"));
        let back = DenseQp::from_json_str(&text).unwrap();
        assert_eq!(back.gradient, qp.gradient); // bit-exact (float_roundtrip)
        assert_eq!(back.lower, qp.lower);
        assert_eq!(back.upper, qp.upper);
        for i in 0..2 {
            for j in 0..2 {
                assert_eq!(back.hessian[(i, j)], qp.hessian[(i, j)]);
                assert_eq!(back.constraints[(i, j)], qp.constraints[(i, j)]);
            }
        }
        assert!(back.bounds_lower.iter().all(|v| *v == f64::NEG_INFINITY));
    }

    #[test]
    fn json_export_turns_finite_bounds_into_unit_rows() {
        let mut qp = sample();
        qp.bounds_upper[1] = 3.0;
        let back = DenseQp::from_json_str(&qp.to_json_string().unwrap()).unwrap();
        assert_eq!(back.m(), 3);
        assert_eq!(back.constraints[(2, 0)], 0.0);
        assert_eq!(back.constraints[(2, 1)], 1.0);
        assert_eq!(back.upper[2], 3.0);
        assert_eq!(back.lower[2], f64::NEG_INFINITY);
        // same objective everywhere
        assert_eq!(back.objective(&[0.3, -0.2]), qp.objective(&[0.3, -0.2]));
    }

    #[test]
    fn json_errors_name_the_field() {
        let e = DenseQp::from_json_str(
            r#"{"n":2,"m":0,"H":[1.0,0.0,0.0],"g":[0.0,0.0],"C":[],"l":[],"u":[]}"#,
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("\"H\" has 3 entries, expected 4"),
            "{e}"
        );
        let e =
            DenseQp::from_json_str(r#"{"n":1,"m":0,"H":[1],"g":[0],"C":[],"l":[],"u":[],"x":1}"#)
                .unwrap_err();
        assert!(matches!(e, QpError::Json { .. }));
        assert!(DenseQp::from_json_str("not json").is_err());
    }

    #[test]
    fn check_reports_dimension_and_nan_errors() {
        let mut qp = sample();
        assert!(qp.check("t").is_ok());
        qp.gradient[1] = f64::NAN;
        let e = qp.check("t").unwrap_err();
        assert!(e.to_string().contains("gradient[1]"), "{e}");
        let mut qp = sample();
        qp.upper.pop();
        assert!(matches!(qp.check("t"), Err(QpError::InvalidData { .. })));
    }
}
