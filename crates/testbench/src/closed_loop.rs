//! Run the controller against the simulated Pepper over a course and judge it
//! against the simulator's ground truth.

use std::path::Path;

use omnimpc_controller::{
    Config, Controller, Course, DIAGNOSTICS_SCHEMA_NAME, RateLimitedReference,
    diagnostics_json_schema,
};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_hw_interface::log::McapRecorder;
use omnimpc_model::SupportTriangle;
use omnimpc_sim::{GroundTruth, PepperSim, SimSettings};
use serde::Serialize;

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
    /// RMS yaw-rate error against the rate-limited reference, rad/s.
    pub yaw_rate_rms_rad_s: f64,
    /// Smallest distance of the true CoP (from the contact forces) inside the
    /// triangle of the true wheel contacts, over the run, m (negative: outside).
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

/// Topic of the velocity reference in effect for each cycle (needed to replay a run).
pub const REFERENCE_TOPIC: &str = "/reference";
/// Schema name of [`ReferenceMessage`].
pub const REFERENCE_SCHEMA_NAME: &str = "omnimpc.Reference.v1";
/// JSON schema of [`ReferenceMessage`] (flat).
pub const REFERENCE_JSON_SCHEMA: &str = r#"{"title":"omnimpc.Reference.v1","type":"object","properties":{"timestamp_ns":{"type":"integer"},"vx_m_s":{"type":"number"},"vy_m_s":{"type":"number"},"wz_rad_s":{"type":"number"}},"required":["timestamp_ns","vx_m_s","vy_m_s","wz_rad_s"]}"#;
/// Metadata record holding the controller configuration (`toml` entry) of a recorded run.
pub const CONFIG_METADATA_NAME: &str = "omnimpc.config";

/// The velocity reference of one cycle, as recorded on [`REFERENCE_TOPIC`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct ReferenceMessage {
    /// The sensor frame's timestamp the reference applied to, ns.
    pub timestamp_ns: u64,
    /// Forward velocity, base frame, m/s.
    pub vx_m_s: f64,
    /// Leftward velocity, base frame, m/s.
    pub vy_m_s: f64,
    /// Yaw rate, rad/s.
    pub wz_rad_s: f64,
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

fn true_cop_margin(truth: &GroundTruth) -> f64 {
    let contacts = truth.wheel_contact_points_m.map(|p| [p[0], p[1]]);
    match (truth.cop_m, SupportTriangle::new(contacts, [0.0; 3])) {
        (Some(cop), Ok(triangle)) => triangle.margin_of(cop),
        _ => f64::NEG_INFINITY,
    }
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
    mut on_cycle: impl FnMut(f64, &Controller, &GroundTruth),
) -> Result<CourseSummary, RunError> {
    let sim = PepperSim::from_urdf_str(plant_urdf, plant_source, run.sim.clone())?;
    let mut controller = Controller::new(run.config.clone())?;
    match record {
        Some(path) => {
            let mut recorder = McapRecorder::create(sim, path)?;
            let channel = recorder.register_channel(
                "/diagnostics",
                DIAGNOSTICS_SCHEMA_NAME,
                &diagnostics_json_schema(),
            )?;
            let reference_channel = recorder.register_channel(
                REFERENCE_TOPIC,
                REFERENCE_SCHEMA_NAME,
                REFERENCE_JSON_SCHEMA,
            )?;
            let mut config_entry = std::collections::BTreeMap::new();
            config_entry.insert("toml".to_string(), toml::to_string(&run.config)?);
            recorder.write_metadata(CONFIG_METADATA_NAME, &config_entry)?;
            let summary = drive(&mut controller, &mut recorder, run, |t, rec, c| {
                on_cycle(t, c, &rec.truth());
                let stamp = c.diagnostics().timestamp_ns;
                let r = c.reference();
                let reference = ReferenceMessage {
                    timestamp_ns: stamp,
                    vx_m_s: r.velocity_m_s[0],
                    vy_m_s: r.velocity_m_s[1],
                    wz_rad_s: r.yaw_rate_rad_s,
                };
                rec.write_message(reference_channel, stamp, &reference)?;
                rec.write_message(channel, stamp, c.diagnostics())?;
                Ok(())
            })?;
            recorder.finish()?;
            Ok(summary)
        }
        None => {
            let mut sim = sim;
            drive(&mut controller, &mut sim, run, |t, sim, c| {
                on_cycle(t, c, &sim.truth());
                Ok(())
            })
        }
    }
}

/// Something that is a driver and can show the simulator's ground truth.
pub trait SimulatedDriver: RobotDriver {
    /// The ground truth now.
    fn truth(&self) -> GroundTruth;
}

impl SimulatedDriver for PepperSim {
    fn truth(&self) -> GroundTruth {
        self.ground_truth()
    }
}

impl<W: std::io::Write + std::io::Seek> SimulatedDriver for McapRecorder<PepperSim, W> {
    fn truth(&self) -> GroundTruth {
        self.driver().ground_truth()
    }
}

fn drive<D: SimulatedDriver>(
    controller: &mut Controller,
    driver: &mut D,
    run: &CourseRun,
    mut after_cycle: impl FnMut(f64, &mut D, &Controller) -> Result<(), RunError>,
) -> Result<CourseSummary, RunError> {
    let dt = driver.cycle_period_ns() as f64 * 1e-9;
    let cycles = (run.course.duration_s / dt).round() as u64;
    let limits = &run.config.limits;
    let leg = controller.model().leg.clone();
    let mut limited = RateLimitedReference::default();
    let mut summary = CourseSummary {
        min_cop_margin_m: f64::INFINITY,
        ..CourseSummary::default()
    };
    let mut lifted = [false; 3];
    let (mut sq, mut sq_w, mut n) = (0.0, 0.0, 0u64);
    let mut offset_sum = [0.0; 2];
    let start = driver.truth().base_position_m;
    let mut previous_vx = 0.0;
    for k in 0..cycles {
        let t = k as f64 * dt;
        let target = run.course.reference_at(t);
        controller.set_velocity_reference(target[0], target[1], target[2])?;
        let sensors = driver.read_sensors()?;
        let commands = controller.step(&sensors);
        driver.write_commands(&commands)?;
        after_cycle(t + dt, driver, controller)?;
        let truth = driver.truth();
        let expected = limited.step(
            target,
            dt,
            limits.base_acceleration_m_s2,
            limits.yaw_acceleration_rad_s2,
        );
        let v = truth.base_twist_in_heading;
        let e = [v[0] - expected[0], v[1] - expected[1]];
        let e_norm = (e[0] * e[0] + e[1] * e[1]).sqrt();
        sq += e_norm * e_norm;
        sq_w += (v[2] - expected[2]).powi(2);
        n += 1;
        summary.tracking_max_m_s = summary.tracking_max_m_s.max(e_norm);
        summary.min_cop_margin_m = summary.min_cop_margin_m.min(true_cop_margin(&truth));
        if truth.wheels_touching.iter().any(|&w| !w) {
            summary.cycles_with_a_wheel_lifted += 1;
        }
        for w in 0..3 {
            lifted[w] |= !truth.wheels_touching[w];
        }
        summary.max_tilt_deg = summary.max_tilt_deg.max(truth.tilt_rad.to_degrees());
        summary.fallen |= truth.fallen;
        summary.max_forward_speed_m_s = summary.max_forward_speed_m_s.max(v[0]);
        summary.max_forward_acceleration_m_s2 = summary
            .max_forward_acceleration_m_s2
            .max((v[0] - previous_vx) / dt);
        previous_vx = v[0];
        let (offset, _) = leg.body_offset(&truth.leg_joint_positions_rad);
        offset_sum[0] += offset[0];
        offset_sum[1] += offset[1];
        if controller.diagnostics().fault != omnimpc_controller::CycleFault::None {
            summary.fault_cycles += 1;
        }
        summary.cycles = k + 1;
    }
    let end = driver.truth().base_position_m;
    let nf = n.max(1) as f64;
    summary.duration_s = summary.cycles as f64 * dt;
    summary.tracking_rms_m_s = (sq / nf).sqrt();
    summary.yaw_rate_rms_rad_s = (sq_w / nf).sqrt();
    summary.mean_body_offset_base_m = [offset_sum[0] / nf, offset_sum[1] / nf];
    summary.wheels_lifted = lifted.iter().filter(|&&l| l).count();
    summary.wheels_lifted_names = (0..3)
        .filter(|&w| lifted[w])
        .map(|w| omnimpc_hw_interface::WHEEL_NAMES[w].to_string())
        .collect();
    summary.travel_m = ((end[0] - start[0]).powi(2) + (end[1] - start[1]).powi(2)).sqrt();
    Ok(summary)
}
