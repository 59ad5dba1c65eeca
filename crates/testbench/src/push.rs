//! One closed-loop push on the simulated Pepper, judged by the simulator's
//! ground truth (`cargo xtask push`, the push tests, the recovery-limit table).

use omnimpc_controller::{Config, Controller};
use omnimpc_sim::{PepperSim, Push, SimSettings};
use omnimpc_supervisor::RecoveryStrategy;
use serde::Serialize;

use crate::closed_loop::RunError;
use crate::meters::PushMeter;
use crate::plant_variant::PlantVariant;
use crate::run_loop::{Cycle, HoldPosture, Meter, Observer};
use crate::script::{References, Script};

/// What to run.
#[derive(Clone, Debug)]
pub struct PushRun {
    /// Controller configuration (its `[supervisor] strategy` is overridden by `strategy`).
    pub config: Config,
    /// Plant settings; the push is added to its `pushes`.
    pub sim: SimSettings,
    /// The simulated robot (masses, wheel torque); the controller keeps the
    /// nominal model. Default: the built-in robot.
    pub plant: PlantVariant,
    /// The push (its `start_s` is when it begins).
    pub push: Push,
    /// `None`: no controller at all (the posture is held, wheels still).
    pub strategy: Option<RecoveryStrategy>,
    /// Simulated time after the push's end, s.
    pub after_s: f64,
    /// Measure the planning time with a wall clock (diagnostics `qp_time_us`);
    /// the commands do not depend on it.
    pub time_planning: bool,
}

impl PushRun {
    /// A push of `force_n` for `duration_s` at 0.9 m towards `direction_deg`
    /// (0 = forward) at 1 s, on `slope_deg` (ground rising towards +x), with
    /// `strategy`, judged 3.5 s after it ends.
    pub fn new(
        force_n: f64,
        duration_s: f64,
        direction_deg: f64,
        slope_deg: f64,
        strategy: Option<RecoveryStrategy>,
    ) -> Self {
        Self {
            config: Config::default(),
            sim: SimSettings {
                slope_pitch_deg: slope_deg,
                ..SimSettings::default()
            },
            plant: PlantVariant::default(),
            push: Push {
                force_n,
                duration_s,
                height_m: 0.9,
                direction_deg,
                start_s: 1.0,
                ramp_s: 0.0,
            },
            strategy,
            after_s: 3.5,
            time_planning: false,
        }
    }
}

/// What a push did (ground truth unless said otherwise).
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct PushSummary {
    /// Strategy name (`"none"` without a controller).
    pub strategy: String,
    /// Force, N.
    pub force_n: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Direction, deg.
    pub direction_deg: f64,
    /// Ground slope, deg.
    pub slope_deg: f64,
    /// Impulse `F t`, N s.
    pub impulse_n_s: f64,
    /// Largest base inclination from the ground normal, deg.
    pub max_tilt_deg: f64,
    /// Time with a wheel off the ground, s.
    pub time_on_two_wheels_s: f64,
    /// Tilt rate just before the last landing (finite difference of the true
    /// tilt over the cycle before the lifted wheel touches again), rad/s (>= 0).
    pub impact_velocity_rad_s: f64,
    /// Distance of the base from where it was when the push began, at the end, m.
    pub base_travel_m: f64,
    /// Largest base speed, m/s.
    pub max_base_speed_m_s: f64,
    /// Whether the base moved against the push direction at some point (backed up), beyond 2 cm.
    pub backed_up: bool,
    /// Last time a wheel was off the ground, from the push start, s (0 if never).
    pub last_lift_after_push_s: f64,
    /// Whether the robot is standing at the end: not fallen, three wheels down,
    /// base slower than 0.05 m/s, and no wheel in the air later than 3 s after
    /// the push start.
    pub recovered: bool,
    /// Whether the robot fell.
    pub fallen: bool,
    /// Modes the controller visited, in order of first visit.
    pub modes: Vec<String>,
    /// Mode transitions of the run.
    pub mode_transitions: u64,
    /// Mode of the last cycle (`""` without a controller).
    pub final_mode: String,
    /// Mode transitions after the first entry into `landing`.
    pub transitions_after_landing: u64,
    /// Time from the push start to the controller's `tilting`, s (negative: never).
    pub detection_delay_s: f64,
    /// Planned impact sample on the first tilting cycle (0 if none).
    pub first_impact_step: u32,
    /// Cycles in `tilting`.
    pub tilting_cycles: u64,
    /// Median planning time of the `tilting` cycles, µs (0 unless timed).
    pub tilting_time_median_us: f64,
    /// 99th percentile of it, µs.
    pub tilting_time_p99_us: f64,
    /// Largest QP count of a cycle.
    pub max_qp_count: u32,
    /// Cycles without a fresh plan.
    pub fault_cycles: u64,
    /// Cycles whose leg IK failed (the previous joint targets held).
    #[serde(default)]
    pub leg_ik_failures: u64,
    /// Cycles whose planned body offset was clamped into the leg's reach box.
    #[serde(default)]
    pub body_clamp_cycles: u64,
}

/// Percentile of a sorted slice: [`crate::stats::percentile`] (nearest rank).
pub use crate::stats::percentile;

/// Run one push.
pub fn run_push(run: &PushRun) -> Result<PushSummary, RunError> {
    run_push_observed(run, |_, _| {})
}

/// [`run_push`], calling `on_cycle(controller, truth)` after every cycle.
pub fn run_push_observed(
    run: &PushRun,
    mut on_cycle: impl FnMut(Option<&Controller>, &omnimpc_sim::GroundTruth),
) -> Result<PushSummary, RunError> {
    run_push_cycles(run, |cycle| {
        if let Some(truth) = cycle.truth {
            on_cycle(cycle.controller, truth);
        }
    })
}

/// [`run_push`], calling `on_cycle` with every cycle (sensors, commands,
/// controller, ground truth).
pub fn run_push_cycles(
    run: &PushRun,
    mut on_cycle: impl FnMut(&Cycle<'_>),
) -> Result<PushSummary, RunError> {
    let push_start = run.push.start_s;
    let script = Script {
        references: References::None,
        pushes: vec![run.push.clone()],
        duration_s: Some(push_start + run.push.duration_s + run.after_s),
        ..Script::default()
    };
    let settings = script.plant_settings(&run.sim);
    let mut sim = if run.plant == PlantVariant::default() {
        PepperSim::from_urdf_str(
            omnimpc_model::PEPPER_URDF,
            omnimpc_model::BUILTIN_SOURCE,
            settings,
        )?
    } else {
        PepperSim::from_urdf_str(&run.plant.urdf()?, "plant variant", settings)?
    };
    let strategy = run.strategy.map_or("none", |s| s.name());
    let mut meter = PushMeter::new(&run.push, run.sim.slope_pitch_deg, strategy);
    let mut observer = Observer(|cycle: &Cycle<'_>| on_cycle(cycle));
    let meters: &mut [&mut dyn Meter] = &mut [&mut observer, &mut meter];
    match run.strategy {
        Some(strategy) => {
            let mut config = run.config.clone();
            config.supervisor.strategy = strategy;
            let mut c = Controller::new(config)?;
            if run.time_planning {
                c.set_clock(std::sync::Arc::new(omnimpc_controller::StdClock::new()));
            }
            crate::run(&mut c, &mut sim, &script, meters)?;
        }
        None => {
            let mut hold = HoldPosture {
                leg_joint_targets_rad: run.sim.initial_leg_joint_positions_rad,
            };
            crate::run(&mut hold, &mut sim, &script, meters)?;
        }
    }
    Ok(meter.into_summary())
}

/// The recovery limit of one strategy in one direction: see
/// [`largest_recovered_impulse`].
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RecoveryLimit {
    /// The largest recovered impulse `F t` before the first failure, N s (0 if none).
    pub impulse_n_s: f64,
    /// The first failure, e.g. `"falls at 80 N"` or `"unsettled at 80 N"`
    /// (empty if every force was recovered).
    pub first_failure: String,
}

/// Pushes of `duration_s` towards `direction_deg` on `slope_deg` with
/// `strategy` ([`PushRun::new`], `config`), at each of `forces` (N, ascending)
/// until the first one not recovered.
pub fn largest_recovered_impulse(
    config: &Config,
    strategy: Option<RecoveryStrategy>,
    direction_deg: f64,
    duration_s: f64,
    slope_deg: f64,
    forces: &[f64],
) -> Result<RecoveryLimit, RunError> {
    let mut limit = RecoveryLimit::default();
    for &force in forces {
        let mut run = PushRun::new(force, duration_s, direction_deg, slope_deg, strategy);
        run.config = config.clone();
        let summary = run_push(&run)?;
        if summary.recovered {
            limit.impulse_n_s = force * duration_s;
            continue;
        }
        limit.first_failure = if summary.fallen {
            format!("falls at {force:.0} N")
        } else {
            format!("unsettled at {force:.0} N")
        };
        break;
    }
    Ok(limit)
}
