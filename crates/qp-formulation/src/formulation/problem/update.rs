//! One cycle's update from the state and reference: the horizon frame, the
//! yaw plan (rebuilding `C` when it moved), the free responses, then `g` and
//! the bounds.

use super::super::types::{FormulationError, MpcState, ProblemKind, Reference, TiltDisturbance};
use super::{MpcProblem, finite2, rotate};

/// `a` and `b` bit for bit (a pure function of a twist gives the same
/// answer for both).
fn same_twist(a: &omnimpc_model::BaseTwist, b: &omnimpc_model::BaseTwist) -> bool {
    a.vx_m_s.to_bits() == b.vx_m_s.to_bits()
        && a.vy_m_s.to_bits() == b.vy_m_s.to_bits()
        && a.wz_rad_s.to_bits() == b.wz_rad_s.to_bits()
}

impl MpcProblem {
    /// The yaw plan for this cycle into the candidate buffers;
    /// `preview` as [`update_previewed`](Self::update_previewed)'s.
    pub(super) fn plan_yaw(&mut self, state: &MpcState, preview: &[Reference]) {
        let limit = self.limits.yaw_rate_rad_s;
        let last = preview.len() - 1;
        let target = |k: usize| match self.kind {
            ProblemKind::Balanced => preview[k.min(last)].yaw_rate_rad_s.clamp(-limit, limit),
            _ => 0.0,
        };
        match self.kind {
            ProblemKind::Balanced | ProblemKind::Landing => {}
            ProblemKind::TiltRecovery { .. } => {
                // the tilt model is time-invariant only at constant yaw
                self.candidate_rate.iter_mut().for_each(|v| *v = 0.0);
                self.candidate_yaw.iter_mut().for_each(|v| *v = 0.0);
                self.yaw_acceleration0_rad_s2 = 0.0;
                return;
            }
        };
        let step = self.limits.yaw_acceleration_rad_s2 * self.period_s;
        let mut rate = state.yaw_rate_rad_s;
        let mut yaw = 0.0;
        let v0 = [self.x0[0][1], self.x0[1][1]];
        let lag_s = self.limits.base_acceleration_m_s2 / (2.0 * self.limits.base_jerk_m_s3);
        // the last twist asked of the wheels and their answer: once the
        // linear velocity has reached the reference, the samples ask the
        // same twist (the wheel limits are a pure function of it)
        let mut asked: Option<(omnimpc_model::BaseTwist, f64)> = None;
        for k in 0..self.steps {
            let t = (k + 1) as f64 * self.period_s - lag_s;
            let cap = match self.kind {
                ProblemKind::Balanced => {
                    let twist = self.room_twist(v0, target(k), t, k);
                    match asked {
                        Some((last, wz)) if same_twist(&last, &twist) => wz,
                        _ => {
                            let wz = self.yaw_room(&twist);
                            asked = Some((twist, wz));
                            wz
                        }
                    }
                }
                _ => target(k),
            };
            let next = rate + (cap - rate).clamp(-step, step);
            if k == 0 {
                self.yaw_acceleration0_rad_s2 = (next - rate) / self.period_s;
            }
            yaw += 0.5 * (rate + next) * self.period_s;
            rate = next;
            self.candidate_rate[k] = rate;
            self.candidate_yaw[k] = yaw;
        }
    }

    /// Update `g`, the bounds, `lower` and `upper` from `state` and
    /// `reference` (ignored outside the balanced problem). Allocates nothing.
    /// When the yaw plan changed (see [`constraints_changed`](Self::constraints_changed)),
    /// `C` is rebuilt in place and the solver must be prepared again.
    pub fn update(
        &mut self,
        state: &MpcState,
        reference: &Reference,
    ) -> Result<(), FormulationError> {
        self.update_previewed(state, std::slice::from_ref(reference))
    }

    /// [`update`](Self::update) with a previewed reference: `preview[k]` is
    /// the reference at sample `k` of the horizon (`(k + 1) T` from now),
    /// a shorter preview holds its last sample (one sample: the constant
    /// reference of [`update`](Self::update), bit for bit). Between 1 and
    /// `N` samples, each finite. Allocates nothing.
    pub fn update_previewed(
        &mut self,
        state: &MpcState,
        preview: &[Reference],
    ) -> Result<(), FormulationError> {
        self.check_input(state, preview)?;
        self.constraints_changed = false;
        let last = preview.len() - 1;
        for k in 0..self.steps {
            self.references[k] = match (k > last, self.kind) {
                (true, _) => self.references[last],
                (false, ProblemKind::Balanced) => self.feasible_reference(&preview[k]),
                (false, _) => preview[k],
            };
        }
        // horizon frame
        let (s0, c0) = state.yaw_rad.sin_cos();
        self.yaw0_rad = state.yaw_rad;
        self.yaw_rate0_rad_s = state.yaw_rate_rad_s;
        self.origin_m = state.masses[0].position_m;
        for (j, m) in state.masses.iter().enumerate() {
            let p = rotate(
                c0,
                -s0,
                [
                    m.position_m[0] - self.origin_m[0],
                    m.position_m[1] - self.origin_m[1],
                ],
            );
            let v = rotate(c0, -s0, m.velocity_m_s);
            let a = rotate(c0, -s0, m.acceleration_m_s2);
            for axis in 0..2 {
                self.x0[2 * j + axis] = [p[axis], v[axis], a[axis]];
            }
        }
        let g = rotate(c0, -s0, [state.gravity_m_s2[0], state.gravity_m_s2[1]]);
        self.gravity_h = [g[0], g[1], state.gravity_m_s2[2]];
        let load_moved = self
            .traction
            .as_mut()
            .is_some_and(|t| t.set_normal_gravity(-state.gravity_m_s2[2]));
        // yaw plan
        self.plan_yaw(state, preview);
        let moved = self
            .candidate_yaw
            .iter()
            .zip(&self.plan_yaw)
            .any(|(a, b)| (a - b).abs() > self.yaw_tolerance_rad);
        if moved || !self.updated_once {
            // the first update's rebuild counts as a new pattern (the
            // solver was prepared for the construction's `C`, or not at all)
            let first = !self.updated_once;
            self.pattern_changed = first;
            self.updated_once = true;
            self.plan_yaw.copy_from_slice(&self.candidate_yaw);
            for k in 0..self.steps {
                let (s, c) = self.plan_yaw[k].sin_cos();
                self.plan_sin[k] = s;
                self.plan_cos[k] = c;
            }
            // (the first one too: construction built `C` for the zero plan,
            // and a turn writes the same entries as a rebuild)
            self.turn_constraints();
        } else if load_moved {
            // the traction rows' normal load changed (a turn rebuilds them anyway)
            self.rebuild_traction_rows();
            self.constraints_changed = true;
        }
        // the yaw rates are not in C: use this cycle's plan for the wheel bounds
        self.plan_rate.copy_from_slice(&self.candidate_rate);
        self.free_responses()?;
        if let Some(t) = state.tilt.filter(|_| self.tilt.is_some()) {
            self.tilt_initial(t.angle_rad, t.rate_rad_s, state.tilt_disturbance)?;
        }
        self.update_gradient();
        self.update_bounds();
        self.update_traction_bounds();
        Ok(())
    }

    /// The twist of [`yaw_room`](Self::yaw_room) at time `t_s` from now:
    /// the linear velocity on its way from `v0` (horizon frame) to sample
    /// `k`'s reference at the acceleration limit, with the yaw rate `target`.
    fn room_twist(
        &self,
        v0: [f64; 2],
        target: f64,
        t_s: f64,
        k: usize,
    ) -> omnimpc_model::BaseTwist {
        let r = self.references[k].velocity_m_s;
        let d = [r[0] - v0[0], r[1] - v0[1]];
        let norm = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let reach = self.acceleration_apothem_m_s2 * t_s.max(0.0);
        let s = if norm <= reach { 1.0 } else { reach / norm };
        omnimpc_model::BaseTwist {
            vx_m_s: v0[0] + s * d[0],
            vy_m_s: v0[1] + s * d[1],
            wz_rad_s: target,
        }
    }

    /// The yaw rate towards `twist`'s (of [`room_twist`](Self::room_twist))
    /// the wheels leave while the linear velocity is `twist`'s: the yaw
    /// rate waits for the linear velocity to make room (else the wheel rows
    /// turn the linear velocity sideways during the change). Never beyond
    /// the asked one.
    fn yaw_room(&self, twist: &omnimpc_model::BaseTwist) -> f64 {
        self.omniwheel
            .feasible_twist(
                twist,
                self.limits.wheel_speed_rad_s,
                omnimpc_model::WheelPriority::LinearFirst,
            )
            .wz_rad_s
    }

    /// `reference` with its twist made feasible for the wheels under the
    /// configured priority ([`omnimpc_model::WheelPriority`]): the balanced
    /// problem tracks the best twist the wheels can give, so the wheel rows
    /// do not pick one by least squares (which turns the linear velocity
    /// sideways). The yaw rate is first clamped to its limit.
    fn feasible_reference(&self, reference: &Reference) -> Reference {
        let limit = self.limits.yaw_rate_rad_s;
        let [vx, vy] = reference.velocity_m_s;
        let twist = omnimpc_model::BaseTwist {
            vx_m_s: vx,
            vy_m_s: vy,
            wz_rad_s: reference.yaw_rate_rad_s.clamp(-limit, limit),
        };
        let t = self.omniwheel.feasible_twist(
            &twist,
            self.limits.wheel_speed_rad_s,
            self.limits.wheel_priority,
        );
        Reference {
            velocity_m_s: [t.vx_m_s, t.vy_m_s],
            yaw_rate_rad_s: t.wz_rad_s,
            ..*reference
        }
    }

    pub(super) fn check_input(
        &self,
        state: &MpcState,
        preview: &[Reference],
    ) -> Result<(), FormulationError> {
        if preview.is_empty() || preview.len() > self.steps {
            return Err(FormulationError::InvalidInput {
                field: "reference preview",
                detail: format!(
                    "{} samples: give 1 to {} (the horizon)",
                    preview.len(),
                    self.steps
                ),
            });
        }
        if state.masses.len() != self.masses {
            return Err(FormulationError::InvalidInput {
                field: "state.masses",
                detail: format!(
                    "{} masses, the model has {}",
                    state.masses.len(),
                    self.masses
                ),
            });
        }
        for m in &state.masses {
            finite2("state.masses[..].position_m", m.position_m)?;
            finite2("state.masses[..].velocity_m_s", m.velocity_m_s)?;
            finite2("state.masses[..].acceleration_m_s2", m.acceleration_m_s2)?;
        }
        finite2(
            "state.yaw_rad/yaw_rate_rad_s",
            [state.yaw_rad, state.yaw_rate_rad_s],
        )?;
        let g = state.gravity_m_s2;
        if !(g.iter().all(|v| v.is_finite()) && g[2] < 0.0) {
            return Err(FormulationError::InvalidInput {
                field: "state.gravity_m_s2",
                detail: format!("{g:?}: must be finite with gz < 0"),
            });
        }
        for reference in preview {
            finite2("reference.velocity_m_s", reference.velocity_m_s)?;
            finite2("reference.yaw_rate_rad_s", [reference.yaw_rate_rad_s, 0.0])?;
            if let Some(p) = reference.position_m {
                finite2("reference.position_m", p)?;
            }
        }
        if let ProblemKind::TiltRecovery { lifted_wheel, .. } = self.kind {
            match state.tilt {
                Some(t) if t.lifted_wheel == lifted_wheel => {
                    finite2("state.tilt", [t.angle_rad, t.rate_rad_s])?;
                }
                other => {
                    return Err(FormulationError::TiltStateMismatch {
                        expected: lifted_wheel,
                        got: other,
                    });
                }
            }
        }
        Ok(())
    }

    pub(super) fn free_responses(&mut self) -> Result<(), FormulationError> {
        // The free responses (zero jerk) by recurrence of the triple
        // integrator over the sampling period, and the CoP's from them.
        let n = self.steps;
        let gz = -self.gravity_h[2];
        for axis in 0..2 {
            let offset = self.sum_mass_height * self.gravity_h[axis] / (self.total_mass_kg * gz);
            self.cop_offset_m[axis] = offset;
            self.cop_free[axis * n..(axis + 1) * n]
                .iter_mut()
                .for_each(|v| *v = offset);
        }
        // `free` holds the positions, then the velocities, then the
        // accelerations, each `(mass, axis)`-major with `n` samples
        let quantity = 2 * self.masses * n;
        let (positions, rest) = self.free.split_at_mut(quantity);
        let (velocities, accelerations) = rest.split_at_mut(quantity);
        for j in 0..self.masses {
            let (weight_p, weight_a) = (self.cop_position[j], self.cop_acceleration[j]);
            for axis in 0..2 {
                let mut x = self.x0[2 * j + axis];
                let span = (2 * j + axis) * n..(2 * j + axis + 1) * n;
                let samples = positions[span.clone()]
                    .iter_mut()
                    .zip(&mut velocities[span.clone()])
                    .zip(&mut accelerations[span])
                    .zip(&mut self.cop_free[axis * n..(axis + 1) * n]);
                for (((p, v), a), cop) in samples {
                    x = self.sample_step.step(x, 0.0);
                    (*p, *v, *a) = (x[0], x[1], x[2]);
                    *cop += weight_p * x[0] + weight_a * x[2];
                }
            }
        }
        self.add_upper_body_offsets();
        // slope lean of the non-base masses: cancels the CoP offset
        let upper_mass: f64 = self.mass_kg.iter().skip(1).sum();
        self.lean_m = [0.0; 2];
        if upper_mass > 0.0 {
            let limits = [self.limits.body_offset_x_m, self.limits.body_offset_y_m];
            for axis in 0..2 {
                let offset =
                    self.sum_mass_height * self.gravity_h[axis] / (self.total_mass_kg * gz);
                self.lean_m[axis] =
                    (-offset * self.total_mass_kg / upper_mass).clamp(-limits[axis], limits[axis]);
            }
        }
        if let Some(tilt) = &mut self.tilt {
            let normal = tilt.model.edge.normal;
            for j in 0..self.masses {
                for q in 0..3 {
                    tilt.x0[3 * j + q] =
                        normal[0] * self.x0[2 * j][q] + normal[1] * self.x0[2 * j + 1][q];
                }
            }
            let g_n = normal[0] * self.gravity_h[0] + normal[1] * self.gravity_h[1];
            tilt.constant = (self.sum_mass_height * g_n - gz * self.total_mass_kg * tilt.delta_m)
                / tilt.model.inertia_kg_m2;
        }
        Ok(())
    }

    pub(super) fn tilt_initial(
        &mut self,
        angle: f64,
        rate: f64,
        disturbance: TiltDisturbance,
    ) -> Result<(), FormulationError> {
        let period_s = self.period_s;
        if let Some(tilt) = &mut self.tilt {
            let s = 3 * self.masses;
            tilt.x0[s] = angle;
            tilt.x0[s + 1] = rate;
            tilt.prediction
                .angle
                .apply_free(&tilt.x0, tilt.constant, &mut tilt.angle_free)?;
            tilt.prediction
                .rate
                .apply_free(&tilt.x0, tilt.constant, &mut tilt.rate_free)?;
            tilt.disturbance = disturbance;
            if disturbance.acts() {
                // Sample t's constant is the disturbance's mean over it; the
                // response of sample k to a unit constant in sample t alone is
                // the step response's increment `constant[k - t] - constant[k - t - 1]`.
                for (free, response) in [
                    (&mut tilt.angle_free, &tilt.prediction.angle.constant),
                    (&mut tilt.rate_free, &tilt.prediction.rate.constant),
                ] {
                    for (k, out) in free.iter_mut().enumerate() {
                        let mut v = 0.0;
                        for t in 0..=k {
                            let m = k - t;
                            let increment = response[m] - if m > 0 { response[m - 1] } else { 0.0 };
                            v += increment * disturbance.mean_over(t as f64 * period_s, period_s);
                        }
                        *out += v;
                    }
                }
            }
        }
        Ok(())
    }
}
