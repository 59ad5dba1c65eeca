//! Decoding a solution into a plan (every sample in the ground frame, the
//! state after one control period, the slacks) and the recovery check.

use super::super::types::{FormulationError, MassState, MpcState, Plan, PlanSample, SlackReport};
use super::{MpcProblem, rotate};

impl MpcProblem {
    /// A plan with buffers sized for this problem (allocates; call once).
    pub fn new_plan(&self) -> Plan {
        let masses = vec![MassState::default(); self.masses];
        Plan {
            kind: self.kind,
            samples: vec![
                PlanSample {
                    masses: masses.clone(),
                    ..PlanSample::default()
                };
                self.steps
            ],
            first_jerks_m_s3: vec![[0.0; 2]; self.masses],
            next_state: MpcState {
                masses,
                yaw_rad: 0.0,
                yaw_rate_rad_s: 0.0,
                gravity_m_s2: [0.0, 0.0, -9.81],
                tilt: None,
                tilt_disturbance: Default::default(),
            },
            slacks: SlackReport::default(),
            traction_hold_released: false,
        }
    }

    /// Decode `solution` (of the QP last [`update`](Self::update)d) into `plan`
    /// (from [`new_plan`](Self::new_plan)): every sample in the ground frame,
    /// and the state after one control period. `state` must be the state
    /// given to the last update. Allocates nothing.
    pub fn decode(
        &self,
        solution: &[f64],
        state: &MpcState,
        plan: &mut Plan,
    ) -> Result<(), FormulationError> {
        if solution.len() != self.qp.n() {
            return Err(FormulationError::SolutionLength {
                expected: self.qp.n(),
                got: solution.len(),
            });
        }
        if plan.samples.len() != self.steps
            || plan.first_jerks_m_s3.len() != self.masses
            || plan.next_state.masses.len() != self.masses
            || plan.samples.iter().any(|s| s.masses.len() != self.masses)
        {
            return Err(FormulationError::InvalidInput {
                field: "plan",
                detail: "not sized for this problem (use MpcProblem::new_plan)".into(),
            });
        }
        self.decode_samples(solution, plan);
        self.decode_next_state(solution, state, plan);
        plan.slacks = self.slack_report(solution);
        plan.traction_hold_released = self.traction.as_ref().is_some_and(|t| t.hold_released());
        Ok(())
    }

    /// Tilt recovery: whether `plan` brings the tilt back to 0 at the impact
    /// sample under the hard constraints. The row `psi_impact <= 0` and the
    /// rows `psi_k >= 0` are soft with an exact penalty, so their slacks are
    /// zero when the recovery is feasible
    /// (and `weights.slack_linear` exceeds their multipliers; near the limit
    /// the test is conservative). A slack above `tolerance_rad` gives
    /// [`FormulationError::HorizonTooShort`]; a CoP that leaves the segment
    /// between the two grounded wheels (its slack above
    /// `limits.edge_cop_margin_m`: the robot would rock over one wheel)
    /// [`FormulationError::RocksOverWheel`]. Always `Ok` for the other problems.
    pub fn check_recovery(&self, plan: &Plan, tolerance_rad: f64) -> Result<(), FormulationError> {
        if self.tilt.is_none() {
            return Ok(());
        }
        let s = plan.slacks;
        if s.edge_cop_m > self.limits.edge_cop_margin_m {
            return Err(FormulationError::RocksOverWheel {
                edge_cop_m: s.edge_cop_m,
                margin_m: self.limits.edge_cop_margin_m,
            });
        }
        if s.terminal_tilt_rad > tolerance_rad || s.negative_tilt_rad > tolerance_rad {
            return Err(FormulationError::HorizonTooShort {
                steps: self.steps,
                horizon_s: self.steps as f64 * self.period_s,
                terminal_tilt_rad: s.terminal_tilt_rad,
                negative_tilt_rad: s.negative_tilt_rad,
            });
        }
        Ok(())
    }

    /// The samples of the plan: the masses by recurrence of the triple
    /// integrator, the CoP, the yaw plan and the tilt (ground frame).
    fn decode_samples(&self, solution: &[f64], plan: &mut Plan) {
        let (s0, c0) = self.yaw0_rad.sin_cos();
        let to_ground = |v: [f64; 2]| rotate(c0, s0, v);
        let origin = self.origin_m;
        plan.kind = self.kind;
        // The masses by recurrence of the triple integrator over the sampling
        // period (the same prediction as the condensed matrices, O(N) per
        // coordinate); the CoP (horizon frame) accumulated in `cop_m`.
        for (k, sample) in plan.samples.iter_mut().enumerate() {
            sample.time_s = (k + 1) as f64 * self.period_s;
            sample.cop_m = self.cop_offset_m;
        }
        for j in 0..self.masses {
            let (weight_p, weight_a) = (self.cop_position[j], self.cop_acceleration[j]);
            let mut x = self.x0[2 * j];
            let mut y = self.x0[2 * j + 1];
            let jerks_x = &solution[self.var(j, 0, 0)..][..self.steps];
            let jerks_y = &solution[self.var(j, 1, 0)..][..self.steps];
            for ((sample, &jx), &jy) in plan.samples.iter_mut().zip(jerks_x).zip(jerks_y) {
                x = self.sample_step.step(x, jx);
                y = self.sample_step.step(y, jy);
                let p = to_ground([x[0], y[0]]);
                sample.masses[j] = MassState {
                    position_m: [origin[0] + p[0], origin[1] + p[1]],
                    velocity_m_s: to_ground([x[1], y[1]]),
                    acceleration_m_s2: to_ground([x[2], y[2]]),
                };
                sample.cop_m[0] += weight_p * x[0] + weight_a * x[2];
                sample.cop_m[1] += weight_p * y[0] + weight_a * y[2];
            }
        }
        for (k, sample) in plan.samples.iter_mut().enumerate() {
            if self.arm_active {
                // the known offset of the upper body (arms)
                sample.cop_m[0] += self.arm_cop_m[k][0];
                sample.cop_m[1] += self.arm_cop_m[k][1];
            }
            let d = to_ground(sample.cop_m);
            sample.cop_m = [origin[0] + d[0], origin[1] + d[1]];
            sample.yaw_rad = self.yaw0_rad + self.plan_yaw[k];
            sample.yaw_rate_rad_s = self.plan_rate[k];
            let (angle, rate) = match &self.tilt {
                Some(t) if k <= self.impact => {
                    let mut angle = t.angle_free[k];
                    let mut rate = t.rate_free[k];
                    for j in 0..self.masses {
                        for a in 0..2 {
                            for tt in 0..=k {
                                let x = t.model.edge.normal[a] * solution[self.var(j, a, tt)];
                                angle += t.prediction.angle.forced[j][(k, tt)] * x;
                                rate += t.prediction.rate.forced[j][(k, tt)] * x;
                            }
                        }
                    }
                    (angle, rate)
                }
                _ => (0.0, 0.0),
            };
            sample.tilt_angle_rad = angle;
            sample.tilt_rate_rad_s = rate;
        }
    }

    /// The first jerks and the state after one control period (`state`: the
    /// state of the last update).
    fn decode_next_state(&self, solution: &[f64], state: &MpcState, plan: &mut Plan) {
        let (s0, c0) = self.yaw0_rad.sin_cos();
        let to_ground = |v: [f64; 2]| rotate(c0, s0, v);
        let origin = self.origin_m;
        // first jerks and the state after one control period
        for j in 0..self.masses {
            let jerk = [solution[self.var(j, 0, 0)], solution[self.var(j, 1, 0)]];
            plan.first_jerks_m_s3[j] = to_ground(jerk);
            let x = self.control_step.step(self.x0[2 * j], jerk[0]);
            let y = self.control_step.step(self.x0[2 * j + 1], jerk[1]);
            let p = to_ground([x[0], y[0]]);
            plan.next_state.masses[j] = MassState {
                position_m: [origin[0] + p[0], origin[1] + p[1]],
                velocity_m_s: to_ground([x[1], y[1]]),
                acceleration_m_s2: to_ground([x[2], y[2]]),
            };
        }
        let dt = self.control_period_s;
        plan.next_state.yaw_rad = self.yaw0_rad
            + self.yaw_rate0_rad_s * dt
            + 0.5 * self.yaw_acceleration0_rad_s2 * dt * dt;
        plan.next_state.yaw_rate_rad_s = self.yaw_rate0_rad_s + self.yaw_acceleration0_rad_s2 * dt;
        plan.next_state.gravity_m_s2 = state.gravity_m_s2;
        plan.next_state.tilt = None;
        if let (Some(t), Some(tilt_state)) = (&self.tilt, state.tilt) {
            // the two tilt rows of the exact one-period discretization
            let d = &t.control_step;
            let row = |r: usize| {
                let constant = t.constant + t.disturbance.mean_over(0.0, self.control_period_s);
                let mut v = constant * d.k_unit[r];
                for (i, x) in t.x0.iter().enumerate() {
                    v += d.a[(r, i)] * x;
                }
                for j in 0..self.masses {
                    let jerk = t.model.edge.normal[0] * solution[self.var(j, 0, 0)]
                        + t.model.edge.normal[1] * solution[self.var(j, 1, 0)];
                    v += d.b[(r, j)] * jerk;
                }
                v
            };
            let mut next_tilt = tilt_state;
            next_tilt.angle_rad = row(d.angle_index());
            next_tilt.rate_rad_s = row(d.rate_index());
            plan.next_state.tilt = Some(next_tilt);
        }
    }

    /// The largest slacks of `solution` per family.
    fn slack_report(&self, solution: &[f64]) -> SlackReport {
        let sl = &self.slacks;
        let mut support: f64 = 0.0;
        let mut negative_tilt: f64 = 0.0;
        for k in 0..self.steps {
            let v = solution[sl.support + k];
            if self.tilt.is_some() && k <= self.impact {
                negative_tilt = negative_tilt.max(v);
            } else {
                support = support.max(v);
            }
        }
        SlackReport {
            support,
            negative_tilt_rad: negative_tilt,
            velocity_m_s: solution[sl.velocity],
            acceleration_m_s2: solution[sl.acceleration],
            wheel_speed_rad_s: solution[sl.wheel],
            body_offset_m: solution[sl.body],
            terminal_tilt_rad: sl.terminal.map_or(0.0, |t| solution[t]),
            edge_cop_m: sl.edge_cop.map_or(0.0, |e| solution[e]),
            traction: sl.traction.map_or(0.0, |t| solution[t]),
        }
    }
}
