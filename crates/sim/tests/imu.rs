//! The base IMU: specific force and angular rate in the base frame.

use omnimpc_hw_interface::{CommandFrame, RobotDriver};
use omnimpc_sim::{PepperSim, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

fn imu_at_rest(pitch_deg: f64, roll_deg: f64) -> ([f64; 3], [f64; 3]) {
    let settings = SimSettings {
        slope_pitch_deg: pitch_deg,
        slope_roll_deg: roll_deg,
        ..SimSettings::default()
    };
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    for _ in 0..100 {
        sim.write_commands(&CommandFrame::default()).unwrap();
    }
    let frame = sim.read_sensors().unwrap();
    (frame.imu_accelerometer_m_s2, frame.imu_gyroscope_rad_s)
}

#[test]
fn flat_ground_reads_plus_g_on_z() {
    let (a, w) = imu_at_rest(0.0, 0.0);
    assert!(a[0].abs() < 0.02 && a[1].abs() < 0.02, "{a:?}");
    assert!((a[2] - 9.81).abs() < 0.02, "{a:?}");
    assert!(w.iter().all(|v| v.abs() < 1e-3), "{w:?}");
}

#[test]
fn accelerometer_reads_a_5_degree_slope_within_0_2_degree() {
    let (a, _) = imu_at_rest(5.0, 0.0);
    let pitch_deg = a[0].atan2(a[2]).to_degrees();
    assert!(
        (pitch_deg - 5.0).abs() < 0.2,
        "pitch {pitch_deg}° from {a:?}"
    );
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    assert!((norm - 9.81).abs() < 0.02, "{a:?}");
}

#[test]
fn accelerometer_reads_a_sideways_slope_within_0_2_degree() {
    let (a, _) = imu_at_rest(0.0, 4.0);
    let roll_deg = a[1].atan2(a[2]).to_degrees();
    assert!((roll_deg - 4.0).abs() < 0.2, "roll {roll_deg}° from {a:?}");
}

#[test]
fn gyroscope_reads_the_turn_rate() {
    let mut sim = PepperSim::from_urdf_file(URDF, SimSettings::default()).unwrap();
    let wheels = omnimpc_sim::scenario::pepper_wheel_speeds_rad_s(0.0, 0.0, 0.5);
    for _ in 0..150 {
        sim.write_commands(&CommandFrame {
            wheel_speed_targets_rad_s: wheels,
            ..CommandFrame::default()
        })
        .unwrap();
    }
    let frame = sim.read_sensors().unwrap();
    let truth = sim.ground_truth();
    assert!((frame.imu_gyroscope_rad_s[2] - truth.base_angular_velocity_rad_s[2]).abs() < 1e-9);
    assert!(
        (frame.imu_gyroscope_rad_s[2] - 0.5).abs() < 0.02,
        "{:?}",
        frame.imu_gyroscope_rad_s
    );
    // Turning in place: the IMU near the centre sees little horizontal force.
    assert!(
        frame.imu_accelerometer_m_s2[0].abs() < 0.1,
        "{:?}",
        frame.imu_accelerometer_m_s2
    );
}
