//! The standard course with the one-, two- and three-mass models (issue 22,
//! "n masses in the closed loop"): prints the table of docs/model.md.
//!
//! `cargo run -p omnimpc-testbench --release --example masses`
//!
//! One mass: the whole robot rigid with the base (`mass_model = "one"`);
//! two: base and upper body (the default); three: base, hip + thigh (the
//! `Hip` and `Pelvis` links) and torso (`torso`, `Head`, the arms:
//! `RobotSettings::pepper_three_masses`). The plant is the simulator of the
//! built-in URDF every time; only the controller's model changes.

use omnimpc_controller::{Config, Course};
use omnimpc_model::{MassModel, RobotSettings};
use omnimpc_testbench::courses::{limits_course, loose_configuration, loose_plant, run_on_variant};
use omnimpc_testbench::horizon_study::course_study;
use omnimpc_testbench::plant_variant::select_variants;

/// The configurations compared: name and configuration.
fn models() -> Vec<(&'static str, Config)> {
    let mut one = Config::default();
    one.robot.mass_model = MassModel::One;
    let three = Config {
        robot: RobotSettings::pepper_three_masses(),
        ..Config::default()
    };
    vec![
        ("1 (robot)", one),
        ("2 (base, upper body)", Config::default()),
        ("3 (base, hip + thigh, torso)", three),
    ]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "| masses | tracking RMS, m/s | raw tracking RMS, m/s | yaw-rate RMS, rad/s | min true CoP margin, mm | mean true c - b (base frame), mm | wheels lifted | fallen | QP time median / p99, µs |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (name, config) in models() {
        let steps = config.mpc.horizon.steps;
        let run = course_study(&config, &Course::standard(), steps)?;
        let s = &run.summary;
        println!(
            "| {name} | {:.5} | {:.5} | {:.5} | {:.2} | ({:.2}, {:.2}) | {} | {} | {:.1} / {:.1} |",
            s.tracking_rms_m_s,
            s.raw_tracking_rms_m_s,
            s.yaw_rate_rms_rad_s,
            s.min_cop_margin_m * 1e3,
            s.mean_body_offset_base_m[0] * 1e3,
            s.mean_body_offset_base_m[1] * 1e3,
            s.wheels_lifted,
            if s.fallen { "yes" } else { "no" },
            run.qp_time_us[0],
            run.qp_time_us[1],
        );
    }
    println!();
    println!(
        "| plant | masses | raw tracking RMS, m/s | floor ratio | min true CoP margin, mm | wheels lifted | fallen |"
    );
    println!("|---|---|---|---|---|---|---|");
    for variant in select_variants("nominal,com-fwd-3cm,com-back-3cm")? {
        for (name, config) in models() {
            let sim = loose_plant(&variant.sim);
            let run = run_on_variant(
                &variant,
                &loose_configuration(&config),
                &sim,
                &limits_course(),
            )?;
            let s = &run.summary;
            println!(
                "| {} | {name} | {:.5} | {:.3} | {:.2} | {} | {} |",
                variant.name,
                s.raw_tracking_rms_m_s,
                s.floor_ratio,
                s.min_cop_margin_m * 1e3,
                s.wheels_lifted,
                if s.fallen { "yes" } else { "no" },
            );
        }
    }
    Ok(())
}
