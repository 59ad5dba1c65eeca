//! The tracking figures of issue 23: the limits course at the default and
//! the looser limits, the 5° slope course, on the nominal plant (or the
//! plant variants named in the first argument, `all` for every one):
//! `cargo run --release -p omnimpc-testbench --example tracking_floor [VARIANTS]`.

use omnimpc_controller::{Config, Course};
use omnimpc_sim::SimSettings;
use omnimpc_testbench::closed_loop::{CourseRun, CourseSummary, run_course_on_plant};
use omnimpc_testbench::courses::{limits_course, slope_course};
use omnimpc_testbench::plant_variant::{NamedVariant, select_variants};

fn loose(mut config: Config) -> Config {
    let l = &mut config.mpc.limits;
    l.base_velocity_m_s = 0.8;
    l.base_acceleration_m_s2 = 1.5;
    l.base_jerk_m_s3 = 20.0;
    l.wheel_speed_rad_s = 12.0;
    config
}

fn run(v: &NamedVariant, config: Config, sim: SimSettings, course: Course) -> CourseSummary {
    let urdf = v.plant.urdf().expect("variant");
    let run = CourseRun {
        config,
        sim,
        course,
    };
    let trace = std::env::var("TRACE").is_ok();
    run_course_on_plant(&run, &urdf, v.name, None, |t, c, truth| {
        let k = (t * 100.0).round() as i64;
        if trace && k % 5 == 0 {
            let v = truth.base_twist_in_heading;
            let d = c.diagnostics();
            println!(
                "t {t:.2} v {:+.3} {:+.3} {:+.3} cmd {:+.3} {:+.3} {:+.3} scale {:.3} off {:+.3} slope {:.3}",
                v[0],
                v[1],
                v[2],
                d.commanded_twist[0],
                d.commanded_twist[1],
                d.commanded_twist[2],
                d.wheel_scale,
                d.body_offset_m[0],
                d.slope_rad.to_degrees()

            );
        }
    })
    .expect("run")
}

fn print(name: &str, course: &str, s: &CourseSummary) {
    println!(
        "{name:<16} {course:<8} raw {:.4} floor {:.4} ratio {:.3} | yaw raw {:.4} floor {:.4} | over {:.4} yaw-over {:.4} drift {:.4} | CoP {:.4} lifted {} fallen {} faults {}",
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
        s.fault_cycles
    );
}

fn main() {
    let list = std::env::args().nth(1).unwrap_or_else(|| "nominal".into());
    let which = std::env::args().nth(2).unwrap_or_else(|| "dls".into());
    let config = match std::env::var("OMNIMPC_CONFIG") {
        Ok(path) => Config::from_toml_file(std::path::Path::new(&path)).expect("config"),
        Err(_) => Config::default(),
    };
    for v in select_variants(&list).expect("variants") {
        if which.contains('d') {
            let s = run(&v, config.clone(), v.sim.clone(), limits_course());
            print(v.name, "default", &s);
        }
        if which.contains('l') {
            let sim = SimSettings {
                wheel_speed_limit_rad_s: 12.0,
                ..v.sim.clone()
            };
            let s = run(&v, loose(config.clone()), sim, limits_course());
            print(v.name, "loose", &s);
        }
        if which.contains('s') {
            let sim = SimSettings {
                slope_pitch_deg: 5.0,
                ..v.sim.clone()
            };
            let s = run(&v, config.clone(), sim, slope_course());
            print(v.name, "slope5", &s);
        }
    }
}
