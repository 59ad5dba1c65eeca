//! The wheel/ground knobs of the plant variants (roller friction, a compliant
//! tyre) act as their settings say, and are off by default.

use omnimpc_hw_interface::CommandFrame;
use omnimpc_sim::scenario::pepper_wheel_speeds_rad_s;
use omnimpc_sim::{GroundTruth, PepperSim, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

/// Drive forward at 0.3 m/s (from the first cycle) for `until_s`; the truth after each cycle.
fn drive(settings: SimSettings, until_s: f64) -> Vec<GroundTruth> {
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    let wheels = pepper_wheel_speeds_rad_s(0.3, 0.0, 0.0);
    let mut truths = Vec::new();
    while sim.time_s() < until_s {
        sim.step(&CommandFrame {
            wheel_speed_targets_rad_s: wheels,
            ..CommandFrame::default()
        })
        .unwrap();
        truths.push(sim.ground_truth());
    }
    truths
}

fn total_traction(t: &GroundTruth) -> f64 {
    t.wheel_traction_forces_n.iter().map(|f| f.abs()).sum()
}

#[test]
fn a_compliant_tyre_delays_the_traction() {
    let rigid = drive(SimSettings::default(), 0.02);
    let tyre = drive(
        SimSettings {
            wheel_tyre_relaxation_s: 0.05,
            ..SimSettings::default()
        },
        0.02,
    );
    // The first cycle (10 steps of 1 ms): a 50 ms lag passes at most
    // 1 - (50/51)^10 = 18 % of the drive's force.
    let (r, t) = (total_traction(&rigid[0]), total_traction(&tyre[0]));
    assert!(r > 1.0, "the rigid drive pulls: {r} N");
    assert!(t < 0.3 * r, "tyre {t} N against rigid {r} N");
}

#[test]
fn roller_friction_costs_traction_at_steady_speed() {
    // Driving forward, the wheels whose drive direction is not along x
    // slide sideways on their rollers, so holding the speed against the
    // rollers' resistance needs more traction.
    let free = drive(SimSettings::default(), 2.0);
    let rough = drive(
        SimSettings {
            wheel_roller_friction_n_s_m: 100.0,
            ..SimSettings::default()
        },
        2.0,
    );
    let (f, r) = (free.last().unwrap(), rough.last().unwrap());
    assert!(
        (r.base_velocity_m_s[0] - 0.3).abs() < 0.03,
        "{:?}",
        r.base_velocity_m_s
    );
    assert!(
        total_traction(r) > total_traction(f) + 20.0,
        "rough {} N, free {} N",
        total_traction(r),
        total_traction(f)
    );
}
