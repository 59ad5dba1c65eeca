//! Recordings depend only on their inputs: two identical runs give identical
//! bytes, equal to a checked-in golden file, and an independent MCAP reader
//! (the `mcap` crate's `MessageStream`) sees exactly what the format promises.

mod common;

use common::{awkward_frames, command_for, record};
use omnimpc_hw_interface::log::read_log_bytes;
use omnimpc_hw_interface::{CommandFrame, SensorFrame};

const PERIOD_NS: u64 = 10_000_000;
const GOLDEN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/three_cycles_v1.mcap"
);

fn golden_frames() -> Vec<SensorFrame> {
    (0..3u64)
        .map(|i| SensorFrame {
            timestamp_ns: 1_000_000_000 + i * PERIOD_NS,
            wheel_speeds_rad_s: [0.5, -0.25, 0.1 + 0.2],
            leg_joint_positions_rad: [0.01 * i as f64, -0.0, 0.0],
            imu_accelerometer_m_s2: [0.0, 0.0, 9.81],
            imu_gyroscope_rad_s: [0.0, 0.0, 1e-3 * i as f64],
        })
        .collect()
}

#[test]
fn two_identical_recordings_are_byte_identical() {
    let frames = awkward_frames(25, PERIOD_NS);
    let a = record(&frames, PERIOD_NS);
    let b = record(&frames, PERIOD_NS);
    assert_eq!(a, b);
    // And the bytes do depend on the data: one changed bit changes the file.
    let mut other = frames.clone();
    other[7].imu_gyroscope_rad_s[1] = f64::from_bits(other[7].imu_gyroscope_rad_s[1].to_bits() ^ 1);
    assert_ne!(record(&other, PERIOD_NS), a);
}

#[test]
fn the_recording_matches_the_golden_file() {
    let bytes = record(&golden_frames(), PERIOD_NS);
    if std::env::var_os("OMNIMPC_BLESS").is_some() {
        std::fs::write(GOLDEN, &bytes).unwrap();
    }
    let golden = std::fs::read(GOLDEN).expect(
        "tests/data/three_cycles_v1.mcap is missing; regenerate deliberately with OMNIMPC_BLESS=1",
    );
    assert!(
        bytes == golden,
        "the recording differs from tests/data/three_cycles_v1.mcap: the on-disk format changed; \
         if intended, bump the schema/format version (docs/log-format.md) and re-bless with OMNIMPC_BLESS=1"
    );
    let read = read_log_bytes(&golden, "golden");
    assert!(read.error.is_none());
    assert_eq!(read.log.sensor_frames, golden_frames());
}

#[test]
fn an_independent_reader_sees_the_documented_format() {
    let frames = golden_frames();
    let bytes = record(&frames, PERIOD_NS);
    let mut sensors = Vec::new();
    let mut commands = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(m.log_time, m.publish_time);
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        assert_eq!(v["timestamp_ns"].as_u64(), Some(m.log_time));
        assert_eq!(
            v["timestamp"]["sec"].as_u64().unwrap() * 1_000_000_000
                + v["timestamp"]["nsec"].as_u64().unwrap(),
            m.log_time
        );
        match m.channel.topic.as_str() {
            "/sensors" => {
                assert_eq!(schema.name, "omnimpc.SensorFrame.v1");
                sensors.push((m.sequence, v));
            }
            "/commands" => {
                assert_eq!(schema.name, "omnimpc.CommandFrame.v1");
                commands.push((m.sequence, v));
            }
            other => panic!("unexpected topic {other}"),
        }
    }
    assert_eq!(sensors.len(), 3);
    assert_eq!(commands.len(), 3);
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    for (i, ((seq, s), (cseq, c))) in sensors.iter().zip(&commands).enumerate() {
        assert_eq!(*seq as usize, i);
        assert_eq!(*cseq as usize, i);
        let f = &frames[i];
        assert_eq!(nums(&s["wheel_speeds_rad_s"]), f.wheel_speeds_rad_s);
        assert_eq!(
            nums(&s["leg_joint_positions_rad"]),
            f.leg_joint_positions_rad
        );
        assert_eq!(nums(&s["imu_accelerometer_m_s2"]), f.imu_accelerometer_m_s2);
        assert_eq!(nums(&s["imu_gyroscope_rad_s"]), f.imu_gyroscope_rad_s);
        let expected: CommandFrame = command_for(f);
        assert_eq!(
            nums(&c["wheel_speed_targets_rad_s"]),
            expected.wheel_speed_targets_rad_s
        );
        assert_eq!(
            nums(&c["leg_joint_targets_rad"]),
            expected.leg_joint_targets_rad
        );
    }
    // The cycle period is in the metadata, as documented.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let index = summary
        .metadata_indexes
        .iter()
        .find(|i| i.name == "omnimpc.log")
        .unwrap();
    let meta = mcap::read::metadata(&bytes, index).unwrap();
    assert_eq!(meta.metadata["cycle_period_ns"], "10000000");
    assert_eq!(meta.metadata["format_version"], "1");
}
