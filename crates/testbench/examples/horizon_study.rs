//! The II.3 studies of issue 22 (docs/math.md §6.3):
//! `cargo run --release -p omnimpc-testbench --example horizon_study [a][c]`
//! (`a`: the limit accelerations on the MPC's own model, `c`: the standard
//! course on the simulator per horizon; both by default). `HORIZONS=1,4,8`
//! chooses the horizons (default 1,2,4,8,16,24).

use omnimpc_controller::{Config, Course};
use omnimpc_model::RobotModel;
use omnimpc_testbench::horizon_study::{
    STEP_SPEED_M_S, course_study, limit_acceleration, static_limits,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let which = std::env::args().nth(1).unwrap_or_else(|| "ac".into());
    let horizons: Vec<usize> = match std::env::var("HORIZONS") {
        Ok(list) => list
            .split(',')
            .map(|s| s.trim().parse())
            .collect::<Result<_, _>>()?,
        Err(_) => vec![1, 2, 4, 8, 16, 24],
    };
    let config = Config::default();
    let model = RobotModel::new(&config.robot, &config.support)?;
    if which.contains('a') {
        let s = static_limits(&model, config.mpc.limits.body_offset_x_m);
        println!(
            "closed form (m/s²): start rigid {:.2}, leaned {:.2}; stop rigid {:.2}, leaned {:.2}",
            s.start_rigid_m_s2, s.start_leaned_m_s2, s.stop_rigid_m_s2, s.stop_leaned_m_s2
        );
        println!(
            "\nstep 0 -> {STEP_SPEED_M_S} m/s and stop, MPC on its own model, only the triangle limits:\n"
        );
        println!(
            "| N | horizon s | start peak m/s² | to 90 % s | stop peak m/s² | stop s | stop distance m | min CoP margin m | max support slack m | max lean m | max c'' m/s² | solve median / p99 µs |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
        for &n in &horizons {
            let r = limit_acceleration(&model, &config.mpc, n)?;
            println!(
                "| {} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} | {:.4} | {:.4} | {:.3} | {:.1} | {:.1} / {:.1} |",
                r.steps,
                r.horizon_s,
                r.start_peak_m_s2,
                r.time_to_speed_s.unwrap_or(f64::INFINITY),
                r.stop_peak_m_s2,
                r.stop_time_s,
                r.stop_distance_m,
                r.min_cop_margin_m,
                r.max_support_slack_m,
                r.max_body_offset_m,
                r.max_upper_acceleration_m_s2,
                r.solve_us[0],
                r.solve_us[1],
            );
        }
    }
    if which.contains('c') {
        println!("\nstandard course on the simulator, default limits:\n");
        println!(
            "| N | raw tracking RMS m/s | causal floor m/s | floor ratio | max overshoot m/s | min true CoP margin m | wheels lifted | fallen | QP time median / p99 µs |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        for &n in &horizons {
            let r = course_study(&config, &Course::standard(), n)?;
            let s = &r.summary;
            println!(
                "| {} | {:.4} | {:.4} | {:.3} | {:.4} | {:.4} | {} | {} | {:.0} / {:.0} |",
                r.steps,
                s.raw_tracking_rms_m_s,
                s.floor_rms_m_s,
                s.floor_ratio,
                s.max_overshoot_m_s,
                s.min_cop_margin_m,
                s.wheels_lifted,
                if s.fallen { "yes" } else { "no" },
                r.qp_time_us[0],
                r.qp_time_us[1],
            );
        }
    }
    Ok(())
}
