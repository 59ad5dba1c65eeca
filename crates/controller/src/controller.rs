//! The closed-loop cycle of docs/math.md §12, in five stages: estimate
//! (observer) -> choose the mode (supervisor) -> plan (MPC) -> safety
//! (fallback) -> actuate. Each stage owns its state; one [`Cycle`] carries
//! what they found forward, and the diagnostics are assembled from it once.

use omnimpc_hw_interface::{CommandFrame, SensorFrame};
use omnimpc_model::{LegReach, RobotDescription, RobotModel};
use omnimpc_observer::{EstimatedState, ObserverReset};
use omnimpc_qp_formulation::{Plan, Reference};
use omnimpc_supervisor::{Deadline, Mode, ModeMachine, MonotonicClock};

use crate::actuation::Actuator;
use crate::config::Config;
use crate::cycle::{After, Cycle};
use crate::diagnostics::{CycleFault, Diagnostics};
use crate::error::ControllerError;
use crate::estimation::{Estimation, ModeStage};
use crate::masses::MassMap;
use crate::planner::Planner;
use crate::safety::{FallbackState, MotionSample, Safety};
use crate::tilt_decision::RecoveryDecision;

mod arms;
mod trajectory;

/// A monotonic clock, injected by the runtime ([`crate::StdClock`]; a
/// [`crate::FakeClock`] in tests): it times the QP solves for the diagnostics
/// and bounds the impact search of a tilting cycle by
/// `supervisor.tilting_budget_us`. Without one nothing is timed or cut, and
/// the commands depend on the frames alone.
pub type Clock = std::sync::Arc<dyn MonotonicClock>;

/// Part of the tilting budget kept for what follows the impact search
/// (decoding, the checks, the actuation's IK), ns.
const AFTER_SEARCH_RESERVE_NS: u64 = 100_000;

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
    estimation: Estimation,
    modes: ModeStage,
    planner: Planner,
    safety: Safety,
    actuator: Actuator,
    reference: Reference,
    trajectory: trajectory::Trajectory,
    /// The arm offsets of [`Controller::set_arm_offsets`] (room for the horizon).
    arm_offsets: Vec<[f64; 2]>,
    diagnostics: Diagnostics,
    clock: Option<Clock>,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("reference", &self.reference)
            .field("fallback", &self.safety.state())
            .field("diagnostics", &self.diagnostics)
            .finish_non_exhaustive()
    }
}

impl Controller {
    /// Build the controller for `config` (the URDF it names, or the built-in one).
    pub fn new(config: Config) -> Result<Self, ControllerError> {
        config.validate()?;
        let model = RobotModel::new(&config.robot, &config.support)?;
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
            None => RobotModel::new(&config.robot, &config.support)?,
        };
        Self::with_model(config, model)
    }

    /// Build for an already derived robot model.
    pub fn with_model(config: Config, model: RobotModel) -> Result<Self, ControllerError> {
        config.validate()?;
        let estimation = Estimation::new(&model, config.observer.clone())?;
        let planner = Planner::new(&model, &config)?;
        let modes = ModeStage::new(config.supervisor.clone());
        let safety = Safety::new(config.safety.clone(), config.mpc.horizon.control_period_s);
        let limits = &config.mpc.limits;
        let reach = ik_reach(
            &model,
            estimation.masses(),
            [limits.body_offset_x_m, limits.body_offset_y_m],
        )?;
        let mut actuator = Actuator::new(model, limits.wheel_speed_rad_s);
        actuator.set_reach(reach);
        let trajectory = trajectory::Trajectory::with_capacity(config.mpc.horizon.steps);
        let arm_offsets = Vec::with_capacity(config.mpc.horizon.steps);
        Ok(Self {
            config,
            estimation,
            modes,
            planner,
            safety,
            actuator,
            reference: Reference::default(),
            trajectory,
            arm_offsets,
            diagnostics: Diagnostics::default(),
            clock: None,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The robot model in use.
    pub fn model(&self) -> &RobotModel {
        self.actuator.model()
    }

    /// Inject the monotonic clock that times the QP solves in the
    /// diagnostics and bounds the tilting cycles' search ([`Clock`]).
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
        self.trajectory.clear();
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
        self.trajectory.clear();
        self.reference = Reference {
            velocity_m_s: [0.0; 2],
            yaw_rate_rad_s: 0.0,
            position_m: Some([x_m, y_m]),
        };
        Ok(())
    }

    /// The current reference (with a [trajectory](Self::set_trajectory):
    /// its first sample).
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Whether the last cycle's balanced problem turned its rows for a new
    /// yaw plan (a yaw replan: the constraint rows and the solver's row
    /// data were updated; the benchmarks' "replan" cycles).
    pub fn yaw_replanned(&self) -> bool {
        self.planner.rows_turned()
    }

    /// Diagnostics of the last cycle.
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diagnostics
    }

    /// The last computed plan, if the last cycle produced one.
    pub fn last_plan(&self) -> Option<&Plan> {
        if self.safety.state() == FallbackState::Nominal {
            self.planner.good_plan()
        } else {
            None
        }
    }

    /// The observer's last estimate.
    pub fn estimate(&self) -> &EstimatedState {
        self.estimation.last_estimate()
    }

    /// Restart the estimation at a known pose (and slope), forgetting the plan.
    pub fn reset(&mut self, reset: &ObserverReset) {
        self.estimation.reset(reset);
        self.planner.reset();
        self.safety.reset();
        self.actuator.reset();
        self.modes.reset();
    }

    /// The supervisor's mode of the last cycle.
    pub fn mode(&self) -> Mode {
        self.modes.mode()
    }

    /// The supervisor's state machine (its transitions, dwell times).
    pub fn mode_machine(&self) -> &ModeMachine {
        self.modes.machine()
    }

    fn now_ns(&self) -> u64 {
        self.clock.as_ref().map_or(0, |c| c.now_ns())
    }

    /// One control cycle: sensors in, commands out. Never panics, never returns
    /// a non-finite command, allocates nothing.
    pub fn step(&mut self, sensors: &SensorFrame) -> CommandFrame {
        let deadline = self.clock.as_ref().map(|clock| {
            let budget_ns = (self.config.supervisor.tilting_budget_us * 1e3) as u64;
            let at = clock.now_ns().saturating_add(budget_ns);
            Deadline::new(clock.clone(), at.saturating_sub(AFTER_SEARCH_RESERVE_NS))
        });
        self.planner.set_deadline(deadline);
        self.actuator.begin(sensors);
        let mut cycle = Cycle::default();
        let planned = self.estimate_and_plan(sensors, &mut cycle);
        let (motion, fault) =
            self.safety
                .motion(planned, self.planner.good_plan(), self.estimation.masses());
        cycle.fault = fault;
        let nominal = self.safety.state() == FallbackState::Nominal;
        let jerks = nominal.then(|| self.planner.first_jerks(self.estimation.masses()));
        // On two wheels while tilting about an edge (not when rocking over a vertex).
        let lifted = self
            .modes
            .mode()
            .lifted_wheel()
            .filter(|_| cycle.plan.recovery_decision != RecoveryDecision::DeclinedOffEdge);
        let actuated = self
            .actuator
            .actuate(sensors.timestamp_ns, &motion, jerks, lifted);
        let after = After {
            mode: self.modes.mode(),
            strategy: self.config.supervisor.strategy,
            backend: self.planner.backend(),
            fallback: self.safety.state(),
            fallback_cycles: self.safety.cycles(),
        };
        self.diagnostics = cycle.diagnostics(sensors.timestamp_ns, &after, &actuated);
        actuated.command
    }

    /// Stages 1 to 3: estimate, choose the mode (told where the safety stage
    /// ended the previous cycle), plan. On success the new plan is the good
    /// plan and its state after one control period is returned.
    fn estimate_and_plan(
        &mut self,
        sensors: &SensorFrame,
        cycle: &mut Cycle,
    ) -> Result<MotionSample, CycleFault> {
        let estimated =
            self.estimation
                .estimate(sensors, self.actuator.applied(), self.actuator.model());
        (cycle.frame_time, cycle.rejected_frames) = self.estimation.frame_time();
        let estimate = estimated?;
        cycle.estimate = Some(estimate);
        if estimate.state.flags.frame_time.is_resync() {
            // The machine's dwell times are in the old time base.
            self.modes.reset();
        }
        let decision = self.modes.choose(sensors, &estimate, self.safety.state());
        cycle.decision = Some(decision);
        let start = self.now_ns();
        let solved = self.planner.solve(
            &estimate,
            self.estimation.masses().states(),
            &decision,
            self.trajectory.preview(&self.reference),
            &mut cycle.plan,
        );
        let end = self.now_ns();
        cycle.plan.qp_time_us = end.saturating_sub(start) as f64 * 1e-3;
        solved?;
        self.planner.accept(
            self.actuator.model(),
            self.estimation.masses(),
            &mut cycle.plan,
        )
    }
}

/// The box of upper-body offsets the leg IK is given (`half_widths_m` the
/// MPC's body-offset limits): the model's for two masses; for any other
/// count the box the leg reaches around the reference posture's upper-body
/// offset (one mass: the IK holds that posture; three or more: the IK
/// places the upper masses' weighted mean, the upper body's CoM).
fn ik_reach(
    model: &RobotModel,
    masses: &MassMap,
    half_widths_m: [f64; 2],
) -> Result<LegReach, ControllerError> {
    Ok(if model.reduced.len() == 2 {
        model.leg_reach(half_widths_m)?
    } else {
        LegReach::inscribed_box(
            &model.leg,
            model.torso_pitch_rad,
            masses.posture_offset_m(),
            half_widths_m,
        )?
    })
}
