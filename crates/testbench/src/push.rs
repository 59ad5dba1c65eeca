//! One closed-loop push on the simulated Pepper, judged by the simulator's
//! ground truth (`cargo xtask push`, the push tests, the recovery-limit table).

use omnimpc_controller::{Config, Controller};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_sim::{PepperSim, Push, SimSettings};
use omnimpc_supervisor::RecoveryStrategy;
use serde::Serialize;

use crate::closed_loop::RunError;

/// What to run.
#[derive(Clone, Debug)]
pub struct PushRun {
    /// Controller configuration (its `[supervisor] strategy` is overridden by `strategy`).
    pub config: Config,
    /// Plant settings; the push is added to its `pushes`.
    pub sim: SimSettings,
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
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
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
}

/// Percentile (nearest rank) of a sorted slice.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Run one push.
pub fn run_push(run: &PushRun) -> Result<PushSummary, RunError> {
    run_push_observed(run, |_, _| {})
}

/// [`run_push`], calling `on_cycle(controller, truth)` after every cycle.
pub fn run_push_observed(
    run: &PushRun,
    mut on_cycle: impl FnMut(Option<&Controller>, &omnimpc_sim::GroundTruth),
) -> Result<PushSummary, RunError> {
    let mut sim_settings = run.sim.clone();
    sim_settings.pushes.push(run.push.clone());
    let mut sim = PepperSim::from_urdf_str(
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        sim_settings,
    )?;
    let mut controller = match run.strategy {
        Some(strategy) => {
            let mut config = run.config.clone();
            config.supervisor.strategy = strategy;
            let mut c = Controller::new(config)?;
            if run.time_planning {
                let origin = std::time::Instant::now();
                c.set_clock(Box::new(move || origin.elapsed().as_nanos() as u64));
            }
            Some(c)
        }
        None => None,
    };
    let dt = sim.cycle_period_ns() as f64 * 1e-9;
    let push_start = run.push.start_s;
    let end_s = push_start + run.push.duration_s + run.after_s;
    let cycles = (end_s / dt).round() as u64;
    let mut summary = PushSummary {
        strategy: run.strategy.map_or("none", |s| s.name()).to_string(),
        force_n: run.push.force_n,
        duration_s: run.push.duration_s,
        direction_deg: run.push.direction_deg,
        slope_deg: run.sim.slope_pitch_deg,
        impulse_n_s: run.push.force_n * run.push.duration_s,
        detection_delay_s: -1.0,
        ..PushSummary::default()
    };
    let hold = omnimpc_hw_interface::CommandFrame {
        timestamp_ns: 0,
        wheel_speed_targets_rad_s: [0.0; 3],
        leg_joint_targets_rad: run.sim.initial_leg_joint_positions_rad,
    };
    let (dx, dy) = {
        let a = run.push.direction_deg.to_radians();
        (a.cos(), a.sin())
    };
    let mut start_position = None;
    let mut min_along = 0.0f64;
    let mut previous_tilt = 0.0;
    let mut previous_touching = [true; 3];
    let mut landing_seen = false;
    let mut transitions_at_landing = 0;
    let mut tilting_times = Vec::new();
    let mut last_speed = 0.0;
    for _ in 0..cycles {
        let sensors = sim.read_sensors()?;
        let commands = match controller.as_mut() {
            Some(c) => c.step(&sensors),
            None => omnimpc_hw_interface::CommandFrame {
                timestamp_ns: sensors.timestamp_ns,
                ..hold
            },
        };
        sim.write_commands(&commands)?;
        let truth = sim.ground_truth();
        on_cycle(controller.as_ref(), &truth);
        let t = truth.time_s;
        if t >= push_start && start_position.is_none() {
            start_position = Some(truth.base_position_m);
        }
        let touching = truth.wheels_touching;
        let all_down = touching.iter().all(|&w| w);
        if !all_down {
            summary.time_on_two_wheels_s += dt;
            if t >= push_start {
                summary.last_lift_after_push_s = t - push_start;
            }
        }
        if all_down && previous_touching.iter().any(|&w| !w) {
            summary.impact_velocity_rad_s = ((previous_tilt - truth.tilt_rad) / dt).max(0.0);
        }
        previous_touching = touching;
        previous_tilt = truth.tilt_rad;
        summary.max_tilt_deg = summary.max_tilt_deg.max(truth.tilt_rad.to_degrees());
        summary.fallen |= truth.fallen;
        let v = truth.base_velocity_m_s;
        last_speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
        summary.max_base_speed_m_s = summary.max_base_speed_m_s.max(last_speed);
        if let Some(p0) = start_position {
            let p = truth.base_position_m;
            min_along = min_along.min((p[0] - p0[0]) * dx + (p[1] - p0[1]) * dy);
        }
        if let Some(c) = controller.as_ref() {
            let d = c.diagnostics();
            if !summary.modes.iter().any(|m| m == d.mode) {
                summary.modes.push(d.mode.to_string());
            }
            summary.mode_transitions = d.mode_transitions;
            if summary.final_mode != d.mode {
                summary.final_mode = d.mode.to_string();
            }
            if d.mode == "landing" && !landing_seen {
                landing_seen = true;
                transitions_at_landing = d.mode_transitions;
            }
            if d.mode == "tilting" {
                if summary.tilting_cycles == 0 {
                    summary.detection_delay_s = t - push_start;
                    summary.first_impact_step = d.impact_step;
                }
                summary.tilting_cycles += 1;
                tilting_times.push(d.qp_time_us);
            }
            summary.max_qp_count = summary.max_qp_count.max(d.qp_count);
            if d.fault != omnimpc_controller::CycleFault::None {
                summary.fault_cycles += 1;
            }
        }
    }
    if landing_seen {
        summary.transitions_after_landing = summary.mode_transitions - transitions_at_landing;
    }
    let end = sim.ground_truth();
    if let Some(p0) = start_position {
        let p = end.base_position_m;
        summary.base_travel_m = ((p[0] - p0[0]).powi(2) + (p[1] - p0[1]).powi(2)).sqrt();
    }
    summary.backed_up = min_along < -0.02;
    tilting_times.sort_by(f64::total_cmp);
    summary.tilting_time_median_us = percentile(&tilting_times, 50.0);
    summary.tilting_time_p99_us = percentile(&tilting_times, 99.0);
    summary.recovered = !summary.fallen
        && end.wheels_touching.iter().all(|&w| w)
        && last_speed < 0.05
        && summary.last_lift_after_push_s <= 3.0;
    Ok(summary)
}
