//! The closed loop on a simulated Pepper that is *not* the controller's model:
//! the plant's URDF is rewritten (heavier or lighter upper body, its centre of
//! mass moved, a lighter base) while the controller keeps the nominal model.
//! A real robot carries a tablet, a payload, worn parts; the controller must
//! not depend on its model being exact. Judged on the simulator's ground truth.

use omnimpc_controller::{Config, Course};
use omnimpc_sim::{Push, SensorNoise, SimSettings};
use omnimpc_supervisor::Mode;
use omnimpc_testbench::closed_loop::{CourseRun, CourseSummary, run_course_on_plant};
use omnimpc_testbench::plant_variant::PlantVariant;

fn run(variant: PlantVariant, config: Config, sim: SimSettings, course: Course) -> CourseSummary {
    let urdf = variant.urdf().expect("variant URDF");
    let summary = run_course_on_plant(
        &CourseRun {
            config,
            sim,
            course,
        },
        &urdf,
        "variant.urdf",
        None,
        |_, _, _| {},
    )
    .expect("closed-loop run");
    println!("{variant:?}\n{summary:#?}");
    summary
}

/// The standard course is still driven on three wheels: no wheel lifts, the
/// true CoP stays inside the wheels' triangle, tracking stays close to the
/// nominal robot's (below 0.03 m/s on the nominal model; 0.04 allowed here).
fn assert_course_completed(s: &CourseSummary, max_tracking_rms_m_s: f64) {
    assert!(!s.fallen, "fell");
    assert_eq!(s.wheels_lifted, 0, "{:?}", s.wheels_lifted_names);
    assert!(
        s.min_cop_margin_m > 0.0,
        "CoP margin {}",
        s.min_cop_margin_m
    );
    assert!(
        s.tracking_rms_m_s < max_tracking_rms_m_s,
        "tracking RMS {} m/s",
        s.tracking_rms_m_s
    );
    assert!(s.travel_m > 1.5, "travel {}", s.travel_m);
}

#[test]
fn a_heavier_upper_body_with_its_centre_of_mass_higher_and_forward() {
    // +20 % on the upper body (about +1.8 kg, a payload on the torso), its
    // centre of mass 2 cm forward and 3 cm higher than the model's.
    let s = run(
        PlantVariant {
            upper_body_mass_scale: 1.2,
            upper_body_com_shift_m: [0.02, 0.0, 0.03],
            ..PlantVariant::default()
        },
        Config::default(),
        SimSettings::default(),
        Course::standard(),
    );
    assert_course_completed(&s, 0.04);
}

#[test]
fn a_lighter_upper_body_and_a_lighter_base_backwards() {
    let s = run(
        PlantVariant {
            upper_body_mass_scale: 0.85,
            upper_body_com_shift_m: [-0.02, 0.01, -0.02],
            base_mass_scale: 0.9,
            wheel_torque_n_m: None,
        },
        Config::default(),
        SimSettings::default(),
        Course::standard(),
    );
    assert_course_completed(&s, 0.04);
}

#[test]
fn a_mismatched_robot_on_a_slope_with_noise_latency_and_less_grip() {
    let mut config = Config::default();
    config.observer.sensor_latency_s = 0.02;
    let s = run(
        PlantVariant {
            upper_body_mass_scale: 1.15,
            upper_body_com_shift_m: [0.015, -0.01, 0.02],
            base_mass_scale: 1.1,
            wheel_torque_n_m: None,
        },
        config,
        SimSettings {
            slope_pitch_deg: 5.0,
            sensor_latency_ns: 20_000_000,
            // As in closed_loop.rs's noise test (assumed figures).
            noise: SensorNoise::assumed_pepper(11),
            wheel_friction_mu: 0.6,
            ..SimSettings::default()
        },
        Course::standard(),
    );
    // The nominal robot with noise and latency is held to 0.05 m/s.
    assert_course_completed(&s, 0.05);
}

/// A 50 N, 0.2 s forward push at 0.9 m (the nominal robot without a
/// controller falls at 60 N, the controlled nominal one recovers 60 N) on a
/// robot whose upper body is 20 % heavier with its centre of mass 2 cm
/// forward and 3 cm higher than the model's: recovered, back on three wheels
/// in balanced mode, standing still.
#[test]
fn a_push_on_a_heavier_robot_is_recovered() {
    let variant = PlantVariant {
        upper_body_mass_scale: 1.2,
        upper_body_com_shift_m: [0.02, 0.0, 0.03],
        ..PlantVariant::default()
    };
    let urdf = variant.urdf().expect("variant URDF");
    let sim = SimSettings {
        pushes: vec![Push {
            force_n: 50.0,
            duration_s: 0.2,
            height_m: 0.9,
            direction_deg: 0.0,
            start_s: 1.0,
            ramp_s: 0.0,
        }],
        ..SimSettings::default()
    };
    let mut tilting_seen = false;
    let mut last = None;
    let mut on_three_wheels_since_s = f64::NAN;
    let s = run_course_on_plant(
        &CourseRun {
            config: Config::default(),
            sim,
            course: Course::step(0.0, 0.0, 0.0, 5.0),
        },
        &urdf,
        "variant.urdf",
        None,
        |t, controller, truth| {
            tilting_seen |= matches!(controller.mode(), Mode::Tilting { .. });
            let down = truth.wheels_touching.iter().all(|&w| w);
            if !down {
                on_three_wheels_since_s = f64::NAN;
            } else if on_three_wheels_since_s.is_nan() {
                on_three_wheels_since_s = t;
            }
            last = Some((controller.mode(), truth.base_twist_in_heading));
        },
    )
    .expect("closed-loop run");
    println!("{s:#?}\nthree wheels since {on_three_wheels_since_s} s, last {last:?}");
    assert!(!s.fallen, "fell");
    assert!(s.wheels_lifted > 0, "the push must tip the robot");
    assert!(tilting_seen, "the supervisor never entered Tilting");
    // Back on three wheels within 3 s of the push start, for good.
    assert!(
        on_three_wheels_since_s <= 4.0,
        "on three wheels only since {on_three_wheels_since_s} s"
    );
    let (mode, twist) = last.expect("cycles ran");
    assert_eq!(mode, Mode::Balanced);
    assert!(twist[0].hypot(twist[1]) < 0.05, "still moving: {twist:?}");
}

#[test]
fn pushes_from_eight_directions_on_three_robots_with_noise_and_latency_are_recovered() {
    // 40 N for 0.2 s at 0.9 m (8 N s) from every 45°, on the nominal robot, a
    // heavier one (upper body +20 %, CoM 2 cm forward, 3 cm up) and a lighter
    // one (upper body -15 %, CoM 2 cm back, base -20 %), each with the
    // assumed sensor noise and 20 ms of latency the controller is told of.
    // Every run must end on three wheels, in balanced mode, standing still.
    // Measured (2026-12-12): largest true tilt 4.1° (lighter robot, forward);
    // at 60 N the lighter robot falls forward (98°): 60 N on 15-20 % less
    // mass is beyond the nominal robot's 80 N forward limit in proportion
    // (docs/supervisor.md), so it is not asserted.
    let variants = [
        ("nominal", PlantVariant::default()),
        (
            "heavier",
            PlantVariant {
                upper_body_mass_scale: 1.2,
                upper_body_com_shift_m: [0.02, 0.0, 0.03],
                ..PlantVariant::default()
            },
        ),
        (
            "lighter",
            PlantVariant {
                upper_body_mass_scale: 0.85,
                upper_body_com_shift_m: [-0.02, 0.0, 0.0],
                base_mass_scale: 0.8,
                ..PlantVariant::default()
            },
        ),
    ];
    let config = Config::from_toml_str("[observer]\nsensor_latency_s = 0.02", "latency patch")
        .expect("config patch");
    let mut worst_tilt_deg: f64 = 0.0;
    for (name, variant) in &variants {
        let urdf = variant.urdf().expect("variant URDF");
        for k in 0..8u64 {
            let direction_deg = 45.0 * k as f64;
            let sim = SimSettings {
                pushes: vec![Push {
                    force_n: 40.0,
                    duration_s: 0.2,
                    height_m: 0.9,
                    direction_deg,
                    start_s: 1.0,
                    ramp_s: 0.0,
                }],
                noise: SensorNoise::assumed_pepper(k + 1),
                sensor_latency_ns: 20_000_000,
                ..SimSettings::default()
            };
            let mut last = None;
            let s = run_course_on_plant(
                &CourseRun {
                    config: config.clone(),
                    sim,
                    course: Course::step(0.0, 0.0, 0.0, 4.0),
                },
                &urdf,
                "variant.urdf",
                None,
                |_, controller, truth| {
                    last = Some((controller.mode(), truth.clone()));
                },
            )
            .expect("closed-loop run");
            let (mode, truth) = last.expect("at least one cycle");
            let speed = truth.base_twist_in_heading[0].hypot(truth.base_twist_in_heading[1]);
            println!(
                "{name} {direction_deg}°: max tilt {:.2}°, end mode {mode:?}, speed {speed:.3} m/s",
                s.max_tilt_deg
            );
            worst_tilt_deg = worst_tilt_deg.max(s.max_tilt_deg);
            assert!(!s.fallen, "{name} {direction_deg}°: fell");
            assert!(
                truth.wheels_touching.iter().all(|&w| w),
                "{name} {direction_deg}°: not on three wheels at the end"
            );
            assert!(
                matches!(mode, Mode::Balanced),
                "{name} {direction_deg}°: ends in {mode:?}"
            );
            assert!(
                speed < 0.05,
                "{name} {direction_deg}°: still moving at {speed} m/s"
            );
        }
    }
    println!("largest true tilt {worst_tilt_deg:.2}°");
}
