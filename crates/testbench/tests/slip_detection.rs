//! The observer's wheel-slip detector in closed loop on the simulator
//! (docs/observer.md "Wheel slip"): injected slip is flagged within the stated
//! delay after the plant's wheels start sliding, and nominal driving on the
//! default floor (μ 0.8) raises no flag, with and without sensor noise.
//!
//! The slip is a slippery floor (what `Fault::WheelSlip` does to the plant,
//! `PepperSim::set_wheel_friction_mu`) under a robot that drives off: the
//! plant's wheels then spin (their encoders read the rims,
//! `GroundTruth::wheel_sliding_m_s`). Figures printed with `--nocapture`:
//! `cargo test -p omnimpc-testbench --release --test slip_detection -- --nocapture`.

use omnimpc_controller::Course;
use omnimpc_sim::SimSettings;
use omnimpc_testbench::experiments::slip::{
    ONSET_M_S, SLIDING_M_S, STATED_DELAY_S, SlipWatch, drive_off, noise_levels, sliding_plant,
    watch_slip,
};

fn watch(sim: SimSettings, course: Course) -> SlipWatch {
    watch_slip(String::new(), false, sim, course).expect("the closed loop runs")
}

fn assert_detected(name: &str, seen: &SlipWatch) {
    println!("{name}: {seen:?}");
    let slip = seen
        .sliding_from_s
        .unwrap_or_else(|| panic!("{name}: the plant's wheels never slid: {seen:?}"));
    let flagged = seen
        .flagged_from_s
        .unwrap_or_else(|| panic!("{name}: slip never flagged: {seen:?}"));
    let delay = flagged - slip;
    let onset = seen.onset_s.unwrap_or(slip);
    println!(
        "{name}: sliding > {ONSET_M_S} m/s from {onset:.2} s, > {SLIDING_M_S} m/s from {slip:.2} s, \
         flagged from {flagged:.2} s: delay {delay:.2} s ({:.2} s from the onset)",
        flagged - onset
    );
    assert!(
        delay <= STATED_DELAY_S + 1e-9,
        "{name}: flagged {delay:.3} s after the wheels slid (stated {STATED_DELAY_S} s)"
    );
    assert!(!seen.fallen, "{name}: fell");
}

#[test]
fn slip_on_a_slippery_floor_is_flagged_within_the_stated_delay() {
    // Ice (μ 0.05): driving off at the planned 0.55 m/s² asks each front
    // wheel for about 9 N, the floor gives 4.7 N.
    let ice = SimSettings {
        wheel_friction_mu: 0.05,
        ..sliding_plant()
    };
    assert_detected("μ 0.05, flat", &watch(ice, drive_off(0.5)));
    // The same with sensor noise (the false-positive check's levels).
    let noisy_ice = SimSettings {
        wheel_friction_mu: 0.05,
        noise: noise_levels(),
        ..sliding_plant()
    };
    assert_detected(
        "μ 0.05, flat, sensor noise",
        &watch(noisy_ice, drive_off(0.5)),
    );
}

#[test]
fn nominal_driving_raises_no_slip_flag() {
    let noise = noise_levels();
    for (name, sim) in [
        ("flat", sliding_plant()),
        (
            "flat, sensor noise",
            SimSettings {
                noise: noise.clone(),
                ..sliding_plant()
            },
        ),
        (
            "5° uphill, sensor noise",
            SimSettings {
                slope_pitch_deg: 5.0,
                noise,
                ..sliding_plant()
            },
        ),
    ] {
        let seen = watch(sim, Course::standard());
        println!("standard course, {name}: {seen:?}");
        // With noise the plant's wheels may slide for a few cycles (a
        // wheel briefly unloaded): flags then are true ones.
        assert!(
            seen.sliding_cycles <= 10,
            "{name}: the plant slid: {seen:?}"
        );
        assert_eq!(seen.false_flags, 0, "{name}: false flags: {seen:?}");
        assert!(!seen.fallen, "{name}: fell");
        // Not vacuous: the detector did see the driving's residuals.
        assert!(seen.max_score > 1e-3, "{name}: {seen:?}");
    }
}

/// Largest and final `|yaw estimate - true yaw|` (rad) while turning on ice
/// under wheels whose encoders read the rims, with the slip episodes' yaw
/// taken from the gyroscope (`correct_yaw`) or from the wheels.
fn yaw_error_turning_on_ice(correct_yaw: bool) -> (f64, f64) {
    use omnimpc_controller::{Config, CourseLeg};
    use omnimpc_testbench::closed_loop::{CourseRun, run_course_observed};
    let mut config = Config::default();
    config.observer.slip.correct_yaw = correct_yaw;
    let turn = |start_s: f64, vx_m_s: f64, wz_rad_s: f64| CourseLeg {
        start_s,
        vx_m_s,
        vy_m_s: 0.0,
        wz_rad_s,
    };
    let run = CourseRun {
        config,
        sim: SimSettings {
            wheel_friction_mu: 0.05,
            ..sliding_plant()
        },
        course: Course {
            // stand while the detector settles, then drive off turning
            legs: vec![turn(0.0, 0.0, 0.0), turn(2.5, 0.5, 1.0)],
            duration_s: 5.5,
        },
    };
    let (mut offset, mut worst, mut last) = (None, 0.0f64, 0.0);
    run_course_observed(&run, None, |_, controller, truth| {
        // the estimate's yaw from the truth's at the start (both unwrapped)
        let error = controller.estimate().yaw_rad - truth.base_yaw_rad;
        let e = error - *offset.get_or_insert(error);
        let e = (e + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        worst = worst.max(e.abs());
        last = e.abs();
    })
    .expect("the closed loop runs");
    (worst, last)
}

#[test]
fn while_the_wheels_slip_the_yaw_follows_the_gyroscope() {
    let (gyro_worst, gyro_last) = yaw_error_turning_on_ice(true);
    let (wheels_worst, wheels_last) = yaw_error_turning_on_ice(false);
    println!(
        "turning on ice: yaw error with the gyro while slipping {gyro_worst:.4} rad \
         (final {gyro_last:.4}), from the wheels {wheels_worst:.4} rad (final {wheels_last:.4})"
    );
    assert!(
        wheels_worst > 0.05,
        "the spinning rims mislead the wheels' yaw: {wheels_worst} rad"
    );
    assert!(
        gyro_worst < 0.5 * wheels_worst,
        "the gyro's yaw while slipping: {gyro_worst} rad against {wheels_worst} from the wheels"
    );
}
