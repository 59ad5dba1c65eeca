//! [`ActiveSetSettings`]: the tolerances, caps and switches of the solver.

use serde::{Deserialize, Serialize};

use super::NAME;
use crate::qp::QpError;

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
