//! The constraint rows `a.J - slack <= upper` and `C`, built in place for
//! the yaw plan in use.

use super::{MpcProblem, Quantity, ROW_GROUP, Row, rotate};

impl MpcProblem {
    /// Adds the coefficient row of constraint `r` (yaw plan in use) to `row`
    /// (zero on entry). Its nonzeros are among the jerks of samples
    /// `0..=k` of every mass and axis and one slack: returns `k` and that slack.
    pub(super) fn constraint_row(&self, r: Row, row: &mut [f64]) -> (usize, Option<usize>) {
        let rot = |k: usize, v: [f64; 2]| rotate(self.plan_cos[k], self.plan_sin[k], v);
        match r {
            Row::Cop(e, k) => {
                let n = rot(k, self.edge_rows[e].0);
                for a in 0..2 {
                    self.add_cop(row, a, k, n[a]);
                    self.add_mass(row, Quantity::Position, 0, a, k, -n[a]);
                }
                row[self.slacks.support + k] = -1.0;
                (k, Some(self.slacks.support + k))
            }
            Row::Velocity(i, k) | Row::Acceleration(i, k) => {
                let n = rot(k, self.polygon_normals[i]);
                let (q, slack) = match r {
                    Row::Velocity(..) => (Quantity::Velocity, self.slacks.velocity),
                    _ => (Quantity::Acceleration, self.slacks.acceleration),
                };
                for a in 0..2 {
                    self.add_mass(row, q, 0, a, k, n[a]);
                }
                row[slack] = -1.0;
                (k, Some(slack))
            }
            Row::Wheel(w, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let n = rot(k, [self.wheel_rows[w][0], self.wheel_rows[w][1]]);
                for a in 0..2 {
                    self.add_mass(row, Quantity::Velocity, 0, a, k, s * n[a]);
                }
                row[self.slacks.wheel] = -1.0;
                (k, Some(self.slacks.wheel))
            }
            Row::Body(j, axis, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let mut e = [0.0; 2];
                e[axis] = 1.0;
                let n = rot(k, e);
                for a in 0..2 {
                    self.add_mass(row, Quantity::Position, j, a, k, s * n[a]);
                    self.add_mass(row, Quantity::Position, 0, a, k, -s * n[a]);
                }
                row[self.slacks.body] = -1.0;
                (k, Some(self.slacks.body))
            }
            Row::EdgeCop(sign, k) => {
                let n = rot(k, self.edge_cop_row(sign).0);
                for a in 0..2 {
                    self.add_cop(row, a, k, n[a]);
                    self.add_mass(row, Quantity::Position, 0, a, k, -n[a]);
                }
                if let Some(e) = self.slacks.edge_cop {
                    row[e] = -1.0;
                }
                (k, self.slacks.edge_cop)
            }
            Row::TiltNonNegative(k) => {
                self.add_tilt(row, false, k, -1.0);
                row[self.slacks.support + k] = -1.0;
                (k, Some(self.slacks.support + k))
            }
            Row::Traction(wheel, sign, k) => (k, Some(self.traction_row(wheel, sign, k, row))),
            Row::TiltTerminal => {
                self.add_tilt(row, false, self.impact, 1.0);
                if let Some(t) = self.slacks.terminal {
                    row[t] = -1.0;
                }
                (self.impact, self.slacks.terminal)
            }
        }
    }

    /// The row `t . (d - b) <= bound` (base yaw frame) of the CoP along the
    /// tilting edge, `sign` 0 towards its end vertex, 1 towards its start
    /// (zero without a tilt part).
    pub(super) fn edge_cop_row(&self, sign: usize) -> ([f64; 2], f64) {
        self.tilt
            .as_ref()
            .map_or(([0.0; 2], 0.0), |t| t.edge_cop_rows[sign.min(1)])
    }

    /// The direction of row `r`'s bound, rotated by the yaw plan in use.
    pub(super) fn row_direction(&self, r: Row) -> [f64; 2] {
        self.row_base_direction(r).map_or([0.0; 2], |(v, k)| {
            rotate(self.plan_cos[k], self.plan_sin[k], v)
        })
    }

    /// The direction of row `r`'s bound before the yaw plan's rotation, and
    /// the sample whose yaw turns it (`None` for the tilt rows, which do not
    /// turn).
    pub(super) fn row_base_direction(&self, r: Row) -> Option<([f64; 2], usize)> {
        match r {
            Row::Cop(e, k) => Some((self.edge_rows[e].0, k)),
            Row::EdgeCop(sign, k) => Some((self.edge_cop_row(sign).0, k)),
            Row::Velocity(i, k) | Row::Acceleration(i, k) => Some((self.polygon_normals[i], k)),
            Row::Wheel(w, _, k) => Some(([self.wheel_rows[w][0], self.wheel_rows[w][1]], k)),
            Row::Body(_, axis, _, k) => {
                let mut e = [0.0; 2];
                e[axis] = 1.0;
                Some((e, k))
            }
            // the traction rows turn by two directions: rebuilt, not turned
            Row::TiltNonNegative(_) | Row::TiltTerminal | Row::Traction(..) => None,
        }
    }

    /// (Re)builds `C` in place for the yaw plan in use (a new pattern for
    /// [`constraint_pattern_changed`](Self::constraint_pattern_changed)).
    /// Allocates nothing.
    /// Writes only the entries that can be nonzero (jerks of samples `0..=k`
    /// and the row's slack; in a group of [`ROW_GROUP`] rows, the jerks up
    /// to the group's largest `k`, zeros included): the others are zero
    /// since construction.
    pub(super) fn build_constraints(&mut self) {
        let n = self.qp.n();
        let mut rows = std::mem::take(&mut self.row_scratch);
        rows.iter_mut().for_each(|v| *v = 0.0);
        let m = self.rows.len();
        let mut first = 0;
        while first < m {
            let count = (m - first).min(ROW_GROUP);
            let mut k_max = 0;
            let mut slacks = [None; ROW_GROUP];
            for t in 0..count {
                let r = first + t;
                let (k, slack) = self.constraint_row(self.rows[r], &mut rows[t * n..(t + 1) * n]);
                k_max = k_max.max(k);
                slacks[t] = slack;
                self.qp.lower[r] = f64::NEG_INFINITY;
                self.row_normal[r] = self.row_direction(self.rows[r]);
                self.bound_recipes[r] = self.bound_recipe(self.rows[r], self.row_normal[r]);
            }
            for block in 0..2 * self.masses {
                let start = block * self.steps;
                for col in start..=start + k_max {
                    let dst = &mut self.qp.constraints.col_as_slice_mut(col)[first..first + count];
                    for (t, d) in dst.iter_mut().enumerate() {
                        let v = &mut rows[t * n + col];
                        *d = *v;
                        *v = 0.0;
                    }
                }
            }
            for (t, slack) in slacks[..count].iter().enumerate() {
                if let Some(i) = *slack {
                    let v = &mut rows[t * n + i];
                    self.qp.constraints[(first + t, i)] = *v;
                    *v = 0.0;
                }
            }
            first += count;
        }
        self.row_scratch = rows;
        // a full build counts as a new pattern
        self.pattern_changed = true;
        self.turn.turned = false;
        self.constraints_changed = true;
    }
}
