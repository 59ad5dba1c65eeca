//! The rows' right-hand sides: one recipe per row (a linear function of the
//! cycle's free responses, built with `C`) and their evaluation each cycle.

use super::{MpcProblem, Quantity, Row};

/// A row's right-hand side as `constant - sum_t weight[t] * f[index[t]]`
/// over the free responses `f` of the cycle ([`MpcProblem::free_all`]:
/// positions, velocities, accelerations of the masses as in `free`, then the
/// CoP's free response per axis, the planned yaw rates and the tilt angle's
/// free response), at most four terms (unused ones have weight 0 at index
/// 0). Built with `C`, since the weights carry the rows' rotated directions.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct BoundRecipe {
    constant: f64,
    index: [u32; 4],
    weight: [f64; 4],
}

impl BoundRecipe {
    /// The weights for a new rotated direction `n`: weight `i` becomes
    /// `factors[i] n[i % 2]` where `factors[i]` (of [`direction_factors`])
    /// is nonzero, the others stay. Bit for bit the weights of
    /// [`MpcProblem::bound_recipe`] (a factor of 1 or -1 is exact).
    pub(super) fn turn(&mut self, factors: [f64; 4], n: [f64; 2]) {
        for (i, (w, &f)) in self.weight.iter_mut().zip(&factors).enumerate() {
            if f != 0.0 {
                *w = f * n[i % 2];
            }
        }
    }
}

/// Per weight of row `r`'s [`BoundRecipe`], its factor on the rotated
/// direction's component `i % 2` (0: a weight that does not turn).
pub(super) fn direction_factors(r: Row) -> [f64; 4] {
    let s = |sign: usize| if sign == 0 { 1.0 } else { -1.0 };
    match r {
        Row::Cop(..) | Row::EdgeCop(..) => [1.0, 1.0, -1.0, -1.0],
        Row::Velocity(..) | Row::Acceleration(..) => [1.0, 1.0, 0.0, 0.0],
        Row::Wheel(_, sign, _) => [s(sign), s(sign), 0.0, 0.0],
        Row::Body(_, _, sign, _) => [s(sign), s(sign), -s(sign), -s(sign)],
        Row::TiltNonNegative(_) | Row::TiltTerminal | Row::Traction(..) => [0.0; 4],
    }
}

impl MpcProblem {
    /// The rows' right-hand sides from their recipes (`O(1)` per row).
    pub(super) fn update_bounds(&mut self) {
        let steps = self.steps;
        let (free, rest) = self.free_all.split_at_mut(self.free.len());
        let (cop, rest) = rest.split_at_mut(2 * steps);
        let (rate, angle) = rest.split_at_mut(steps);
        free.copy_from_slice(&self.free);
        cop.copy_from_slice(&self.cop_free);
        rate.copy_from_slice(&self.plan_rate);
        if let Some(t) = &self.tilt {
            angle.copy_from_slice(&t.angle_free);
        }
        let f = &self.free_all;
        for (u, recipe) in self.qp.upper.iter_mut().zip(&self.bound_recipes) {
            let [i0, i1, i2, i3] = recipe.index.map(|i| i as usize);
            let w = recipe.weight;
            *u = recipe.constant - ((w[0] * f[i0] + w[1] * f[i1]) + (w[2] * f[i2] + w[3] * f[i3]));
        }
    }

    /// The recipe of row `r` (rotated direction `n`): the terms of
    /// [`row_upper`](Self::row_upper) on the free responses, with the
    /// indices of [`free_all`](Self::free_all).
    pub(super) fn bound_recipe(&self, r: Row, n: [f64; 2]) -> BoundRecipe {
        let steps = self.steps;
        let fi = |q: Quantity, mass: usize, axis: usize, k: usize| {
            self.free_index(q, mass, axis, k) as u32
        };
        let cop = |axis: usize, k: usize| (self.free.len() + axis * steps + k) as u32;
        let rate = |k: usize| (self.free.len() + 2 * steps + k) as u32;
        let angle = |k: usize| (self.free.len() + 3 * steps + k) as u32;
        let pos = Quantity::Position;
        let (constant, index, weight) = match r {
            Row::Cop(e, k) => (
                self.edge_rows[e].1,
                [cop(0, k), cop(1, k), fi(pos, 0, 0, k), fi(pos, 0, 1, k)],
                [n[0], n[1], -n[0], -n[1]],
            ),
            Row::EdgeCop(sign, k) => (
                self.edge_cop_row(sign).1,
                [cop(0, k), cop(1, k), fi(pos, 0, 0, k), fi(pos, 0, 1, k)],
                [n[0], n[1], -n[0], -n[1]],
            ),
            Row::Velocity(_, k) | Row::Acceleration(_, k) => {
                let (q, limit) = match r {
                    Row::Velocity(..) => (Quantity::Velocity, self.velocity_apothem_m_s),
                    _ => (Quantity::Acceleration, self.acceleration_apothem_m_s2),
                };
                (
                    limit,
                    [fi(q, 0, 0, k), fi(q, 0, 1, k), 0, 0],
                    [n[0], n[1], 0.0, 0.0],
                )
            }
            Row::Wheel(w, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let row = self.wheel_rows[w];
                let r = self.base_mass_offset_m;
                let yaw = row[0] * r[1] - row[1] * r[0] + row[2];
                let vel = Quantity::Velocity;
                (
                    self.limits.wheel_speed_rad_s,
                    [fi(vel, 0, 0, k), fi(vel, 0, 1, k), rate(k), 0],
                    [s * n[0], s * n[1], s * yaw, 0.0],
                )
            }
            Row::Body(j, axis, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let limit = [self.limits.body_offset_x_m, self.limits.body_offset_y_m][axis];
                (
                    limit + s * self.reference_offsets_m[j][axis],
                    [
                        fi(pos, j, 0, k),
                        fi(pos, j, 1, k),
                        fi(pos, 0, 0, k),
                        fi(pos, 0, 1, k),
                    ],
                    [s * n[0], s * n[1], -s * n[0], -s * n[1]],
                )
            }
            Row::TiltNonNegative(k) => (0.0, [angle(k), 0, 0, 0], [-1.0, 0.0, 0.0, 0.0]),
            Row::TiltTerminal => (0.0, [angle(self.impact), 0, 0, 0], [1.0, 0.0, 0.0, 0.0]),
            // evaluated by `update_traction_bounds` (eight terms)
            Row::Traction(..) => (0.0, [0; 4], [0.0; 4]),
        };
        BoundRecipe {
            constant,
            index,
            weight,
        }
    }

    /// Right-hand side of row `r` (rotated direction `n`, see
    /// [`row_direction`](Self::row_direction)): its bound minus its free
    /// response. The reference for [`bound_recipe`](Self::bound_recipe)
    /// (a unit test compares them).
    #[cfg(test)]
    pub(super) fn row_upper(&self, r: Row, n: [f64; 2]) -> f64 {
        match r {
            Row::Cop(..) | Row::EdgeCop(..) => {
                let (bound, k) = match r {
                    Row::Cop(e, k) => (self.edge_rows[e].1, k),
                    Row::EdgeCop(sign, k) => (self.edge_cop_row(sign).1, k),
                    _ => (0.0, 0),
                };
                let mut free = 0.0;
                for a in 0..2 {
                    free += n[a]
                        * (self.cop_free[a * self.steps + k]
                            - self.free_of(Quantity::Position, 0, a, k));
                }
                bound - free
            }
            Row::Velocity(_, k) | Row::Acceleration(_, k) => {
                let (q, limit) = match r {
                    Row::Velocity(..) => (Quantity::Velocity, self.velocity_apothem_m_s),
                    _ => (Quantity::Acceleration, self.acceleration_apothem_m_s2),
                };
                limit - (0..2).map(|a| n[a] * self.free_of(q, 0, a, k)).sum::<f64>()
            }
            Row::Wheel(w, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let row = self.wheel_rows[w];
                let r = self.base_mass_offset_m;
                // wheel speed = K_xy . (v_b - wz z x r_b) + K_z wz
                let wz = self.plan_rate[k];
                let yaw_part = wz * (row[0] * r[1] - row[1] * r[0] + row[2]);
                let free: f64 = (0..2)
                    .map(|a| n[a] * self.free_of(Quantity::Velocity, 0, a, k))
                    .sum();
                self.limits.wheel_speed_rad_s - s * (free + yaw_part)
            }
            Row::Body(j, axis, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let limit = [self.limits.body_offset_x_m, self.limits.body_offset_y_m][axis];
                let free: f64 = (0..2)
                    .map(|a| {
                        n[a] * (self.free_of(Quantity::Position, j, a, k)
                            - self.free_of(Quantity::Position, 0, a, k))
                    })
                    .sum();
                limit + s * self.reference_offsets_m[j][axis] - s * free
            }
            Row::TiltNonNegative(k) => self.tilt.as_ref().map_or(0.0, |t| t.angle_free[k]),
            Row::TiltTerminal => self
                .tilt
                .as_ref()
                .map_or(0.0, |t| -t.angle_free[self.impact]),
            Row::Traction(..) => f64::NAN,
        }
    }
}
