//! A slope that changes along the path (thesis V.4): the robot drives from
//! flat ground onto a 5° uphill slope over a 1.5 m ramp (`SimSettings::
//! slope_ramps`). Judged on the simulator's ground truth; the observer's
//! slope estimate is compared with the filter it is designed to be (a
//! first-order lag of the true slope with `slope_time_constant_s`, the
//! gyroscope carrying the base's rotation onto the ramp).

use omnimpc_controller::{Config, Course};
use omnimpc_sim::{SimSettings, SlopeRamp};
use xtask::closed_loop::{CourseRun, run_course_observed};

#[test]
fn driving_from_flat_ground_onto_a_5_degree_slope() {
    let config = Config::default();
    let sim = SimSettings {
        slope_ramps: vec![SlopeRamp {
            start_x_m: 0.8,
            length_m: 1.5,
            pitch_change_deg: 5.0,
            roll_change_deg: 0.0,
        }],
        ..SimSettings::default()
    };
    let tau_s = config.observer.slope_time_constant_s;
    let dt_s = sim.control_period_ns as f64 * 1e-9;
    let k = 1.0 - (-dt_s / tau_s).exp();
    let mut lag_rad = 0.0;
    let mut worst = (0.0f64, 0.0f64);
    let mut final_slope = (0.0, 0.0);
    let mut true_slope_deg = 0.0;
    let sim_for_truth = sim.clone();
    let summary = run_course_observed(
        &CourseRun {
            config,
            sim,
            course: Course::step(0.3, 0.0, 0.5, 12.0),
        },
        None,
        |t, controller, truth| {
            let (pitch_deg, _) = sim_for_truth.slope_at_deg(truth.base_position_m[0]);
            true_slope_deg = pitch_deg;
            lag_rad += k * (pitch_deg.to_radians() - lag_rad);
            let estimate = controller.estimate().slope.inclination_rad;
            let deviation = (estimate - lag_rad).abs();
            if deviation > worst.0 {
                worst = (deviation, t);
            }
            final_slope = (estimate.to_degrees(), pitch_deg);
        },
    )
    .expect("closed-loop run");
    println!(
        "{summary:#?}\nworst deviation from the first-order lag {:.3} deg at {:.2} s; \
         final estimate {:.2} deg (truth {:.2} deg)",
        worst.0.to_degrees(),
        worst.1,
        final_slope.0,
        final_slope.1
    );
    // It really drove onto the slope.
    assert!(
        (true_slope_deg - 5.0).abs() < 1e-9,
        "ended on {true_slope_deg} deg"
    );
    assert!(!summary.fallen);
    assert_eq!(
        summary.wheels_lifted, 0,
        "{:?}",
        summary.wheels_lifted_names
    );
    assert!(
        summary.min_cop_margin_m > 0.0,
        "{}",
        summary.min_cop_margin_m
    );
    assert!(
        summary.tracking_rms_m_s < 0.03,
        "tracking RMS {}",
        summary.tracking_rms_m_s
    );
    // The estimate is the designed slow filter of the true slope.
    assert!(
        worst.0 < 0.3f64.to_radians(),
        "slope estimate {:.3} deg off the designed lag",
        worst.0.to_degrees()
    );
}
