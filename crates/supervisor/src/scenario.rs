//! Scripted closed-loop runs of the MPC problems on the reduced model itself:
//! every control cycle the problem of the current mode is updated and solved,
//! and the plan's state after one control period becomes the next state.
//! Tilt recovery is the exhaustive impact-time search ([`ImpactSearch`],
//! sequential). Used by `cargo xtask qp-export`, `cargo xtask bench` and by
//! the formulation and solver tests.

use omnimpc_model::{RobotModel, gravity_on_slope};
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{
    DenseQp, FormulationError, MpcProblem, MpcState, Plan, ProblemKind, QpError, QpSolveInfo,
    Reference, TiltState,
};

use crate::error::SupervisorError;
use crate::search::{ImpactSearch, SendSolver};
use crate::settings::{RecoveryStrategy, SupervisorSettings};

/// The scripted scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// Flat ground: accelerate to 0.5 m/s forward for 3 s, then stop (reference 0) for 2 s.
    Ramp,
    /// Flat ground: a velocity step to 2 m/s (beyond every limit) for 3 s.
    Infeasible,
    /// 5° slope descending towards +x: stand for 1.5 s, then 0.2 m/s uphill for 1.5 s.
    Slope,
    /// Tilted forward about the front edge (back wheel lifted) from
    /// `psi = 3°, psi' = 0.2 rad/s`: tilt recovery (impact-time search) until
    /// the tilt returns to 0, then landing until 2.5 s.
    Tilt,
}

impl Scenario {
    /// All scenarios.
    pub const ALL: [Scenario; 4] = [
        Scenario::Ramp,
        Scenario::Infeasible,
        Scenario::Slope,
        Scenario::Tilt,
    ];

    /// Command-line name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Ramp => "ramp",
            Self::Infeasible => "infeasible",
            Self::Slope => "slope",
            Self::Tilt => "tilt",
        }
    }

    /// From a command-line name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        match self {
            Self::Ramp => 5.0,
            Self::Infeasible | Self::Slope => 3.0,
            Self::Tilt => 2.5,
        }
    }

    /// Ground-frame gravity of the scenario.
    pub fn gravity(&self, model: &RobotModel) -> [f64; 3] {
        match self {
            Self::Slope => gravity_on_slope(model.gravity_m_s2, 5f64.to_radians(), 0.0),
            _ => model.flat_gravity(),
        }
    }

    /// The reference at time `t_s`.
    pub fn reference(&self, t_s: f64) -> Reference {
        let vx = match self {
            Self::Ramp if t_s < 3.0 => 0.5,
            Self::Infeasible => 2.0,
            Self::Slope if t_s >= 1.5 => -0.2,
            _ => 0.0,
        };
        Reference {
            velocity_m_s: [vx, 0.0],
            ..Reference::default()
        }
    }
}

/// Edge of the tilt scenario: the back wheel lifts (forward tilt).
pub const TILT_LIFTED_WHEEL: usize = 2;

/// Slack (rad) above which the scenario's recovery search counts a recovery as infeasible.
pub const RECOVERY_TOLERANCE_RAD: f64 = 1e-6;

/// Why a scenario run stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// A problem could not be built, updated or decoded.
    #[error("{0}")]
    Formulation(#[from] FormulationError),
    /// A solver failed on the balanced or landing problem.
    #[error("solver: {0}")]
    Solver(#[from] QpError),
    /// The impact search could not be built.
    #[error("{0}")]
    Search(#[from] SupervisorError),
    /// No impact sample of the recovery search could be solved in a cycle.
    #[error(
        "cycle {cycle}: no tilt-recovery candidate could be solved (chosen impact sample {impact_step})"
    )]
    RecoveryUnsolved {
        /// Control-cycle index.
        cycle: usize,
        /// The impact sample the search chose (1..=N).
        impact_step: usize,
    },
}

/// What a cycle hands to the observer.
pub struct Cycle<'a> {
    /// Cycle index from 0.
    pub index: usize,
    /// Time at the start of the cycle, s.
    pub time_s: f64,
    /// The mode solved.
    pub kind: ProblemKind,
    /// The state the cycle started from.
    pub state: &'a MpcState,
    /// The reference.
    pub reference: &'a Reference,
    /// The QP solved.
    pub qp: &'a DenseQp,
    /// The solver's solution.
    pub solution: &'a [f64],
    /// The solver's report (tilt recovery: the chosen candidate's iterations
    /// and its full cost, see [`crate::CandidateOutcome::objective`]).
    pub info: QpSolveInfo,
    /// The decoded plan.
    pub plan: &'a Plan,
    /// The problem (for its layout).
    pub problem: &'a MpcProblem,
    /// Tilt recovery: whether the impact-time search found a feasible
    /// recovery (`false`: the least violating candidate is used). `None` in
    /// the other modes.
    pub recovery_feasible: Option<bool>,
}

/// The tilt scenario's recovery: the impact search, and one copy of each of
/// its problems to hand the chosen QP to the observer.
struct Recovery {
    search: ImpactSearch,
    problems: Vec<MpcProblem>,
    plan: Plan,
    solution: Vec<f64>,
}

impl Recovery {
    /// The search over the edge lifting [`TILT_LIFTED_WHEEL`] (exhaustive,
    /// sequential, no hysteresis: the feasible candidate of least cost).
    fn new(
        model: &RobotModel,
        config: &MpcSettings,
        gravity: [f64; 3],
        make_solver: &mut dyn FnMut() -> SendSolver,
    ) -> Result<Self, ScenarioError> {
        let search = ImpactSearch::new(
            model,
            config,
            gravity,
            RecoveryStrategy::Unified,
            1,
            RECOVERY_TOLERANCE_RAD,
            SupervisorSettings::default().supervisor_recovery_time_s,
            0.0,
            &mut || Ok(make_solver()),
        )?;
        let mut problems = Vec::with_capacity(config.horizon.steps);
        for impact_step in 1..=config.horizon.steps {
            let kind = ProblemKind::TiltRecovery {
                lifted_wheel: TILT_LIFTED_WHEEL,
                impact_step,
            };
            problems.push(MpcProblem::new(model, config, kind, gravity)?);
        }
        let plan = problems[0].new_plan();
        let solution = vec![0.0; problems[0].qp().n()];
        Ok(Self {
            search,
            problems,
            plan,
            solution,
        })
    }

    /// Search from `state`, hand the chosen candidate to `observe` and step
    /// `state` to its plan's next state.
    fn cycle(
        &mut self,
        index: usize,
        time_s: f64,
        state: &mut MpcState,
        reference: &Reference,
        observe: &mut dyn FnMut(&Cycle<'_>),
    ) -> Result<(), ScenarioError> {
        let result = self.search.solve(state);
        let outcome = self
            .search
            .outcome(result.lifted_wheel, result.index)
            .unwrap_or_default();
        let unsolved = ScenarioError::RecoveryUnsolved {
            cycle: index,
            impact_step: result.impact_step,
        };
        let Some(problem) = self.problems.get_mut(result.index) else {
            return Err(unsolved);
        };
        // the candidate's QP, rebuilt from the same state
        problem.update(state, &Reference::default())?;
        if !outcome.solved
            || !self
                .search
                .copy_plan(result.lifted_wheel, result.index, &mut self.plan)
            || !self
                .search
                .copy_solution(result.lifted_wheel, result.index, &mut self.solution)
        {
            return Err(unsolved);
        }
        observe(&Cycle {
            index,
            time_s,
            kind: problem.kind(),
            state,
            reference,
            qp: problem.qp(),
            solution: &self.solution,
            info: QpSolveInfo {
                iterations: outcome.iterations,
                objective: result.objective,
            },
            plan: &self.plan,
            problem,
            recovery_feasible: Some(result.feasible),
        });
        state.clone_from(&self.plan.next_state);
        Ok(())
    }
}

/// One mode's problem, its solver and plan.
struct Stage {
    problem: MpcProblem,
    solver: SendSolver,
    plan: Plan,
    prepared: bool,
}

impl Stage {
    fn new(
        model: &RobotModel,
        config: &MpcSettings,
        kind: ProblemKind,
        gravity: [f64; 3],
        make_solver: &mut dyn FnMut() -> SendSolver,
    ) -> Result<Self, ScenarioError> {
        let problem = MpcProblem::new(model, config, kind, gravity)?;
        let plan = problem.new_plan();
        Ok(Self {
            problem,
            solver: make_solver(),
            plan,
            prepared: false,
        })
    }

    /// Update, (prepare,) solve and decode from `state`, hand the cycle to
    /// `observe` and step `state` to the plan's next state.
    fn cycle(
        &mut self,
        index: usize,
        time_s: f64,
        state: &mut MpcState,
        reference: &Reference,
        observe: &mut dyn FnMut(&Cycle<'_>),
    ) -> Result<(), ScenarioError> {
        let (problem, solver, plan) = (&mut self.problem, &mut self.solver, &mut self.plan);
        problem.update(state, reference)?;
        if problem.constraints_changed() || !self.prepared {
            solver.prepare(problem.qp())?;
            self.prepared = true;
        }
        let info = solver.solve(problem.qp())?;
        problem.decode(solver.solution(), state, plan)?;
        observe(&Cycle {
            index,
            time_s,
            kind: problem.kind(),
            state,
            reference,
            qp: problem.qp(),
            solution: solver.solution(),
            info,
            plan,
            problem,
            recovery_feasible: None,
        });
        state.clone_from(&plan.next_state);
        Ok(())
    }
}

/// Run `scenario`, calling `observe` after every cycle. The balanced and
/// landing problems get one solver each from `make_solver`; tilt recovery is
/// the impact-time search ([`ImpactSearch`], one solver per impact sample and
/// edge). Returns the number of cycles. Any failure (update, solve, decode)
/// stops the run with its error, except an infeasible recovery, whose least
/// violating plan is used (and reported through `observe`).
pub fn run_scenario(
    scenario: Scenario,
    model: &RobotModel,
    config: &MpcSettings,
    make_solver: &mut dyn FnMut() -> SendSolver,
    observe: &mut dyn FnMut(&Cycle<'_>),
) -> Result<usize, ScenarioError> {
    let gravity = scenario.gravity(model);
    let mut balanced = Stage::new(model, config, ProblemKind::Balanced, gravity, make_solver)?;
    let mut landing = Stage::new(model, config, ProblemKind::Landing, gravity, make_solver)?;
    let mut recovery = match scenario {
        Scenario::Tilt => Some(Recovery::new(model, config, gravity, make_solver)?),
        _ => None,
    };
    let mut state = MpcState::at_rest(model, [0.0, 0.0], 0.0);
    state.gravity_m_s2 = gravity;
    let mut tilted = false;
    if scenario == Scenario::Tilt {
        state.tilt = Some(TiltState {
            lifted_wheel: TILT_LIFTED_WHEEL,
            angle_rad: 3f64.to_radians(),
            rate_rad_s: 0.2,
        });
        tilted = true;
    }
    let mut landed = false;
    let dt = config.horizon.control_period_s;
    let cycles = (scenario.duration_s() / dt).round() as usize;
    for index in 0..cycles {
        let time_s = index as f64 * dt;
        let reference = scenario.reference(time_s);
        match (&mut recovery, tilted) {
            (Some(recovery), true) => {
                recovery.cycle(index, time_s, &mut state, &reference, observe)?
            }
            _ => {
                let stage = if landed { &mut landing } else { &mut balanced };
                stage.cycle(index, time_s, &mut state, &reference, observe)?
            }
        }
        // the tilt scenario lands when the tilt returns to 0 (inelastic impact)
        if tilted && state.tilt.is_none_or(|t| t.angle_rad <= 0.0) {
            state.tilt = None;
            tilted = false;
            landed = true;
        }
    }
    Ok(cycles)
}
