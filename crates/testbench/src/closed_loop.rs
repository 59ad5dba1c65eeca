//! Run the controller against the simulated Pepper over a course and judge it
//! against the simulator's ground truth.

use std::path::Path;

use omnimpc_controller::{Config, Controller, Course};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_sim::{GroundTruth, PepperSim, SimSettings};
use serde::Serialize;

use crate::meters::CourseMeter;
use crate::recording::{Recording, RecordingContent};
use crate::run_loop::{Cycle, Meter, Observer};
use crate::script::Script;

/// The error type of the runner.
pub type RunError = crate::TestbenchError;

/// What a closed-loop run did, from the simulator's ground truth.
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct CourseSummary {
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Control cycles run.
    pub cycles: u64,
    /// RMS of the true base velocity (heading frame, vx and vy) minus the
    /// reference rate-limited at the configured base acceleration, m/s.
    pub tracking_rms_m_s: f64,
    /// Largest such error, m/s.
    pub tracking_max_m_s: f64,
    /// RMS of the true base velocity (heading frame, vx and vy) minus the
    /// reference as given (no rate limit): the error a user sees, m/s.
    #[serde(default)]
    pub raw_tracking_rms_m_s: f64,
    /// The causal floor of that error: the RMS of the fastest approach the
    /// configured limits allow to each new reference value minus the
    /// reference as given ([`crate::meters::CausalFloor`]), m/s.
    #[serde(default)]
    pub floor_rms_m_s: f64,
    /// `raw_tracking_rms_m_s / floor_rms_m_s`: 1 at the floor (0 when the
    /// floor is 0, a reference that never changes).
    #[serde(default)]
    pub floor_ratio: f64,
    /// RMS of the true yaw rate minus the reference as given, rad/s.
    #[serde(default)]
    pub raw_yaw_rate_rms_rad_s: f64,
    /// Its causal floor, rad/s.
    #[serde(default)]
    pub floor_yaw_rate_rms_rad_s: f64,
    /// Largest overshoot of the true vx or vy past a new reference value,
    /// away from the value before it, m/s (after a step stop: the reverse
    /// motion, the undershoot).
    #[serde(default)]
    pub max_overshoot_m_s: f64,
    /// The same of the yaw rate, rad/s.
    #[serde(default)]
    pub max_yaw_rate_overshoot_rad_s: f64,
    /// Largest true base velocity across the direction of a nonzero linear
    /// reference (sideways drift nobody asked for), m/s.
    #[serde(default)]
    pub max_sideways_drift_m_s: f64,
    /// RMS yaw-rate error against the rate-limited reference, rad/s.
    pub yaw_rate_rms_rad_s: f64,
    /// Smallest distance of the true CoP (from the contact forces) inside the
    /// triangle of the true wheel contacts, over the run, m (negative: outside;
    /// `-inf` if some cycle had no support: [`crate::meters::true_cop_margin`]).
    pub min_cop_margin_m: f64,
    /// Number of wheels that lost contact at some point.
    pub wheels_lifted: usize,
    /// Names of those wheels.
    pub wheels_lifted_names: Vec<String>,
    /// Cycles with at least one wheel off the ground.
    pub cycles_with_a_wheel_lifted: u64,
    /// Largest base inclination from the ground normal, deg.
    pub max_tilt_deg: f64,
    /// Whether the robot fell.
    pub fallen: bool,
    /// Largest true forward speed reached, m/s.
    pub max_forward_speed_m_s: f64,
    /// Largest true forward acceleration (finite difference over a cycle), m/s².
    pub max_forward_acceleration_m_s2: f64,
    /// Mean of the true `c - b` in the base frame over the run, m (from the
    /// true joint angles through the model's forward kinematics).
    pub mean_body_offset_base_m: [f64; 2],
    /// Cycles whose plan was not fresh (a fault or fallback).
    pub fault_cycles: u64,
    /// Base travel (ground frame), m.
    pub travel_m: f64,
}

pub use crate::recording::{
    CONFIG_METADATA_NAME, REFERENCE_JSON_SCHEMA, REFERENCE_SCHEMA_NAME, REFERENCE_TOPIC,
    ReferenceMessage,
};

/// Several runs taken together (the demo's flat and slope runs).
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Overall {
    /// RMS tracking error over every cycle of the runs, m/s (each run's RMS
    /// weighted by its cycles).
    pub tracking_rms_m_s: f64,
    /// Smallest true CoP margin of the runs, m.
    pub min_cop_margin_m: f64,
    /// Largest number of wheels lifted in one run.
    pub wheels_lifted: usize,
    /// Whether the robot fell in any run.
    pub fallen: bool,
    /// Simulated time of the runs, s.
    pub duration_s: f64,
}

impl Overall {
    /// The runs `parts` taken together.
    pub fn of(parts: &[&CourseSummary]) -> Self {
        let cycles: u64 = parts.iter().map(|p| p.cycles).sum();
        let weighted: f64 = parts
            .iter()
            .map(|p| p.tracking_rms_m_s.powi(2) * p.cycles as f64)
            .sum();
        Self {
            tracking_rms_m_s: (weighted / cycles.max(1) as f64).sqrt(),
            min_cop_margin_m: parts
                .iter()
                .map(|p| p.min_cop_margin_m)
                .fold(f64::INFINITY, f64::min),
            wheels_lifted: parts.iter().map(|p| p.wheels_lifted).max().unwrap_or(0),
            fallen: parts.iter().any(|p| p.fallen),
            duration_s: parts.iter().map(|p| p.duration_s).sum(),
        }
    }
}

/// Options of a run.
#[derive(Clone, Debug, Default)]
pub struct CourseRun {
    /// Controller configuration.
    pub config: Config,
    /// Plant settings.
    pub sim: SimSettings,
    /// The velocity reference over time.
    pub course: Course,
}

/// Run `run` on a fresh simulator; record to MCAP at `record` if given
/// (sensors, commands and the controller's `/diagnostics`).
pub fn run_course(run: &CourseRun, record: Option<&Path>) -> Result<CourseSummary, RunError> {
    run_course_observed(run, record, |_, _, _| {})
}

/// [`run_course`], calling `on_cycle(time_s, controller, truth)` after every cycle.
pub fn run_course_observed(
    run: &CourseRun,
    record: Option<&Path>,
    on_cycle: impl FnMut(f64, &Controller, &GroundTruth),
) -> Result<CourseSummary, RunError> {
    run_course_on_plant(
        run,
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        record,
        on_cycle,
    )
}

/// [`run_course_observed`] with the simulator built from `plant_urdf` (shown as
/// `plant_source` in errors) while the controller keeps the model of its
/// configuration: a robot that differs from the model
/// ([`crate::plant_variant::PlantVariant`]).
pub fn run_course_on_plant(
    run: &CourseRun,
    plant_urdf: &str,
    plant_source: &str,
    record: Option<&Path>,
    on_cycle: impl FnMut(f64, &Controller, &GroundTruth),
) -> Result<CourseSummary, RunError> {
    let script = Script::course(&run.course);
    run_script_on_plant(run, &script, plant_urdf, plant_source, record, on_cycle)
}

/// [`run_course_on_plant`] with `script` instead of `run.course`'s (e.g.
/// [`Script::previewed_course`]).
pub fn run_script_on_plant(
    run: &CourseRun,
    script: &Script,
    plant_urdf: &str,
    plant_source: &str,
    record: Option<&Path>,
    mut on_cycle: impl FnMut(f64, &Controller, &GroundTruth),
) -> Result<CourseSummary, RunError> {
    let mut sim = PepperSim::from_urdf_str(plant_urdf, plant_source, run.sim.clone())?;
    let mut controller = Controller::new(run.config.clone())?;
    let mut course = CourseMeter::for_controller(&controller);
    let mut observer = Observer(|cycle: &Cycle<'_>| {
        if let (Some(c), Some(truth)) = (cycle.controller, cycle.truth) {
            on_cycle(cycle.end_s, c, truth);
        }
    });
    match record {
        Some(path) => {
            let content = RecordingContent {
                references: true,
                config: Some(&run.config),
            };
            let mut recording = Recording::create(path, sim.cycle_period_ns(), content)?;
            let meters: &mut [&mut dyn Meter] = &mut [&mut observer, &mut recording, &mut course];
            crate::run(&mut controller, &mut sim, script, meters)?;
        }
        None => {
            crate::run(
                &mut controller,
                &mut sim,
                script,
                &mut [&mut observer, &mut course],
            )?;
        }
    }
    Ok(course.into_summary())
}
