//! Stage 3 of the cycle: the MPC. The state of the cycle goes into the QP of
//! the chosen mode (balanced, tilt recovery through the impact search,
//! landing), the solution is decoded and checked, and becomes the good plan.

use omnimpc_model::{RobotModel, WheelId};
use omnimpc_observer::EstimatedState;
use omnimpc_qp_formulation::{
    ActiveSetSolver, ClarabelSolver, MassState, MpcProblem, MpcState, Plan, ProblemKind, QpError,
    QpSolver, Reference, TiltState,
};
use omnimpc_supervisor::{
    Deadline, ImpactSearch, Mode, RecoveryStrategy, SearchResult, SendSolver, TiltObservation,
};

use crate::config::{Config, SolverBackend};
use crate::diagnostics::CycleFault;
use crate::error::ControllerError;
use crate::estimation::{CycleEstimate, ModeDecision};
use crate::masses::MassMap;
use crate::safety::MotionSample;
use crate::tilt_decision::{RecoveryDecision, TiltPredictor, decide};
use crate::tilt_disturbance::DisturbanceEstimator;

/// What the planner did this cycle (zero where it did not get that far).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PlanReport {
    /// QPs solved.
    pub qp_count: u32,
    /// Solver iterations.
    pub qp_iterations: u32,
    /// The clarabel fallback solved the balanced QP.
    pub used_fallback_solver: bool,
    /// While tilting: the planned impact sample.
    pub impact_step: u32,
    /// While tilting: predicted time to the impact, s.
    pub impact_time_s: f64,
    /// While tilting: predicted tilt rate before the impact, rad/s.
    pub impact_rate_rad_s: f64,
    /// While tilting: the chosen plan recovers within the tolerance.
    pub recovery_feasible: bool,
    /// Smallest planned CoP margin over the horizon, m.
    pub min_planned_cop_margin_m: f64,
    /// Largest slack of the plan.
    pub max_slack: f64,
    /// Time of the QP solves, µs.
    pub qp_time_us: f64,
    /// While tilting: whether the recovery plan was used, and why.
    pub recovery_decision: RecoveryDecision,
    /// While tilting: the time budget cut the impact search.
    pub budget_spent: bool,
    /// While tilting: the impact is closer than one sample and the landing
    /// plan was used.
    pub landing_handover: bool,
    /// While tilting: the external tilt acceleration the recovery assumed, rad/s².
    pub tilt_disturbance_rad_s2: f64,
}

/// Stage 3: the MPC problems, their solvers and the plans.
pub(crate) struct Planner {
    backend: SolverBackend,
    problem: MpcProblem,
    primary: SendSolver,
    fallback_solver: Option<ClarabelSolver>,
    fallback_stale: bool,
    landing: MpcProblem,
    landing_solver: SendSolver,
    search: Option<ImpactSearch>,
    /// The MPC's initial state of this cycle.
    state: MpcState,
    plan: Plan,
    good_plan: Plan,
    have_good_plan: bool,
    /// While tilting: the balanced plan of the cycle, the alternative to the
    /// recovery plan.
    balanced_plan: Plan,
    predictor: TiltPredictor,
    better_margin: f64,
    edge_cop_margin_m: f64,
    period_s: f64,
    edge_lean_min_rad: f64,
    edge_lean_tolerance_rad: f64,
    /// The cycle's deadline for the impact search (none: not cut).
    deadline: Option<Deadline>,
    /// Partial feedback of the measured yaw rate into the MPC's initial
    /// yaw rate (the observer's `base_velocity_small_feedback`).
    yaw_rate_feedback: f64,
    /// The external tilt acceleration (a push still acting) for the tilt
    /// recovery's tilt model.
    disturbance: DisturbanceEstimator,
}

fn solver_error(key: &'static str) -> impl Fn(QpError) -> ControllerError {
    move |source| ControllerError::Solver { key, source }
}

fn landing_error(source: omnimpc_qp_formulation::FormulationError) -> ControllerError {
    ControllerError::Formulation {
        problem: "landing",
        source,
    }
}

/// A solver of the configured backend (the landing QP's and the search's).
fn make_solver(config: &Config) -> Result<SendSolver, QpError> {
    Ok(match config.solver.backend {
        SolverBackend::ActiveSet => {
            Box::new(ActiveSetSolver::new(config.solver.active_set.clone())?)
        }
        SolverBackend::Clarabel => Box::new(ClarabelSolver::new(config.solver.clarabel.clone())?),
    })
}

impl Planner {
    /// The problems and solvers for `model` and `config`.
    pub fn new(model: &RobotModel, config: &Config) -> Result<Self, ControllerError> {
        let problem = MpcProblem::new(
            model,
            &config.mpc,
            ProblemKind::Balanced,
            model.flat_gravity(),
        )
        .map_err(|source| ControllerError::Formulation {
            problem: "balanced",
            source,
        })?;
        let (primary, fallback_solver) = Self::balanced_solvers(config, &problem)?;
        let state = MpcState::at_rest(model, model.base_mass_position_m(), 0.0);
        // The landing QP keeps the balanced limits: decelerating at the
        // recovery limits tipped the robot again (docs/supervisor.md).
        let mut landing = MpcProblem::new(
            model,
            &config.mpc,
            ProblemKind::Landing,
            model.flat_gravity(),
        )
        .map_err(landing_error)?;
        landing
            .update(&state, &Reference::default())
            .map_err(landing_error)?;
        let mut landing_solver = make_solver(config).map_err(solver_error("solver"))?;
        landing_solver
            .prepare(landing.qp())
            .map_err(solver_error("solver"))?;
        let search = Self::impact_search(model, config)?;
        let plan = problem.new_plan();
        let good_plan = problem.new_plan();
        let balanced_plan = problem.new_plan();
        let predictor = TiltPredictor::new(model).ok_or(ControllerError::Formulation {
            problem: "tilt prediction",
            source: omnimpc_qp_formulation::FormulationError::UnknownEdge(3),
        })?;
        Ok(Self {
            backend: config.solver.backend,
            problem,
            primary,
            fallback_solver,
            fallback_stale: false,
            landing,
            landing_solver,
            search,
            state,
            plan,
            good_plan,
            have_good_plan: false,
            balanced_plan,
            predictor,
            better_margin: config.supervisor.recovery_better_margin,
            edge_cop_margin_m: config.mpc.limits.edge_cop_margin_m,
            period_s: config.mpc.horizon.sampling_period_s,
            edge_lean_min_rad: config.supervisor.edge_lean_min_rad,
            edge_lean_tolerance_rad: config.supervisor.edge_lean_tolerance_rad,
            deadline: None,
            yaw_rate_feedback: config.observer.base_velocity_small_feedback,
            disturbance: DisturbanceEstimator::new(
                config.supervisor.tilt_disturbance_persistence_s,
                config.supervisor.tilt_disturbance_filter_s,
            ),
        })
    }

    /// The balanced QP's primary solver and its clarabel fallback (if enabled).
    fn balanced_solvers(
        config: &Config,
        problem: &MpcProblem,
    ) -> Result<(SendSolver, Option<ClarabelSolver>), ControllerError> {
        let mut primary: SendSolver = match config.solver.backend {
            SolverBackend::ActiveSet => Box::new(
                ActiveSetSolver::new(config.solver.active_set.clone())
                    .map_err(solver_error("solver.active_set"))?,
            ),
            SolverBackend::Clarabel => Box::new(
                ClarabelSolver::new(config.solver.clarabel.clone())
                    .map_err(solver_error("solver.clarabel"))?,
            ),
        };
        primary
            .prepare(problem.qp())
            .map_err(solver_error("solver"))?;
        // (the row structure of the turned rows, out of the cycle)
        if let Some(turn) = problem.row_bases() {
            primary.tabulate_turned_pattern(turn);
        }
        let fallback_solver = if config.solver.clarabel_fallback
            && config.solver.backend != SolverBackend::Clarabel
        {
            let mut s = ClarabelSolver::new(config.solver.clarabel.clone())
                .map_err(solver_error("solver.clarabel"))?;
            s.prepare(problem.qp())
                .map_err(solver_error("solver.clarabel"))?;
            Some(s)
        } else {
            None
        };
        Ok((primary, fallback_solver))
    }

    /// The tilt-recovery search of the strategy (none for `balanced_only`).
    fn impact_search(
        model: &RobotModel,
        config: &Config,
    ) -> Result<Option<ImpactSearch>, ControllerError> {
        let supervisor = &config.supervisor;
        // Tilt recovery is planned for the two-mass model only; with any
        // other mass count a tilt is handled by the balanced MPC.
        if supervisor.strategy == RecoveryStrategy::BalancedOnly || model.reduced.len() != 2 {
            return Ok(None);
        }
        let recovery_config = supervisor.recovery_config(&config.mpc);
        let mut make = || make_solver(config);
        let mut search = ImpactSearch::new(
            model,
            &recovery_config,
            model.flat_gravity(),
            supervisor.strategy,
            supervisor.threads,
            supervisor.recovery_tolerance_rad,
            supervisor.supervisor_recovery_time_s,
            supervisor.impact_switch_margin,
            &mut make,
        )?;
        search.set_infeasible_latest_impact(supervisor.infeasible_latest_impact);
        Ok(Some(search))
    }

    /// The primary solver's backend.
    pub fn backend(&self) -> SolverBackend {
        self.backend
    }

    /// Whether the balanced problem's last update turned its rows (a yaw
    /// replan).
    pub fn rows_turned(&self) -> bool {
        self.problem.constraints_changed()
    }

    /// The last good plan, if there is one.
    pub fn good_plan(&self) -> Option<&Plan> {
        self.have_good_plan.then_some(&self.good_plan)
    }

    /// The good plan's first jerks (base, upper body: `masses`' lumping of
    /// the model's), m/s³: what is applied while the plans are fresh.
    pub fn first_jerks(&self, masses: &MassMap) -> [[f64; 2]; 2] {
        masses.jerks(&self.good_plan.first_jerks_m_s3)
    }

    /// The planned offset of the upper body's CoM (the arms), for the
    /// balanced and landing problems (`MpcProblem::set_upper_body_offsets`).
    pub fn set_upper_body_offsets(
        &mut self,
        offsets_m: &[[f64; 2]],
    ) -> Result<(), omnimpc_qp_formulation::FormulationError> {
        self.problem.set_upper_body_offsets(offsets_m)?;
        self.landing.set_upper_body_offsets(offsets_m)
    }

    /// The deadline of this cycle's impact search (`None`: unbounded).
    pub fn set_deadline(&mut self, deadline: Option<Deadline>) {
        self.deadline = deadline;
    }

    /// Forget the plan and the solvers' warm starts.
    pub fn reset(&mut self) {
        self.have_good_plan = false;
        self.disturbance.reset();
        self.primary.reset_warm_start();
        self.landing_solver.reset_warm_start();
    }

    /// The MPC's initial state from the estimate and the model's masses
    /// derived from it; the tilt only for the tilt-recovery problems.
    fn load_state(
        &mut self,
        estimate: &EstimatedState,
        masses: &[MassState],
        tilt: Option<TiltState>,
    ) {
        // The same length by construction (the model's mass count).
        for (state, mass) in self.state.masses.iter_mut().zip(masses) {
            *state = *mass;
        }
        self.state.yaw_rad = estimate.yaw_rad;
        // The yaw rate as the base velocity: the plan's own, corrected
        // partially towards the odometry's, which lags the commands by the
        // wheel servos' response (full feedback overshoots every change).
        self.state.yaw_rate_rad_s = if self.have_good_plan {
            let planned = self.good_plan.next_state.yaw_rate_rad_s;
            planned + self.yaw_rate_feedback * (estimate.yaw_rate_rad_s - planned)
        } else {
            estimate.yaw_rate_rad_s
        };
        self.state.gravity_m_s2 = estimate.slope.gravity_m_s2;
        self.state.tilt = tilt;
    }

    /// Solve the QPs of `decision`'s mode into the working plan.
    pub fn solve(
        &mut self,
        estimate: &CycleEstimate,
        masses: &[MassState],
        decision: &ModeDecision,
        reference: &[Reference],
        report: &mut PlanReport,
    ) -> Result<(), CycleFault> {
        let tilting = match (decision.mode, self.search.is_some()) {
            (Mode::Tilting { lifted_wheel }, true) => Some(lifted_wheel),
            _ => None,
        };
        let tilt = tilting.map(|wheel| tilt_of_edge(wheel, estimate.tilt()));
        self.load_state(&estimate.state, masses, tilt);
        let disturbance = self.disturbance.update(
            estimate.tilt(),
            estimate.state.measured_at_ns,
            &self.state,
            &self.predictor,
        );
        self.state.tilt_disturbance = if tilting.is_some() {
            disturbance
        } else {
            Default::default()
        };
        report.tilt_disturbance_rad_s2 = self.state.tilt_disturbance.acceleration_rad_s2;
        match (decision.mode, tilting) {
            (_, Some(lifted_wheel)) => {
                if decision.entered
                    && let Some(search) = self.search.as_mut()
                {
                    search.start_episode(lifted_wheel.index());
                }
                let lean = estimate.state.diagnostics.tilt_lean_rad;
                self.plan_tilting(lifted_wheel, lean, reference, report)
            }
            (Mode::Landing | Mode::SafeStop, None) => self.plan_landing(report),
            _ => self.plan_balanced(reference, report),
        }
    }

    /// Check the working plan; on success it becomes the good plan and its
    /// state after one control period is returned.
    pub fn accept(
        &mut self,
        model: &RobotModel,
        masses: &MassMap,
        report: &mut PlanReport,
    ) -> Result<MotionSample, CycleFault> {
        let next = &self.plan.next_state;
        let sample = masses.motion(&next.masses, next.yaw_rad, next.yaw_rate_rad_s);
        let jerks_finite = self
            .plan
            .first_jerks_m_s3
            .iter()
            .flatten()
            .all(|j| j.is_finite());
        if !sample.is_finite() || !jerks_finite {
            return Err(CycleFault::PlanInvalid);
        }
        let triangle = model.support_triangle();
        let mut min_margin = f64::INFINITY;
        for s in &self.plan.samples {
            let (sy, cy) = s.yaw_rad.sin_cos();
            let b = s.masses[0].position_m;
            let rel = [s.cop_m[0] - b[0], s.cop_m[1] - b[1]];
            let local = [cy * rel[0] + sy * rel[1], -sy * rel[0] + cy * rel[1]];
            min_margin = min_margin.min(triangle.margin_of(local));
        }
        report.min_planned_cop_margin_m = min_margin;
        report.max_slack = self.plan.slacks.max();
        std::mem::swap(&mut self.plan, &mut self.good_plan);
        self.have_good_plan = true;
        Ok(sample)
    }

    /// The balanced QP (primary solver, clarabel fallback) into the working plan.
    fn plan_balanced(
        &mut self,
        reference: &[Reference],
        report: &mut PlanReport,
    ) -> Result<(), CycleFault> {
        self.problem
            .update_previewed(&self.state, reference)
            .map_err(|_| CycleFault::FormulationFailed)?;
        if self.problem.constraints_changed() {
            update_rows(&mut *self.primary, &self.problem)?;
            // The fallback is brought up to date only when it is needed (it
            // allocates, on the failure path only).
            self.fallback_stale = true;
        }
        report.qp_count = 1;
        let solved = match self.primary.solve(self.problem.qp()) {
            Ok(info) => {
                report.qp_iterations = info.iterations as u32;
                Some(false)
            }
            Err(_) => match self.fallback_solver.as_mut() {
                Some(s) => match (if self.fallback_stale {
                    s.prepare(self.problem.qp())
                } else {
                    Ok(())
                })
                .and_then(|()| {
                    self.fallback_stale = false;
                    s.solve(self.problem.qp())
                }) {
                    Ok(info) => {
                        report.qp_iterations = info.iterations as u32;
                        report.used_fallback_solver = true;
                        report.qp_count = 2;
                        Some(true)
                    }
                    Err(_) => None,
                },
                None => None,
            },
        };
        let used_fallback = solved.ok_or(CycleFault::SolverFailed)?;
        let solution = match (used_fallback, self.fallback_solver.as_ref()) {
            (true, Some(s)) => s.solution(),
            _ => self.primary.solution(),
        };
        self.problem
            .decode(solution, &self.state, &mut self.plan)
            .map_err(|_| CycleFault::PlanInvalid)
    }

    /// The landing QP (MATH 7.3: base to rest, CoP constraints) into the
    /// working plan; also the controlled stop of `SafeStop`.
    fn plan_landing(&mut self, report: &mut PlanReport) -> Result<(), CycleFault> {
        self.landing
            .update(&self.state, &Reference::default())
            .map_err(|_| CycleFault::FormulationFailed)?;
        if self.landing.constraints_changed() {
            update_rows(&mut *self.landing_solver, &self.landing)?;
        }
        report.qp_count = 1;
        let info = match self.landing_solver.solve(self.landing.qp()) {
            Ok(info) => info,
            Err(_) => {
                self.landing_solver.reset_warm_start();
                return Err(CycleFault::SolverFailed);
            }
        };
        report.qp_iterations = info.iterations as u32;
        self.landing
            .decode(self.landing_solver.solution(), &self.state, &mut self.plan)
            .map_err(|_| CycleFault::PlanInvalid)
    }

    /// The tilt-recovery QPs of the strategy and the balanced QP; the
    /// recovery plan goes into the working plan only when it predicts a
    /// better outcome on the tilt model than the balanced plan (the state's
    /// tilt is the mode's edge's; `tilt_decision`).
    fn plan_tilting(
        &mut self,
        lifted_wheel: WheelId,
        lean_rad: [f64; 2],
        reference: &[Reference],
        report: &mut PlanReport,
    ) -> Result<(), CycleFault> {
        if self.search.is_none() {
            return Err(CycleFault::SolverFailed);
        }
        let mut balanced = PlanReport::default();
        if self.predictor.off_edge(
            lifted_wheel.index(),
            lean_rad,
            self.edge_lean_min_rad,
            self.edge_lean_tolerance_rad,
        ) {
            // Not the one-edge tilt the recovery is planned for: the
            // balanced plan alone, as if there were no tilt mode.
            let solved = self.plan_balanced(reference, report);
            report.recovery_decision = RecoveryDecision::DeclinedOffEdge;
            return solved;
        }
        let balanced_ok = self.plan_balanced(reference, &mut balanced).is_ok();
        if balanced_ok {
            std::mem::swap(&mut self.plan, &mut self.balanced_plan);
        }
        let recovered = self.plan_recovery(lifted_wheel, report);
        report.qp_count += balanced.qp_count;
        report.qp_iterations += balanced.qp_iterations;
        if !balanced_ok {
            report.recovery_decision = RecoveryDecision::UsedNoBalancedPlan;
            return recovered;
        }
        let decision = match recovered {
            Ok(()) => {
                let rocks = self.plan.slacks.edge_cop_m > self.edge_cop_margin_m;
                // Both judged over the recovery's tilt phase and one sample
                // more: after its impact the recovery plan is a three-wheel
                // plan, which the tilt model does not describe.
                let until_s = report.impact_time_s + self.period_s;
                decide(
                    self.predictor.outcome(&self.state, &self.plan, until_s),
                    self.predictor
                        .outcome(&self.state, &self.balanced_plan, until_s),
                    report.recovery_feasible,
                    rocks,
                    self.better_margin,
                )
            }
            Err(_) => RecoveryDecision::DeclinedInfeasible,
        };
        report.recovery_decision = decision;
        if !decision.used() {
            std::mem::swap(&mut self.plan, &mut self.balanced_plan);
            report.used_fallback_solver = balanced.used_fallback_solver;
        }
        Ok(())
    }

    /// The tilt-recovery QPs of the strategy into the working plan.
    fn plan_recovery(
        &mut self,
        lifted_wheel: WheelId,
        report: &mut PlanReport,
    ) -> Result<(), CycleFault> {
        // An impact closer than one sample: no sampled impact time fits, the
        // landing plan takes over (docs/supervisor.md, "Impacts between samples").
        let sub_sample = self
            .search
            .as_ref()
            .and_then(|s| s.sub_sample_impact_s(&self.state));
        if let Some(impact_s) = sub_sample {
            report.impact_time_s = impact_s;
            report.recovery_feasible = true;
            report.landing_handover = true;
            return self.plan_landing(report);
        }
        let Some(search) = self.search.as_mut() else {
            return Err(CycleFault::SolverFailed);
        };
        let result: SearchResult = search.solve_within(&self.state, self.deadline.as_ref());
        report.qp_count = result.qp_count;
        report.budget_spent = result.budget_spent;
        report.qp_iterations = result.iterations as u32;
        if !result.objective.is_finite() {
            return Err(CycleFault::SolverFailed);
        }
        report.impact_step = result.impact_step as u32;
        report.impact_time_s = result.impact_time_s;
        report.impact_rate_rad_s = result.impact_rate_rad_s;
        report.recovery_feasible = result.feasible;
        if search.copy_plan(lifted_wheel.index(), result.index, &mut self.plan) {
            Ok(())
        } else {
            Err(CycleFault::PlanInvalid)
        }
    }
}

/// The tilt about the edge of `lifted_wheel`; another edge's (or none) reads as psi = 0.
fn tilt_of_edge(lifted_wheel: WheelId, tilt: Option<TiltObservation>) -> TiltState {
    let (angle, rate) = tilt
        .filter(|t| t.lifted_wheel == lifted_wheel)
        .map_or((0.0, 0.0), |t| (t.angle_rad.max(0.0), t.rate_rad_s));
    TiltState {
        lifted_wheel: lifted_wheel.index(),
        angle_rad: angle,
        rate_rad_s: rate,
    }
}

/// Hand `problem`'s new rows to `solver`: a yaw replan that turns the rows
/// without changing their pattern keeps the solver's row structure.
fn update_rows(solver: &mut dyn QpSolver, problem: &MpcProblem) -> Result<(), CycleFault> {
    let qp = problem.qp();
    if problem.constraint_pattern_changed() {
        match problem.row_turn() {
            Some(turn) => solver.load_turned_rows(qp, turn),
            None => solver.update_constraints(qp),
        }
    } else if let Some(turn) = problem.row_turn() {
        solver.update_turned_rows(qp, turn)
    } else {
        solver.update_constraint_values(qp)
    }
    .map_err(|_| CycleFault::SolverFailed)
}
