//! The model's passive recovery limit (`omnimpc_model::RecoveryLimit`,
//! wheels held, joints stiff) checked against the simulator.
//!
//! The simulator's wheels are spheres of the wheel radius (0.07 m): when the
//! robot tips, they roll about the pivot line, which moves the contact
//! outwards and makes the robot a little more stable than a sharp contact at
//! the wheels' ground points (the model's default). The model with
//! `wheel_rolling_radius_m = 0.07` matches the simulator within 1 % for a
//! push along the edge's normal (forward); pushes at an angle to the edge's
//! normal also load the grounded wheels unevenly along the edge (the model is
//! planar), and the simulator stands up to 16 % more there (45°, where the
//! push's component along the front edge moves the CoP to the front-left
//! wheel). Over the back wheel (180°) the simulated robot slides back while
//! rocking between the two rear edges; the model's weakest pivot there (a
//! rear edge, pinned) stands 11 % more than the simulator.
//!
//! `cargo test --release -p omnimpc-sim --test recovery_limit_vs_sim -- --nocapture`
//! prints the figures.

use omnimpc_hw_interface::CommandFrame;
use omnimpc_model::{BaseMotion, RecoveryLimit, RecoveryLimitSettings, RobotModel};
use omnimpc_sim::scenario::pepper_wheel_speeds_rad_s;
use omnimpc_sim::{PepperSim, Push, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");
const PUSH_START_S: f64 = 0.5;
/// The simulator's wheel radius, m.
const WHEEL_RADIUS_M: f64 = 0.07;

/// What the plant did after a push of `impulse_n_s` over 0.15 s at 0.9 m.
#[derive(Debug)]
struct Outcome {
    lifted: bool,
    fallen: bool,
    max_tilt_deg: f64,
    hull_touched: bool,
    three_wheels_at_end: bool,
}

fn push(direction_deg: f64, impulse_n_s: f64) -> Outcome {
    push_and_drive(direction_deg, impulse_n_s, None)
}

/// A forward base motion from the push's start: the wheel speed command
/// ramped at `(acceleration, speed)` (m/s², m/s) to the speed and held.
type Drive = Option<(f64, f64)>;

fn push_and_drive(direction_deg: f64, impulse_n_s: f64, drive: Drive) -> Outcome {
    let settings = SimSettings {
        pushes: vec![Push {
            force_n: impulse_n_s / 0.15,
            duration_s: 0.15,
            height_m: 0.9,
            direction_deg,
            start_s: PUSH_START_S,
            ramp_s: 0.0,
        }],
        ..SimSettings::default()
    };
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    let mut outcome = Outcome {
        lifted: false,
        fallen: false,
        max_tilt_deg: 0.0,
        hull_touched: false,
        three_wheels_at_end: false,
    };
    // Without a drive: wheels held at zero speed, legs held at zero, the passive robot.
    while sim.time_s() < PUSH_START_S + 3.0 {
        let speed = drive.map_or(0.0, |(a, v)| {
            // The command of the cycle that ends at the next control instant.
            (a * (sim.time_s() - PUSH_START_S + 0.01)).clamp(0.0, v)
        });
        sim.step(&CommandFrame {
            wheel_speed_targets_rad_s: pepper_wheel_speeds_rad_s(speed, 0.0, 0.0),
            ..CommandFrame::default()
        })
        .unwrap();
        let truth = sim.ground_truth();
        outcome.lifted |= truth.time_s > PUSH_START_S && !truth.wheels_touching.iter().all(|&w| w);
        outcome.max_tilt_deg = outcome.max_tilt_deg.max(truth.tilt_rad.to_degrees());
        outcome.hull_touched |= truth.hull_touching_ground;
        if truth.fallen {
            outcome.fallen = true;
            return outcome;
        }
        outcome.three_wheels_at_end = truth.wheels_touching.iter().all(|&w| w);
    }
    outcome
}

/// The model's passive limit with the wheels rolling on `rolling_radius_m`.
fn model_passive_limit(direction_deg: f64, rolling_radius_m: f64) -> f64 {
    let robot = RobotModel::pepper().unwrap();
    let settings = RecoveryLimitSettings {
        wheel_rolling_radius_m: rolling_radius_m,
        ..RecoveryLimitSettings::default()
    };
    let limit = RecoveryLimit::new(&robot, &settings).unwrap();
    limit.limit_n_s(direction_deg, BaseMotion::Held).unwrap()
}

/// The simulator's passive limit by bisection between `lo` (stands) and `hi` (falls).
fn simulated_passive_limit(direction_deg: f64, lo: f64, hi: f64, tolerance: f64) -> f64 {
    simulated_limit(direction_deg, None, lo, hi, tolerance)
}

/// The simulator's limit with `drive`, by bisection between `lo` (stands) and `hi` (falls).
fn simulated_limit(
    direction_deg: f64,
    drive: Drive,
    mut lo: f64,
    mut hi: f64,
    tolerance: f64,
) -> f64 {
    let fallen = |j: f64| push_and_drive(direction_deg, j, drive).fallen;
    assert!(
        !fallen(lo) && fallen(hi),
        "{direction_deg}°: [{lo}, {hi}] N s is no bracket"
    );
    while hi - lo > tolerance {
        let mid = 0.5 * (lo + hi);
        if fallen(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

fn assert_bracket(direction_deg: f64, j: f64) {
    let below = push(direction_deg, 0.9 * j);
    let above = push(direction_deg, 1.1 * j);
    eprintln!("{direction_deg}°: model passive limit {j:.2} N s; 0.9×: {below:?}; 1.1×: {above:?}");
    assert!(
        below.lifted && !below.fallen && below.three_wheels_at_end,
        "{direction_deg}°: 0.9 × {j:.2} N s should tip and land back: {below:?}"
    );
    assert!(
        above.fallen && !above.hull_touched,
        "{direction_deg}°: 1.1 × {j:.2} N s should fall over the tilt: {above:?}"
    );
}

#[test]
fn a_forward_push_at_0_9_of_the_passive_limit_lands_and_at_1_1_falls() {
    // Both the rolling-wheel model and the default sharp contact (6 % lower).
    assert_bracket(0.0, model_passive_limit(0.0, WHEEL_RADIUS_M));
    assert_bracket(0.0, model_passive_limit(0.0, 0.0));
}

#[test]
fn the_simulated_passive_limit_is_within_its_band_in_every_direction() {
    // (direction, band below, band above the rolling-wheel model), fractions.
    let cases = [
        (0.0, 0.02, 0.02),
        (90.0, 0.0, 0.15),
        (135.0, 0.0, 0.08),
        (45.0, 0.0, 0.20),
        (180.0, 0.15, 0.0),
    ];
    for (direction, below, above) in cases {
        let model = model_passive_limit(direction, WHEEL_RADIUS_M);
        let sim = simulated_passive_limit(direction, 0.8 * model, 1.3 * model, 0.05);
        let ratio = sim / model;
        eprintln!(
            "{direction:>5.0}°: model {model:.2} N s, simulator {sim:.2} N s ({:+.1} %)",
            100.0 * (ratio - 1.0)
        );
        assert!(
            ratio >= 1.0 - below && ratio <= 1.0 + above,
            "{direction}°: simulator {sim:.2} N s against the model's {model:.2} N s"
        );
    }
}

#[test]
fn the_base_motion_limit_matches_the_simulator_driven_by_the_same_motion() {
    // The model's extreme forward motion: the base acceleration limit, then
    // coasting at the wheel speed limit (0.50 m/s along the front edge's
    // normal, 6.28 rad/s on the two front wheels), from the push's start.
    let robot = RobotModel::pepper().unwrap();
    for acceleration in [2.0, 4.0] {
        let settings = RecoveryLimitSettings {
            base_acceleration_m_s2: acceleration,
            ..RecoveryLimitSettings::default()
        };
        let limit = RecoveryLimit::new(&robot, &settings).unwrap();
        let model = limit.limit_n_s(0.0, BaseMotion::Extreme).unwrap();
        let speed = limit.tip_axis(0.0).unwrap().speed_limit_m_s;
        let drive = Some((acceleration, speed));
        let sim = simulated_limit(0.0, drive, 0.8 * model, 1.2 * model, 0.05);
        let ratio = sim / model;
        eprintln!(
            "{acceleration} m/s²: model {model:.2} N s, simulator {sim:.2} N s ({:+.1} %)",
            100.0 * (ratio - 1.0)
        );
        assert!(
            (ratio - 1.0).abs() < 0.03,
            "{acceleration} m/s²: simulator {sim:.2} N s, model {model:.2} N s"
        );
    }
}
