//! A yaw replan in place: the rows that depend on the yaw plan are
//! rotations of fixed per-sample rows (Toeplitz rows of the jerk and CoP
//! responses times the row's rotated direction), so their entries are
//! rewritten column by column from those, without building dense rows.

use super::{MpcProblem, Row};

/// The entries of a turned row in the columns of one mass: `0 + (scale n) u`
/// with `u` the coefficient of `response` (0 CoP, 1 position, 2 velocity,
/// 3 acceleration) at the row's sample, plus `(base (-n)) u_position`
/// (`base` 1 for the CoP rows' base mass, 0 otherwise), `n` the component of
/// the row's rotated direction along the column's axis. `scale` 0: not in
/// these columns (the entries stay 0). Each entry is the same sum of the same
/// products as the row [`constraint_row`](MpcProblem::constraint_row) builds
/// (a zero term adds nothing).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct TurnTerm {
    scale: f64,
    response: u8,
    base: f64,
}

/// Per mass `j` (outer) and row, the [`TurnTerm`] of `rows`.
pub(super) fn turn_terms(rows: &[Row], masses: usize) -> Vec<TurnTerm> {
    let sign = |s: usize| if s == 0 { 1.0 } else { -1.0 };
    let term = |scale: f64, response: u8| TurnTerm {
        scale,
        response,
        base: 0.0,
    };
    let mut terms = Vec::with_capacity(rows.len() * masses);
    for j in 0..masses {
        terms.extend(rows.iter().map(|&r| match r {
            Row::Cop(..) => TurnTerm {
                base: if j == 0 { 1.0 } else { 0.0 },
                ..term(1.0, 0)
            },
            Row::Velocity(..) if j == 0 => term(1.0, 2),
            Row::Acceleration(..) if j == 0 => term(1.0, 3),
            Row::Wheel(_, s, _) if j == 0 => term(sign(s), 2),
            Row::Body(_, _, s, _) if j == 0 => term(-sign(s), 1),
            Row::Body(jj, _, s, _) if j == jj => term(sign(s), 1),
            _ => TurnTerm::default(),
        }));
    }
    terms
}

impl MpcProblem {
    /// Rewrite the entries of `C` that depend on the yaw plan in use (every
    /// row but the tilt rows; the slack entries are constant), their
    /// directions and bound recipes. Bit for bit what
    /// [`build_constraints`](Self::build_constraints) writes (each entry is
    /// the same sum of the same products), column by column over the rows of
    /// the samples that reach the column. Notes in `pattern_changed`
    /// whether an entry turned zero or nonzero. Allocates nothing.
    pub(super) fn turn_constraints(&mut self) {
        for r in 0..self.rows.len() {
            self.row_normal[r] = self.row_direction(self.rows[r]);
            self.bound_recipes[r] = self.bound_recipe(self.rows[r], self.row_normal[r]);
        }
        if self.tilt.is_some() {
            // the tilt rows do not turn (and the tilt problems keep yaw)
            self.build_constraints();
            return;
        }
        let mut moved = 0u64;
        let m = self.rows.len();
        for j in 0..self.masses {
            let terms = &self.turn_terms[j * m..(j + 1) * m];
            let (cop, position) = (&self.cop_markov[j][..], &self.markov[0][..]);
            let (velocity, acceleration) = (&self.markov[1][..], &self.markov[2][..]);
            for a in 0..2 {
                for t in 0..self.steps {
                    let col = self.var(j, a, t);
                    let column = self.qp.constraints.col_as_slice_mut(col);
                    for k in t..self.steps {
                        // the rows of sample k: one coefficient of each response
                        let u = [cop, position, velocity, acceleration].map(|c| c[k - t]);
                        let rows = self.sample_rows[k]..self.sample_rows[k + 1];
                        for ((c, term), normal) in column[rows.clone()]
                            .iter_mut()
                            .zip(&terms[rows.clone()])
                            .zip(&self.row_normal[rows])
                        {
                            let n = normal[a];
                            let v = (0.0 + (term.scale * n) * u[term.response as usize])
                                + (term.base * -n) * u[1];
                            moved |= is_zero(*c) ^ is_zero(v);
                            *c = v;
                        }
                    }
                }
            }
        }
        self.pattern_changed |= moved != 0;
        self.constraints_changed = true;
    }
}

/// 1 when `v` is zero (of either sign), else 0: branch-free on the bits.
#[inline(always)]
pub(super) fn is_zero(v: f64) -> u64 {
    u64::from(v.to_bits() << 1 == 0)
}
