//! Standing still with zero wheel speeds: no drift, no wheel lift, flat and on a slope.

use omnimpc_hw_interface::CommandFrame;
use omnimpc_sim::{PepperSim, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

fn stand(settings: SimSettings, seconds: f64) -> (f64, bool) {
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    let start = sim.ground_truth().base_position_m;
    let mut lifted = false;
    let mut max_drift: f64 = 0.0;
    let cycles = (seconds / 0.01).round() as usize;
    for _ in 0..cycles {
        sim.step(&CommandFrame::default()).unwrap();
        let truth = sim.ground_truth();
        lifted |= truth.wheels_touching.iter().any(|t| !t);
        let dx = truth.base_position_m[0] - start[0];
        let dy = truth.base_position_m[1] - start[1];
        max_drift = max_drift.max(dx.hypot(dy));
        assert!(!truth.fallen, "fell at t = {}", truth.time_s);
    }
    (max_drift, lifted)
}

#[test]
fn standing_on_flat_ground_for_5_s_drifts_less_than_5_mm() {
    let (drift, lifted) = stand(SimSettings::default(), 5.0);
    assert!(drift < 0.005, "drift {drift} m");
    assert!(!lifted, "a wheel lifted");
}

#[test]
fn standing_on_a_5_degree_slope_for_5_s_drifts_less_than_5_mm() {
    let settings = SimSettings {
        slope_pitch_deg: 5.0,
        ..SimSettings::default()
    };
    let (drift, lifted) = stand(settings, 5.0);
    assert!(drift < 0.005, "drift {drift} m");
    assert!(!lifted, "a wheel lifted");
}

#[test]
fn standing_on_a_sideways_5_degree_slope_holds_too() {
    let settings = SimSettings {
        slope_roll_deg: 5.0,
        ..SimSettings::default()
    };
    let (drift, lifted) = stand(settings, 2.0);
    assert!(drift < 0.005, "drift {drift} m");
    assert!(!lifted, "a wheel lifted");
}

#[test]
fn without_wheel_servo_the_robot_slides_down_the_slope() {
    // The omni wheels' rollers are free: only the drive holds the robot. With
    // the drive's gains at zero it slides at about g sin(5°) = 0.855 m/s².
    let settings = SimSettings {
        slope_pitch_deg: 5.0,
        wheel_servo_stiffness_n_m: 0.0,
        wheel_servo_damping_n_s_m: 0.0,
        ..SimSettings::default()
    };
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    for _ in 0..50 {
        sim.step(&CommandFrame::default()).unwrap();
    }
    let x = sim.ground_truth().base_position_m[0];
    let expected = -0.5 * 9.81 * 5f64.to_radians().sin() * 0.5 * 0.5;
    assert!(
        (x - expected).abs() < 0.05 * expected.abs(),
        "x {x} vs {expected}"
    );
}
