//! The thesis's II.3 studies (issue 22): why the controller must predict
//! ("les contraintes dynamiques sont trop fortes pour autoriser un contrôle
//! sans prédiction du futur à haute accélération") and how long the horizon
//! must be. `cargo run --release -p omnimpc-testbench --example horizon_study`
//! prints both tables; docs/math.md §6.3 gives the argument.
//!
//! - [`static_limits`]: the closed-form limit accelerations of a robot that
//!   does not plan its posture (rigid, the CoP moved only by the
//!   acceleration) and of one holding the largest lean, from the model's
//!   support triangle and `S = sum m h`.
//! - [`limit_acceleration`]: the balanced MPC on its own reduced model (no
//!   simulator: the prediction's role alone), with the acceleration, jerk,
//!   speed and wheel limits lifted so that only the support triangle limits
//!   the motion, for a horizon of `N` samples: a step to a fast reference and
//!   a step stop. `N = 1` sees one sample ahead, the nearest an MPC comes to
//!   a reactive controller.
//! - [`course_study`]: the full controller on the simulator's standard
//!   course at each `N`: tracking against the raw reference (the causal
//!   floor ratio), the true CoP margin, the QP solve time.

use omnimpc_controller::{Config, Controller, Course, StdClock};
use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::{
    ActiveSetSolver, FormulationError, MpcProblem, MpcSettings, MpcState, ProblemKind, QpError,
    QpSolver, Reference,
};
use omnimpc_sim::{PepperSim, SimSettings};

use crate::closed_loop::CourseSummary;
use crate::meters::CourseMeter;
use crate::run_loop::{Cycle, Observer};
use crate::script::Script;

/// Why a study could not run.
#[derive(Debug, thiserror::Error)]
pub enum HorizonStudyError {
    /// A balanced problem could not be built, updated or decoded.
    #[error("horizon study, N = {steps}: formulation: {source}")]
    Formulation {
        /// The horizon.
        steps: usize,
        /// The formulation's error.
        source: FormulationError,
    },
    /// The solver failed.
    #[error("horizon study, N = {steps}: solver: {source}")]
    Solver {
        /// The horizon.
        steps: usize,
        /// The solver's error.
        source: QpError,
    },
    /// The closed loop on the simulator failed.
    #[error("horizon study, N = {steps}: closed loop: {source}")]
    Run {
        /// The horizon.
        steps: usize,
        /// The loop's error.
        source: Box<crate::TestbenchError>,
    },
}

/// The closed-form limit accelerations along the forward axis, m/s².
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StaticLimits {
    /// Accelerating forward, posture rigid: the CoP moves back from the
    /// masses' reference CoP by `S a / (M g)` until it meets the shrunk
    /// triangle.
    pub start_rigid_m_s2: f64,
    /// Braking from forward motion, posture rigid (the CoP moves forward).
    pub stop_rigid_m_s2: f64,
    /// Accelerating forward with the upper body held at the largest forward
    /// lean `limits.body_offset_x_m` (the CoP moves by `m_c / M` of the lean).
    pub start_leaned_m_s2: f64,
    /// Braking with the largest backward lean.
    pub stop_leaned_m_s2: f64,
}

/// Distance from `p` to the boundary of the MPC's (shrunk) support triangle
/// along the unit direction `u`, m (0 if `p` is outside).
fn reach_along(model: &RobotModel, p: [f64; 2], u: [f64; 2]) -> f64 {
    model
        .support_triangle()
        .edges()
        .iter()
        .filter_map(|e| {
            let (n, bound) = e.inside_row();
            let along = n[0] * u[0] + n[1] * u[1];
            (along > 0.0).then(|| ((bound - n[0] * p[0] - n[1] * p[1]) / along).max(0.0))
        })
        .fold(f64::INFINITY, f64::min)
}

/// The limit accelerations of `model` under `limits` (flat ground).
pub fn static_limits(model: &RobotModel, body_offset_x_m: f64) -> StaticLimits {
    let reduced = &model.reduced;
    let total = reduced.total_mass_kg();
    let per_metre = model.gravity_m_s2 * total / reduced.sum_mass_height();
    // The CoP at rest relative to the base mass, base frame.
    let offsets = model.reference_offsets_m();
    let mut rest = [0.0; 2];
    for (m, r) in reduced.masses.iter().zip(&offsets) {
        for a in 0..2 {
            rest[a] += m.mass_kg * r[a] / total;
        }
    }
    let upper_share = 1.0 - reduced.masses[0].mass_kg / total;
    let lean = upper_share * body_offset_x_m;
    let back = reach_along(model, rest, [-1.0, 0.0]);
    let front = reach_along(model, rest, [1.0, 0.0]);
    StaticLimits {
        start_rigid_m_s2: per_metre * back,
        stop_rigid_m_s2: per_metre * front,
        start_leaned_m_s2: per_metre * reach_along(model, [rest[0] + lean, rest[1]], [-1.0, 0.0]),
        stop_leaned_m_s2: per_metre * reach_along(model, [rest[0] - lean, rest[1]], [1.0, 0.0]),
    }
}

/// The speed of the step of [`limit_acceleration`], m/s.
pub const STEP_SPEED_M_S: f64 = 1.0;
/// When the step starts, s.
pub const STEP_START_S: f64 = 0.2;
/// When the stop starts, s.
pub const STOP_START_S: f64 = 3.0;
/// The end of the run, s.
pub const STUDY_END_S: f64 = 5.0;

/// `config` with every limit but the support triangle's lifted: 20 m/s²,
/// 200 m/s³, 2 m/s, wheels 100 rad/s, and `steps` samples.
pub fn lifted_limits(config: &MpcSettings, steps: usize) -> MpcSettings {
    let mut config = config.clone();
    config.horizon.steps = steps;
    let l = &mut config.limits;
    l.base_acceleration_m_s2 = 20.0;
    l.base_jerk_m_s3 = 200.0;
    l.base_velocity_m_s = 2.0;
    l.wheel_speed_rad_s = 100.0;
    config
}

/// What the MPC did on its own model over the step and the stop.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LimitRun {
    /// Horizon samples `N`.
    pub steps: usize,
    /// Horizon length `N T`, s.
    pub horizon_s: f64,
    /// Largest forward acceleration of the base mass during the step, m/s².
    pub start_peak_m_s2: f64,
    /// Time from the step to 90 % of [`STEP_SPEED_M_S`], s (`None`: never).
    pub time_to_speed_s: Option<f64>,
    /// Largest deceleration during the stop, m/s².
    pub stop_peak_m_s2: f64,
    /// Time from the stop command until the base's speed stays below 5 % of
    /// the step, s.
    pub stop_time_s: f64,
    /// Distance travelled from the stop command to the end of the run, m.
    pub stop_distance_m: f64,
    /// Smallest margin of the executed CoP inside the MPC's (shrunk)
    /// triangle, m (negative: the CoP left it; the support constraint is
    /// soft).
    pub min_cop_margin_m: f64,
    /// Largest support slack of the plans, m.
    pub max_support_slack_m: f64,
    /// Largest forward/backward offset `|c - b|_x` of the upper body, m.
    pub max_body_offset_m: f64,
    /// Largest upper-body acceleration `|c''_x|`, m/s².
    pub max_upper_acceleration_m_s2: f64,
    /// Median and 99th percentile of the wall time of a QP solve, µs.
    pub solve_us: [f64; 2],
}

/// Median and 99th percentile of `samples` ([`crate::stats`], nearest rank).
fn median_p99(samples: Vec<f64>) -> [f64; 2] {
    let sorted = crate::stats::sorted(samples);
    [
        crate::stats::median(&sorted),
        crate::stats::percentile(&sorted, 99.0),
    ]
}

/// The executed CoP's margin inside the shrunk triangle, from the state
/// (masses' positions and accelerations, ground frame, yaw 0).
fn executed_margin(model: &RobotModel, state: &MpcState) -> f64 {
    let positions: Vec<[f64; 2]> = state.masses.iter().map(|m| m.position_m).collect();
    let accelerations: Vec<[f64; 2]> = state.masses.iter().map(|m| m.acceleration_m_s2).collect();
    let Some(d) = model
        .reduced
        .cop(&positions, &accelerations, state.gravity_m_s2)
    else {
        return f64::NEG_INFINITY;
    };
    let b = positions[0];
    let rel = [d[0] - b[0], d[1] - b[1]];
    model
        .support_triangle()
        .edges()
        .iter()
        .map(|e| {
            let (n, bound) = e.inside_row();
            bound - n[0] * rel[0] - n[1] * rel[1]
        })
        .fold(f64::INFINITY, f64::min)
}

/// The balanced MPC at `steps` samples on `model` itself (the plan's state
/// after one control period becomes the next state) over the step and the
/// stop, every limit but the triangle lifted ([`lifted_limits`]).
pub fn limit_acceleration(
    model: &RobotModel,
    config: &MpcSettings,
    steps: usize,
) -> Result<LimitRun, HorizonStudyError> {
    let config = lifted_limits(config, steps);
    let formulation = |source| HorizonStudyError::Formulation { steps, source };
    let solver_error = |source| HorizonStudyError::Solver { steps, source };
    let mut problem = MpcProblem::new(model, &config, ProblemKind::Balanced, model.flat_gravity())
        .map_err(formulation)?;
    let mut solver = ActiveSetSolver::default();
    let mut plan = problem.new_plan();
    let mut state = MpcState::at_rest(model, [0.0, 0.0], 0.0);
    let dt = config.horizon.control_period_s;
    let cycles = (STUDY_END_S / dt).round() as usize;
    let mut run = LimitRun {
        steps,
        horizon_s: steps as f64 * config.horizon.sampling_period_s,
        min_cop_margin_m: f64::INFINITY,
        ..LimitRun::default()
    };
    let mut prepared = false;
    let mut stop_x = None;
    // The upper body's reference offset from the base mass (forward).
    let offsets_x = model.reference_offsets_m().get(1).map_or(0.0, |r| r[0]);
    let mut solve_us = Vec::with_capacity(cycles);
    for k in 0..cycles {
        let t = k as f64 * dt;
        let vx = if (STEP_START_S..STOP_START_S).contains(&t) {
            STEP_SPEED_M_S
        } else {
            0.0
        };
        let reference = Reference {
            velocity_m_s: [vx, 0.0],
            ..Reference::default()
        };
        problem.update(&state, &reference).map_err(formulation)?;
        if problem.constraints_changed() || !prepared {
            solver.prepare(problem.qp()).map_err(solver_error)?;
            prepared = true;
        }
        let start = std::time::Instant::now();
        solver.solve(problem.qp()).map_err(solver_error)?;
        solve_us.push(start.elapsed().as_secs_f64() * 1e6);
        problem
            .decode(solver.solution(), &state, &mut plan)
            .map_err(formulation)?;
        run.max_support_slack_m = run.max_support_slack_m.max(plan.slacks.support);
        state.copy_from(&plan.next_state);
        let (end, base, upper) = (t + dt, &state.masses[0], &state.masses[1]);
        let (v, a) = (base.velocity_m_s[0], base.acceleration_m_s2[0]);
        let offset = (upper.position_m[0] - base.position_m[0] - offsets_x).abs();
        run.max_body_offset_m = run.max_body_offset_m.max(offset);
        run.max_upper_acceleration_m_s2 = run
            .max_upper_acceleration_m_s2
            .max(upper.acceleration_m_s2[0].abs());
        run.min_cop_margin_m = run.min_cop_margin_m.min(executed_margin(model, &state));
        if t < STOP_START_S {
            run.start_peak_m_s2 = run.start_peak_m_s2.max(a);
            if v >= 0.9 * STEP_SPEED_M_S && run.time_to_speed_s.is_none() {
                run.time_to_speed_s = Some(end - STEP_START_S);
            }
        } else {
            let x0 = *stop_x.get_or_insert(base.position_m[0]);
            run.stop_peak_m_s2 = run.stop_peak_m_s2.max(-a);
            run.stop_distance_m = base.position_m[0] - x0;
            if v.abs() >= 0.05 * STEP_SPEED_M_S {
                run.stop_time_s = end - STOP_START_S;
            }
        }
    }
    run.solve_us = median_p99(solve_us);
    Ok(run)
}

/// The full controller on the simulator over a course at one horizon.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CourseAtHorizon {
    /// Horizon samples `N`.
    pub steps: usize,
    /// The course meter's summary (raw tracking, causal floor ratio, true
    /// CoP margin, wheels lifted, fallen).
    pub summary: CourseSummary,
    /// Median and 99th percentile of the QP time of a cycle (the
    /// controller's `qp_time_us`, measured by its clock), µs.
    pub qp_time_us: [f64; 2],
}

/// Run `config` at `steps` samples over `course` on the default plant.
pub fn course_study(
    config: &Config,
    course: &Course,
    steps: usize,
) -> Result<CourseAtHorizon, HorizonStudyError> {
    let run_error = |source: crate::TestbenchError| HorizonStudyError::Run {
        steps,
        source: Box::new(source),
    };
    let mut config = config.clone();
    config.mpc.horizon.steps = steps;
    let mut sim = PepperSim::from_urdf_str(
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        SimSettings::default(),
    )
    .map_err(|e| run_error(e.into()))?;
    let mut controller = Controller::new(config).map_err(|e| run_error(e.into()))?;
    controller.set_clock(std::sync::Arc::new(StdClock::new()));
    let script = Script::course(course);
    let mut meter = CourseMeter::for_controller(&controller);
    let mut times = Vec::new();
    let mut timing = Observer(|cycle: &Cycle<'_>| {
        if let Some(c) = cycle.controller {
            times.push(c.diagnostics().qp_time_us);
        }
    });
    crate::run(
        &mut controller,
        &mut sim,
        &script,
        &mut [&mut timing, &mut meter],
    )
    .map_err(run_error)?;
    let mut summary = meter.into_summary();
    crate::experiments::run::sanitize(&mut summary);
    Ok(CourseAtHorizon {
        steps,
        summary,
        qp_time_us: median_p99(times),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form against the model's own CoP map: every mass
    /// accelerating together at 0.99 of a rigid limit keeps the CoP inside
    /// the shrunk triangle, at 1.01 of it puts it outside.
    #[test]
    fn the_rigid_limits_put_the_cop_on_the_boundary() {
        let model = RobotModel::pepper().unwrap();
        let limits = static_limits(&model, 0.08);
        let positions = model.reference_offsets_m();
        let g = model.flat_gravity();
        let triangle = model.support_triangle();
        for (a, what) in [
            (limits.start_rigid_m_s2, "start"),
            (-limits.stop_rigid_m_s2, "stop"),
        ] {
            let at = |scale: f64| {
                let acc = vec![[scale * a, 0.0]; positions.len()];
                model.reduced.cop(&positions, &acc, g).unwrap()
            };
            assert!(
                triangle.contains(at(0.99), 0.0),
                "{what}: inside below the limit"
            );
            assert!(
                !triangle.contains(at(1.01), 0.0),
                "{what}: outside above it"
            );
        }
        assert!(limits.start_leaned_m_s2 > limits.start_rigid_m_s2);
        assert!(limits.stop_leaned_m_s2 > limits.stop_rigid_m_s2);
    }
}
