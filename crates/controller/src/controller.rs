//! The closed-loop cycle of MATH.md section 12.

use omnimpc_hw_interface::{CommandFrame, SensorFrame};
use omnimpc_model::{RobotDescription, RobotModel};
use omnimpc_observer::{AppliedCommand, EstimatedState, Observer, ObserverReset};
use omnimpc_qp_formulation::{
    ActiveSetSolver, ClarabelSolver, MassState, MpcProblem, MpcState, Plan, ProblemKind, QpSolver,
    Reference, TiltState,
};
use omnimpc_supervisor::{
    ImpactSearch, MachineInput, Mode, ModeMachine, RecoveryStrategy, SearchResult, SendSolver,
    TiltObservation,
};

use crate::actuation::Actuation;
use crate::config::{Config, SolverBackend};
use crate::diagnostics::{CycleFault, Diagnostics};
use crate::error::ControllerError;
use crate::safety::{FallbackState, MotionSample, decelerate};

/// A monotonic clock in nanoseconds, injected by the runtime (only used to
/// time the QP for diagnostics; the commands never depend on it).
pub type Clock = Box<dyn FnMut() -> u64 + Send>;

/// The controller: observer, MPC, solver and actuation, stepped once per cycle.
///
/// ```
/// use omnimpc_controller::{Config, Controller};
/// use omnimpc_hw_interface::SensorFrame;
/// let mut controller = Controller::new(Config::default())?;
/// controller.set_velocity_reference(0.2, 0.0, 0.0)?;
/// let frame = SensorFrame {
///     timestamp_ns: 10_000_000,
///     imu_accelerometer_m_s2: [0.0, 0.0, 9.81],
///     ..SensorFrame::default()
/// };
/// let commands = controller.step(&frame);
/// assert!(commands.wheel_speed_targets_rad_s.iter().all(|w| w.is_finite()));
/// # Ok::<(), omnimpc_controller::ControllerError>(())
/// ```
pub struct Controller {
    config: Config,
    observer: Observer,
    problem: MpcProblem,
    primary: Box<dyn QpSolver + Send>,
    landing: MpcProblem,
    landing_solver: SendSolver,
    search: Option<ImpactSearch>,
    machine: ModeMachine,
    mode: Mode,
    fallback_solver: Option<ClarabelSolver>,
    fallback_stale: bool,
    plan: Plan,
    good_plan: Plan,
    have_good_plan: bool,
    state: MpcState,
    reference: Reference,
    actuation: Actuation,
    applied: AppliedCommand,
    fallback: FallbackState,
    fallback_sample: MotionSample,
    diagnostics: Diagnostics,
    control_period_s: f64,
    clock: Option<Clock>,
    started: bool,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("reference", &self.reference)
            .field("fallback", &self.fallback)
            .field("diagnostics", &self.diagnostics)
            .finish_non_exhaustive()
    }
}

impl Controller {
    /// Build the controller for `config` (the URDF it names, or the built-in one).
    pub fn new(config: Config) -> Result<Self, ControllerError> {
        config.validate()?;
        let model = RobotModel::from_config(&config.model_config())?;
        Self::with_model(config, model)
    }

    /// Build from configuration text (`None` = defaults) and URDF text (`None` =
    /// the built-in Pepper); the form the C ABI uses.
    pub fn from_text(
        config_toml: Option<&str>,
        urdf: Option<&str>,
    ) -> Result<Self, ControllerError> {
        let config = match config_toml {
            Some(text) => Config::from_toml_str(text, "<config text>")?,
            None => Config::default(),
        };
        let model = match urdf {
            Some(text) => {
                let description = RobotDescription::from_urdf_str(text, "<urdf text>")?;
                RobotModel::from_description(description, &config.robot, &config.support)?
            }
            None => RobotModel::from_config(&config.model_config())?,
        };
        Self::with_model(config, model)
    }

    /// Build for an already derived robot model.
    pub fn with_model(config: Config, model: RobotModel) -> Result<Self, ControllerError> {
        config.validate()?;
        if model.reduced.len() != 2 {
            return Err(ControllerError::Config {
                key: "robot.mass_model".into(),
                problem: format!(
                    "the closed-loop controller runs the two-mass model; this one has {} masses",
                    model.reduced.len()
                ),
            });
        }
        let model_config = config.model_config();
        let observer = Observer::new(&model, config.observer.clone()).map_err(|e| {
            ControllerError::Config {
                key: "observer".into(),
                problem: e.to_string(),
            }
        })?;
        let problem = MpcProblem::new(
            &model,
            &model_config,
            ProblemKind::Balanced,
            model.flat_gravity(),
        )
        .map_err(|e| ControllerError::Config {
            key: "horizon/limits/weights".into(),
            problem: e.to_string(),
        })?;
        let solver_error =
            |key: &str, e: omnimpc_qp_formulation::QpError| ControllerError::Config {
                key: key.into(),
                problem: e.to_string(),
            };
        let mut primary: Box<dyn QpSolver + Send> = match config.solver.backend {
            SolverBackend::ActiveSet => Box::new(
                ActiveSetSolver::new(config.solver.active_set.clone())
                    .map_err(|e| solver_error("solver.active_set", e))?,
            ),
            SolverBackend::Clarabel => Box::new(
                ClarabelSolver::new(config.solver.clarabel.clone())
                    .map_err(|e| solver_error("solver.clarabel", e))?,
            ),
        };
        primary
            .prepare(problem.qp())
            .map_err(|e| solver_error("solver", e))?;
        let fallback_solver = if config.solver.clarabel_fallback
            && config.solver.backend != SolverBackend::Clarabel
        {
            let mut s = ClarabelSolver::new(config.solver.clarabel.clone())
                .map_err(|e| solver_error("solver.clarabel", e))?;
            s.prepare(problem.qp())
                .map_err(|e| solver_error("solver.clarabel", e))?;
            Some(s)
        } else {
            None
        };
        let state = MpcState::at_rest(&model, model.base_mass_position_m(), 0.0);
        let mut make_solver = || -> Result<SendSolver, omnimpc_qp_formulation::QpError> {
            Ok(match config.solver.backend {
                SolverBackend::ActiveSet => {
                    Box::new(ActiveSetSolver::new(config.solver.active_set.clone())?)
                }
                SolverBackend::Clarabel => {
                    Box::new(ClarabelSolver::new(config.solver.clarabel.clone())?)
                }
            })
        };
        // The landing QP keeps the balanced limits: decelerating at the
        // recovery limits tipped the robot again (docs/supervisor.md).
        let recovery_config = config.supervisor.recovery_config(&model_config);
        let mut landing = MpcProblem::new(
            &model,
            &model_config,
            ProblemKind::Landing,
            model.flat_gravity(),
        )
        .map_err(|e| ControllerError::Config {
            key: "horizon/limits/weights".into(),
            problem: e.to_string(),
        })?;
        landing
            .update(&state, &Reference::default())
            .map_err(|e| ControllerError::Config {
                key: "horizon/limits/weights".into(),
                problem: e.to_string(),
            })?;
        let mut landing_solver = make_solver().map_err(|e| solver_error("solver", e))?;
        landing_solver
            .prepare(landing.qp())
            .map_err(|e| solver_error("solver", e))?;
        let supervisor = &config.supervisor;
        let search = if supervisor.strategy == RecoveryStrategy::BalancedOnly {
            None
        } else {
            Some(
                ImpactSearch::new(
                    &model,
                    &recovery_config,
                    model.flat_gravity(),
                    supervisor.strategy,
                    supervisor.threads,
                    supervisor.recovery_tolerance_rad,
                    supervisor.supervisor_recovery_time_s,
                    supervisor.impact_switch_margin,
                    &mut make_solver,
                )
                .map_err(|e| ControllerError::Config {
                    key: "supervisor".into(),
                    problem: e.to_string(),
                })?,
            )
        };
        let machine = ModeMachine::new(supervisor.clone());
        let plan = problem.new_plan();
        let good_plan = problem.new_plan();
        let control_period_s = config.horizon.control_period_s;
        let wheel_limit = config.limits.wheel_speed_rad_s;
        Ok(Self {
            config,
            observer,
            problem,
            primary,
            landing,
            landing_solver,
            search,
            machine,
            mode: Mode::Balanced,
            fallback_solver,
            fallback_stale: false,
            plan,
            good_plan,
            have_good_plan: false,
            state,
            reference: Reference::default(),
            actuation: Actuation::new(model, wheel_limit),
            applied: AppliedCommand::default(),
            fallback: FallbackState::Nominal,
            fallback_sample: MotionSample::default(),
            diagnostics: Diagnostics::default(),
            control_period_s,
            clock: None,
            started: false,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The robot model in use.
    pub fn model(&self) -> &RobotModel {
        self.actuation.model()
    }

    /// Inject a monotonic nanosecond clock used to time the QP solves in the diagnostics.
    pub fn set_clock(&mut self, clock: Clock) {
        self.clock = Some(clock);
    }

    /// Track the base velocity `(vx, vy)` (base frame, m/s) and yaw rate `wz` (rad/s).
    /// Clears any position target.
    pub fn set_velocity_reference(
        &mut self,
        vx_m_s: f64,
        vy_m_s: f64,
        wz_rad_s: f64,
    ) -> Result<(), ControllerError> {
        for (key, v) in [
            ("vx_m_s", vx_m_s),
            ("vy_m_s", vy_m_s),
            ("wz_rad_s", wz_rad_s),
        ] {
            if !v.is_finite() {
                return Err(ControllerError::Config {
                    key: format!("velocity reference {key}"),
                    problem: format!("{v} is not finite"),
                });
            }
        }
        self.reference = Reference {
            velocity_m_s: [vx_m_s, vy_m_s],
            yaw_rate_rad_s: wz_rad_s,
            position_m: None,
        };
        Ok(())
    }

    /// Drive the base mass to the world-frame position `(x, y)` (m); needs
    /// `weights.position_tracking > 0` to have an effect. The velocity reference is zeroed.
    pub fn set_position_target(&mut self, x_m: f64, y_m: f64) -> Result<(), ControllerError> {
        if !(x_m.is_finite() && y_m.is_finite()) {
            return Err(ControllerError::Config {
                key: "position target".into(),
                problem: format!("({x_m}, {y_m}) is not finite"),
            });
        }
        self.reference = Reference {
            velocity_m_s: [0.0; 2],
            yaw_rate_rad_s: 0.0,
            position_m: Some([x_m, y_m]),
        };
        Ok(())
    }

    /// The current reference.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Diagnostics of the last cycle.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diagnostics
    }

    /// The last computed plan, if the last cycle produced one.
    pub fn last_plan(&self) -> Option<&Plan> {
        (self.fallback == FallbackState::Nominal && self.have_good_plan).then_some(&self.good_plan)
    }

    /// The observer's last estimate.
    pub fn estimate(&self) -> &EstimatedState {
        self.observer.last_estimate()
    }

    /// Restart the estimation at a known pose (and slope), forgetting the plan.
    pub fn reset(&mut self, reset: &ObserverReset) {
        self.observer.reset(reset);
        self.have_good_plan = false;
        self.fallback = FallbackState::Nominal;
        self.applied = AppliedCommand::default();
        self.primary.reset_warm_start();
        self.landing_solver.reset_warm_start();
        self.machine.reset();
        self.mode = Mode::Balanced;
        self.started = false;
    }

    /// The supervisor's mode of the last cycle.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The supervisor's state machine (its transitions, dwell times).
    pub fn mode_machine(&self) -> &ModeMachine {
        &self.machine
    }

    fn now_ns(&mut self) -> u64 {
        self.clock.as_mut().map_or(0, |c| c())
    }

    /// One control cycle: sensors in, commands out. Never panics, never returns
    /// a non-finite command, allocates nothing.
    pub fn step(&mut self, sensors: &SensorFrame) -> CommandFrame {
        let mut diagnostics = Diagnostics {
            timestamp_ns: sensors.timestamp_ns,
            mode: self.mode.name(),
            strategy: self.config.supervisor.strategy.name(),
            mode_lifted_wheel: -1,
            solver: self.primary.name(),
            wheel_scale: 1.0,
            ..Diagnostics::default()
        };
        if !self.started {
            self.actuation.reset_leg(sensors.leg_joint_positions_rad);
            self.started = true;
        }
        let sample = match self.plan_cycle(sensors, &mut diagnostics) {
            Ok(sample) => {
                self.fallback = FallbackState::Nominal;
                sample
            }
            Err(fault) => {
                diagnostics.fault = fault;
                self.fallback_motion()
            }
        };
        let sample = if sample.is_finite() {
            sample
        } else {
            decelerate(&sample, &self.config.safety, 0.0)
        };
        let twist = self.actuation.base_twist(
            sample.base_velocity_m_s,
            sample.yaw_rad,
            sample.yaw_rate_rad_s,
        );
        let (wheels, scale) = self.actuation.wheel_speeds(&twist);
        let (legs, ik_error) = self
            .actuation
            .leg_targets(sample.body_offset_m, sample.yaw_rad);
        self.applied.base_twist = twist;
        if self.fallback != FallbackState::Nominal {
            self.applied.base_jerk_m_s3 = [0.0; 2];
            self.applied.upper_body_jerk_m_s3 = [0.0; 2];
        }
        diagnostics.commanded_twist = [twist.vx_m_s, twist.vy_m_s, twist.wz_rad_s];
        diagnostics.wheel_scale = scale;
        diagnostics.leg_ik_failed = ik_error.is_some();
        let (name, cycles) = match self.fallback {
            FallbackState::Nominal => ("nominal", 0),
            FallbackState::Holding(n) => ("holding", n),
            FallbackState::Stopping => ("stopping", self.config.safety.hold_cycles + 1),
        };
        diagnostics.fallback = name;
        diagnostics.fallback_cycles = cycles;
        self.diagnostics = diagnostics;
        CommandFrame {
            timestamp_ns: sensors.timestamp_ns,
            wheel_speed_targets_rad_s: wheels,
            leg_joint_targets_rad: legs,
        }
    }

    /// Observer, MPC update, solve, decode. On success the new plan is the good
    /// plan and its state after one control period is returned.
    fn plan_cycle(
        &mut self,
        sensors: &SensorFrame,
        diagnostics: &mut Diagnostics,
    ) -> Result<MotionSample, CycleFault> {
        let estimate = self
            .observer
            .update(sensors, &self.applied)
            .map_err(|_| CycleFault::ObserverRejected)?;
        let flags = estimate.flags;
        diagnostics.sensor_rejected = flags.wheel_speeds_rejected
            || flags.leg_joints_rejected
            || flags.accelerometer_rejected
            || flags.gyroscope_rejected;
        diagnostics.base_position_m = estimate.base.position_m;
        diagnostics.base_velocity_m_s = estimate.base.velocity_m_s;
        diagnostics.body_offset_m = estimate.body_offset_m;
        diagnostics.yaw_rad = estimate.yaw_rad;
        diagnostics.slope_rad = estimate.slope.inclination_rad;
        diagnostics.slope_heading_rad = estimate.slope.downhill_heading_rad;
        if let Some(t) = estimate.tilt {
            diagnostics.tilt_angle_rad = t.angle_rad;
            diagnostics.tilt_lifted_wheel = t.lifted_wheel as i32;
        } else {
            diagnostics.tilt_lifted_wheel = -1;
        }

        self.state.masses[0] = estimate.base;
        self.state.masses[1] = estimate.upper_body;
        self.state.yaw_rad = estimate.yaw_rad;
        self.state.yaw_rate_rad_s = estimate.yaw_rate_rad_s;
        self.state.gravity_m_s2 = estimate.slope.gravity_m_s2;
        self.state.tilt = None;
        let positions = [estimate.base.position_m, estimate.upper_body.position_m];
        let accelerations = [
            estimate.base.acceleration_m_s2,
            estimate.upper_body.acceleration_m_s2,
        ];
        if let Some(cop) = self.actuation.model().reduced.cop(
            &positions,
            &accelerations,
            estimate.slope.gravity_m_s2,
        ) {
            diagnostics.cop_m = cop;
        }
        let tilt = estimate.tilt.map(|t| TiltObservation {
            lifted_wheel: t.lifted_wheel,
            angle_rad: t.angle_rad,
            rate_rad_s: t.rate_rad_s,
        });
        let v = estimate.base.velocity_m_s;
        let previous_mode = self.mode;
        self.mode = self.machine.update(&MachineInput {
            time_s: sensors.timestamp_ns as f64 * 1e-9,
            tilt,
            base_speed_m_s: (v[0] * v[0] + v[1] * v[1]).sqrt(),
            fault_stop: self.fallback == FallbackState::Stopping,
            planning_ok: self.fallback == FallbackState::Nominal,
        });
        diagnostics.mode = self.mode.name();
        diagnostics.mode_transitions = self.machine.transitions();
        diagnostics.mode_lifted_wheel = self.mode.lifted_wheel().map_or(-1, |w| w as i32);
        let start = self.now_ns();
        let planned = match (self.mode, self.search.is_some()) {
            (Mode::Tilting { lifted_wheel }, true) => {
                if previous_mode != self.mode
                    && let Some(search) = self.search.as_mut()
                {
                    search.start_episode(lifted_wheel);
                }
                self.plan_tilting(lifted_wheel, tilt, diagnostics)
            }
            (Mode::Landing | Mode::SafeStop, _) => self.plan_landing(diagnostics),
            _ => self.plan_balanced(diagnostics),
        };
        let end = self.now_ns();
        diagnostics.qp_time_us = end.saturating_sub(start) as f64 * 1e-3;
        planned?;
        let next = &self.plan.next_state;
        let sample = MotionSample {
            base_velocity_m_s: next.masses[0].velocity_m_s,
            body_offset_m: [
                next.masses[1].position_m[0] - next.masses[0].position_m[0],
                next.masses[1].position_m[1] - next.masses[0].position_m[1],
            ],
            yaw_rad: next.yaw_rad,
            yaw_rate_rad_s: next.yaw_rate_rad_s,
        };
        let jerks_finite = self
            .plan
            .first_jerks_m_s3
            .iter()
            .flatten()
            .all(|j| j.is_finite());
        if !sample.is_finite() || !jerks_finite {
            return Err(CycleFault::PlanInvalid);
        }
        let triangle = self.actuation.model().support_triangle();
        let mut min_margin = f64::INFINITY;
        for s in &self.plan.samples {
            let (sy, cy) = s.yaw_rad.sin_cos();
            let b = s.masses[0].position_m;
            let rel = [s.cop_m[0] - b[0], s.cop_m[1] - b[1]];
            let local = [cy * rel[0] + sy * rel[1], -sy * rel[0] + cy * rel[1]];
            min_margin = min_margin.min(triangle.margin_of(local));
        }
        diagnostics.min_planned_cop_margin_m = min_margin;
        diagnostics.max_slack = self.plan.slacks.max();
        self.applied.base_jerk_m_s3 = self.plan.first_jerks_m_s3[0];
        self.applied.upper_body_jerk_m_s3 = self.plan.first_jerks_m_s3[1];
        std::mem::swap(&mut self.plan, &mut self.good_plan);
        self.have_good_plan = true;
        Ok(sample)
    }

    /// The balanced QP (primary solver, clarabel fallback) into `self.plan`.
    fn plan_balanced(&mut self, diagnostics: &mut Diagnostics) -> Result<(), CycleFault> {
        self.problem
            .update(&self.state, &self.reference)
            .map_err(|_| CycleFault::FormulationFailed)?;
        if self.problem.constraints_changed() {
            self.primary
                .update_constraints(self.problem.qp())
                .map_err(|_| CycleFault::SolverFailed)?;
            // The fallback is brought up to date only when it is needed (it
            // allocates, on the failure path only).
            self.fallback_stale = true;
        }
        diagnostics.qp_count = 1;
        let solved = match self.primary.solve(self.problem.qp()) {
            Ok(info) => {
                diagnostics.qp_iterations = info.iterations as u32;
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
                        diagnostics.qp_iterations = info.iterations as u32;
                        diagnostics.solver = s.name();
                        diagnostics.qp_count = 2;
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

    /// The landing QP (MATH 7.3: base to rest, CoP constraints) into
    /// `self.plan`; also the controlled stop of `SafeStop`.
    fn plan_landing(&mut self, diagnostics: &mut Diagnostics) -> Result<(), CycleFault> {
        self.landing
            .update(&self.state, &Reference::default())
            .map_err(|_| CycleFault::FormulationFailed)?;
        if self.landing.constraints_changed() {
            self.landing_solver
                .update_constraints(self.landing.qp())
                .map_err(|_| CycleFault::SolverFailed)?;
        }
        diagnostics.qp_count = 1;
        let info = match self.landing_solver.solve(self.landing.qp()) {
            Ok(info) => info,
            Err(_) => {
                self.landing_solver.reset_warm_start();
                return Err(CycleFault::SolverFailed);
            }
        };
        diagnostics.qp_iterations = info.iterations as u32;
        self.landing
            .decode(self.landing_solver.solution(), &self.state, &mut self.plan)
            .map_err(|_| CycleFault::PlanInvalid)
    }

    /// The tilt-recovery QPs of the strategy into `self.plan`.
    fn plan_tilting(
        &mut self,
        lifted_wheel: usize,
        tilt: Option<TiltObservation>,
        diagnostics: &mut Diagnostics,
    ) -> Result<(), CycleFault> {
        let Some(search) = self.search.as_mut() else {
            return Err(CycleFault::SolverFailed);
        };
        // The tilt of the mode's edge; another edge's (or none) reads as psi = 0.
        let (angle, rate) = tilt
            .filter(|t| t.lifted_wheel == lifted_wheel)
            .map_or((0.0, 0.0), |t| (t.angle_rad.max(0.0), t.rate_rad_s));
        self.state.tilt = Some(TiltState {
            lifted_wheel,
            angle_rad: angle,
            rate_rad_s: rate,
        });
        let result: SearchResult = search.solve(&self.state);
        self.state.tilt = None;
        diagnostics.qp_count = result.qp_count;
        diagnostics.qp_iterations = result.iterations as u32;
        if !result.objective.is_finite() {
            return Err(CycleFault::SolverFailed);
        }
        diagnostics.impact_step = result.impact_step as u32;
        diagnostics.impact_time_s = result.impact_time_s;
        diagnostics.impact_rate_rad_s = result.impact_rate_rad_s;
        diagnostics.recovery_feasible = result.feasible;
        if search.copy_plan(lifted_wheel, result.index, &mut self.plan) {
            Ok(())
        } else {
            Err(CycleFault::PlanInvalid)
        }
    }

    /// The motion when no fresh plan is available: follow the last good plan
    /// for `safety.hold_cycles`, then decelerate to a stop with the body upright.
    fn fallback_motion(&mut self) -> MotionSample {
        let dt = self.control_period_s;
        let hold = self.config.safety.hold_cycles;
        let next_state = match self.fallback {
            FallbackState::Nominal => FallbackState::Holding(1),
            FallbackState::Holding(n) if n < hold => FallbackState::Holding(n + 1),
            FallbackState::Holding(_) | FallbackState::Stopping => FallbackState::Stopping,
        };
        self.fallback = if self.have_good_plan {
            next_state
        } else {
            FallbackState::Stopping
        };
        match self.fallback {
            FallbackState::Holding(n) => {
                let sample = self.sample_good_plan(n as f64 * dt + dt);
                self.fallback_sample = sample;
                sample
            }
            _ => {
                let sample = decelerate(&self.fallback_sample, &self.config.safety, dt);
                self.fallback_sample = sample;
                sample
            }
        }
    }

    /// The good plan's motion at `time_s` after it was computed (linear
    /// interpolation between its samples; its state after one control period at `dt`).
    fn sample_good_plan(&self, time_s: f64) -> MotionSample {
        let plan = &self.good_plan;
        let at = |masses: &[MassState], yaw: f64, rate: f64| MotionSample {
            base_velocity_m_s: masses[0].velocity_m_s,
            body_offset_m: [
                masses[1].position_m[0] - masses[0].position_m[0],
                masses[1].position_m[1] - masses[0].position_m[1],
            ],
            yaw_rad: yaw,
            yaw_rate_rad_s: rate,
        };
        let first = at(
            &plan.next_state.masses,
            plan.next_state.yaw_rad,
            plan.next_state.yaw_rate_rad_s,
        );
        let mut previous = (self.control_period_s, first);
        for s in &plan.samples {
            let here = at(&s.masses, s.yaw_rad, s.yaw_rate_rad_s);
            if time_s <= s.time_s {
                let span = s.time_s - previous.0;
                let w = if span > 0.0 {
                    ((time_s - previous.0) / span).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let mix = |a: f64, b: f64| a + w * (b - a);
                let p = previous.1;
                return MotionSample {
                    base_velocity_m_s: [
                        mix(p.base_velocity_m_s[0], here.base_velocity_m_s[0]),
                        mix(p.base_velocity_m_s[1], here.base_velocity_m_s[1]),
                    ],
                    body_offset_m: [
                        mix(p.body_offset_m[0], here.body_offset_m[0]),
                        mix(p.body_offset_m[1], here.body_offset_m[1]),
                    ],
                    yaw_rad: mix(p.yaw_rad, here.yaw_rad),
                    yaw_rate_rad_s: mix(p.yaw_rate_rad_s, here.yaw_rate_rad_s),
                };
            }
            previous = (s.time_s, here);
        }
        previous.1
    }
}
