//! [`QpSolver`] for [`ActiveSetSolver`]: `prepare` (the Cholesky factor of
//! `H`, `J = L^{-T}`, the rows, the buffers), `update_constraints`, `solve`
//! and the mapping of how a solve stopped to [`QpError`].

use faer::Side;
use faer::linalg::solvers::Llt;

use super::kernels::Isa;
use super::{Active, ActiveSetSolver, NAME, Stop, elastic, gather};
use crate::qp::{DenseQp, QpError, QpSolveInfo, QpSolver};
use crate::turn::RowTurn;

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
        // (at most `n` entries in a working set)
        self.multipliers_set.clear();
        self.multipliers_set.reserve(n);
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
        if let Some(done) = self.start_row_update(qp, elastic::SlackElimination::update_constraints)
        {
            return done;
        }
        let loaded = self.load_constraints(qp, false);
        self.take_rows(loaded)
    }

    /// Keeps the factor of `H`, the rows' runs and blocks, and the warm
    /// start: only the entries, the row norms and the working set's
    /// factorization are recomputed (bit-identical to `update_constraints`
    /// when the pattern is unchanged, as required); allocates nothing.
    fn update_constraint_values(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        if let Some(done) =
            self.start_row_update(qp, elastic::SlackElimination::update_constraint_values)
        {
            return done;
        }
        let c = &qp.constraints;
        let (loaded, _) =
            self.reload_by_columns(|j| c.col_as_slice(j), |i| (i as u32, gather::NO_TWIN));
        self.take_rows(loaded)
    }

    /// [`update_constraint_values`](QpSolver::update_constraint_values)
    /// with the rows computed from `turn`'s bases when every column of the
    /// solver's rows is turned (the slack elimination's hard problem, whose
    /// slack columns are left unread: they do not turn): the same entries,
    /// the row norms to rounding; allocates nothing.
    fn update_turned_rows(&mut self, qp: &DenseQp, turn: &RowTurn) -> Result<(), QpError> {
        if let Some(done) = self.start_row_update(qp, |e, qp| e.update_turned_rows(qp, turn)) {
            return done;
        }
        let c = &qp.constraints;
        let (loaded, _) = self.turn_rows(
            turn,
            |j| c.col_as_slice(j),
            |j| j,
            |i| (i as u32, gather::NO_TWIN),
        );
        self.take_rows(loaded)
    }

    /// [`update_constraints`](QpSolver::update_constraints), then `turn`'s
    /// bases gathered over the new rows (when every column of the solver's
    /// rows is turned, as in `update_turned_rows`). Not while no row is
    /// turned ([`RowTurn::unturned`], e.g. a zero yaw plan): the first turn
    /// from there usually changes the pattern (the entries whose first
    /// basis is zero turn nonzero), which loads the rows again anyway; the
    /// bases are then gathered by that turn. Allocates nothing.
    fn load_turned_rows(&mut self, qp: &DenseQp, turn: &RowTurn) -> Result<(), QpError> {
        if let Some(done) = self.start_row_update(qp, |e, qp| e.load_turned_rows(qp, turn)) {
            return done;
        }
        if !turn.unturned()
            && let Some(loaded) = self.load_wide(turn, &|i| (i as u32, gather::NO_TWIN))
        {
            return self.take_rows(loaded);
        }
        let loaded = self.load_constraints(qp, false);
        if loaded && !turn.unturned() {
            self.gather_bases(turn, &|j| j, &|i| (i as u32, gather::NO_TWIN));
        }
        self.take_rows(loaded)
    }

    /// Tabulates the layout of the widest pattern (the hard problem's, with
    /// the slack elimination) when `turn`'s bases cover the solver's columns.
    fn tabulate_turned_pattern(&mut self, turn: &RowTurn) {
        match self.elastic.as_mut() {
            Some(e) => e.tabulate_turned_pattern(turn),
            None => {
                if self.turned.span_count() != self.m {
                    self.size_turned_buffers();
                }
                self.tabulate_wide(turn, &|j| j, &|i| (i as u32, gather::NO_TWIN));
            }
        }
    }

    fn set_iteration_cap(&mut self, cap: Option<usize>) {
        let configured = self.configured_max_iterations.max(1);
        let limit = cap.map_or(configured, |c| c.clamp(1, configured));
        self.settings.max_iterations = limit;
        if let Some(e) = self.elastic.as_mut() {
            e.set_iteration_limit(limit);
        }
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
        // branch-free scans first (they vectorize), one per pair of limits
        // for a NaN and a crossing at once; the checks' messages and the
        // index only on failure
        let scan = |lower: &[f64], upper: &[f64]| {
            lower
                .iter()
                .zip(upper)
                .fold((false, false), |(nan, bad), (l, u)| {
                    (nan | l.is_nan() | u.is_nan(), bad | (l > u))
                })
        };
        let (nan_bounds, crossed_bounds) = scan(&qp.bounds_lower, &qp.bounds_upper);
        let (nan_rows, crossed_rows) = scan(&qp.lower, &qp.upper);
        let gradient_ok = qp.gradient.iter().fold(true, |ok, g| ok & g.is_finite());
        if nan_bounds | nan_rows | !gradient_ok {
            qp.check_vectors(NAME)?;
        }
        let any_crossed = crossed_bounds | crossed_rows;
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
    /// The start of a row update: `prepare` when not prepared for these
    /// dimensions, the checks (`H` is not read, its factor is kept; the
    /// entries of `C` are checked while they are copied), the slack
    /// elimination's `elastic` update. `None`: the plain solver takes the rows.
    fn start_row_update(
        &mut self,
        qp: &DenseQp,
        elastic: impl FnOnce(&mut elastic::SlackElimination, &DenseQp) -> Result<(), QpError>,
    ) -> Option<Result<(), QpError>> {
        if !self.prepared || qp.n() != self.n || qp.m() != self.m {
            return Some(self.prepare(qp));
        }
        if let Err(e) = qp
            .check_dimensions(NAME)
            .and_then(|()| qp.check_vectors(NAME))
        {
            return Some(Err(e));
        }
        let e = self.elastic.as_mut()?;
        let result = elastic(e, qp);
        if result.is_err() {
            self.prepared = false;
        }
        Some(result)
    }

    /// After new rows were `loaded` (`false`: a non-finite entry), keep the
    /// working set and rebuild its factorization for the new normals (the
    /// same path as the periodic refactorization), or start cold.
    pub(super) fn take_rows(&mut self, loaded: bool) -> Result<(), QpError> {
        if !loaded {
            self.prepared = false;
            self.warm = false;
            return Err(QpError::InvalidData {
                solver: NAME,
                detail: "constraints have a non-finite entry".into(),
            });
        }
        if self.warm {
            self.refactor();
        } else {
            self.cold();
        }
        Ok(())
    }

    /// Solve `qp` after `solve`'s checks (dimensions, finite vectors,
    /// uncrossed limits), keeping the warm start on success. Allocates
    /// nothing, also on failure.
    pub(super) fn solve_checked(&mut self, qp: &DenseQp) -> Result<QpSolveInfo, Stop> {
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
    pub(super) fn stop_error(&self, stop: Stop) -> QpError {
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
