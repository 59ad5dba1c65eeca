//! Slack elimination: solve the hard problem first.
//!
//! A softened QP carries *slack variables*: a variable `s_j` with the bound
//! `0 <= s_j` (no upper bound) that `H` couples to nothing (`H[i, j] = 0` for
//! `i != j`), entering rows to relax them. When the hard problem (every
//! slack at 0) is feasible and the penalty is exact, the softened optimum
//! has every slack at 0 — in the MPC this is every cycle but the rare ones
//! after a disturbance. Solving with the slacks removed is cheaper: `n`
//! shrinks by the number of slacks (the passes over `J~` go as `n^2`), and
//! rows that differ only in their slack are merged: two rows whose
//! coefficients on the kept variables are exact negatives of each other
//! (a two-sided limit written as two one-sided rows, `a x - s <= u`,
//! `-a x - s <= -l`) become one two-sided row `l <= a x <= u`.
//!
//! The hard solution `x*` with its multipliers `y` (signed so that
//! `H x + g = y_bounds + C' y_rows`) is the softened problem's optimum,
//! with `s = 0`, exactly when every slack's bound multiplier
//! `g_j - sum_r C[r, j] y_r` is nonnegative (stationarity in `s_j`; the rest
//! of the KKT conditions are those of the hard problem). That is checked;
//! the softened problem is solved instead (warm-started on its own
//! factorization) when the check fails, when the hard problem is
//! infeasible or fails, or when a slack's bounds are not `[0, inf)` in that
//! cycle's data. After a fallback the softened problem is solved directly
//! until its solution has every slack at 0 again. The answer is always the
//! softened problem's optimum; only the work differs.

use faer::Mat;

use super::{ActiveSetSolver, SlackEliminationReport, Stop};
use crate::qp::{DenseQp, QpError, QpSolveInfo, QpSolver};

/// How many rows ahead of a row its exact negative is looked for (the
/// formulation writes a two-sided wheel-speed or body limit as two adjacent
/// rows and a polygon's opposite sides half a polygon apart).
const TWIN_WINDOW: usize = 16;

/// A row of the hard problem: general row `row` of the softened problem,
/// merged with row `twin` (its exact negative on the kept variables) when
/// `twin != NO_TWIN`.
#[derive(Clone, Copy, Debug)]
struct HardRow {
    row: u32,
    twin: u32,
}

use super::gather::NO_TWIN;

/// The two problems and their solvers (see the module documentation).
#[derive(Clone)]
pub(super) struct SlackElimination {
    /// The slack variables (indices into the softened problem).
    slacks: Vec<usize>,
    /// The kept variables, in order: variable `i` of the hard problem is
    /// `core[i]`.
    core: Vec<usize>,
    /// The hard problem's rows.
    rows: Vec<HardRow>,
    /// The merged pairs `(row, twin)` of `rows` (capacity `m`).
    twins: Vec<(u32, u32)>,
    /// Scratch of the pairing, per softened row: already taken as a twin.
    taken: Vec<bool>,
    /// Per slack `t`, the nonzeros `(row, coefficient)` of its column of `C`:
    /// `column[column_start[t]..column_start[t + 1]]`.
    column: Vec<(u32, f64)>,
    column_start: Vec<usize>,
    /// The same nonzeros by row: `(slack t, coefficient)` of row `r` at
    /// `row_slacks[row_slack_start[r]..row_slack_start[r + 1]]`, and a
    /// cursor per row to build it.
    row_slacks: Vec<(u32, f64)>,
    row_slack_start: Vec<usize>,
    row_cursor: Vec<usize>,
    /// Per slack, its bound multiplier in the check of a hard answer.
    slack_y: Vec<f64>,
    /// Scratch of a switch to the softened problem: the hard working set in
    /// the softened problem's indices `(constraint, side)`, then every
    /// slack's bound (capacity `n`).
    start_entries: Vec<(usize, f64)>,
    /// The hard problem (its `H` and `C` fixed at prepare /
    /// `update_constraints`, its vectors written every solve).
    hard_qp: DenseQp,
    pub(super) hard: ActiveSetSolver,
    soft: ActiveSetSolver,
    /// Solution and multipliers in the softened problem's layout.
    solution: Vec<f64>,
    multipliers: Vec<f64>,
    /// The entries of `multipliers` a hard answer set (the rest are zero),
    /// cleared before the next one; capacity `n + m`.
    written: Vec<usize>,
    /// `multipliers` holds a softened answer (any entry may be nonzero).
    dense_multipliers: bool,
    /// The last solve's answer came from the softened problem.
    used_soft: bool,
    /// Solve the softened problem directly (after a fallback, until its
    /// solution has every slack at 0 again).
    soft_first: bool,
    /// The softened solver has not seen the last `update_constraints` yet
    /// (it is brought up to date when it is next needed).
    soft_stale: bool,
    /// The same for the hard problem and its solver (an `update_constraints`
    /// while the softened problem is solved directly).
    hard_stale: bool,
    /// The caller's cap on add/drop steps per solve, shared by the hard
    /// attempt (at most half of it) and the softened solve (the rest).
    max_iterations: usize,
    /// Solves answered by the hard problem / by the softened one.
    hard_solves: u64,
    soft_solves: u64,
}

/// The error for a non-finite entry `(r, j)` of `C`.
fn non_finite_entry(r: usize, j: usize, v: f64) -> QpError {
    QpError::InvalidData {
        solver: super::NAME,
        detail: format!("constraints: entry ({r}, {j}) is {v}"),
    }
}

/// The slack variables of `qp`: bound `[0, inf)`, a positive diagonal
/// entry of `H` and no off-diagonal one.
pub(super) fn find_slacks(qp: &DenseQp) -> Vec<usize> {
    let n = qp.n();
    (0..n)
        .filter(|&j| {
            qp.bounds_lower[j] == 0.0
                && qp.bounds_upper[j] == f64::INFINITY
                && qp.hessian[(j, j)] > 0.0
                && (0..n)
                    .all(|i| i == j || (qp.hessian[(i, j)] == 0.0 && qp.hessian[(j, i)] == 0.0))
        })
        .collect()
}

/// Whether merged row `hr`, active at the side of `sign` (`> 0` lower,
/// `< 0` upper), binds at its own row's limit rather than at its twin's:
/// the merged limit is `max(l_r, -u_t)` below and `min(u_r, -l_t)` above;
/// a tie goes to the row itself, and so does an unmerged row.
fn binds_own_limit(qp: &DenseQp, hr: HardRow, sign: f64) -> bool {
    let (r, t) = (hr.row as usize, hr.twin as usize);
    if hr.twin == NO_TWIN {
        true
    } else if sign < 0.0 {
        qp.upper[r] <= -qp.lower[t]
    } else {
        qp.lower[r] >= -qp.upper[t]
    }
}

impl SlackElimination {
    /// Set up both problems for `qp` with the slacks `slacks` (nonempty, not
    /// every variable) and prepare both solvers (`solver` gives their
    /// settings, with the elimination switched off).
    pub(super) fn new(
        qp: &DenseQp,
        slacks: Vec<usize>,
        solver: &ActiveSetSolver,
    ) -> Result<Self, QpError> {
        let (n, m) = (qp.n(), qp.m());
        let mut settings = solver.settings.clone();
        settings.eliminate_slacks = false;
        let max_iterations = settings.max_iterations;
        let mut hard_settings = settings.clone();
        hard_settings.max_iterations = (max_iterations / 2).max(1);
        let core: Vec<usize> = (0..n).filter(|j| !slacks.contains(j)).collect();
        let nc = core.len();
        let mut this = Self {
            column: Vec::with_capacity(m * slacks.len()),
            column_start: Vec::with_capacity(slacks.len() + 1),
            row_slacks: Vec::with_capacity(m * slacks.len()),
            row_slack_start: Vec::with_capacity(m + 1),
            row_cursor: Vec::with_capacity(m),
            slack_y: vec![0.0; slacks.len()],
            start_entries: Vec::with_capacity(n + slacks.len()),
            slacks,
            core,
            rows: Vec::with_capacity(m),
            twins: Vec::with_capacity(m),
            taken: vec![false; m],
            hard_qp: DenseQp::zeros(nc, 0),
            hard: ActiveSetSolver::new(hard_settings)?,
            soft: ActiveSetSolver::new(settings)?,
            solution: vec![0.0; n],
            multipliers: vec![0.0; n + m],
            written: Vec::with_capacity(n + m),
            dense_multipliers: false,
            used_soft: false,
            soft_first: false,
            soft_stale: false,
            hard_stale: false,
            max_iterations,
            hard_solves: 0,
            soft_solves: 0,
        };
        this.hard_qp.hessian =
            Mat::from_fn(nc, nc, |i, j| qp.hessian[(this.core[i], this.core[j])]);
        this.load_rows(qp)?;
        this.hard.prepare(&this.hard_qp)?;
        // the hard rows may be turned from bases: their buffers now
        this.hard.size_turned_buffers();
        this.soft.prepare(qp)?;
        Ok(this)
    }

    /// Pair the rows, fill the hard problem's `C` and the slack columns.
    /// Allocates only when the number of hard rows changes. Fails on a
    /// non-finite entry in a slack column (the hard solver checks the rest).
    fn load_rows(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        // New rows of the same structure (e.g. turned by the planned yaw)
        // usually pair as before: copy with the last pairing, checking on the
        // way that every merged pair is still an exact negative pair; pair
        // again only if one is not. (A pair that could be merged now but was
        // not is only a missed saving.)
        // (`update_constraints` is only called with the prepared dimensions.)
        if self.rows.is_empty() || !self.copy_rows(qp, true) {
            self.pair_rows(qp);
            self.copy_rows(qp, false);
        }
        self.load_slack_columns(qp)
    }

    /// Pair each row with the first later row (within [`TWIN_WINDOW`]) that
    /// is its exact negative on the kept variables.
    fn pair_rows(&mut self, qp: &DenseQp) {
        let m = qp.m();
        let c = &qp.constraints;
        let columns = &self.core;
        let taken = &mut self.taken;
        self.rows.clear();
        taken.fill(false);
        for r in 0..m {
            if taken[r] {
                continue;
            }
            let nonzero = columns.iter().any(|&j| c.col_as_slice(j)[r] != 0.0);
            let mut twin = NO_TWIN;
            if nonzero {
                for s in r + 1..m.min(r + 1 + TWIN_WINDOW) {
                    if !taken[s]
                        && columns.iter().all(|&j| {
                            let col = c.col_as_slice(j);
                            col[s] == -col[r]
                        })
                    {
                        twin = s as u32;
                        taken[s] = true;
                        break;
                    }
                }
            }
            self.rows.push(HardRow {
                row: r as u32,
                twin,
            });
        }
        self.twins.clear();
        self.twins.extend(
            self.rows
                .iter()
                .filter(|hr| hr.twin != NO_TWIN)
                .map(|hr| (hr.row, hr.twin)),
        );
    }

    /// Fill the hard problem's `C` for the pairing. With `check`, returns
    /// whether every merged pair was an exact negative pair (the copy is
    /// unusable otherwise); without, `true` (`false` only if the pairing
    /// names a row beyond `C`, which `pair_rows` never does).
    fn copy_rows(&mut self, qp: &DenseQp, check: bool) -> bool {
        let c = &qp.constraints;
        let core = &self.core;
        let (nc, mh) = (core.len(), self.rows.len());
        if self.hard_qp.m() != mh {
            let hessian = std::mem::replace(&mut self.hard_qp.hessian, Mat::zeros(0, 0));
            self.hard_qp = DenseQp::zeros(nc, mh);
            self.hard_qp.hessian = hessian;
        }
        // every row index below `m` (the pairing was made for these
        // dimensions: checked once here, so the loops below index unchecked)
        let m = c.nrows();
        let in_range = self.rows.iter().all(|hr| (hr.row as usize) < m)
            && self
                .twins
                .iter()
                .all(|&(r, t)| (r as usize) < m && (t as usize) < m);
        if !in_range {
            return false;
        }
        let mut paired = true;
        for (i, &j) in core.iter().enumerate() {
            let src = c.col_as_slice(j);
            debug_assert_eq!(src.len(), m);
            // SAFETY: every index below is below `m = src.len()` (checked above).
            let at = |r: u32| unsafe { *src.get_unchecked(r as usize) };
            let dst = self.hard_qp.constraints.col_as_slice_mut(i);
            for (d, hr) in dst.iter_mut().zip(&self.rows) {
                *d = at(hr.row);
            }
            if check {
                // branch-free over the merged pairs only
                paired &= self
                    .twins
                    .iter()
                    .fold(true, |ok, &(r, t)| ok & (at(t) == -at(r)));
            }
        }
        paired
    }

    /// The nonzeros of the slack columns; fails on a non-finite one (the
    /// hard solver checks the other columns).
    fn load_slack_columns(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        let m = qp.m();
        let c = &qp.constraints;
        self.column.clear();
        self.column_start.clear();
        for &j in &self.slacks {
            self.column_start.push(self.column.len());
            for (r, &v) in c.col_as_slice(j)[..m].iter().enumerate() {
                if v != 0.0 {
                    if !v.is_finite() {
                        return Err(non_finite_entry(r, j, v));
                    }
                    self.column.push((r as u32, v));
                }
            }
        }
        self.column_start.push(self.column.len());
        // by row (counting sort; the capacities were reserved in `new`)
        self.row_slack_start.clear();
        self.row_slack_start.resize(m + 1, 0);
        for &(r, _) in &self.column {
            self.row_slack_start[r as usize + 1] += 1;
        }
        for r in 0..m {
            self.row_slack_start[r + 1] += self.row_slack_start[r];
        }
        self.row_slacks.clear();
        self.row_slacks.resize(self.column.len(), (0, 0.0));
        self.fill_row_slacks(m);
        Ok(())
    }

    /// `row_slacks` from `column` (the counts in `row_slack_start` given).
    fn fill_row_slacks(&mut self, m: usize) {
        self.row_cursor.clear();
        self.row_cursor
            .extend_from_slice(&self.row_slack_start[..m]);
        for t in 0..self.slacks.len() {
            for &(r, v) in &self.column[self.column_start[t]..self.column_start[t + 1]] {
                let pos = &mut self.row_cursor[r as usize];
                self.row_slacks[*pos] = (t as u32, v);
                *pos += 1;
            }
        }
    }

    /// New values of the slack columns' nonzeros (same pattern).
    fn refresh_slack_values(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        let c = &qp.constraints;
        for (t, &j) in self.slacks.iter().enumerate() {
            let col = c.col_as_slice(j);
            for e in &mut self.column[self.column_start[t]..self.column_start[t + 1]] {
                let v = col[e.0 as usize];
                if !v.is_finite() {
                    return Err(non_finite_entry(e.0 as usize, j, v));
                }
                e.1 = v;
            }
        }
        self.fill_row_slacks(qp.m());
        Ok(())
    }

    /// New values of `C`, its nonzero pattern that of the last load (see
    /// [`QpSolver::update_constraint_values`](crate::QpSolver::update_constraint_values)):
    /// the hard problem's entries are copied over the hard solver's runs
    /// only (the rest are zero), the merged pairs checked there, the slack
    /// columns' values refreshed; the same result as
    /// [`update_constraints`](Self::update_constraints), to which it falls
    /// back when the hard problem is stale or a pair is no longer an exact
    /// negative pair.
    pub(super) fn update_constraint_values(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        if self.soft_first {
            // as in `update_constraints`: the softened problem first
            if self.soft_stale {
                self.soft.update_constraints(qp)?;
            } else {
                self.soft.update_constraint_values(qp)?;
            }
            self.soft_stale = false;
            self.hard_stale = true;
            return Ok(());
        }
        if self.hard_stale || !self.hard.prepared {
            return self.update_constraints(qp);
        }
        self.refresh_slack_values(qp)?;
        let c = &qp.constraints;
        let (rows, core) = (&self.rows, &self.core);
        // `hard_qp`'s `C` is left as it is: the hard solver reads it only
        // when it loads its rows in full, and every full load copies the
        // rows again first (`load_rows`); `NO_TWIN` is the gather's
        let (loaded, paired) = self
            .hard
            .reload_by_columns(|j| c.col_as_slice(core[j]), |i| (rows[i].row, rows[i].twin));
        if loaded && !paired {
            return self.update_constraints(qp);
        }
        self.soft_stale = true;
        self.hard.take_rows(loaded)
    }

    /// [`update_constraint_values`](Self::update_constraint_values) for
    /// rows written by `turn`: the hard solver computes its rows from
    /// `turn`'s bases; the slack columns, which must not turn, keep their
    /// values (not read again). Falls back as that one does, and to it when
    /// a slack column is among `turn`'s columns.
    pub(super) fn update_turned_rows(
        &mut self,
        qp: &DenseQp,
        turn: &crate::turn::RowTurn,
    ) -> Result<(), QpError> {
        let slack_turns = self.slacks.iter().any(|&j| j < turn.columns());
        if self.soft_first || self.hard_stale || !self.hard.prepared || slack_turns {
            return self.update_constraint_values(qp);
        }
        let c = &qp.constraints;
        let (rows, core) = (&self.rows, &self.core);
        let (loaded, paired) = self.hard.turn_rows(
            turn,
            |j| c.col_as_slice(core[j]),
            |j| core[j],
            |i| (rows[i].row, rows[i].twin),
        );
        if loaded && !paired {
            return self.update_constraints(qp);
        }
        self.soft_stale = true;
        self.hard.take_rows(loaded)
    }

    /// [`update_constraints`](Self::update_constraints), then `turn`'s bases
    /// gathered over the hard solver's new rows when it took them and no
    /// slack column turns (see [`update_turned_rows`](Self::update_turned_rows)).
    pub(super) fn load_turned_rows(
        &mut self,
        qp: &DenseQp,
        turn: &crate::turn::RowTurn,
    ) -> Result<(), QpError> {
        let slack_turns = self.slacks.iter().any(|&j| j < turn.columns());
        if !self.soft_first && self.hard.prepared && !slack_turns && !turn.unturned() {
            // the widest pattern, tabulated: the hard rows from the bases
            // (the pairing kept: a twin's bases are its row's negatives and
            // its angle its row's, so `load_rows` would keep it; the slack
            // columns do not turn), as `update_constraints` leaves them
            let rows = &self.rows;
            if let Some(loaded) = self.hard.load_wide(turn, &|i| (rows[i].row, rows[i].twin)) {
                self.soft_stale = true;
                self.hard_stale = false;
                return self.hard.take_rows(loaded);
            }
        }
        self.update_constraints(qp)?;
        let hard_took = !self.soft_first && !self.hard_stale && self.hard.prepared;
        if hard_took && !slack_turns && !turn.unturned() {
            let (rows, core) = (&self.rows, &self.core);
            self.hard
                .gather_bases(turn, &|j| core[j], &|i| (rows[i].row, rows[i].twin));
        }
        Ok(())
    }

    /// Tabulate the hard problem's layout of the widest pattern of `turn`'s
    /// rows (see `wide`), for the current pairing, when no slack column
    /// turns.
    pub(super) fn tabulate_turned_pattern(&mut self, turn: &crate::turn::RowTurn) {
        if self.slacks.iter().any(|&j| j < turn.columns()) {
            return;
        }
        let (rows, core) = (&self.rows, &self.core);
        self.hard
            .tabulate_wide(turn, &|j| core[j], &|i| (rows[i].row, rows[i].twin));
    }

    /// New rows (same dimensions, same `H`): both solvers keep their
    /// factorization of `H` and their warm start. The solver that the next
    /// solve does not go to first is updated when it is next needed (its
    /// refactorization would be wasted while the other problem answers).
    pub(super) fn update_constraints(&mut self, qp: &DenseQp) -> Result<(), QpError> {
        if self.soft_first {
            // The next solve goes to the softened problem: bring that one up
            // to date now (this also checks every entry of `C`), the hard one
            // when it is next needed.
            self.soft.update_constraints(qp)?;
            self.soft_stale = false;
            self.hard_stale = true;
            return Ok(());
        }
        self.load_rows(qp)?;
        self.soft_stale = true;
        self.hard_stale = false;
        self.hard.update_constraints(&self.hard_qp)
    }

    /// Forget both warm starts.
    pub(super) fn reset_warm_start(&mut self) {
        self.hard.reset_warm_start();
        self.soft.reset_warm_start();
        self.soft_first = false;
    }

    /// Write this cycle's vectors into the hard problem; `false` when it
    /// cannot stand for the softened one (a slack's bounds are not
    /// `[0, inf)`) or is trivially infeasible (a merged row's limits cross).
    fn load_vectors(&mut self, qp: &DenseQp) -> bool {
        if self
            .slacks
            .iter()
            .any(|&j| qp.bounds_lower[j] != 0.0 || qp.bounds_upper[j] != f64::INFINITY)
        {
            return false;
        }
        let h = &mut self.hard_qp;
        let core = h
            .gradient
            .iter_mut()
            .zip(&mut h.bounds_lower)
            .zip(&mut h.bounds_upper)
            .zip(&self.core);
        for (((g, bl), bu), &j) in core {
            *g = qp.gradient[j];
            *bl = qp.bounds_lower[j];
            *bu = qp.bounds_upper[j];
        }
        // (no NaN here: the caller checked the vectors, so plain comparisons
        // stand for `max` and `min`)
        // (one length for both, so one range check per index)
        let lower = &qp.lower[..];
        let upper = &qp.upper[..lower.len()];
        // `pair_rows` made every row and twin index below the `m` of the
        // pairing (`taken.len()`, its loop bound): with `m` limits here the
        // loop below indexes unchecked (a softened solve otherwise)
        if lower.len() != self.taken.len() {
            return false;
        }
        // SAFETY: `r` and `t` are below `lower.len() = upper.len()` (above).
        let at = |v: &[f64], i: usize| unsafe { *v.get_unchecked(i) };
        let mut crossed = false;
        for ((hl, hu), hr) in h.lower.iter_mut().zip(&mut h.upper).zip(&self.rows) {
            let (r, has_twin) = (hr.row as usize, hr.twin != NO_TWIN);
            let t = if has_twin { hr.twin as usize } else { r };
            let (mut l, mut u) = (at(lower, r), at(upper, r));
            // (branch-free: a row without a twin takes the infinite limits)
            let tl = if has_twin {
                -at(upper, t)
            } else {
                f64::NEG_INFINITY
            };
            let tu = if has_twin {
                -at(lower, t)
            } else {
                f64::INFINITY
            };
            l = if tl > l { tl } else { l };
            u = if tu < u { tu } else { u };
            crossed |= l > u;
            *hl = l;
            *hu = u;
        }
        !crossed
    }

    /// The hard solution in the softened layout, if it is the softened
    /// problem's optimum (every slack's bound multiplier nonnegative).
    fn accept_hard(&mut self, qp: &DenseQp) -> bool {
        let n = qp.n();
        let nc = self.core.len();
        // clear what the last answer left (only the entries a hard answer set)
        if self.dense_multipliers {
            self.multipliers.fill(0.0);
            self.dense_multipliers = false;
        } else {
            for &k in &self.written {
                self.multipliers[k] = 0.0;
            }
        }
        self.written.clear();
        for &j in &self.slacks {
            self.solution[j] = 0.0;
        }
        for (i, &j) in self.core.iter().enumerate() {
            self.solution[j] = self.hard.x[i];
        }
        // The nonzero multipliers are those of the hard working set
        // (`hard.multipliers()[index] = side * lambda`). A merged row's goes
        // to the row whose limit is the binding one (the row itself on a tie).
        let mut scale = 1.0f64;
        for pos in 0..self.hard.q {
            let entry = self.hard.active[pos];
            let y = entry.side * self.hard.lambda[pos];
            if y == 0.0 {
                continue;
            }
            let (k, signed) = if entry.index < nc {
                (self.core[entry.index], y)
            } else {
                let hr = self.rows[entry.index - nc];
                if binds_own_limit(qp, hr, y) {
                    (n + hr.row as usize, y)
                } else {
                    (n + hr.twin as usize, -y)
                }
            };
            self.multipliers[k] = signed;
            self.written.push(k);
            scale = scale.max(y.abs());
        }
        let tolerance = self.hard.settings.dual_tolerance * scale;
        // slack t's bound multiplier g_t - sum_r C[r, t] y_r, over the
        // nonzero row multipliers only
        for (y, &j) in self.slack_y.iter_mut().zip(&self.slacks) {
            *y = qp.gradient[j];
        }
        for &k in self.written.iter().filter(|&&k| k >= n) {
            let y_row = self.multipliers[k];
            let r = k - n;
            for &(t, v) in &self.row_slacks[self.row_slack_start[r]..self.row_slack_start[r + 1]] {
                self.slack_y[t as usize] -= v * y_row;
            }
        }
        for (t, &j) in self.slacks.iter().enumerate() {
            let y = self.slack_y[t];
            if !(y >= -tolerance) {
                return false;
            }
            self.multipliers[j] = y.max(0.0);
            self.written.push(j);
        }
        true
    }

    /// The hard solver's working set in the softened problem's indices
    /// into `start_entries`, followed by every slack's bound `s >= 0`: a
    /// merged row stands for the original row whose limit is the merged one
    /// at the active side (the row's own on a tie).
    fn map_hard_working_set(&mut self, qp: &DenseQp) {
        let (nh, ns) = (self.hard.n, qp.n());
        self.start_entries.clear();
        for pos in 0..self.hard.q {
            let e = self.hard.active[pos];
            let entry = if e.index < nh {
                (self.core[e.index], e.side)
            } else {
                let hr = self.rows[e.index - nh];
                if binds_own_limit(qp, hr, e.side) {
                    (ns + hr.row as usize, e.side)
                } else {
                    (ns + hr.twin as usize, -e.side)
                }
            };
            self.start_entries.push(entry);
        }
        for &j in &self.slacks {
            self.start_entries.push((j, 1.0));
        }
    }

    /// Cap the iterations of the following solves at `limit` (the hard
    /// attempt at half of it, as at construction).
    pub(super) fn set_iteration_limit(&mut self, limit: usize) {
        self.max_iterations = limit;
        self.hard.settings.max_iterations = (limit / 2).max(1);
    }

    /// Solve the softened problem `qp` (already checked by the caller).
    pub(super) fn solve(&mut self, qp: &DenseQp) -> Result<QpSolveInfo, QpError> {
        let mut hard_iterations = 0;
        // the hard problem is tried first; if it does not answer, this
        // solve switches to the softened one
        let switching = !self.soft_first;
        if switching && self.hard_stale {
            self.load_rows(qp)?;
            self.hard.update_constraints(&self.hard_qp)?;
            self.hard_stale = false;
        }
        if switching && self.load_vectors(qp) {
            match self.hard.solve_checked(&self.hard_qp) {
                Ok(info) if self.accept_hard(qp) => {
                    self.used_soft = false;
                    self.hard_solves += 1;
                    return Ok(info);
                }
                Err(Stop::IterationLimit(k)) => hard_iterations = k,
                _ => hard_iterations = self.hard.last_iterations,
            }
        }
        // the softened solve gets what the hard attempt left of the cap
        let remaining = self.max_iterations.saturating_sub(hard_iterations);
        if remaining == 0 {
            self.soft_first = true;
            return Err(self.soft.stop_error(Stop::IterationLimit(hard_iterations)));
        }
        self.soft.settings.max_iterations = remaining;
        if switching {
            // From the hard problem to the softened one: start the latter
            // from the hard working set with every slack at 0 (its own warm
            // start is from its last use, possibly long ago). Its rows are
            // brought up to date without refactoring the old working set.
            if self.soft_stale {
                self.soft.warm = false;
                self.soft.update_constraints(qp)?;
                self.soft_stale = false;
            }
            self.map_hard_working_set(qp);
            self.soft.start_from(qp, &self.start_entries);
        } else if self.soft_stale {
            self.soft.update_constraints(qp)?;
            self.soft_stale = false;
        }
        let mut info = self.soft.solve_checked(qp).map_err(|stop| {
            let stop = match stop {
                Stop::IterationLimit(k) => Stop::IterationLimit(k + hard_iterations),
                other => other,
            };
            self.soft.stop_error(stop)
        })?;
        info.iterations += hard_iterations;
        self.used_soft = true;
        self.soft_solves += 1;
        self.solution.copy_from_slice(&self.soft.x);
        self.multipliers.copy_from_slice(self.soft.multipliers());
        self.dense_multipliers = true;
        self.soft_first = self.slacks.iter().any(|&j| self.solution[j] != 0.0);
        Ok(info)
    }

    pub(super) fn solution(&self) -> &[f64] {
        &self.solution
    }

    pub(super) fn multipliers(&self) -> &[f64] {
        &self.multipliers
    }

    /// The working set of the solver that gave the last answer, counted in
    /// the softened problem (a hard answer adds the slacks' bounds).
    pub(super) fn active_set_size(&self) -> usize {
        if self.used_soft {
            self.soft.q
        } else {
            self.hard.q + self.slacks.len()
        }
    }

    pub(super) fn skipped_constraints(&self) -> usize {
        if self.used_soft {
            self.soft.n_skipped
        } else {
            self.hard.n_skipped
        }
    }

    /// Sizes and counts (see [`SlackEliminationReport`]).
    pub(super) fn report(&self) -> SlackEliminationReport {
        SlackEliminationReport {
            slacks: self.slacks.len(),
            hard_rows: self.rows.len(),
            hard_solves: self.hard_solves,
            soft_solves: self.soft_solves,
        }
    }
}
