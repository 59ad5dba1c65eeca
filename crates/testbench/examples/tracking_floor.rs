//! The tracking figures of issue 23: the limits course at the default (`d`)
//! and the looser limits (`l`: with their 0.05 s horizon samples and 4 cm
//! margins, `courses::loose_configuration`; `L`: the limits alone) and the
//! slope course (`s`, 5° uphill unless `SLOPE_PITCH` / `SLOPE_ROLL` say
//! otherwise, degrees) on the plant
//! variants named in the first argument (`all` for every one):
//! `cargo run --release -p omnimpc-testbench --example tracking_floor [VARIANTS] [dlLs]`.
//! `OMNIMPC_CONFIG=file.toml` runs another configuration.

use omnimpc_controller::Config;
use omnimpc_sim::SimSettings;
use omnimpc_testbench::courses::{
    VariantRun, limits_course, loose_configuration, loose_limits, loose_plant, run_on_variant,
    slope_course,
};
use omnimpc_testbench::plant_variant::select_variants;

fn print(name: &str, course: &str, run: &VariantRun) {
    let s = &run.summary;
    println!(
        "{name:<16} {course:<8} raw {:.4} floor {:.4} ratio {:.3} | yaw raw {:.4} floor {:.4} | over {:.4} yaw-over {:.4} drift {:.4} | CoP {:.4} lifted {} fallen {} | slope err {:.3}°",
        s.raw_tracking_rms_m_s,
        s.floor_rms_m_s,
        s.floor_ratio,
        s.raw_yaw_rate_rms_rad_s,
        s.floor_yaw_rate_rms_rad_s,
        s.max_overshoot_m_s,
        s.max_yaw_rate_overshoot_rad_s,
        s.max_sideways_drift_m_s,
        s.min_cop_margin_m,
        s.wheels_lifted,
        s.fallen,
        run.max_slope_error_rad.to_degrees(),
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let list = std::env::args().nth(1).unwrap_or_else(|| "nominal".into());
    let which = std::env::args().nth(2).unwrap_or_else(|| "dls".into());
    let config = match std::env::var("OMNIMPC_CONFIG") {
        Ok(path) => Config::from_toml_file(std::path::Path::new(&path))?,
        Err(_) => Config::default(),
    };
    let degrees = |key: &str, default: f64| -> Result<f64, Box<dyn std::error::Error>> {
        Ok(std::env::var(key).map_or(Ok(default), |v| v.parse())?)
    };
    for v in select_variants(&list)? {
        if which.contains('d') {
            let run = run_on_variant(&v, &config, &v.sim, &limits_course())?;
            print(v.name, "default", &run);
        }
        if which.contains('l') {
            let run = run_on_variant(
                &v,
                &loose_configuration(&config),
                &loose_plant(&v.sim),
                &limits_course(),
            )?;
            print(v.name, "loose", &run);
        }
        if which.contains('L') {
            let run = run_on_variant(
                &v,
                &loose_limits(&config),
                &loose_plant(&v.sim),
                &limits_course(),
            )?;
            print(v.name, "loose-0.1s", &run);
        }
        if which.contains('s') {
            let sim = SimSettings {
                slope_pitch_deg: degrees("SLOPE_PITCH", 5.0)?,
                slope_roll_deg: degrees("SLOPE_ROLL", 0.0)?,
                ..v.sim.clone()
            };
            let run = run_on_variant(&v, &config, &sim, &slope_course())?;
            print(v.name, "slope", &run);
        }
    }
    Ok(())
}
