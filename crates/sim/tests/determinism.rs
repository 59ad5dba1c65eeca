//! Same settings and commands give bit-identical frames.

use omnimpc_hw_interface::{CommandFrame, RobotDriver, SensorFrame};
use omnimpc_sim::{PepperSim, Push, SensorNoise, SimSettings};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/pepper.urdf");

fn run(seed: u64) -> Vec<SensorFrame> {
    let settings = SimSettings {
        slope_pitch_deg: 2.0,
        pushes: vec![Push {
            force_n: 50.0,
            start_s: 0.3,
            ..Push::default()
        }],
        noise: SensorNoise {
            wheel_speed_rad_s: 0.01,
            leg_joint_rad: 0.001,
            accelerometer_m_s2: 0.05,
            gyroscope_rad_s: 0.01,
            seed,
        },
        sensor_latency_ns: 20_000_000,
        leg_backlash_rad: 0.01,
        ..SimSettings::default()
    };
    let mut sim = PepperSim::from_urdf_file(URDF, settings).unwrap();
    let mut frames = Vec::new();
    for k in 0..100 {
        let sensors = sim.read_sensors().unwrap();
        frames.push(sensors);
        let s = (k as f64 * 0.05).sin();
        sim.write_commands(&CommandFrame {
            timestamp_ns: sensors.timestamp_ns,
            wheel_speed_targets_rad_s: [s, -s, 0.5 * s],
            leg_joint_targets_rad: [0.05 * s, -0.05 * s, 0.02 * s],
        })
        .unwrap();
    }
    frames
}

fn bits(frame: &SensorFrame) -> Vec<u64> {
    let mut out = vec![frame.timestamp_ns];
    for arr in [
        frame.wheel_speeds_rad_s,
        frame.leg_joint_positions_rad,
        frame.imu_accelerometer_m_s2,
        frame.imu_gyroscope_rad_s,
    ] {
        out.extend(arr.iter().map(|v| v.to_bits()));
    }
    out
}

#[test]
fn two_runs_are_bit_identical() {
    let a = run(7);
    let b = run(7);
    assert_eq!(a.len(), b.len());
    for (fa, fb) in a.iter().zip(&b) {
        assert_eq!(bits(fa), bits(fb));
    }
}

#[test]
fn another_noise_seed_gives_other_frames() {
    let a = run(7);
    let c = run(8);
    assert!(a.iter().zip(&c).any(|(fa, fc)| bits(fa) != bits(fc)));
}
