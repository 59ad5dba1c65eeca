//! A yaw replan in place: the rows that depend on the yaw plan are
//! rotations of fixed per-sample rows (Toeplitz rows of the jerk and CoP
//! responses times the row's rotated direction), so their entries are
//! rewritten column by column from those, without building dense rows.

use super::{MpcProblem, Row};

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
        let mut moved = 0u64;
        for j in 0..self.masses {
            for a in 0..2 {
                for t in 0..self.steps {
                    let col = self.var(j, a, t);
                    let first = self.sample_rows[t];
                    let (cop, position) = (&self.cop_markov[j][..], &self.markov[0][..]);
                    let (velocity, acceleration) = (&self.markov[1][..], &self.markov[2][..]);
                    let column = &mut self.qp.constraints.col_as_slice_mut(col)[first..];
                    for ((c, &row), normal) in column
                        .iter_mut()
                        .zip(&self.rows[first..])
                        .zip(&self.row_normal[first..])
                    {
                        let n = normal[a];
                        let v = match row {
                            Row::Cop(_, k) => {
                                let v = 0.0 + n * cop[k - t];
                                if j == 0 { v + -n * position[k - t] } else { v }
                            }
                            Row::Velocity(_, k) if j == 0 => 0.0 + n * velocity[k - t],
                            Row::Acceleration(_, k) if j == 0 => 0.0 + n * acceleration[k - t],
                            Row::Wheel(_, sign, k) if j == 0 => {
                                let s = if sign == 0 { 1.0 } else { -1.0 };
                                0.0 + (s * n) * velocity[k - t]
                            }
                            Row::Body(jj, _, sign, k) if j == 0 || j == jj => {
                                let s = if sign == 0 { 1.0 } else { -1.0 };
                                let scale = if j == 0 { -s * n } else { s * n };
                                0.0 + scale * position[k - t]
                            }
                            // not in this column, or not turned (tilt rows)
                            _ => continue,
                        };
                        moved |= is_zero(*c) ^ is_zero(v);
                        *c = v;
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
