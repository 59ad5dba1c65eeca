//! `cargo xtask push --direction DEG --force N --duration S [--slope DEG]
//! [--strategy ...] [--config FILE] [--json]`: one closed-loop push on the
//! simulated Pepper; `--sweep`: the push sweep over plant variants
//! (`push_sweep_cmd.rs`).

use std::path::PathBuf;

use omnimpc_controller::Config;
use omnimpc_controller::Controller;
use omnimpc_sim::GroundTruth;
use omnimpc_supervisor::RecoveryStrategy;
use omnimpc_testbench::push::{PushRun, PushSummary, run_push_cycles};

/// Arguments of `cargo xtask push`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Direction of the push in the ground frame, degrees (0 = pushed forward, 90 = to the left).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    direction: f64,
    /// Force, N (applied at 0.9 m above the ground).
    #[arg(long, default_value_t = 60.0)]
    force: f64,
    /// Duration of the push, s.
    #[arg(long, default_value_t = 0.2)]
    duration: f64,
    /// Ground slope, degrees (the ground rises towards +x: a push towards 0
    /// deg is uphill, towards 180 deg downhill).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    slope: f64,
    /// Recovery strategy: none (no controller), balanced_only, supervisor, unified, unified_search.
    /// Default: the configuration's (`unified` on the embedded defaults).
    #[arg(long)]
    strategy: Option<String>,
    /// Controller configuration (TOML); default: the embedded defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override the wheel speed limit of both the plant and the controller,
    /// rad/s (docs/pepper.md: 6.28319). For showing what the limit costs; not a tuning knob.
    #[arg(long)]
    wheel_speed_limit: Option<f64>,
    /// Plant variant of the push sweep (`omnimpc_testbench::plant_variant`), e.g. `noise`.
    #[arg(long, default_value = "nominal")]
    variant: String,
    /// No clock for the controller: the tilting cycles are not timed and the
    /// search is never cut by its budget (as in the sweep: deterministic).
    #[arg(long)]
    untimed: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Instead of one push: issue 19's push sweep over plant variants,
    /// directions, impulses, durations and strategies (the options below),
    /// printed as a table of the largest recovered impulse next to the
    /// physical limit (`--json`: the whole table).
    #[arg(long)]
    sweep: bool,
    /// The sweep's grid, shards and records.
    #[command(flatten)]
    sweep_args: crate::push_sweep_cmd::SweepArgs,
    /// Print a CSV line per control cycle (time, true and estimated tilt, mode,
    /// planned impact, QPs, commanded twist) to standard error.
    #[arg(long)]
    trace: bool,
    /// Draw the run as `tilting-episode.png` and `.svg` in this directory
    /// (tilt, wheel commands, CoP along the edge, mode, planning time):
    /// docs/supervisor.md's figure is `--direction 0 --force 60 --plot
    /// docs/supervisor`.
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// The strategy `--strategy` names (`None`: no controller).
fn strategy(config: &Config, args: &Args) -> Result<Option<RecoveryStrategy>, crate::TaskError> {
    Ok(match args.strategy.as_deref() {
        None => Some(config.supervisor.strategy),
        Some("none") => None,
        Some(name) => Some(RecoveryStrategy::from_name(name).ok_or_else(|| {
            format!(
                "--strategy {name}: unknown; use none, balanced_only, supervisor, unified or unified_search"
            )
        })?),
    })
}

fn check_ranges(args: &Args) -> Result<(), crate::TaskError> {
    for (name, v, ok) in [
        ("--force", args.force, args.force >= 0.0),
        ("--duration", args.duration, args.duration > 0.0),
        ("--direction", args.direction, true),
        ("--slope", args.slope, args.slope.abs() < 30.0),
    ] {
        if !v.is_finite() || !ok {
            return Err(format!("{name} {v}: out of range").into());
        }
    }
    Ok(())
}

/// Run the task.
pub fn run(args: &Args) -> Result<(), crate::TaskError> {
    let config = match &args.config {
        Some(path) => Config::from_toml_file(path)?,
        None => Config::default(),
    };
    if args.sweep {
        return crate::push_sweep_cmd::run(&args.sweep_args, args.json);
    }
    let strategy = strategy(&config, args)?;
    check_ranges(args)?;
    let mut run = PushRun::new(
        args.force,
        args.duration,
        args.direction,
        args.slope,
        strategy,
    );
    run.config = config;
    run.time_planning = !args.untimed;
    let variant = omnimpc_testbench::plant_variant::select_variants(&args.variant)?
        .pop()
        .ok_or_else(|| format!("--variant {}: no such plant", args.variant))?;
    run.sim = omnimpc_sim::SimSettings {
        slope_pitch_deg: args.slope,
        ..variant.sim
    };
    run.plant = variant.plant;
    if let Some(limit) = args.wheel_speed_limit {
        if !(limit.is_finite() && limit > 0.0) {
            return Err(format!("--wheel-speed-limit {limit}: must be > 0").into());
        }
        run.sim.wheel_speed_limit_rad_s = limit;
        run.config.mpc.limits.wheel_speed_rad_s = limit;
    }
    if args.trace {
        eprintln!("{TRACE_HEADER}");
    }
    let trace = args.trace;
    let mut episode =
        crate::episode_plot::EpisodeTrace::new(run.config.supervisor.tilting_budget_us);
    let s = run_push_cycles(&run, |cycle| {
        if let Some(truth) = cycle.truth
            && trace
        {
            eprintln!("{}", trace_line(cycle.controller, truth));
        }
        episode.push(cycle);
    })?;
    if let Some(dir) = &args.plot {
        let title = format!(
            "{} N for {} s from {}°, strategy {}",
            args.force, args.duration, args.direction, s.strategy
        );
        episode.render(dir, &title)?;
    }
    if args.json {
        println!("{}", summary_json(&s));
    } else {
        print_summary(&s);
    }
    Ok(())
}

/// The columns of `--trace`.
const TRACE_HEADER: &str = "time_s,true_tilt_deg,wheels_touching,est_tilt_deg,est_tilt_rate_rad_s,est_lifted_wheel,mode,impact_step,feasible,qp_count,qp_iterations,plan_time_us,fault,vx_cmd_m_s,vy_cmd_m_s,base_vx_m_s,base_vy_m_s,recovery_decision,wheel_scale,body_offset_x_m,body_offset_y_m,leg_ik_failed,body_clamp_m,tilt_disturbance_rad_s2";

/// One `--trace` line.
fn trace_line(controller: Option<&Controller>, truth: &GroundTruth) -> String {
    let touching: String = truth
        .wheels_touching
        .iter()
        .map(|&w| if w { '1' } else { '0' })
        .collect();
    match controller {
        Some(c) => {
            let d = c.diagnostics();
            format!(
                "{:.3},{:.3},{touching},{:.3},{:.3},{},{},{},{},{},{},{:.0},{:?},{:.3},{:.3},{:.3},{:.3},{},{:.3},{:.3},{:.3},{},{:.3},{:.2}",
                truth.time_s,
                truth.tilt_rad.to_degrees(),
                d.tilt_angle_rad.to_degrees(),
                c.estimate().tilt.map_or(0.0, |t| t.rate_rad_s),
                omnimpc_model::WheelId::index_or_minus_one(d.tilt_lifted_wheel),
                d.mode_name(),
                d.impact_step,
                d.recovery_feasible,
                d.qp_count,
                d.qp_iterations,
                d.qp_time_us,
                d.fault,
                d.commanded_twist[0],
                d.commanded_twist[1],
                truth.base_velocity_m_s[0],
                truth.base_velocity_m_s[1],
                d.recovery_decision.name(),
                d.wheel_scale,
                d.body_offset_m[0],
                d.body_offset_m[1],
                d.leg_ik_failed,
                d.body_clamp_m,
                d.tilt_disturbance_rad_s2,
            )
        }
        None => format!(
            "{:.3},{:.3},{touching},,,,,,,,,,,,,{:.3},{:.3},,,,,,,",
            truth.time_s,
            truth.tilt_rad.to_degrees(),
            truth.base_velocity_m_s[0],
            truth.base_velocity_m_s[1]
        ),
    }
}

/// The `--json` object.
fn summary_json(s: &PushSummary) -> serde_json::Value {
    serde_json::json!({
        "max_tilt_deg": s.max_tilt_deg,
        "time_on_two_wheels_s": s.time_on_two_wheels_s,
        "impact_velocity_rad_s": s.impact_velocity_rad_s,
        "base_travel_m": s.base_travel_m,
        "recovered": s.recovered,
        "fallen": s.fallen,
        "strategy": s.strategy,
        "impulse_n_s": s.impulse_n_s,
        "detection_delay_s": s.detection_delay_s,
        "modes": s.modes,
        "mode_transitions": s.mode_transitions,
        "tilting_time_median_us": s.tilting_time_median_us,
        "tilting_time_p99_us": s.tilting_time_p99_us,
        "leg_ik_failures": s.leg_ik_failures,
        "body_clamp_cycles": s.body_clamp_cycles,
    })
}

/// The summary as text.
fn print_summary(s: &PushSummary) {
    println!(
        "push {:.0} N for {:.2} s ({:.1} N s) at 0.9 m towards {:.0} deg, slope {:.1} deg, strategy {}",
        s.force_n, s.duration_s, s.impulse_n_s, s.direction_deg, s.slope_deg, s.strategy
    );
    println!("  max tilt               {:.2} deg", s.max_tilt_deg);
    println!("  time on two wheels     {:.2} s", s.time_on_two_wheels_s);
    println!(
        "  impact velocity        {:.3} rad/s",
        s.impact_velocity_rad_s
    );
    println!(
        "  base travel            {:.3} m (max speed {:.2} m/s{})",
        s.base_travel_m,
        s.max_base_speed_m_s,
        if s.backed_up { ", backed up" } else { "" }
    );
    if s.strategy != "none" {
        println!(
            "  modes                  {} ({} transitions, {} after landing)",
            s.modes.join(" -> "),
            s.mode_transitions,
            s.transitions_after_landing
        );
        if s.detection_delay_s >= 0.0 {
            println!(
                "  tilt detected after    {:.3} s; planning while tilting: median {:.0} us, p99 {:.0} us, up to {} QPs a cycle",
                s.detection_delay_s,
                s.tilting_time_median_us,
                s.tilting_time_p99_us,
                s.max_qp_count
            );
        }
    }
    println!(
        "  outcome                {}",
        if s.fallen {
            "FALLEN"
        } else if s.recovered {
            "recovered"
        } else {
            "standing but not settled"
        }
    );
}
