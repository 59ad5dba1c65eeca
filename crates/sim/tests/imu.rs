//! The base IMU: specific force and angular rate in the base frame.

use omnimpc_hw_interface::{CommandFrame, RobotDriver};
use omnimpc_sim::{PepperSim, Push, SimSettings};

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
    // The gyro reads the pose's rotation over the last physics step; in a
    // steady turn that is the solver's angular velocity too.
    assert!(
        (frame.imu_gyroscope_rad_s[2] - truth.base_angular_velocity_rad_s[2]).abs() < 1e-3,
        "{:?} vs {:?}",
        frame.imu_gyroscope_rad_s,
        truth.base_angular_velocity_rad_s
    );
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

/// Rotate `v` by the rotation vector `w` (Rodrigues).
fn rotate_by(v: [f64; 3], w: [f64; 3]) -> [f64; 3] {
    let angle = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    if angle < 1e-15 {
        return v;
    }
    let k = [w[0] / angle, w[1] / angle, w[2] / angle];
    let (s, c) = angle.sin_cos();
    let kxv = [
        k[1] * v[2] - k[2] * v[1],
        k[2] * v[0] - k[0] * v[2],
        k[0] * v[1] - k[1] * v[0],
    ];
    let kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
    [0, 1, 2].map(|i| v[i] * c + kxv[i] * s + k[i] * kv * (1.0 - c))
}

#[test]
fn the_gyro_integrates_to_the_attitude_through_a_tip_and_a_landing() {
    // 40 N for 0.15 s at 0.9 m, no controller: the robot tips onto its front
    // edge by a few degrees and falls back onto its wheels (contacts making and
    // breaking). The world's up direction, carried in the base frame by the
    // gyro alone (trapezoidal rate, 10 ms), must give the true tilt: a gyro
    // reading the solver's angular velocity instead missed the contact
    // corrections (0.2-0.45 deg over such a push).
    let settings = SimSettings {
        pushes: vec![Push {
            force_n: 40.0,
            duration_s: 0.15,
            height_m: 0.9,
            direction_deg: 0.0,
            start_s: 0.3,
            ramp_s: 0.0,
        }],
        ..SimSettings::default()
    };
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    for _ in 0..20 {
        sim.write_commands(&CommandFrame::default()).unwrap();
    }
    // Start from the true attitude (pitch, roll of the ZYX angles): up in the
    // base frame is R^T z = (-sin p, sin r cos p, cos r cos p).
    let t0 = sim.ground_truth();
    let (p, r) = (t0.base_pitch_rad, t0.base_roll_rad);
    let mut up = [-p.sin(), r.sin() * p.cos(), r.cos() * p.cos()];
    let start_error = (up[2].acos() - t0.tilt_rad).abs();
    let mut last = sim.read_sensors().unwrap().imu_gyroscope_rad_s;
    let (mut worst, mut max_tilt): (f64, f64) = (0.0, 0.0);
    for _ in 0..150 {
        sim.write_commands(&CommandFrame::default()).unwrap();
        let w = sim.read_sensors().unwrap().imu_gyroscope_rad_s;
        let mean = [0, 1, 2].map(|i| -0.5 * (w[i] + last[i]) * 0.01);
        last = w;
        up = rotate_by(up, mean);
        let truth = sim.ground_truth().tilt_rad;
        max_tilt = max_tilt.max(truth);
        worst = worst.max((up[2].clamp(-1.0, 1.0).acos() - truth).abs());
    }
    println!(
        "true tilt up to {:.3} deg; gyro-integrated tilt off by {:.4} deg at most (start {:.4} deg)",
        max_tilt.to_degrees(),
        worst.to_degrees(),
        start_error.to_degrees()
    );
    assert!(
        max_tilt > 1.5f64.to_radians(),
        "the push did not tip the robot"
    );
    assert!(!sim.ground_truth().fallen);
    assert!(worst < 0.05f64.to_radians(), "{} deg", worst.to_degrees());
}
