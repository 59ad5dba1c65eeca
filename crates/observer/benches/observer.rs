//! Time of one observer update (criterion).

use criterion::{Criterion, criterion_group, criterion_main};
use omnimpc_hw_interface::SensorFrame;
use omnimpc_model::RobotModel;
use omnimpc_observer::{AppliedCommand, Observer, ObserverSettings};
use std::hint::black_box;

fn update(c: &mut Criterion) {
    let model = RobotModel::pepper().expect("built-in Pepper model");
    let settings = ObserverSettings {
        sensor_latency_s: 0.02,
        ..ObserverSettings::default()
    };
    let mut observer = Observer::new(&model, settings).expect("default settings are valid");
    let applied = AppliedCommand {
        base_jerk_m_s3: [0.3, -0.1],
        upper_body_jerk_m_s3: [0.2, 0.1],
        ..AppliedCommand::default()
    };
    let mut frame = SensorFrame {
        wheel_speeds_rad_s: [1.0, -1.0, 0.1],
        leg_joint_positions_rad: [0.05, -0.1, 0.02],
        imu_accelerometer_m_s2: [0.1, 0.05, 9.8],
        imu_gyroscope_rad_s: [0.01, -0.02, 0.1],
        ..SensorFrame::default()
    };
    let mut t = 0u64;
    c.bench_function("observer update", |b| {
        b.iter(|| {
            t += 10_000_000;
            frame.timestamp_ns = t;
            black_box(observer.update(black_box(&frame), &applied))
        })
    });
}

criterion_group!(benches, update);
criterion_main!(benches);
