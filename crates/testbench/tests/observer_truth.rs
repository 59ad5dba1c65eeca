//! The observer against the simulator's ground truth, in closed loop (issue 6):
//! odometry drift without slip, the slope at start-up and learnt from a flat
//! belief, and the tilt during a push told apart from the slope. The measured
//! figures are printed (`--nocapture`) and quoted next to each bound.
//!
//! Every comparison pairs an estimate with the truth at the estimate's own
//! measurement time (`EstimatedState::measured_at_ns`; the sensors have no
//! latency here, so the estimate is for the time the frame was read, one
//! control period before the truth the runner shows after the step).

use std::f64::consts::PI;

use omnimpc_controller::{Config, Controller, Course};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_sim::{GroundTruth, PepperSim, Push, SimSettings};
use omnimpc_testbench::closed_loop::{CourseRun, CourseSummary, run_course_observed};

/// Wrap an angle to (-pi, pi].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI { w - 2.0 * PI } else { w }
}

/// One cycle as the test sees it: the estimate and the truth at the same instant.
struct Sample {
    truth: GroundTruth,
    ground_origin_m: [f64; 2],
    yaw_rad: f64,
    slope_lean_rad: [f64; 2],
    slope_inclination_rad: f64,
    slope_heading_rad: f64,
    tilt_rad: f64,
    lifted_wheel: Option<usize>,
}

fn sample(controller: &Controller, truth: &GroundTruth) -> Sample {
    let e = controller.estimate();
    let s = e.slope;
    Sample {
        truth: truth.clone(),
        ground_origin_m: e.ground_origin_m,
        yaw_rad: e.yaw_rad,
        slope_lean_rad: [
            s.inclination_rad * s.downhill_heading_rad.cos(),
            s.inclination_rad * s.downhill_heading_rad.sin(),
        ],
        slope_inclination_rad: s.inclination_rad,
        slope_heading_rad: s.downhill_heading_rad,
        tilt_rad: e.tilt.map_or(0.0, |t| t.angle_rad),
        lifted_wheel: e.tilt.map(|t| t.lifted_wheel),
    }
}

/// Run `course` through the closed-loop runner and return, per cycle, the
/// estimate paired with the truth at its measurement time.
fn run_paired(config: Config, sim: SimSettings, course: Course) -> (CourseSummary, Vec<Sample>) {
    let mut samples = Vec::new();
    let mut previous: Option<GroundTruth> = None;
    let summary = run_course_observed(
        &CourseRun {
            config,
            sim,
            course,
        },
        None,
        |_, controller, truth| {
            // The frame this estimate came from was read before the step: the
            // truth of the previous callback is at its time.
            if let Some(before) = previous.replace(truth.clone()) {
                let measured_s = controller.estimate().measured_at_ns as f64 * 1e-9;
                assert!(
                    (before.time_s - measured_s).abs() < 1e-9,
                    "truth at {} s, estimate measured at {measured_s} s",
                    before.time_s
                );
                samples.push(sample(controller, &before));
            }
        },
    )
    .expect("closed-loop run");
    (summary, samples)
}

// ---------------------------------------------------------------- odometry

/// Final odometry position error as a fraction of the distance the truth
/// travelled, final yaw error (rad), and that distance (m).
fn odometry_drift(samples: &[Sample]) -> (f64, f64, f64) {
    let first = &samples[0];
    // The observer's world frame starts at the robot's start pose; subtract
    // both start positions (the sim's `base_footprint` may not start at 0).
    let t0 = first.truth.base_position_m;
    let e0 = first.ground_origin_m;
    let yaw0 = first.truth.base_yaw_rad - first.yaw_rad;
    let mut distance = 0.0;
    for w in samples.windows(2) {
        let (a, b) = (w[0].truth.base_position_m, w[1].truth.base_position_m);
        distance += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    }
    let last = samples.last().unwrap();
    let t = last.truth.base_position_m;
    let e = last.ground_origin_m;
    let error =
        ((e[0] - e0[0] - (t[0] - t0[0])).powi(2) + (e[1] - e0[1] - (t[1] - t0[1])).powi(2)).sqrt();
    let yaw_error = wrap(last.yaw_rad + yaw0 - last.truth.base_yaw_rad);
    (error / distance, yaw_error, distance)
}

fn check_odometry(name: &str, course: Course) {
    let (summary, samples) = run_paired(Config::default(), SimSettings::default(), course);
    assert!(!summary.fallen, "{name}: fell");
    assert_eq!(summary.wheels_lifted, 0, "{name}: a wheel lifted");
    let (drift, yaw_error, distance) = odometry_drift(&samples);
    println!(
        "{name}: {distance:.3} m travelled, drift {:.4} %, yaw error {:.4} deg",
        drift * 100.0,
        yaw_error.to_degrees()
    );
    assert!(distance > 1.0, "{name}: only {distance} m travelled");
    // Measured: 0.014 % over 2.56 m (standard course), 0.020 % over 1.26 m
    // sideways; yaw 1e-4 and 1e-3 deg (no slip in the plant below its force cap).
    assert!(drift < 0.01, "{name}: drift {} %", drift * 100.0);
    assert!(
        yaw_error.abs() < 0.1f64.to_radians(),
        "{name}: yaw error {} deg",
        yaw_error.to_degrees()
    );
}

#[test]
fn odometry_drifts_less_than_1_percent_of_the_distance_on_the_standard_course() {
    check_odometry("standard course", Course::standard());
}

#[test]
fn odometry_drifts_less_than_1_percent_of_the_distance_driving_sideways() {
    check_odometry("sideways", Course::step(0.0, 0.3, 0.5, 5.0));
}

// ---------------------------------------------------------------- slope

/// An `ObserverReset` value (the testbench does not depend on `omnimpc-observer`, so the
/// type is reached through the signature of `Controller::reset`).
fn default_reset<R: Default>(_: fn(&mut Controller, &R)) -> R {
    R::default()
}

/// Stand on the slope for `seconds` with the controller in the loop, starting
/// the observer from a flat belief (`ObserverReset::slope = Some((0, 0))`): the
/// slope is learnt only from the IMU, as after driving onto a ramp.
fn stand_on_slope_from_flat_belief(
    config: Config,
    sim_settings: SimSettings,
    seconds: f64,
) -> Vec<Sample> {
    let mut sim = PepperSim::from_urdf_str(
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        sim_settings,
    )
    .expect("simulator");
    let mut controller = Controller::new(config).expect("controller");
    let mut reset = default_reset(Controller::reset);
    reset.slope = Some((0.0, 0.0));
    controller.reset(&reset);
    controller.set_velocity_reference(0.0, 0.0, 0.0).unwrap();
    let mut samples = Vec::new();
    while sim.time_s() < seconds - 1e-9 {
        let truth = sim.ground_truth();
        let sensors = sim.read_sensors().expect("sensors");
        let commands = controller.step(&sensors);
        samples.push(sample(&controller, &truth));
        sim.write_commands(&commands).expect("step");
    }
    samples
}

/// The true inclination of the ground from the horizontal, rad.
fn true_slope_rad(sim: &SimSettings) -> f64 {
    let g = sim.gravity_in_ground_m_s2();
    (g[0].hypot(g[1]) / -g[2]).atan()
}

/// The observer's inclination from a flat belief on a constant slope `s`, as
/// designed: the complementary filter (`tau_a`) takes the base's inclination
/// from 0 to `s`, and the slope low-pass (`tau_s`) follows that: two first-order
/// lags in cascade.
fn cascade_rad(s: f64, t: f64, tau_a: f64, tau_s: f64) -> f64 {
    s * (1.0 - (tau_s * (-t / tau_s).exp() - tau_a * (-t / tau_a).exp()) / (tau_s - tau_a))
}

/// Heading error of a direction, rad, wrapped.
fn heading_error(estimate_rad: f64, truth_rad: f64) -> f64 {
    wrap(estimate_rad - truth_rad).abs()
}

/// From a flat belief on a constant slope: the robot stands on its three
/// wheels throughout, the downhill heading is right from 1 s on; returns, per
/// cycle, the time and the slope estimate's error, and when the estimate
/// entered 0.3 deg of the truth for good.
fn slope_from_flat_belief(
    name: &str,
    config: Config,
    sim_settings: SimSettings,
    downhill_heading_rad: f64,
) -> (Vec<(f64, f64)>, Option<f64>) {
    let slope = true_slope_rad(&sim_settings);
    let samples = stand_on_slope_from_flat_belief(config, sim_settings, 10.0);
    let mut converged_at = None;
    let mut estimates = Vec::new();
    for s in &samples {
        // The robot really stands on its three wheels: all the inclination is
        // slope (contacts exist from the first physics step on).
        assert!(
            s.truth.time_s == 0.0
                || (!s.truth.fallen && s.truth.wheels_touching.iter().all(|&w| w)),
            "{name}: at {} s wheels touching {:?}",
            s.truth.time_s,
            s.truth.wheels_touching
        );
        assert!(
            s.truth.tilt_rad < 0.1f64.to_radians(),
            "{name}: true tilt {}",
            s.truth.tilt_rad
        );
        let error = (s.slope_inclination_rad - slope).abs();
        match (error < 0.3f64.to_radians(), converged_at) {
            (true, None) => converged_at = Some(s.truth.time_s),
            (false, _) => converged_at = None,
            _ => {}
        }
        estimates.push((s.truth.time_s, s.slope_inclination_rad));
        if s.truth.time_s >= 1.0 {
            assert!(
                heading_error(s.slope_heading_rad, downhill_heading_rad) < 1f64.to_radians(),
                "{name}: downhill heading {} deg at {} s, truth {} deg",
                s.slope_heading_rad.to_degrees(),
                s.truth.time_s,
                downhill_heading_rad.to_degrees()
            );
        }
    }
    let at_2s = samples.iter().find(|s| s.truth.time_s >= 2.0).unwrap();
    println!(
        "{name}: from a flat belief, slope {:.3} deg at 2 s (truth {:.3} deg), within 0.3 deg from {converged_at:?} s",
        at_2s.slope_inclination_rad.to_degrees(),
        slope.to_degrees(),
    );
    (estimates, converged_at)
}

/// The two ground slopes of these tests: 5 deg rising towards +x (downhill
/// heading pi) and towards +y (-pi/2).
fn five_degree_slopes() -> [(&'static str, SimSettings, f64); 2] {
    [
        (
            "pitch 5 (ground rises towards +x)",
            SimSettings {
                slope_pitch_deg: 5.0,
                ..SimSettings::default()
            },
            PI,
        ),
        (
            "roll 5 (ground rises towards +y)",
            SimSettings {
                slope_roll_deg: 5.0,
                ..SimSettings::default()
            },
            -PI / 2.0,
        ),
    ]
}

#[test]
fn the_slope_is_learnt_from_a_flat_belief_within_2_s() {
    // Issue 6: within 0.3 deg after 2 s on a 5 deg slope, here from the worst
    // start, a belief of flat ground (as after driving onto a ramp), with the
    // default settings: the fast slope filter takes over once the gyro has
    // been quiet for 0.5 s with the model's CoP well inside the triangle.
    // Measured: within 0.3 deg from 1.66 s (pitch) and 1.65 s (roll).
    for (name, sim, heading) in five_degree_slopes() {
        let slope = true_slope_rad(&sim);
        let (estimates, converged_at) =
            slope_from_flat_belief(name, Config::default(), sim, heading);
        assert!(
            converged_at.is_some_and(|t| t <= 2.0),
            "{name}: within 0.3 deg from {converged_at:?} s"
        );
        // Never beyond the truth by more than the bound on the way (no
        // overshoot: a first-order cascade approaches from below).
        for (t, estimate) in estimates {
            assert!(
                estimate < slope + 0.3f64.to_radians(),
                "{name}: {} deg at {t} s",
                estimate.to_degrees()
            );
        }
    }
}

#[test]
fn with_the_fast_slope_filter_off_the_slope_is_learnt_by_the_two_lag_law() {
    // The slope filter alone (its fast mode disabled): the complementary
    // filter (tau_a) takes the base's inclination from 0 to s, the slope
    // low-pass (tau_s) follows that: two first-order lags in cascade. The
    // design gives 5 * (1 - 0.612) = 1.94 deg at 2 s and 0.3 deg only after
    // 8.5 s; measured 1.947 deg at 2 s, within 0.3 deg from 8.9 s. Checked:
    // within 0.1 deg of the law throughout (neither faster nor slower).
    let mut config = Config::default();
    config.observer.slope_quiet_rate_rad_s = 0.0;
    let (tau_a, tau_s) = (
        config.observer.accelerometer_time_constant_s,
        config.observer.slope_time_constant_s,
    );
    for (name, sim, heading) in five_degree_slopes() {
        let slope = true_slope_rad(&sim);
        let (estimates, converged_at) = slope_from_flat_belief(name, config.clone(), sim, heading);
        let max_law_error = estimates
            .iter()
            .map(|&(t, e)| (e - cascade_rad(slope, t, tau_a, tau_s)).abs())
            .fold(0.0f64, f64::max);
        println!(
            "{name}: largest deviation from the two-lag law {:.3} deg",
            max_law_error.to_degrees()
        );
        assert!(
            max_law_error < 0.1f64.to_radians(),
            "{name}: {} deg from the two-lag law",
            max_law_error.to_degrees()
        );
        assert!(
            converged_at.is_some_and(|t| t < 9.5),
            "{name}: within 0.3 deg from {converged_at:?} s"
        );
    }
}

/// Starting up on the slope (the default reset: the first accelerometer
/// reading is the slope) and then driving the standard course, standing still
/// and turning: within 0.3 deg of the truth from 2 s on, downhill the right way.
fn check_slope_at_start_up(name: &str, sim_settings: SimSettings, downhill_heading_rad: f64) {
    let slope = true_slope_rad(&sim_settings);
    let (summary, samples) = run_paired(Config::default(), sim_settings, Course::standard());
    assert!(
        !summary.fallen && summary.wheels_lifted == 0,
        "{name}: {summary:?}"
    );
    let mut worst: (f64, f64) = (0.0, 0.0);
    for s in samples.iter().filter(|s| s.truth.time_s >= 2.0) {
        worst.0 = worst.0.max((s.slope_inclination_rad - slope).abs());
        worst.1 = worst
            .1
            .max(heading_error(s.slope_heading_rad, downhill_heading_rad));
    }
    println!(
        "{name}: started on the slope, driving: slope error up to {:.3} deg, heading error up to {:.3} deg after 2 s",
        worst.0.to_degrees(),
        worst.1.to_degrees()
    );
    assert!(
        worst.0 < 0.3f64.to_radians(),
        "{name}: slope error {} deg",
        worst.0.to_degrees()
    );
    assert!(
        worst.1 < 2f64.to_radians(),
        "{name}: heading error {} deg",
        worst.1.to_degrees()
    );
}

#[test]
fn the_slope_is_within_0_3_degrees_after_2_s_starting_up_on_a_5_degree_slope() {
    check_slope_at_start_up(
        "pitch 5",
        SimSettings {
            slope_pitch_deg: 5.0,
            ..SimSettings::default()
        },
        PI,
    );
    check_slope_at_start_up(
        "roll 5",
        SimSettings {
            slope_roll_deg: 5.0,
            ..SimSettings::default()
        },
        -PI / 2.0,
    );
}

// ---------------------------------------------------------------- push

/// Tilt tracking bound, rad: issue 6's 0.5 deg. Measured 0.26 deg (forward
/// push) and 0.084 deg (sideways) with the accelerometer compensated by the
/// odometry's acceleration, the lifted wheel ignored and the simulator's gyro
/// differentiating the pose (before: 0.15 and 0.34 deg, two errors partly
/// cancelling forward; `docs/observer.md`); the accelerometer correction also
/// stops while the base rotates fast (before that, 0.62-0.63 deg).
const TILT_BOUND_RAD: f64 = 0.5 * PI / 180.0;

/// Push on flat ground with the controller balancing; while the robot truly
/// tilts by more than 1 deg, compare the estimate's tilt and lifted wheel with
/// the truth; the slope estimate must stay put.
fn check_push(name: &str, push: Push, tips: bool) {
    check_push_on(name, push, tips, SimSettings::default());
}

/// [`check_push`] on the plant `plant` (its pushes replaced).
fn check_push_on(name: &str, push: Push, tips: bool, plant: SimSettings) {
    let sim = SimSettings {
        pushes: vec![push],
        ..plant
    };
    let (summary, samples) = run_paired(Config::default(), sim, Course::step(0.0, 0.0, 0.0, 3.0));
    assert!(!summary.fallen, "{name}: fell");
    let before = samples
        .iter()
        .find(|s| s.truth.time_s >= 0.95)
        .unwrap()
        .slope_lean_rad;
    let (mut tilted, mut wrong_wheel) = (0, 0);
    let (mut max_error, mut max_slope_move): (f64, f64) = (0.0, 0.0);
    for s in &samples {
        let d = [
            s.slope_lean_rad[0] - before[0],
            s.slope_lean_rad[1] - before[1],
        ];
        max_slope_move = max_slope_move.max(d[0].hypot(d[1]));
        if s.truth.tilt_rad <= 1f64.to_radians() {
            continue;
        }
        tilted += 1;
        let error = (s.tilt_rad - s.truth.tilt_rad).abs();
        max_error = max_error.max(error);
        assert!(
            error < TILT_BOUND_RAD,
            "{name}: at {:.2} s tilt {:.3} deg, truth {:.3} deg",
            s.truth.time_s,
            s.tilt_rad.to_degrees(),
            s.truth.tilt_rad.to_degrees()
        );
        let lifted: Vec<usize> = (0..3).filter(|&w| !s.truth.wheels_touching[w]).collect();
        if lifted.len() == 1 && s.lifted_wheel != Some(lifted[0]) {
            wrong_wheel += 1;
            // Allowed only at the onset (below 1.5 deg of true tilt), where the
            // lean vector is small; measured: never, since the accelerometer
            // correction pauses while the base rotates fast (before: 3 cycles).
            assert!(
                s.truth.tilt_rad < 1.5f64.to_radians(),
                "{name}: at {:.2} s the estimate lifts {:?}, the truth {lifted:?} (tilt {:.3} deg)",
                s.truth.time_s,
                s.lifted_wheel,
                s.truth.tilt_rad.to_degrees()
            );
        }
    }
    println!(
        "{name}: true tilt up to {:.2} deg ({tilted} cycles above 1 deg, lifted {:?}); tilt error up to {:.3} deg; wrong wheel in {wrong_wheel} cycles; slope moved {:.3} deg",
        summary.max_tilt_deg,
        summary.wheels_lifted_names,
        max_error.to_degrees(),
        max_slope_move.to_degrees()
    );
    if tips {
        assert!(
            tilted >= 10,
            "{name}: the push did not tip the robot ({tilted} cycles above 1 deg)"
        );
    }
    assert!(
        max_slope_move < 0.5f64.to_radians(),
        "{name}: the slope estimate moved {} deg",
        max_slope_move.to_degrees()
    );
}

fn push(force_n: f64, direction_deg: f64) -> Push {
    Push {
        force_n,
        duration_s: 0.15,
        height_m: 0.9,
        direction_deg,
        start_s: 1.0,
        ramp_s: 0.0,
    }
}

#[test]
fn a_forward_push_onto_the_front_edge_is_tracked_as_tilt_not_slope() {
    // 60 N for 0.15 s at 0.9 m: 7.7 deg onto the front edge, WheelB lifted.
    check_push("forward 60 N", push(60.0, 0.0), true);
}

#[test]
fn sideways_pushes_onto_a_side_edge_are_tracked_as_tilt_not_slope() {
    // 60 N to the left: 2.1 deg onto FL-B with WheelFR lifted; to the right the mirror.
    check_push("left 60 N", push(60.0, 90.0), true);
    check_push("right 60 N", push(60.0, -90.0), true);
}

#[test]
fn a_backward_push_that_does_not_tip_is_not_taken_for_slope() {
    // The balanced robot takes 80 N backward without tilting (0.07 deg): the
    // push's acceleration reaches the accelerometer with no rotation to freeze
    // the slope on.
    check_push("backward 80 N", push(80.0, 180.0), false);
}

#[test]
fn pushes_that_make_the_rims_slide_are_tracked_the_same() {
    // The plant whose friction-limited wheels slide and whose encoders read
    // their rims (`SimSettings::wheel_rim_slides`, as a real robot's and
    // other engines' wheels do): under the 80 N backward push the rims slide
    // by up to 0.26 m/s, so the odometry under-reads the base's acceleration
    // and the accelerometer less it looks like a lean of several degrees
    // with no rotation on the gyro. The innovation gate
    // (`observer.accelerometer_innovation_gate_rad`) keeps it out of the
    // attitude: without it the slope estimate moves by 1.27 deg here.
    let sliding = SimSettings {
        wheel_rim_slides: true,
        ..SimSettings::default()
    };
    check_push_on(
        "backward 80 N, sliding rims",
        push(80.0, 180.0),
        false,
        sliding.clone(),
    );
    check_push_on(
        "forward 60 N, sliding rims",
        push(60.0, 0.0),
        true,
        sliding.clone(),
    );
    check_push_on("left 60 N, sliding rims", push(60.0, 90.0), true, sliding);
}
