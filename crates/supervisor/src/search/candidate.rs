//! One candidate of the search: the tilt-recovery QP for one edge and one
//! impact sample, with its own solver (factorization, warm start), plan and
//! last outcome; and the construction of all `3 N` of them.

use std::sync::{Mutex, MutexGuard};

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{MpcProblem, MpcState, Plan, ProblemKind, Reference, TiltState};

use super::SendSolver;
use crate::error::SupervisorError;

/// What one candidate's last solve gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CandidateOutcome {
    /// The solve (update, solve, decode) succeeded.
    pub solved: bool,
    /// Its plan recovers within the tolerance (slacks of `psi >= 0` and of the
    /// impact row).
    pub feasible: bool,
    /// Full cost of the plan: QP objective plus the constant it leaves out
    /// ([`MpcProblem::objective_constant`]), comparable between impact
    /// samples (infinite when not solved).
    pub objective: f64,
    /// Largest of the two recovery slacks, rad (infinite when not solved).
    pub violation_rad: f64,
    /// Solver iterations.
    pub iterations: usize,
}

impl Default for CandidateOutcome {
    fn default() -> Self {
        Self {
            solved: false,
            feasible: false,
            objective: f64::INFINITY,
            violation_rad: f64::INFINITY,
            iterations: 0,
        }
    }
}

impl CandidateOutcome {
    /// Ordering key: feasible plans by objective, then infeasible ones by
    /// violation, then failures.
    fn key(&self) -> (u8, f64) {
        if !self.solved {
            (2, f64::INFINITY)
        } else if self.feasible {
            (0, self.objective)
        } else {
            (1, self.violation_rad)
        }
    }

    pub(super) fn better_than(&self, other: &Self) -> bool {
        let (a, b) = (self.key(), other.key());
        a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
    }
}

pub(super) struct Candidate {
    pub(super) problem: MpcProblem,
    pub(super) solver: SendSolver,
    pub(super) plan: Plan,
    pub(super) outcome: CandidateOutcome,
    /// Solved in the current cycle (reset when the cycle is posted).
    pub(super) fresh: bool,
}

impl Candidate {
    /// Not solved this cycle (the budget was spent): no outcome to compare.
    pub(super) fn skip(&mut self) {
        self.outcome = CandidateOutcome::default();
        self.fresh = false;
    }

    fn solve(&mut self, state: &MpcState, tolerance_rad: f64) {
        self.outcome = CandidateOutcome::default();
        if self.problem.update(state, &Reference::default()).is_err() {
            return;
        }
        if self.problem.constraints_changed()
            && self.solver.update_constraints(self.problem.qp()).is_err()
        {
            return;
        }
        let info = match self.solver.solve(self.problem.qp()) {
            Ok(info) => info,
            Err(_) => {
                self.solver.reset_warm_start();
                return;
            }
        };
        if self
            .problem
            .decode(self.solver.solution(), state, &mut self.plan)
            .is_err()
        {
            return;
        }
        let s = self.plan.slacks;
        let finite = self
            .plan
            .first_jerks_m_s3
            .iter()
            .flatten()
            .all(|j| j.is_finite());
        if !finite {
            return;
        }
        self.outcome = CandidateOutcome {
            solved: true,
            feasible: self
                .problem
                .check_recovery(&self.plan, tolerance_rad)
                .is_ok(),
            // full cost: the candidates' objective rows differ
            objective: info.objective + self.problem.objective_constant(),
            violation_rad: s.terminal_tilt_rad.max(s.negative_tilt_rad),
            iterations: info.iterations,
        };
    }
}

pub(super) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Solve one candidate, turning a panic inside it into a failed outcome (the
/// search must answer every cycle).
pub(super) fn solve_guarded(candidate: &Mutex<Candidate>, state: &MpcState, tolerance_rad: f64) {
    let mut c = lock(candidate);
    c.fresh = true;
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        c.solve(state, tolerance_rad);
    }));
    if result.is_err() {
        c.outcome = CandidateOutcome::default();
        c.solver.reset_warm_start();
    }
}

/// The state every candidate of the edge lifting `lifted_wheel` is primed
/// with: `rest` tilted by 0.02 rad at 0.1 rad/s.
pub(super) fn primer(rest: &MpcState, lifted_wheel: usize) -> MpcState {
    let mut primer = rest.clone();
    primer.tilt = Some(TiltState {
        lifted_wheel,
        angle_rad: 0.02,
        rate_rad_s: 0.1,
    });
    primer
}

/// The `3 steps` candidates, edge-major (`edge * steps + index`): one
/// tilt-recovery problem per edge and impact sample `1..=steps` (flat
/// gravity `gravity_m_s2`), updated for the edge's primer, and one solver
/// each from `make_solver`, prepared for it.
pub(super) fn build_candidates(
    model: &RobotModel,
    config: &MpcSettings,
    gravity_m_s2: [f64; 3],
    steps: usize,
    rest: &MpcState,
    make_solver: &mut dyn FnMut() -> Result<SendSolver, omnimpc_qp_formulation::QpError>,
) -> Result<Vec<Mutex<Candidate>>, SupervisorError> {
    let mut candidates = Vec::with_capacity(3 * steps);
    for lifted_wheel in 0..3 {
        let primer = primer(rest, lifted_wheel);
        for impact_step in 1..=steps {
            let formulation = |source| SupervisorError::Formulation {
                lifted_wheel,
                impact_step,
                source,
            };
            let solver_error = |source| SupervisorError::Solver {
                lifted_wheel,
                impact_step,
                source,
            };
            let mut problem = MpcProblem::new(
                model,
                config,
                ProblemKind::TiltRecovery {
                    lifted_wheel,
                    impact_step,
                },
                gravity_m_s2,
            )
            .map_err(formulation)?;
            problem
                .update(&primer, &Reference::default())
                .map_err(formulation)?;
            let mut solver = make_solver().map_err(solver_error)?;
            solver.prepare(problem.qp()).map_err(solver_error)?;
            let plan = problem.new_plan();
            candidates.push(Mutex::new(Candidate {
                problem,
                solver,
                plan,
                outcome: CandidateOutcome::default(),
                fresh: false,
            }));
        }
    }
    Ok(candidates)
}
