//! The objective rows' residuals each cycle from per-row terms whose
//! indices are worked out once (the objective rows are fixed at
//! construction): the arithmetic of
//! [`objective_residual`](MpcProblem::objective_residual) and the adjoint's
//! inputs of [`update_gradient`](MpcProblem::update_gradient), without
//! recomputing the layout's indices per row and cycle.

use super::{MpcProblem, Objective};

/// One objective row: where its free response and target are, and where
/// its weighted residual goes in the adjoint's inputs (`adj`: the base
/// mass's block `(0, axis, sample)`; a mass `j`'s is `adj + j * stride`
/// with `stride = 2 N`).
#[derive(Clone, Copy, Debug)]
pub(super) enum Term {
    /// `free[free] - target_velocity[k][a]`, into `adjoint[adj][1]`.
    Velocity { free: u32, k: u32, a: u32, adj: u32 },
    /// `free[free] - target_position[k][a]`, into `adjoint[adj][0]`.
    Position { free: u32, k: u32, a: u32, adj: u32 },
    /// `cop_free[cop] - free[base] - R_k incentre`, into every mass's
    /// position and acceleration entries by the CoP map, minus the base's.
    Cop {
        cop: u32,
        base: u32,
        k: u32,
        a: u32,
        adj: u32,
    },
    /// `free[free] - free[base] - (R_k offset_j + lean)`, into mass `j`'s
    /// position entry, minus the base's.
    Posture {
        free: u32,
        base: u32,
        j: u32,
        k: u32,
        a: u32,
        adj: u32,
    },
    /// The tilt angle's free response at sample `k` (not in the adjoint).
    TiltAngle(u32),
    /// The tilt rate's free response at sample `k` (not in the adjoint).
    TiltRate(u32),
}

/// The terms of `objectives` for `masses` masses over `steps` samples (the
/// layout of `MpcProblem::free_index` and of the adjoint's blocks).
pub(super) fn terms(objectives: &[Objective], steps: usize, masses: usize) -> Vec<Term> {
    let free = |q: usize, mass: usize, axis: usize, k: usize| {
        (((q * masses + mass) * 2 + axis) * steps + k) as u32
    };
    let block = |a: usize, k: usize| (a * steps + k) as u32;
    let u = |v: usize| v as u32;
    objectives
        .iter()
        .map(|&o| match o {
            Objective::BaseVelocity(a, k) => Term::Velocity {
                free: free(1, 0, a, k),
                k: u(k),
                a: u(a),
                adj: block(a, k),
            },
            Objective::BasePosition(a, k) => Term::Position {
                free: free(0, 0, a, k),
                k: u(k),
                a: u(a),
                adj: block(a, k),
            },
            Objective::CopCentering(a, k) => Term::Cop {
                cop: u(a * steps + k),
                base: free(0, 0, a, k),
                k: u(k),
                a: u(a),
                adj: block(a, k),
            },
            Objective::Posture(j, a, k) => Term::Posture {
                free: free(0, j, a, k),
                base: free(0, 0, a, k),
                j: u(j),
                k: u(k),
                a: u(a),
                adj: block(a, k),
            },
            Objective::TiltAngle(k) => Term::TiltAngle(u(k)),
            Objective::TiltRate(k) => Term::TiltRate(u(k)),
        })
        .collect()
}

/// Component `a` of `rotate(c, s, v)`, the same arithmetic.
fn rotated(c: f64, s: f64, v: [f64; 2], a: usize) -> f64 {
    if a == 0 {
        c * v[0] - s * v[1]
    } else {
        s * v[0] + c * v[1]
    }
}

impl MpcProblem {
    /// The residual `free - target` of objective row `r`, bit for bit
    /// [`objective_residual`](Self::objective_residual)'s.
    fn term_residual(&self, term: Term) -> f64 {
        let rot = |k: u32, v: [f64; 2], a: u32| {
            let k = k as usize;
            rotated(self.plan_cos[k], self.plan_sin[k], v, a as usize)
        };
        let f = &self.free;
        match term {
            Term::Velocity { free, k, a, .. } => {
                f[free as usize] - self.target_velocity[k as usize][a as usize]
            }
            Term::Position { free, k, a, .. } => {
                f[free as usize] - self.target_position[k as usize][a as usize]
            }
            Term::Cop {
                cop, base, k, a, ..
            } => self.cop_free[cop as usize] - f[base as usize] - rot(k, self.incentre_m, a),
            Term::Posture {
                free,
                base,
                j,
                k,
                a,
                ..
            } => {
                let shift = rot(k, self.tilt_body_shift_m, a);
                let target = rot(k, self.reference_offsets_m[j as usize], a)
                    + self.lean_m[a as usize]
                    + shift;
                f[free as usize] - f[base as usize] - target
            }
            Term::TiltAngle(k) => self.tilt.as_ref().map_or(0.0, |t| t.angle_free[k as usize]),
            Term::TiltRate(k) => self.tilt.as_ref().map_or(0.0, |t| t.rate_free[k as usize]),
        }
    }

    /// Every objective row's residual and weighted residual, and the
    /// weighted residuals summed into the adjoint's inputs (zeroed first),
    /// in the rows' order.
    pub(super) fn residuals_into_adjoint(&mut self) {
        self.adjoint.iter_mut().for_each(|e| *e = [0.0; 3]);
        let stride = 2 * self.steps;
        for r in 0..self.gradient_terms.len() {
            let term = self.gradient_terms[r];
            let raw = self.term_residual(term);
            let w = self.objective_weights[r] * raw;
            self.raw_residual[r] = raw;
            self.residual[r] = w;
            match term {
                Term::Velocity { adj, .. } => self.adjoint[adj as usize][1] += w,
                Term::Position { adj, .. } => self.adjoint[adj as usize][0] += w,
                Term::Cop { adj, .. } => {
                    let adj = adj as usize;
                    let weights = self.cop_position.iter().zip(&self.cop_acceleration);
                    for (j, (&p, &a)) in weights.enumerate() {
                        let e = &mut self.adjoint[adj + j * stride];
                        e[0] += p * w;
                        e[2] += a * w;
                    }
                    self.adjoint[adj][0] -= w;
                }
                Term::Posture { j, adj, .. } => {
                    let adj = adj as usize;
                    self.adjoint[adj + j as usize * stride][0] += w;
                    self.adjoint[adj][0] -= w;
                }
                Term::TiltAngle(_) | Term::TiltRate(_) => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::MpcProblem;
    use crate::formulation::types::{ProblemKind, Reference, TiltState};
    use crate::settings::MpcSettings;
    use omnimpc_model::RobotModel;

    /// Every kind's objective rows (the balanced one with position tracking
    /// too), a moving, turning, leaning state: each row's residual is
    /// `objective_residual`'s bit for bit.
    #[test]
    fn terms_give_the_objective_residuals_bit_for_bit() {
        let model = RobotModel::pepper().unwrap();
        let mut tracking = MpcSettings::default();
        tracking.weights.position_tracking = 2.0;
        let mut state = super::super::tests::moving_on_a_slope(&model);
        let reference = Reference {
            velocity_m_s: [0.4, -0.1],
            yaw_rate_rad_s: 0.6,
            position_m: Some([0.5, 0.2]),
        };
        let tilt = ProblemKind::TiltRecovery {
            lifted_wheel: 1,
            impact_step: 5,
        };
        let cases = [
            (ProblemKind::Balanced, MpcSettings::default()),
            (ProblemKind::Balanced, tracking),
            (ProblemKind::Landing, MpcSettings::default()),
            (tilt, MpcSettings::default()),
        ];
        let mut kinds_seen = std::collections::HashSet::new();
        for (kind, config) in cases {
            let mut p = MpcProblem::new(&model, &config, kind, state.gravity_m_s2).unwrap();
            state.tilt = (kind == tilt).then_some(TiltState {
                lifted_wheel: 1,
                angle_rad: 0.05,
                rate_rad_s: 0.4,
            });
            for _ in 0..3 {
                p.update(&state, &reference).unwrap();
                assert_eq!(p.gradient_terms.len(), p.objectives.len());
                for (r, &o) in p.objectives.iter().enumerate() {
                    kinds_seen.insert(std::mem::discriminant(&o));
                    let expect = p.objective_residual(o);
                    assert_eq!(
                        p.raw_residual[r].to_bits(),
                        expect.to_bits(),
                        "{kind:?} row {r} {o:?}: {} vs {expect}",
                        p.raw_residual[r]
                    );
                    assert_eq!(p.residual[r], p.objective_weights[r] * expect);
                }
                state.yaw_rad += 0.2;
                state.masses[0].velocity_m_s[1] += 0.05;
            }
        }
        // every kind of objective row was compared
        assert_eq!(kinds_seen.len(), 6);
    }
}
