//! Record through `McapRecorder`, replay through `McapReplay`: every frame
//! comes back bit for bit, and the replay behaves as a driver.

mod common;

use std::io::Cursor;

use common::{
    FakeDriver, awkward_frames, command_for, record, same_command_bits, same_sensor_bits,
};
use omnimpc_hw_interface::log::{McapLogWriter, McapRecorder, McapReplay, read_log_bytes};
use omnimpc_hw_interface::{HwError, RobotDriver, SensorFrame};

const PERIOD_NS: u64 = 12_000_000;

#[test]
fn replay_returns_the_recorded_frames_bit_for_bit() {
    let frames = awkward_frames(40, PERIOD_NS);
    let bytes = record(&frames, PERIOD_NS);
    let mut replay = McapReplay::from_bytes(&bytes, "memory").unwrap();
    assert!(replay.damage().is_none());
    assert_eq!(replay.cycle_period_ns(), PERIOD_NS);
    let mut got = Vec::new();
    loop {
        match replay.read_sensors() {
            Ok(s) => {
                // Reading twice in one cycle gives the same frame.
                assert!(same_sensor_bits(&s, &replay.read_sensors().unwrap()));
                replay.write_commands(&command_for(&s)).unwrap();
                got.push(s);
            }
            Err(HwError::EndOfData(msg)) => {
                assert!(msg.contains("all 40 sensor frames"), "{msg}");
                break;
            }
            Err(e) => panic!("unexpected {e}"),
        }
    }
    assert_eq!(got.len(), frames.len());
    for (a, b) in frames.iter().zip(&got) {
        assert!(same_sensor_bits(a, b), "{a:?} != {b:?}");
    }
    // The recorded commands are those the fake controller computed.
    assert_eq!(replay.recorded_commands().len(), frames.len());
    for (s, c) in frames.iter().zip(replay.recorded_commands()) {
        assert!(same_command_bits(&command_for(s), c));
    }
    // Recomputed commands were kept, and equal the recorded ones.
    assert_eq!(replay.written_commands().len(), frames.len());
    for (w, c) in replay
        .written_commands()
        .iter()
        .zip(replay.recorded_commands())
    {
        assert!(same_command_bits(w, c));
    }
    assert!(matches!(
        replay.write_commands(&command_for(&frames[0])),
        Err(HwError::EndOfData(_))
    ));
}

#[test]
fn awkward_values_survive_specifically() {
    let frames = awkward_frames(12, PERIOD_NS);
    let back = read_log_bytes(&record(&frames, PERIOD_NS), "m")
        .log
        .sensor_frames;
    // -0.0 keeps its sign, the smallest subnormal survives, 0.1 + 0.2 is not 0.3.
    assert_eq!(back[1].wheel_speeds_rad_s[0].to_bits(), (-0.0f64).to_bits());
    assert_eq!(back[2].wheel_speeds_rad_s[0].to_bits(), 1);
    assert_eq!(back[0].wheel_speeds_rad_s[0], 0.1 + 0.2);
    assert_ne!(back[0].wheel_speeds_rad_s[0], 0.3);
    // Timestamps above 2^53 are exact.
    assert_eq!(back[0].timestamp_ns, (1u64 << 53) + 7);
    assert_eq!(back[11].timestamp_ns - back[10].timestamp_ns, PERIOD_NS);
}

#[test]
fn recorder_is_transparent_to_the_driver() {
    let frames = awkward_frames(5, PERIOD_NS);
    let mut rec = McapRecorder::new(
        FakeDriver::new(frames.clone(), PERIOD_NS),
        Cursor::new(Vec::new()),
        "t",
    )
    .unwrap();
    assert_eq!(rec.cycle_period_ns(), PERIOD_NS);
    let mut seen = Vec::new();
    while let Ok(s) = rec.read_sensors() {
        seen.push(s);
        rec.write_commands(&command_for(&s)).unwrap();
    }
    // The driver's own error passes through unchanged.
    assert_eq!(
        rec.read_sensors(),
        Err(HwError::EndOfData("fake driver exhausted".into()))
    );
    assert!(rec.log_error().is_none());
    let (driver, sink) = rec.finish_into_parts();
    assert_eq!(driver.received.len(), 5);
    for (s, c) in frames.iter().zip(&driver.received) {
        assert!(same_command_bits(&command_for(s), c));
    }
    for (a, b) in frames.iter().zip(&seen) {
        assert!(same_sensor_bits(a, b));
    }
    assert!(sink.is_ok());
}

#[test]
fn extra_channels_carry_diagnostics_with_sequence_and_time() {
    #[derive(serde::Serialize)]
    struct Diag {
        cost: f64,
        mode: &'static str,
    }
    let frames = awkward_frames(3, PERIOD_NS);
    let mut rec = McapRecorder::new(
        FakeDriver::new(frames, PERIOD_NS),
        Cursor::new(Vec::new()),
        "t",
    )
    .unwrap();
    let diag = rec
        .register_channel(
            "/controller/diagnostics",
            "omnimpc.Diagnostics.v1",
            r#"{"type":"object","properties":{"cost":{"type":"number"},"mode":{"type":"string"}}}"#,
        )
        .unwrap();
    // A reserved or duplicate topic and a non-JSON schema are refused.
    assert!(rec.register_channel("/sensors", "x.v1", "{}").is_err());
    assert!(
        rec.register_channel("/controller/diagnostics", "x.v1", "{}")
            .is_err()
    );
    let err = rec
        .register_channel("/other", "x.v1", "not json")
        .unwrap_err();
    assert!(err.to_string().contains("/other"), "{err}");
    while let Ok(s) = rec.read_sensors() {
        rec.write_message(
            diag,
            s.timestamp_ns,
            &Diag {
                cost: 0.1 + 0.2,
                mode: "Balanced",
            },
        )
        .unwrap();
        rec.write_commands(&command_for(&s)).unwrap();
    }
    let bytes = rec.finish().unwrap().into_inner();
    let read = read_log_bytes(&bytes, "m");
    assert!(read.error.is_none());
    let msgs: Vec<_> = read.log.messages_on("/controller/diagnostics").collect();
    assert_eq!(msgs.len(), 3);
    for (i, m) in msgs.iter().enumerate() {
        assert_eq!(m.sequence, i as u32);
        assert_eq!(m.log_time_ns, read.log.sensor_frames[i].timestamp_ns);
        assert_eq!(m.publish_time_ns, m.log_time_ns);
        assert_eq!(m.schema_name, "omnimpc.Diagnostics.v1");
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        assert_eq!(v["cost"].as_f64(), Some(0.1 + 0.2));
        assert_eq!(v["mode"], "Balanced");
    }
}

#[test]
fn cycle_period_falls_back_to_the_median_timestamp_difference() {
    // Irregular spacing: differences 10, 10, 30, 10, 11 ms -> median 10 ms.
    let times_ms = [0u64, 10, 20, 50, 60, 71];
    let mut log = McapLogWriter::new(Cursor::new(Vec::new()), "m", None).unwrap();
    for t in times_ms {
        log.write_sensor_frame(&SensorFrame {
            timestamp_ns: t * 1_000_000,
            ..SensorFrame::default()
        })
        .unwrap();
    }
    let bytes = log.finish().unwrap().into_inner();
    let replay = McapReplay::from_bytes(&bytes, "m").unwrap();
    assert_eq!(replay.cycle_period_ns(), 10_000_000);
    assert!(replay.log().metadata_cycle_period_ns.is_none());
    // With one frame and no metadata there is no period, and the error says so.
    let mut log = McapLogWriter::new(Cursor::new(Vec::new()), "single", None).unwrap();
    log.write_sensor_frame(&SensorFrame::default()).unwrap();
    let bytes = log.finish().unwrap().into_inner();
    let err = McapReplay::from_bytes(&bytes, "single").unwrap_err();
    assert!(
        err.to_string().starts_with("single: no cycle period"),
        "{err}"
    );
}

#[test]
fn files_on_disk_round_trip_and_missing_files_name_the_path() {
    let dir = std::env::temp_dir().join(format!("omnimpc-hw-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let frames = awkward_frames(4, PERIOD_NS);
    let mut rec = McapRecorder::create(FakeDriver::new(frames.clone(), PERIOD_NS), &path).unwrap();
    while let Ok(s) = rec.read_sensors() {
        rec.write_commands(&command_for(&s)).unwrap();
    }
    rec.finish().unwrap();
    let replay = McapReplay::open(&path).unwrap();
    assert_eq!(replay.sensor_frames().len(), 4);
    assert!(same_sensor_bits(&replay.sensor_frames()[3], &frames[3]));
    let missing = dir.join("does-not-exist.mcap");
    let err = McapReplay::open(&missing).unwrap_err();
    assert!(err.to_string().contains("does-not-exist.mcap"), "{err}");
    let err = McapLogWriter::create(dir.join("no-such-dir").join("x.mcap"), None).unwrap_err();
    assert!(err.to_string().contains("no-such-dir"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
