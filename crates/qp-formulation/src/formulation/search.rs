//! The exhaustive impact-time search of MATH.md section 8 for one edge: one
//! tilt-recovery problem per impact sample `k* = 1..=N`, each with its own
//! solver (so each keeps its factorization and warm start); every cycle all
//! are solved and the cheapest feasible one is kept.

use omnimpc_model::RobotModel;

use super::problem::MpcProblem;
use super::types::{FormulationError, MpcState, Plan, ProblemKind, Reference};
use crate::qp::QpSolver;
use crate::settings::MpcSettings;

/// The `N` tilt-recovery problems of one edge and their solvers.
pub struct RecoverySearch {
    problems: Vec<MpcProblem>,
    solvers: Vec<Box<dyn QpSolver>>,
    plans: Vec<Plan>,
    objectives: Vec<f64>,
    feasible: Vec<bool>,
    prepared: Vec<bool>,
    tolerance_rad: f64,
}

impl RecoverySearch {
    /// Problems for every impact sample of the edge that `lifted_wheel` lifts,
    /// each with a solver from `make_solver`. `tolerance_rad` is the slack
    /// above which a recovery counts as infeasible (see
    /// [`MpcProblem::check_recovery`]).
    pub fn new(
        model: &RobotModel,
        config: &MpcSettings,
        lifted_wheel: usize,
        gravity_m_s2: [f64; 3],
        make_solver: &mut dyn FnMut() -> Box<dyn QpSolver>,
        tolerance_rad: f64,
    ) -> Result<Self, FormulationError> {
        let steps = config.horizon.steps;
        let mut problems = Vec::with_capacity(steps);
        for impact_step in 1..=steps {
            problems.push(MpcProblem::new(
                model,
                config,
                ProblemKind::TiltRecovery {
                    lifted_wheel,
                    impact_step,
                },
                gravity_m_s2,
            )?);
        }
        let plans = problems.iter().map(MpcProblem::new_plan).collect();
        Ok(Self {
            solvers: (0..steps).map(|_| make_solver()).collect(),
            plans,
            objectives: vec![f64::INFINITY; steps],
            feasible: vec![false; steps],
            prepared: vec![false; steps],
            problems,
            tolerance_rad,
        })
    }

    /// Update and solve every problem from `state`; returns the index of the
    /// chosen one (impact sample = index + 1): the feasible recovery of least
    /// objective, or [`FormulationError::HorizonTooShort`] (of the least
    /// violating one) when none is feasible: its plan is still available
    /// through [`plan`](Self::plan) as the best effort.
    pub fn solve(&mut self, state: &MpcState) -> Result<usize, FormulationError> {
        let reference = Reference::default();
        let mut best: Option<usize> = None;
        let mut least_violating = 0;
        let mut least_violation = f64::INFINITY;
        for i in 0..self.problems.len() {
            let problem = &mut self.problems[i];
            problem.update(state, &reference)?;
            if problem.constraints_changed() || !self.prepared[i] {
                self.solvers[i].prepare(problem.qp())?;
                self.prepared[i] = true;
            }
            let info = match self.solvers[i].solve(problem.qp()) {
                Ok(info) => info,
                Err(_) => {
                    self.feasible[i] = false;
                    self.objectives[i] = f64::INFINITY;
                    self.solvers[i].reset_warm_start();
                    continue;
                }
            };
            problem.decode(self.solvers[i].solution(), state, &mut self.plans[i])?;
            // full cost: the objective rows differ between impact samples
            self.objectives[i] = info.objective + problem.objective_constant();
            self.feasible[i] = problem
                .check_recovery(&self.plans[i], self.tolerance_rad)
                .is_ok();
            let s = self.plans[i].slacks;
            let violation = s.terminal_tilt_rad.max(s.negative_tilt_rad);
            if violation < least_violation {
                least_violation = violation;
                least_violating = i;
            }
            if self.feasible[i] && best.is_none_or(|b| info.objective < self.objectives[b]) {
                best = Some(i);
            }
        }
        match best {
            Some(b) => Ok(b),
            None => Err(self.problems[least_violating]
                .check_recovery(&self.plans[least_violating], self.tolerance_rad)
                .err()
                .unwrap_or(FormulationError::HorizonTooShort {
                    steps: self.problems.len(),
                    horizon_s: f64::NAN,
                    terminal_tilt_rad: least_violation,
                    negative_tilt_rad: least_violation,
                })),
        }
    }

    /// Number of candidate impact samples (`N`).
    pub fn len(&self) -> usize {
        self.problems.len()
    }

    /// Whether there is no candidate (never: `N >= 1`).
    pub fn is_empty(&self) -> bool {
        self.problems.is_empty()
    }

    /// The problem of candidate `index` (impact sample `index + 1`).
    pub fn problem(&self, index: usize) -> Option<&MpcProblem> {
        self.problems.get(index)
    }

    /// The plan of candidate `index` from the last [`solve`](Self::solve).
    pub fn plan(&self, index: usize) -> Option<&Plan> {
        self.plans.get(index)
    }

    /// The solution vector of candidate `index` from the last solve.
    pub fn solution(&self, index: usize) -> Option<&[f64]> {
        self.solvers.get(index).map(|s| s.solution())
    }

    /// Objective of candidate `index` (infinite if its solve failed).
    pub fn objective(&self, index: usize) -> f64 {
        self.objectives.get(index).copied().unwrap_or(f64::INFINITY)
    }

    /// Whether candidate `index` was a feasible recovery.
    pub fn feasible(&self, index: usize) -> bool {
        self.feasible.get(index).copied().unwrap_or(false)
    }
}
