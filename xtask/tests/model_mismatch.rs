//! The closed loop on a simulated Pepper that is *not* the controller's model:
//! the plant's URDF is rewritten (heavier or lighter upper body, its centre of
//! mass moved, a lighter base) while the controller keeps the nominal model.
//! A real robot carries a tablet, a payload, worn parts; the controller must
//! not depend on its model being exact. Judged on the simulator's ground truth.

use omnimpc_controller::{Config, Course};
use omnimpc_sim::{Push, SensorNoise, SimSettings};
use omnimpc_supervisor::Mode;
use xtask::closed_loop::{CourseRun, CourseSummary, run_course_on_plant};
use xtask::plant_variant::PlantVariant;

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
