//! Wheel speeds from docs/math.md §11's map achieve the base twist.

use omnimpc_hw_interface::CommandFrame;
use omnimpc_sim::scenario::pepper_wheel_speeds_rad_s;
use omnimpc_sim::{PepperSim, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

/// Ramp to the twist over 1 s, hold, and average the true twist over the last 0.5 s of 2.5 s.
fn achieved_twist(twist: [f64; 3]) -> [f64; 3] {
    let mut sim = PepperSim::from_urdf_file(URDF, SimSettings::default()).unwrap();
    let mut sum = [0.0; 3];
    let mut count = 0.0;
    while sim.time_s() < 2.5 {
        let ramp = sim.time_s().min(1.0);
        let wheels = pepper_wheel_speeds_rad_s(ramp * twist[0], ramp * twist[1], ramp * twist[2]);
        sim.step(&CommandFrame {
            wheel_speed_targets_rad_s: wheels,
            ..CommandFrame::default()
        })
        .unwrap();
        let truth = sim.ground_truth();
        assert!(
            truth.wheels_touching.iter().all(|t| *t),
            "lifted at {}",
            truth.time_s
        );
        if truth.time_s > 2.0 {
            for k in 0..3 {
                sum[k] += truth.base_twist_in_heading[k];
            }
            count += 1.0;
        }
    }
    sum.map(|s| s / count)
}

fn check(twist: [f64; 3]) {
    let got = achieved_twist(twist);
    eprintln!("twist {twist:?} achieved {got:?}");
    let scale = twist.iter().map(|v| v.abs()).fold(0.0, f64::max);
    for k in 0..3 {
        let tolerance = 0.02
            * if twist[k] != 0.0 {
                twist[k].abs()
            } else {
                scale
            };
        assert!(
            (got[k] - twist[k]).abs() <= tolerance,
            "axis {k}: got {got:?} for {twist:?}"
        );
    }
}

#[test]
fn forward_0_3_m_s() {
    check([0.3, 0.0, 0.0]);
}

#[test]
fn left_0_2_m_s() {
    check([0.0, 0.2, 0.0]);
}

#[test]
fn turn_0_8_rad_s() {
    check([0.0, 0.0, 0.8]);
}

#[test]
fn combined_twist() {
    check([0.2, -0.1, 0.5]);
}
