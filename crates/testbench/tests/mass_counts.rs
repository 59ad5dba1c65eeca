//! The standard course with one, two and three point masses (issue 22, "n
//! masses in the closed loop"; the table of docs/model.md is
//! `cargo run -p omnimpc-testbench --release --example masses`): every model
//! drives the course on the simulator without a lifted wheel, tracking as
//! the two-mass default does; the one-mass controller holds the reference
//! posture, the others lean the upper body.

use omnimpc_controller::{Config, Course};
use omnimpc_model::{MassModel, RobotModel, RobotSettings};
use omnimpc_testbench::horizon_study::{CourseAtHorizon, course_study};

fn run(robot: RobotSettings) -> CourseAtHorizon {
    let config = Config {
        robot,
        ..Config::default()
    };
    let steps = config.mpc.horizon.steps;
    course_study(&config, &Course::standard(), steps).expect("course")
}

#[test]
fn one_two_and_three_masses_drive_the_standard_course() {
    let one = run(RobotSettings {
        mass_model: MassModel::One,
        ..RobotSettings::default()
    });
    let two = run(RobotSettings::default());
    let three = run(RobotSettings::pepper_three_masses());
    for (name, r) in [("one", &one), ("two", &two), ("three", &three)] {
        let s = &r.summary;
        assert!(!s.fallen && s.wheels_lifted == 0, "{name}: {s:?}");
        assert_eq!(s.fault_cycles, 0, "{name}: cycles without a fresh plan");
        // Measured 0.0567, 0.0559, 0.0559 m.
        assert!(
            s.min_cop_margin_m > 0.05,
            "{name}: true CoP margin {}",
            s.min_cop_margin_m
        );
        // Measured 0.01932, 0.01933, 0.01935 m/s: the course's tracking is
        // set by the acceleration limit, not by the mass model.
        let ratio = s.tracking_rms_m_s / two.summary.tracking_rms_m_s;
        assert!(
            (ratio - 1.0).abs() < 0.02,
            "{name}: tracking {ratio} of the two masses'"
        );
        // The one-mass controller holds the reference posture: the true
        // mean `c - b` within 2 mm of it (measured 1.0 mm, the servos' sag).
        if name == "one" {
            let posture = RobotModel::pepper().unwrap().leg.body_offset(&[0.0; 3]).0;
            let m = s.mean_body_offset_base_m;
            assert!((m[0] - posture[0]).hypot(m[1] - posture[1]) < 2e-3, "{m:?}");
        }
    }
    // Each model plans its own motion: the runs differ (from the fourth
    // significant digit of the tracking and the margin on).
    assert_ne!(one.summary, two.summary);
    assert_ne!(three.summary, two.summary);
}
