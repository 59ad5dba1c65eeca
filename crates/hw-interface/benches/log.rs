//! Cost of recording one control cycle (sensor + command frame) and of
//! reading a recorded log back.
//!
//! Run: `cargo bench -p omnimpc-hw-interface --bench log`.

use std::hint::black_box;
use std::io::Cursor;

use criterion::{Criterion, criterion_group, criterion_main};
use omnimpc_hw_interface::log::{McapLogWriter, read_log_bytes};
use omnimpc_hw_interface::{CommandFrame, SensorFrame};

fn frame(i: u64) -> (SensorFrame, CommandFrame) {
    let x = i as f64 * 1e-3;
    let s = SensorFrame {
        timestamp_ns: 1_000_000_000 + i * 10_000_000,
        wheel_speeds_rad_s: [0.1 + x, -0.2 - x, 0.3 * x],
        leg_joint_positions_rad: [0.01 * x, -0.02, 0.003],
        imu_accelerometer_m_s2: [0.05 + x, -0.01, 9.81 - x],
        imu_gyroscope_rad_s: [1e-3 * x, -2e-3, 0.1 + x],
    };
    let c = CommandFrame {
        timestamp_ns: s.timestamp_ns,
        wheel_speed_targets_rad_s: [0.11 + x, -0.21, 0.31],
        leg_joint_targets_rad: [0.0, -0.1 + x, 0.0],
    };
    (s, c)
}

fn bench_log(c: &mut Criterion) {
    c.bench_function("record one cycle (sensors + commands)", |b| {
        let mut log = McapLogWriter::new(
            Cursor::new(Vec::with_capacity(64 << 20)),
            "bench",
            Some(10_000_000),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let mut i = 0u64;
        b.iter(|| {
            let (s, cmd) = frame(i);
            i += 1;
            log.write_sensor_frame(black_box(&s))
                .unwrap_or_else(|e| panic!("{e}"));
            log.write_command_frame(black_box(&cmd))
                .unwrap_or_else(|e| panic!("{e}"));
        });
    });

    let mut log = McapLogWriter::new(Cursor::new(Vec::new()), "bench", Some(10_000_000))
        .unwrap_or_else(|e| panic!("{e}"));
    for i in 0..1000 {
        let (s, cmd) = frame(i);
        log.write_sensor_frame(&s).unwrap_or_else(|e| panic!("{e}"));
        log.write_command_frame(&cmd)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    let bytes = log.finish().unwrap_or_else(|e| panic!("{e}")).into_inner();
    c.bench_function("read a 1000-cycle log (10 s at 100 Hz)", |b| {
        b.iter(|| {
            let read = read_log_bytes(black_box(&bytes), "bench");
            assert!(read.error.is_none());
            black_box(read.log.sensor_frames.len())
        });
    });
}

criterion_group!(benches, bench_log);
criterion_main!(benches);
