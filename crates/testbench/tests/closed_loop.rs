//! The closed loop on the simulated Pepper (issue 6): the standard course, a
//! slope, an infeasible reference, sensor defects. Judged on the simulator's
//! ground truth (contact forces, true velocities), not on the controller's beliefs.

use omnimpc_controller::{Config, Course};
use omnimpc_sim::{SensorNoise, SimSettings};
use omnimpc_testbench::closed_loop::{CourseRun, CourseSummary, run_course};

fn run(config: Config, sim: SimSettings, course: Course) -> CourseSummary {
    let summary = run_course(
        &CourseRun {
            config,
            sim,
            course,
        },
        None,
    )
    .expect("closed-loop run");
    println!("{summary:#?}");
    summary
}

#[test]
fn standard_course_on_flat_ground() {
    let s = run(
        Config::default(),
        SimSettings::default(),
        Course::standard(),
    );
    assert!(!s.fallen);
    assert_eq!(s.wheels_lifted, 0, "{:?}", s.wheels_lifted_names);
    assert!(
        s.tracking_rms_m_s < 0.03,
        "tracking RMS {} m/s",
        s.tracking_rms_m_s
    );
    // The true CoP (contact forces) stays inside the wheels' triangle throughout.
    assert!(
        s.min_cop_margin_m > 0.0,
        "CoP margin {}",
        s.min_cop_margin_m
    );
    assert_eq!(s.fault_cycles, 0);
    // It really went somewhere: 3.5 s at up to 0.5 m/s, then 3 s at 0.3 m/s.
    assert!(s.travel_m > 1.5, "travel {}", s.travel_m);
}

#[test]
fn stands_and_drives_uphill_on_a_5_degree_slope_leaning_uphill() {
    let flat = run(
        Config::default(),
        SimSettings::default(),
        Course::step(0.0, 0.0, 0.0, 3.0),
    );
    let slope = SimSettings {
        slope_pitch_deg: 5.0, // the ground rises towards +x
        ..SimSettings::default()
    };
    let standing = run(
        Config::default(),
        slope.clone(),
        Course::step(0.0, 0.0, 0.0, 4.0),
    );
    assert!(!standing.fallen && standing.wheels_lifted == 0);
    assert!(standing.travel_m < 0.05, "slid {} m", standing.travel_m);
    // Leaning uphill (+x) relative to the flat-ground posture.
    let lean = standing.mean_body_offset_base_m[0] - flat.mean_body_offset_base_m[0];
    assert!(lean > 0.01, "lean uphill {lean} m");
    let driving = run(Config::default(), slope, Course::standard());
    assert!(!driving.fallen && driving.wheels_lifted == 0, "{driving:?}");
    assert!(driving.min_cop_margin_m > 0.0);
    assert!(
        driving.tracking_rms_m_s < 0.05,
        "{}",
        driving.tracking_rms_m_s
    );
    assert!(driving.mean_body_offset_base_m[0] - flat.mean_body_offset_base_m[0] > 0.005);
}

#[test]
fn infeasible_two_metres_per_second_is_followed_at_the_limits() {
    let config = Config::default();
    let s = run(
        config.clone(),
        SimSettings::default(),
        Course::step(2.0, 0.0, 0.5, 5.0),
    );
    assert!(!s.fallen);
    assert_eq!(s.wheels_lifted, 0, "{:?}", s.wheels_lifted_names);
    assert!(s.min_cop_margin_m > 0.0);
    // Saturated at the wheel speed limit (6.28319 rad/s = 0.50 m/s forward).
    let wheel_limited = config.limits.wheel_speed_rad_s * 0.07 / (12.5667 * 0.07);
    assert!(
        s.max_forward_speed_m_s > 0.95 * wheel_limited,
        "{}",
        s.max_forward_speed_m_s
    );
    assert!(
        s.max_forward_speed_m_s < 1.03 * wheel_limited,
        "{}",
        s.max_forward_speed_m_s
    );
    // And it got there at about the limited acceleration, not faster.
    assert!(s.max_forward_acceleration_m_s2 < 2.0 * config.limits.base_acceleration_m_s2);
    assert_eq!(s.fault_cycles, 0);
}

#[test]
fn completes_with_sensor_noise_and_20_ms_latency() {
    let mut config = Config::default();
    config.observer.sensor_latency_s = 0.02;
    let sim = SimSettings {
        sensor_latency_ns: 20_000_000,
        // Encoder and IMU noise of the order of Pepper's sensors (assumed figures).
        noise: SensorNoise::assumed_pepper(7),
        ..SimSettings::default()
    };
    let s = run(config, sim, Course::standard());
    assert!(!s.fallen);
    assert_eq!(s.wheels_lifted, 0, "{:?}", s.wheels_lifted_names);
    assert!(s.min_cop_margin_m > 0.0);
    assert!(s.tracking_rms_m_s < 0.05, "{}", s.tracking_rms_m_s);
}
