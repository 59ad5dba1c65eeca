//! Logs written by another program — here the `mcap` crate's own writer,
//! following `docs/log-format.md` with hand-formatted JSON — replay.

use std::collections::BTreeMap;
use std::io::Cursor;

use mcap::records::{MessageHeader, Metadata};
use mcap::{WriteOptions, Writer};
use omnimpc_hw_interface::log::{LogError, McapReplay, read_log_bytes};
use omnimpc_hw_interface::{RobotDriver, SensorFrame};

fn doc_schema(title: &str) -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/log-format.md");
    let text = std::fs::read_to_string(path).unwrap();
    let marker = format!("\"title\": \"{title}\"");
    let at = text.find(&marker).unwrap();
    let start = text[..at].rfind("```json\n").unwrap() + 8;
    let end = start + text[start..].find("```").unwrap();
    text[start..end].to_owned()
}

/// Rust's `{:?}` prints the shortest representation that round-trips.
fn sensor_json(t_ns: u64, w: [f64; 3], q: [f64; 3], a: [f64; 3], g: [f64; 3]) -> String {
    format!(
        r#"{{"timestamp_ns": {t_ns}, "timestamp": {{"sec": {}, "nsec": {}}},
            "wheel_speeds_rad_s": [{:?}, {:?}, {:?}], "leg_joint_positions_rad": [{:?}, {:?}, {:?}],
            "imu_accelerometer_m_s2": [{:?}, {:?}, {:?}], "imu_gyroscope_rad_s": [{:?}, {:?}, {:?}]}}"#,
        t_ns / 1_000_000_000,
        t_ns % 1_000_000_000,
        w[0],
        w[1],
        w[2],
        q[0],
        q[1],
        q[2],
        a[0],
        a[1],
        a[2],
        g[0],
        g[1],
        g[2]
    )
}

struct RawLog {
    writer: Writer<Cursor<Vec<u8>>>,
    sensors: u16,
    commands: u16,
}

fn raw_log(options: WriteOptions, with_metadata: bool) -> RawLog {
    let mut writer = Writer::with_options(Cursor::new(Vec::new()), options).unwrap();
    let s_schema = writer
        .add_schema(
            "omnimpc.SensorFrame.v1",
            "jsonschema",
            doc_schema("omnimpc.SensorFrame.v1").as_bytes(),
        )
        .unwrap();
    let c_schema = writer
        .add_schema(
            "omnimpc.CommandFrame.v1",
            "jsonschema",
            doc_schema("omnimpc.CommandFrame.v1").as_bytes(),
        )
        .unwrap();
    let sensors = writer
        .add_channel(s_schema, "/sensors", "json", &BTreeMap::new())
        .unwrap();
    let commands = writer
        .add_channel(c_schema, "/commands", "json", &BTreeMap::new())
        .unwrap();
    if with_metadata {
        let mut m = BTreeMap::new();
        m.insert("format_version".to_owned(), "1".to_owned());
        m.insert("cycle_period_ns".to_owned(), "12000000".to_owned());
        writer
            .write_metadata(&Metadata {
                name: "omnimpc.log".into(),
                metadata: m,
            })
            .unwrap();
    }
    RawLog {
        writer,
        sensors,
        commands,
    }
}

fn frame_values(i: u64) -> ([f64; 3], [f64; 3], [f64; 3], [f64; 3]) {
    let x = i as f64;
    (
        [0.1 * x, -0.2 * x, 0.1 + 0.2],
        [0.01 * x, -0.0, 5e-324],
        [0.0, 0.0, 9.81 + x * 1e-3],
        [1.0 / (x + 3.0), 0.0, -1e-300],
    )
}

fn write_sensor(log: &mut RawLog, seq: u32, t_ns: u64, i: u64) {
    let (w, q, a, g) = frame_values(i);
    let json = sensor_json(t_ns, w, q, a, g);
    let header = MessageHeader {
        channel_id: log.sensors,
        sequence: seq,
        log_time: t_ns,
        publish_time: t_ns,
    };
    log.writer
        .write_to_known_channel(&header, json.as_bytes())
        .unwrap();
}

fn check_frame(f: &SensorFrame, t_ns: u64, i: u64) {
    let (w, q, a, g) = frame_values(i);
    assert_eq!(f.timestamp_ns, t_ns);
    let bits = |v: [f64; 3]| v.map(f64::to_bits);
    assert_eq!(bits(f.wheel_speeds_rad_s), bits(w));
    assert_eq!(bits(f.leg_joint_positions_rad), bits(q));
    assert_eq!(bits(f.imu_accelerometer_m_s2), bits(a));
    assert_eq!(bits(f.imu_gyroscope_rad_s), bits(g));
}

#[test]
fn a_chunked_log_from_the_mcap_writer_replays_in_log_time_order() {
    // Default options of the mcap crate (chunked; uncompressed in this build),
    // small chunks so that several are used.
    let mut log = raw_log(
        WriteOptions::new().compression(None).chunk_size(Some(600)),
        true,
    );
    let t0 = 5_000_000_000u64;
    let period = 12_000_000u64;
    // Written out of order: 0, 2, 1, 3, 5, 4, ...
    let order = [0u64, 2, 1, 3, 5, 4, 6, 7, 9, 8];
    for (seq, &i) in order.iter().enumerate() {
        write_sensor(&mut log, seq as u32, t0 + i * period, i);
        let t = t0 + i * period;
        let cmd = format!(
            r#"{{"timestamp_ns":{t},"timestamp":{{"sec":{},"nsec":{}}},"wheel_speed_targets_rad_s":[{:?},0,0],"leg_joint_targets_rad":[0,0,0]}}"#,
            t / 1_000_000_000,
            t % 1_000_000_000,
            i as f64 * 0.5
        );
        let header = MessageHeader {
            channel_id: log.commands,
            sequence: seq as u32,
            log_time: t,
            publish_time: t,
        };
        log.writer
            .write_to_known_channel(&header, cmd.as_bytes())
            .unwrap();
    }
    log.writer.finish().unwrap();
    let bytes = log.writer.into_inner().into_inner();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(
        summary.chunk_indexes.len() > 2,
        "{} chunks",
        summary.chunk_indexes.len()
    );
    let mut replay = McapReplay::from_bytes(&bytes, "raw").unwrap();
    assert!(replay.damage().is_none(), "{:?}", replay.damage());
    assert_eq!(replay.cycle_period_ns(), period);
    for i in 0..10u64 {
        let f = replay.read_sensors().unwrap();
        check_frame(&f, t0 + i * period, i);
        replay.write_commands(&Default::default()).unwrap();
    }
    assert!(replay.read_sensors().is_err());
    let targets: Vec<f64> = replay
        .recorded_commands()
        .iter()
        .map(|c| c.wheel_speed_targets_rad_s[0])
        .collect();
    assert_eq!(targets, (0..10).map(|i| i as f64 * 0.5).collect::<Vec<_>>());
}

#[test]
fn an_unchunked_log_without_metadata_replays_with_the_median_period() {
    let mut log = raw_log(
        WriteOptions::new().compression(None).use_chunks(false),
        false,
    );
    for i in 0..6u64 {
        write_sensor(&mut log, i as u32, i * 20_000_000, i);
    }
    log.writer.finish().unwrap();
    let bytes = log.writer.into_inner().into_inner();
    let mut replay = McapReplay::from_bytes(&bytes, "raw").unwrap();
    assert_eq!(replay.cycle_period_ns(), 20_000_000);
    check_frame(&replay.read_sensors().unwrap(), 0, 0);
    assert!(replay.recorded_commands().is_empty());
}

#[test]
fn a_future_schema_version_is_refused_with_the_channel_named() {
    let mut writer = Writer::with_options(
        Cursor::new(Vec::new()),
        WriteOptions::new().compression(None).use_chunks(false),
    )
    .unwrap();
    let schema = writer
        .add_schema("omnimpc.SensorFrame.v2", "jsonschema", b"{}")
        .unwrap();
    writer
        .add_channel(schema, "/sensors", "json", &BTreeMap::new())
        .unwrap();
    writer.finish().unwrap();
    let bytes = writer.into_inner().into_inner();
    match read_log_bytes(&bytes, "v2.mcap").error {
        Some(LogError::Channel { topic, reason, .. }) => {
            assert_eq!(topic, "/sensors");
            assert!(reason.contains("omnimpc.SensorFrame.v2"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_wrong_format_version_or_period_in_metadata_is_refused_with_the_key_named() {
    for (key, value) in [
        ("format_version", "2"),
        ("cycle_period_ns", "ten ms"),
        ("cycle_period_ns", "0"),
    ] {
        let mut writer = Writer::with_options(
            Cursor::new(Vec::new()),
            WriteOptions::new().compression(None).use_chunks(false),
        )
        .unwrap();
        let mut m = BTreeMap::new();
        m.insert("format_version".to_owned(), "1".to_owned());
        m.insert(key.to_owned(), value.to_owned());
        writer
            .write_metadata(&Metadata {
                name: "omnimpc.log".into(),
                metadata: m,
            })
            .unwrap();
        writer.finish().unwrap();
        let bytes = writer.into_inner().into_inner();
        let err = read_log_bytes(&bytes, "meta.mcap")
            .error
            .expect("must be refused");
        assert!(
            matches!(&err, LogError::Metadata { key: k, .. } if k == key),
            "{err}"
        );
        assert!(
            err.to_string().contains(&format!("omnimpc.log.{key}")),
            "{err}"
        );
    }
}

#[test]
fn a_truncated_chunked_log_keeps_the_complete_messages_of_the_cut_chunk() {
    let mut log = raw_log(
        WriteOptions::new().compression(None).chunk_size(Some(900)),
        true,
    );
    let period = 12_000_000u64;
    for i in 0..20u64 {
        write_sensor(&mut log, i as u32, i * period, i);
    }
    log.writer.finish().unwrap();
    let bytes = log.writer.into_inner().into_inner();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    // Chunks holding messages (the first chunk holds only schemas and channels).
    let chunks: Vec<_> = summary
        .chunk_indexes
        .iter()
        .filter(|c| !c.message_index_offsets.is_empty())
        .collect();
    assert!(chunks.len() >= 3);
    // Cut in the middle of the second chunk of messages.
    let second = chunks[1];
    let cut = (second.chunk_start_offset + second.chunk_length / 2) as usize;
    let read = read_log_bytes(&bytes[..cut], "chunked");
    // The complete chunk before, plus the messages of the cut chunk that end
    // before the cut (its records start after 9 + 28 + 4 + 8 bytes).
    let mut kept = (0..20u64)
        .filter(|i| i * period <= chunks[0].message_end_time)
        .count();
    let mut pos = second.chunk_start_offset as usize + 9 + 28 + 4 + 8;
    loop {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if pos + 9 + len > cut {
            break;
        }
        kept += usize::from(bytes[pos] == 0x05);
        pos += 9 + len;
    }
    assert!(kept > 1 + chunks[0].message_index_offsets.len());
    assert_eq!(read.log.sensor_frames.len(), kept);
    for (i, f) in read.log.sensor_frames.iter().enumerate() {
        check_frame(f, i as u64 * period, i as u64);
    }
    assert!(matches!(
        read.error,
        Some(LogError::Truncated { offset, .. }) if offset == second.chunk_start_offset
    ));
}
