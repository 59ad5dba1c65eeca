//! Sensor latency, noise, backlash and the wheel speed readings.

use omnimpc_hw_interface::{CommandFrame, RobotDriver, SensorFrame};
use omnimpc_sim::{PepperSim, SensorNoise, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

fn frames(settings: SimSettings, cycles: usize) -> Vec<SensorFrame> {
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    let mut out = Vec::new();
    for k in 0..cycles {
        out.push(sim.read_sensors().unwrap());
        let w = if k > 10 { 2.0 } else { 0.0 };
        sim.write_commands(&CommandFrame {
            wheel_speed_targets_rad_s: [w, -w, 0.0],
            ..CommandFrame::default()
        })
        .unwrap();
    }
    out
}

#[test]
fn latency_delays_frames_by_whole_cycles() {
    let plain = frames(SimSettings::default(), 60);
    let late = frames(
        SimSettings {
            sensor_latency_ns: 30_000_000,
            ..SimSettings::default()
        },
        60,
    );
    for k in 3..60 {
        assert_eq!(late[k], plain[k - 3], "cycle {k}");
    }
}

#[test]
fn noise_has_the_configured_standard_deviation() {
    let settings = SimSettings {
        noise: SensorNoise {
            gyroscope_rad_s: 0.02,
            ..SensorNoise::default()
        },
        ..SimSettings::default()
    };
    let noisy = frames(settings, 400);
    let clean = frames(SimSettings::default(), 400);
    let diffs: Vec<f64> = noisy
        .iter()
        .zip(&clean)
        .flat_map(|(n, c)| (0..3).map(move |a| n.imu_gyroscope_rad_s[a] - c.imu_gyroscope_rad_s[a]))
        .collect();
    let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
    let var = diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / diffs.len() as f64;
    assert!(mean.abs() < 0.003, "{mean}");
    assert!((var.sqrt() - 0.02).abs() < 0.002, "{}", var.sqrt());
}

#[test]
fn backlash_lets_gravity_pull_the_knee_to_the_edge_of_the_dead_band() {
    // The upper body's CoM is ahead of the knee: gravity pulls KneePitch
    // negative (forward) by stiffness deflection + half the dead band.
    let stiff = frames(SimSettings::default(), 100);
    let loose = frames(
        SimSettings {
            leg_backlash_rad: 0.02,
            ..SimSettings::default()
        },
        100,
    );
    let sag = stiff[99].leg_joint_positions_rad[0];
    assert!(sag < 0.0 && sag > -0.005, "{sag}");
    let with_backlash = loose[99].leg_joint_positions_rad[0];
    assert!(
        (with_backlash - (sag - 0.01)).abs() < 1e-3,
        "{with_backlash} vs {sag}"
    );
}

#[test]
fn wheel_speed_readings_follow_the_urdf_sign() {
    // FL +2, FR -2 rad/s drives forward; the readings settle at the commands.
    let f = frames(SimSettings::default(), 150);
    let last = f[149].wheel_speeds_rad_s;
    assert!(
        (last[0] - 2.0).abs() < 0.02 && (last[1] + 2.0).abs() < 0.02 && last[2].abs() < 0.02,
        "{last:?}"
    );
}

#[test]
fn commands_are_clamped_to_the_wheel_speed_limit() {
    let mut sim = PepperSim::from_urdf_file(
        URDF,
        SimSettings {
            wheel_speed_limit_rad_s: 1.0,
            ..SimSettings::default()
        },
    )
    .unwrap();
    for _ in 0..150 {
        sim.write_commands(&CommandFrame {
            wheel_speed_targets_rad_s: [5.0, -5.0, 0.0],
            ..CommandFrame::default()
        })
        .unwrap();
    }
    let w = sim.read_sensors().unwrap().wheel_speeds_rad_s;
    assert!(
        (w[0] - 1.0).abs() < 0.02 && (w[1] + 1.0).abs() < 0.02,
        "{w:?}"
    );
}

#[test]
fn non_finite_commands_are_rejected_with_the_field_name() {
    let mut sim = PepperSim::from_urdf_file(URDF, SimSettings::default()).unwrap();
    let err = sim
        .write_commands(&CommandFrame {
            leg_joint_targets_rad: [0.0, f64::NAN, 0.0],
            ..CommandFrame::default()
        })
        .unwrap_err();
    assert!(
        err.to_string().contains("leg_joint_targets_rad[1]"),
        "{err}"
    );
}

#[test]
fn a_missing_urdf_names_the_file() {
    let err = PepperSim::from_urdf_file("/nonexistent/pepper.urdf", SimSettings::default())
        .err()
        .unwrap();
    assert!(
        err.to_string().contains("/nonexistent/pepper.urdf"),
        "{err}"
    );
}

#[test]
fn a_lifted_wheel_reads_its_commanded_speed() {
    // An 80 N forward push lifts the back wheel; while it is in the air it
    // reads its command (1.5 rad/s), on the ground its rim speed.
    let settings = SimSettings {
        pushes: vec![omnimpc_sim::Push {
            force_n: 80.0,
            duration_s: 0.2,
            height_m: 0.9,
            direction_deg: 0.0,
            start_s: 0.1,
            ramp_s: 0.0,
        }],
        ..SimSettings::default()
    };
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    let mut airborne_cycles = 0;
    for _ in 0..60 {
        sim.write_commands(&CommandFrame {
            wheel_speed_targets_rad_s: [0.0, 0.0, 1.5],
            ..CommandFrame::default()
        })
        .unwrap();
        let truth = sim.ground_truth();
        let reading = sim.read_sensors().unwrap().wheel_speeds_rad_s[2];
        if !truth.wheels_touching[2] {
            airborne_cycles += 1;
            assert_eq!(reading, 1.5);
        }
    }
    assert!(airborne_cycles > 5, "the back wheel barely lifted");
}
