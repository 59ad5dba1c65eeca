//! A slope that changes along the path (thesis V.4): the robot drives from
//! flat ground onto a 5° uphill slope over a 1.5 m ramp (`SimSettings::
//! slope_ramps`). Judged on the simulator's ground truth: the observer's
//! slope estimate must be within 0.3° of the true slope 2 s after the base
//! left the ramp (issue 6's figure), and never further from the truth than
//! the slow slope filter alone would be (a first-order lag of the true slope
//! with `slope_time_constant_s`; the fast filter only shortens it while the
//! base stands quietly on three wheels).

use omnimpc_controller::{Config, Course};
use omnimpc_sim::{SimSettings, SlopeRamp};
use omnimpc_testbench::closed_loop::{CourseRun, run_course_observed};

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
    // Largest excess of the estimate's error over the slow lag's, and when.
    let mut worst = (0.0f64, 0.0f64);
    // When the base reached the ramp's end (the full 5°), and the largest
    // error from 2 s after that on.
    let mut on_slope_since_s: Option<f64> = None;
    let mut settled_error = 0.0f64;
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
            let truth_rad = pitch_deg.to_radians();
            let excess = (estimate - truth_rad).abs() - (lag_rad - truth_rad).abs();
            if excess > worst.0 {
                worst = (excess, t);
            }
            if (pitch_deg - 5.0).abs() < 1e-9 {
                let since = *on_slope_since_s.get_or_insert(t);
                if t >= since + 2.0 {
                    settled_error = settled_error.max((estimate - truth_rad).abs());
                }
            }
            final_slope = (estimate.to_degrees(), pitch_deg);
        },
    )
    .expect("closed-loop run");
    println!(
        "{summary:#?}\nerror beyond the slow lag's at most {:.3} deg (at {:.2} s); on the \
         full slope from {on_slope_since_s:?} s, error from 2 s later on at most {:.3} deg; \
         final estimate {:.2} deg (truth {:.2} deg)",
        worst.0.to_degrees(),
        worst.1,
        settled_error.to_degrees(),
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
    // Never worse than the slow filter alone, and learnt within 2 s of
    // reaching the slope.
    assert!(
        worst.0 < 0.1f64.to_radians(),
        "slope estimate {:.3} deg further from the truth than the slow lag",
        worst.0.to_degrees()
    );
    let since = on_slope_since_s.expect("the base reached the full slope");
    assert!(since < 10.0, "the full slope only at {since} s");
    assert!(
        settled_error < 0.3f64.to_radians(),
        "slope estimate {:.3} deg off 2 s after reaching the slope",
        settled_error.to_degrees()
    );
}
