//! Property: any frame (any f64 bit pattern, any timestamp) survives the JSON
//! encoding and a whole MCAP file bit for bit; NaNs come back as NaN.

mod common;

use std::io::Cursor;

use omnimpc_hw_interface::log::{
    McapLogWriter, command_frame_json, parse_command_frame_json, parse_sensor_frame_json,
    read_log_bytes, sensor_frame_json,
};
use omnimpc_hw_interface::{CommandFrame, SensorFrame};
use proptest::prelude::*;

/// Any f64: uniformly random bits (covers subnormals, huge values, NaNs,
/// infinities, -0.0) plus the awkward list.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<u64>().prop_map(f64::from_bits),
        prop::sample::select(common::AWKWARD.to_vec()),
        -10.0f64..10.0,
        prop::sample::select(vec![
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0
        ]),
    ]
}

fn arr() -> impl Strategy<Value = [f64; 3]> {
    [any_f64(), any_f64(), any_f64()]
}

fn sensor_frame() -> impl Strategy<Value = SensorFrame> {
    (any::<u64>(), arr(), arr(), arr(), arr()).prop_map(|(t, w, q, a, g)| SensorFrame {
        timestamp_ns: t,
        wheel_speeds_rad_s: w,
        leg_joint_positions_rad: q,
        imu_accelerometer_m_s2: a,
        imu_gyroscope_rad_s: g,
    })
}

/// Exact equality with tolerance 0: same bits, except that any NaN matches any NaN.
fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a.to_bits() == b.to_bits()
}

fn same3(a: [f64; 3], b: [f64; 3]) -> bool {
    a.iter().zip(&b).all(|(x, y)| same(*x, *y))
}

fn same_sensor(a: &SensorFrame, b: &SensorFrame) -> bool {
    a.timestamp_ns == b.timestamp_ns
        && same3(a.wheel_speeds_rad_s, b.wheel_speeds_rad_s)
        && same3(a.leg_joint_positions_rad, b.leg_joint_positions_rad)
        && same3(a.imu_accelerometer_m_s2, b.imu_accelerometer_m_s2)
        && same3(a.imu_gyroscope_rad_s, b.imu_gyroscope_rad_s)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn sensor_json_round_trips(f in sensor_frame()) {
        let back = parse_sensor_frame_json(&sensor_frame_json(&f)).unwrap();
        prop_assert!(same_sensor(&f, &back), "{f:?} -> {back:?}");
    }

    #[test]
    fn command_json_round_trips(t in any::<u64>(), w in arr(), q in arr()) {
        let c = CommandFrame { timestamp_ns: t, wheel_speed_targets_rad_s: w, leg_joint_targets_rad: q };
        let back = parse_command_frame_json(&command_frame_json(&c)).unwrap();
        prop_assert_eq!(back.timestamp_ns, t);
        prop_assert!(same3(back.wheel_speed_targets_rad_s, w) && same3(back.leg_joint_targets_rad, q));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn frames_round_trip_through_a_file(frames in prop::collection::vec(sensor_frame(), 1..20)) {
        let mut log = McapLogWriter::new(Cursor::new(Vec::new()), "prop", Some(10_000_000)).unwrap();
        for f in &frames {
            log.write_sensor_frame(f).unwrap();
        }
        let bytes = log.finish().unwrap().into_inner();
        let read = read_log_bytes(&bytes, "prop");
        prop_assert!(read.error.is_none(), "{:?}", read.error);
        // The reader sorts by timestamp (stable).
        let mut expected = frames.clone();
        expected.sort_by_key(|f| f.timestamp_ns);
        prop_assert_eq!(read.log.sensor_frames.len(), expected.len());
        for (a, b) in expected.iter().zip(&read.log.sensor_frames) {
            prop_assert!(same_sensor(a, b), "{a:?} -> {b:?}");
        }
    }
}
