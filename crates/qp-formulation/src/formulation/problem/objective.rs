//! The objective: the rows `w/2 (a.J + free - target)^2` and `H` (built
//! once), the targets of the cycle and the gradient `g` by the adjoint of the
//! triple integrator.

use faer::Mat;

use super::super::types::ProblemKind;
use super::{MpcProblem, Objective, Quantity, add_toeplitz, rotate};

/// The factor on the slack weights of the traction rows (their slack is in
/// units of the normal load, a larger quantity than the support slack's
/// metres): a floor whose friction cannot hold the robot gives up traction
/// before the support rows. At 0.1 the rows still hold exactly where they
/// are feasible (tests/formulation_traction.rs); at 1e-3 the QP traded 5 %
/// of the load of traction for tracking.
const TRACTION_SLACK_FACTOR: f64 = 0.1;

/// The factor of `MpcProblem::physical_slack_factor` in the tilt-recovery problems.
pub(super) const PHYSICAL_SLACK_FACTOR: f64 = 1e4;

impl MpcProblem {
    /// Adds `scale * q(mass, axis, sample k)`'s jerk coefficients to `row`.
    pub(super) fn add_mass(
        &self,
        row: &mut [f64],
        q: Quantity,
        mass: usize,
        axis: usize,
        k: usize,
        scale: f64,
    ) {
        let markov = match q {
            Quantity::Position => &self.markov[0],
            Quantity::Velocity => &self.markov[1],
            Quantity::Acceleration => &self.markov[2],
        };
        add_toeplitz(&mut row[self.var(mass, axis, 0)..], markov, k, scale);
    }

    pub(super) fn add_cop(&self, row: &mut [f64], axis: usize, k: usize, scale: f64) {
        for j in 0..self.masses {
            add_toeplitz(
                &mut row[self.var(j, axis, 0)..],
                &self.cop_markov[j],
                k,
                scale,
            );
        }
    }

    pub(super) fn add_tilt(&self, row: &mut [f64], rate: bool, k: usize, scale: f64) {
        if let Some(tilt) = &self.tilt {
            let c = if rate {
                &tilt.prediction.rate
            } else {
                &tilt.prediction.angle
            };
            let normal = tilt.model.edge.normal;
            for j in 0..self.masses {
                let u = &c.forced[j];
                for axis in 0..2 {
                    for t in 0..=k {
                        row[self.var(j, axis, t)] += scale * normal[axis] * u[(k, t)];
                    }
                }
            }
        }
    }

    pub(super) fn free_index(&self, q: Quantity, mass: usize, axis: usize, k: usize) -> usize {
        let qi = match q {
            Quantity::Position => 0,
            Quantity::Velocity => 1,
            Quantity::Acceleration => 2,
        };
        ((qi * self.masses + mass) * 2 + axis) * self.steps + k
    }

    /// The free response of `q` of `mass` along `axis` at sample `k`.
    pub(super) fn free_of(&self, q: Quantity, mass: usize, axis: usize, k: usize) -> f64 {
        self.free[self.free_index(q, mass, axis, k)]
    }

    pub(super) fn objective_row(&self, o: Objective, row: &mut [f64]) {
        row.iter_mut().for_each(|v| *v = 0.0);
        match o {
            Objective::BaseVelocity(a, k) => self.add_mass(row, Quantity::Velocity, 0, a, k, 1.0),
            Objective::BasePosition(a, k) => self.add_mass(row, Quantity::Position, 0, a, k, 1.0),
            Objective::CopCentering(a, k) => {
                self.add_cop(row, a, k, 1.0);
                self.add_mass(row, Quantity::Position, 0, a, k, -1.0);
            }
            Objective::Posture(j, a, k) => {
                self.add_mass(row, Quantity::Position, j, a, k, 1.0);
                self.add_mass(row, Quantity::Position, 0, a, k, -1.0);
            }
            Objective::TiltAngle(k) => self.add_tilt(row, false, k, 1.0),
            Objective::TiltRate(k) => self.add_tilt(row, true, k, 1.0),
        }
    }

    /// The factor on the slack weights of the rows of physical limits (the
    /// leg's reach box, the wheel speed limit) in a tilt-recovery problem:
    /// there the terminal and `psi >= 0` rows are often out of reach, and
    /// with equal weights the solver gave up the reach box (body slacks of
    /// 0.2 m and more, a plan the leg cannot follow) to bring the tilt row
    /// closer; the tilt rows are goals, the reach box and the wheel speed are
    /// not. At 100 the plans of a late impact sample (a terminal slack of a
    /// tenth of a radian and more) still left the box and commanded 0.7 m/s
    /// where the wheels give 0.5; 1e4 keeps them within. 1 in the other problems.
    fn physical_slack_factor(&self) -> f64 {
        if self.slacks.terminal.is_some() {
            PHYSICAL_SLACK_FACTOR
        } else {
            1.0
        }
    }

    pub(super) fn build_objective(&mut self) {
        let n = self.qp.n();
        let mut row = std::mem::take(&mut self.scratch);
        let mut h = Mat::<f64>::zeros(n, n);
        for r in 0..self.objectives.len() {
            self.objective_row(self.objectives[r], &mut row);
            let w = self.objective_weights[r];
            for (i, &ai) in row.iter().enumerate() {
                self.objective_rows[(r, i)] = ai;
            }
            for j in 0..n {
                let aj = row[j];
                if aj != 0.0 {
                    for i in 0..n {
                        h[(i, j)] += w * row[i] * aj;
                    }
                }
            }
        }
        let jerk = match self.kind {
            ProblemKind::Balanced => self.weights.balanced_jerk,
            _ => self.weights.jerk,
        };
        for i in 0..self.jerk_variables {
            h[(i, i)] += jerk;
        }
        let physical = self.physical_slack_factor();
        for i in self.jerk_variables..n {
            let f = if i == self.slacks.body || i == self.slacks.wheel {
                physical
            } else if Some(i) == self.slacks.traction {
                TRACTION_SLACK_FACTOR
            } else {
                1.0
            };
            h[(i, i)] += f * self.weights.slack;
            self.qp.gradient[i] = f * self.weights.slack_linear;
        }
        // exact symmetry
        for j in 0..n {
            for i in 0..j {
                let v = 0.5 * (h[(i, j)] + h[(j, i)]);
                h[(i, j)] = v;
                h[(j, i)] = v;
            }
        }
        self.qp.hessian = h;
        self.scratch = row;
        // bounds: slacks >= 0, base jerk box
        for i in self.jerk_variables..n {
            self.qp.bounds_lower[i] = 0.0;
        }
        let limit = self.limits.base_jerk_m_s3;
        for a in 0..2 {
            for t in 0..self.steps {
                let i = self.var(0, a, t);
                self.qp.bounds_lower[i] = -limit;
                self.qp.bounds_upper[i] = limit;
            }
        }
        let body = self.limits.body_jerk_m_s3;
        if body > 0.0 {
            for j in 1..self.masses {
                for a in 0..2 {
                    for t in 0..self.steps {
                        let i = self.var(j, a, t);
                        self.qp.bounds_lower[i] = -body;
                        self.qp.bounds_upper[i] = body;
                    }
                }
            }
        }
    }

    /// The shift of the tilt phase's posture target: from the reach box's
    /// centre along the tilting edge's inward normal `-n` to the box's
    /// border (`-s n`, `s = min(h_x / |n_x|, h_y / |n_y|)`); zero outside tilt
    /// recovery.
    pub(super) fn body_shift_from_edge(&self) -> [f64; 2] {
        let Some(tilt) = &self.tilt else {
            return [0.0; 2];
        };
        let n = tilt.model.edge.normal;
        let h = [self.limits.body_offset_x_m, self.limits.body_offset_y_m];
        let s = (0..2)
            .filter(|&a| n[a].abs() > 1e-9)
            .map(|a| h[a] / n[a].abs())
            .fold(f64::INFINITY, f64::min);
        if s.is_finite() {
            [-s * n[0], -s * n[1]]
        } else {
            [0.0; 2]
        }
    }

    /// Residual `free - target` of objective row `o` (the reference for the
    /// per-row terms of [`residuals_into_adjoint`](Self::residuals_into_adjoint):
    /// a unit test compares them).
    #[cfg(test)]
    pub(super) fn objective_residual(&self, o: Objective) -> f64 {
        let rot = |k: usize, v: [f64; 2]| rotate(self.plan_cos[k], self.plan_sin[k], v);
        match o {
            Objective::BaseVelocity(a, k) => {
                self.free_of(Quantity::Velocity, 0, a, k) - self.target_velocity[k][a]
            }
            Objective::BasePosition(a, k) => {
                self.free_of(Quantity::Position, 0, a, k) - self.target_position[k][a]
            }
            Objective::CopCentering(a, k) => {
                self.cop_free[a * self.steps + k]
                    - self.free_of(Quantity::Position, 0, a, k)
                    - rot(k, self.incentre_m)[a]
            }
            Objective::Posture(j, a, k) => {
                let shift = rot(k, self.tilt_body_shift_m)[a];
                let target = rot(k, self.reference_offsets_m[j])[a] + self.lean_m[a] + shift;
                self.free_of(Quantity::Position, j, a, k)
                    - self.free_of(Quantity::Position, 0, a, k)
                    - target
            }
            Objective::TiltAngle(k) => self.tilt.as_ref().map_or(0.0, |t| t.angle_free[k]),
            Objective::TiltRate(k) => self.tilt.as_ref().map_or(0.0, |t| t.rate_free[k]),
        }
    }

    /// Reference velocity of the base mass at sample `k`, horizon frame.
    pub(super) fn reference_velocity(&self, k: usize) -> [f64; 2] {
        let wz = self.plan_rate[k];
        let r = self.base_mass_offset_m;
        let v = self.references[k].velocity_m_s;
        rotate(
            self.plan_cos[k],
            self.plan_sin[k],
            [v[0] - wz * r[1], v[1] + wz * r[0]],
        )
    }

    /// This cycle's targets of the base mass (horizon frame): the reference
    /// velocity per sample (balanced problem; zero otherwise) and the
    /// sample's position target, or the reference velocity's running integral.
    pub(super) fn update_targets(&mut self) {
        let (s0, c0) = self.yaw0_rad.sin_cos();
        let mut x = [0.0; 2];
        for k in 0..self.steps {
            let position = self.references[k]
                .position_m
                .map(|p| rotate(c0, -s0, [p[0] - self.origin_m[0], p[1] - self.origin_m[1]]));
            let v = self.reference_velocity(k);
            self.target_velocity[k] = match self.kind {
                ProblemKind::Balanced => v,
                _ => [0.0; 2],
            };
            for a in 0..2 {
                x[a] += v[a] * self.period_s;
            }
            self.target_position[k] = position.unwrap_or(x);
        }
    }

    /// `g = A' W (free - target)` over the objective rows: the rows on the
    /// masses' positions, velocities and accelerations (every row but the
    /// tilt's) through the adjoint of the triple integrator, backwards over
    /// the samples (`O(N)` per mass and axis; `A` is lower triangular
    /// Toeplitz with entries `c' A^(k-t) B`), the tilt rows from their stored
    /// coefficients.
    pub(super) fn update_gradient(&mut self) {
        self.update_targets();
        self.residuals_into_adjoint();
        let steps = self.steps;
        let (ta, tb) = (self.sample_step.a, self.sample_step.b);
        let jerks = &mut self.qp.gradient[..self.jerk_variables];
        for (g, e) in jerks
            .chunks_exact_mut(steps)
            .zip(self.adjoint.chunks_exact(steps))
        {
            // mu_t = e_t + A' mu_(t+1), g_t = B . mu_t
            let mut mu = [0.0; 3];
            for (gt, et) in g.iter_mut().zip(e).rev() {
                mu = [
                    et[0] + ta[0][0] * mu[0],
                    et[1] + ta[0][1] * mu[0] + ta[1][1] * mu[1],
                    et[2] + ta[0][2] * mu[0] + ta[1][2] * mu[1] + ta[2][2] * mu[2],
                ];
                *gt = tb[0] * mu[0] + tb[1] * mu[1] + tb[2] * mu[2];
            }
        }
        for &r in &self.tilt_objectives {
            let w = self.residual[r];
            for (i, g) in self.qp.gradient[..self.jerk_variables]
                .iter_mut()
                .enumerate()
            {
                *g += self.objective_rows[(r, i)] * w;
            }
        }
    }

    /// The constant the QP's objective leaves out for this cycle's
    /// [`update`](Self::update): `1/2 sum_r w_r (free_r - target_r)^2` over
    /// the objective rows (the cost of doing nothing). The full cost of a
    /// solution is its QP objective plus this; compare full costs, not QP
    /// objectives, between problems whose objective rows differ (tilt
    /// recoveries with different impact samples: docs/math.md §8).
    pub fn objective_constant(&self) -> f64 {
        self.raw_residual
            .iter()
            .zip(&self.objective_weights)
            .map(|(&r, &w)| 0.5 * w * r.powi(2))
            .sum()
    }
}
