//! The uncontrolled robot (legs holding zero, wheels at zero speed) under pushes.

use omnimpc_hw_interface::CommandFrame;
use omnimpc_sim::{PepperSim, Push, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

/// The simulated robot with one forward push at 0.9 m from 0.2 s.
fn pushed_robot(force_n: f64, duration_s: f64) -> PepperSim {
    let settings = SimSettings {
        pushes: vec![Push {
            force_n,
            duration_s,
            height_m: 0.9,
            direction_deg: 0.0,
            start_s: 0.2,
            ramp_s: 0.0,
        }],
        ..SimSettings::default()
    };
    PepperSim::from_urdf_file(URDF, settings).unwrap()
}

fn pushed(force_n: f64, duration_s: f64, seconds: f64) -> (bool, f64) {
    let mut sim = pushed_robot(force_n, duration_s);
    let mut max_tilt: f64 = 0.0;
    while sim.time_s() < seconds {
        sim.step(&CommandFrame::default()).unwrap();
        let truth = sim.ground_truth();
        max_tilt = max_tilt.max(truth.tilt_rad);
        if truth.fallen {
            return (true, max_tilt);
        }
    }
    (false, max_tilt)
}

#[test]
fn an_80_n_push_for_0_2_s_at_0_9_m_makes_the_uncontrolled_robot_fall() {
    let (fallen, max_tilt) = pushed(80.0, 0.2, 3.0);
    assert!(fallen, "max tilt {}°", max_tilt.to_degrees());
}

#[test]
fn a_short_light_push_tilts_a_little_and_the_robot_lands_back() {
    let (fallen, max_tilt) = pushed(40.0, 0.1, 2.0);
    assert!(!fallen);
    assert!(
        max_tilt.to_degrees() > 0.1 && max_tilt.to_degrees() < 10.0,
        "{}",
        max_tilt.to_degrees()
    );
}

#[test]
fn a_fallen_robot_comes_to_rest_on_the_ground() {
    let mut sim = pushed_robot(80.0, 0.2);
    while sim.time_s() < 4.0 {
        sim.step(&CommandFrame::default()).unwrap();
    }
    let truth = sim.ground_truth();
    assert!(truth.fallen);
    // Lying down: the CoM is far below its standing height (0.41 m) and the
    // robot is still (no energy gained from the contacts).
    assert!(truth.com_m[2] < 0.3, "CoM height {}", truth.com_m[2]);
    let v = truth.base_velocity_m_s;
    let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    assert!(speed < 0.1, "still moving at {speed} m/s");
}
