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

use omnimpc_controller::{Config, Course, CourseLeg};
use omnimpc_sim::{GroundTruth, SensorNoise, SimSettings};
use omnimpc_testbench::closed_loop::{CourseRun, run_course_observed};

/// The delay the detector is held to (docs/observer.md), s: from the first
/// cycle a touching wheel slides by more than [`SLIDING_M_S`] to the flag.
const STATED_DELAY_S: f64 = 0.1;
/// Sliding (rim minus ground speed) from which the delay counts, m/s: the
/// detector's velocity threshold (`observer.slip.velocity_threshold_m_s`),
/// below which it is not meant to see anything.
const SLIDING_M_S: f64 = 0.05;
/// Sliding that counts as the slip's onset, m/s.
const ONSET_M_S: f64 = 0.02;
/// A flag within this long after a wheel slid by `ONSET_M_S` is a true one, s
/// (the flag's hold, 0.2 s, and the residual's decay).
const TRUE_FLAG_WINDOW_S: f64 = 0.5;

/// What a run showed.
#[derive(Debug, Default)]
struct Seen {
    /// First time a touching wheel slid by more than `ONSET_M_S`, s.
    onset_s: Option<f64>,
    /// First time a touching wheel slid by more than `SLIDING_M_S`, s.
    slip_from_s: Option<f64>,
    /// First time the controller's diagnostics flagged slip, s.
    flagged_from_s: Option<f64>,
    /// Cycles flagged, cycles flagged without a wheel sliding by more than
    /// `ONSET_M_S` in the last `TRUE_FLAG_WINDOW_S`, cycles sliding.
    flagged_cycles: u32,
    false_flags: u32,
    sliding_cycles: u32,
    /// Largest sliding and largest slip score, m/s and 1.
    max_sliding_m_s: f64,
    max_score: f64,
    fallen: bool,
}

fn sliding(truth: &GroundTruth) -> f64 {
    (0..3)
        .filter(|&w| truth.wheels_touching[w])
        .map(|w| truth.wheel_sliding_m_s[w].abs())
        .fold(0.0, f64::max)
}

fn watch(sim: SimSettings, course: Course) -> Seen {
    let run = CourseRun {
        config: Config::default(),
        sim,
        course,
    };
    let mut seen = Seen::default();
    let mut last_onset_s = f64::NEG_INFINITY;
    let summary = run_course_observed(&run, None, |t, controller, truth| {
        let d = controller.diagnostics();
        let s = sliding(truth);
        seen.max_sliding_m_s = seen.max_sliding_m_s.max(s);
        seen.max_score = seen.max_score.max(d.slip_score);
        if s > ONSET_M_S {
            seen.onset_s.get_or_insert(t);
            last_onset_s = t;
        }
        if s > SLIDING_M_S {
            seen.sliding_cycles += 1;
            seen.slip_from_s.get_or_insert(t);
        }
        if d.wheel_slip {
            seen.flagged_cycles += 1;
            seen.false_flags += u32::from(t - last_onset_s > TRUE_FLAG_WINDOW_S);
            seen.flagged_from_s.get_or_insert(t);
        }
    })
    .expect("the closed loop runs");
    seen.fallen = summary.fallen;
    seen
}

/// Stand 2.5 s (the detector settles for 2 s), drive off at `vx` m/s, hold it to 5.5 s.
fn drive_off(vx_m_s: f64) -> Course {
    let leg = |start_s, vx_m_s| CourseLeg {
        start_s,
        vx_m_s,
        vy_m_s: 0.0,
        wz_rad_s: 0.0,
    };
    Course {
        legs: vec![leg(0.0, 0.0), leg(2.5, vx_m_s)],
        duration_s: 5.5,
    }
}

fn assert_detected(name: &str, seen: &Seen) {
    println!("{name}: {seen:?}");
    let slip = seen
        .slip_from_s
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
        noise: noise(),
        ..sliding_plant()
    };
    assert_detected(
        "μ 0.05, flat, sensor noise",
        &watch(noisy_ice, drive_off(0.5)),
    );
}

/// The plant whose friction-limited wheels slide and whose encoders read
/// their rims (`SimSettings::wheel_rim_slides`): the slip the detector is
/// for.
fn sliding_plant() -> SimSettings {
    SimSettings {
        wheel_rim_slides: true,
        ..SimSettings::default()
    }
}

/// The noise of the closed-loop tests (`push_detection.rs`), per sample.
fn noise() -> SensorNoise {
    SensorNoise {
        wheel_speed_rad_s: 0.1,
        leg_joint_rad: 0.004,
        accelerometer_m_s2: 0.1,
        gyroscope_rad_s: 0.01,
        seed: 11,
    }
}

#[test]
fn nominal_driving_raises_no_slip_flag() {
    let noise = noise();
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
        assert_eq!(seen.false_flags, 0, "{name}: false slip flags: {seen:?}");
        assert!(!seen.fallen, "{name}: fell");
        // Not vacuous: the detector did see the driving's residuals.
        assert!(seen.max_score > 1e-3, "{name}: {seen:?}");
    }
}
