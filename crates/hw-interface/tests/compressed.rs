//! Logs from another writer — the official Python `mcap` writer
//! (`tests/data/make_python_logs.py`), chunked with no compression, zstd and
//! lz4 — read and replay to the same frames; a file cut inside a chunk keeps
//! the complete messages before the cut; a chunk cannot make the reader
//! allocate what it claims.

mod common;

use common::{Rec, walk};
use omnimpc_hw_interface::log::{LogError, McapReplay, RecordedLog, read_log_bytes};
use omnimpc_hw_interface::{CommandFrame, RobotDriver, SensorFrame};

const CYCLES: u64 = 16;

fn fixture(name: &str) -> Vec<u8> {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read(path).unwrap()
}

/// The frames the Python script wrote (its `cycle(i)`), computed here independently.
fn expected(i: u64) -> (SensorFrame, CommandFrame) {
    let t = 3_000_000_000 + i * 10_000_000;
    let x = i as f64;
    let s = SensorFrame {
        timestamp_ns: t,
        wheel_speeds_rad_s: [0.1 * x, -0.2 * x, 0.1 + 0.2],
        leg_joint_positions_rad: [0.01 * x, -0.0, 5e-324],
        imu_accelerometer_m_s2: [0.0, 0.0, 9.81 + x * 1e-3],
        imu_gyroscope_rad_s: [1.0 / (x + 3.0), 0.0, -1e-300],
    };
    let c = CommandFrame {
        timestamp_ns: t,
        wheel_speed_targets_rad_s: [0.5 * x, -0.25 * x, 1.0 / 3.0],
        leg_joint_targets_rad: [0.0, -0.0, 0.001 * x],
    };
    (s, c)
}

fn check_frames(sensors: &[SensorFrame], commands: &[CommandFrame], what: &str) {
    for (i, s) in sensors.iter().enumerate() {
        assert!(
            common::same_sensor_bits(s, &expected(i as u64).0),
            "{what}: sensor frame {i}"
        );
    }
    for (i, c) in commands.iter().enumerate() {
        assert!(
            common::same_command_bits(c, &expected(i as u64).1),
            "{what}: command frame {i}"
        );
    }
}

/// Chunk records (opcode 0x06) of a complete file, and the compression of each.
fn chunks(bytes: &[u8]) -> Vec<(Rec, String)> {
    walk(bytes)
        .into_iter()
        .filter(|r| r.opcode == 0x06)
        .map(|r| {
            let at = r.start + 9 + 28;
            let n = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
            let name = String::from_utf8(bytes[at + 4..at + 4 + n].to_vec()).unwrap();
            (r, name)
        })
        .collect()
}

#[test]
fn python_logs_with_each_compression_replay_to_the_same_commands() {
    let mut replays = Vec::new();
    for (name, compression) in [
        ("python_none.mcap", ""),
        ("python_zstd.mcap", "zstd"),
        ("python_lz4.mcap", "lz4"),
    ] {
        let bytes = fixture(name);
        let found = chunks(&bytes);
        assert!(found.len() >= 3, "{name}: {} chunks", found.len());
        assert!(found.iter().all(|(_, c)| c == compression), "{name}");
        let read = read_log_bytes(&bytes, name);
        assert!(read.error.is_none(), "{name}: {:?}", read.error);
        assert_eq!(read.log.sensor_frames.len() as u64, CYCLES, "{name}");
        assert_eq!(read.log.command_frames.len() as u64, CYCLES, "{name}");
        check_frames(&read.log.sensor_frames, &read.log.command_frames, name);
        // Through the replay driver: every sensor frame in order, then the end.
        let mut replay = McapReplay::from_bytes(&bytes, name).unwrap();
        assert_eq!(replay.cycle_period_ns(), 10_000_000);
        let mut seen = Vec::new();
        while let Ok(s) = replay.read_sensors() {
            seen.push(s);
            replay.write_commands(&CommandFrame::default()).unwrap();
        }
        assert_eq!(seen.len() as u64, CYCLES, "{name}");
        replays.push((seen, replay.recorded_commands().to_vec()));
    }
    assert_eq!(replays[0], replays[1]);
    assert_eq!(replays[0], replays[2]);
}

#[test]
fn a_cut_inside_an_uncompressed_chunk_keeps_its_complete_messages() {
    let bytes = fixture("python_none.mcap");
    // The first chunk holds the schemas and channels; cut inside the second.
    let found = chunks(&bytes);
    let first = found[1].0;
    // A chunk's records: after the record header, 28 bytes of fields, the
    // empty compression string (4) and the records length (8).
    let mut message_ends = Vec::new();
    for (chunk, _) in &found[..2] {
        let mut pos = chunk.start + 9 + 28 + 4 + 8;
        while pos < chunk.end {
            let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
            if bytes[pos] == 0x05 {
                message_ends.push(pos + 9 + len);
            }
            pos += 9 + len;
        }
    }
    assert!(message_ends.len() >= 4, "{} messages", message_ends.len());
    for cut in (first.start + 1..first.end).step_by(7) {
        let read = read_log_bytes(&bytes[..cut], "cut.mcap");
        let complete = message_ends.iter().filter(|&&e| e <= cut).count();
        let frames = read.log.sensor_frames.len() + read.log.command_frames.len();
        assert_eq!(frames, complete, "cut at {cut}");
        check_frames(&read.log.sensor_frames, &read.log.command_frames, "cut");
        match &read.error {
            Some(e @ LogError::Truncated { offset, .. }) => {
                assert_eq!(*offset as usize, first.start, "cut at {cut}");
                let text = e.to_string();
                assert!(text.starts_with("cut.mcap: "), "{text}");
                assert!(text.contains("Chunk record"), "{text}");
                assert!(!text.contains('\n'), "{text}");
            }
            other => panic!("cut at {cut}: {other:?}"),
        }
    }
}

#[test]
fn a_cut_inside_a_compressed_chunk_keeps_the_chunks_before_it() {
    for name in ["python_zstd.mcap", "python_lz4.mcap"] {
        let bytes = fixture(name);
        let found = chunks(&bytes);
        let (second, _) = found[1].clone();
        let before = read_log_bytes(&bytes[..second.start], name);
        let kept = before.log.sensor_frames.len() + before.log.command_frames.len();
        assert!(kept > 0, "{name}");
        for cut in [
            second.start + 30,
            (second.start + second.end) / 2,
            second.end - 1,
        ] {
            let read = read_log_bytes(&bytes[..cut], name);
            let frames = read.log.sensor_frames.len() + read.log.command_frames.len();
            assert!(frames >= kept, "{name} cut at {cut}: {frames} < {kept}");
            check_frames(&read.log.sensor_frames, &read.log.command_frames, name);
            match &read.error {
                Some(e @ LogError::Truncated { offset, .. }) => {
                    assert_eq!(*offset as usize, second.start, "{name} cut at {cut}");
                    assert!(e.to_string().contains("Chunk record"), "{e}");
                }
                other => panic!("{name} cut at {cut}: {other:?}"),
            }
        }
    }
}

#[test]
fn a_flipped_byte_in_a_compressed_chunk_is_named_and_earlier_chunks_kept() {
    for name in ["python_zstd.mcap", "python_lz4.mcap"] {
        let mut bytes = fixture(name);
        let found = chunks(&bytes);
        let (second, _) = found[1].clone();
        let mid = (second.start + second.end) / 2;
        bytes[mid] ^= 0x5a;
        let read = read_log_bytes(&bytes, name);
        let before = read_log_bytes(&bytes[..second.start], name);
        let kept = before.log.sensor_frames.len() + before.log.command_frames.len();
        let frames = read.log.sensor_frames.len() + read.log.command_frames.len();
        assert!(frames >= kept, "{name}");
        check_frames(&read.log.sensor_frames, &read.log.command_frames, name);
        let e = read.error.expect("damage reported");
        let text = e.to_string();
        assert!(
            text.contains(&format!("byte offset {}", second.start)),
            "{text}"
        );
        assert!(!text.contains('\n') && !text.contains('\x1b'), "{text}");
    }
}

/// Magic, a Header record and one Chunk record with the given fields.
fn file_with_chunk(compression: &str, uncompressed_size: u64, records: &[u8]) -> Vec<u8> {
    let mut out = b"\x89MCAP0\r\n".to_vec();
    out.push(0x01);
    out.extend(8u64.to_le_bytes());
    out.extend([0u8; 8]);
    let mut body = Vec::new();
    body.extend(0u64.to_le_bytes());
    body.extend(0u64.to_le_bytes());
    body.extend(uncompressed_size.to_le_bytes());
    body.extend(0u32.to_le_bytes());
    body.extend((compression.len() as u32).to_le_bytes());
    body.extend(compression.as_bytes());
    body.extend((records.len() as u64).to_le_bytes());
    body.extend(records);
    out.push(0x06);
    out.extend((body.len() as u64).to_le_bytes());
    out.extend(body);
    out
}

#[test]
fn a_chunk_claiming_two_to_the_62_bytes_is_refused_without_allocating_them() {
    for compression in ["zstd", "lz4", ""] {
        let bytes = file_with_chunk(compression, 1 << 62, b"not really compressed");
        let e = read_log_bytes(&bytes, "huge.mcap").error.unwrap();
        let text = e.to_string();
        assert!(text.contains("uncompressed_size"), "{text}");
        assert!(text.contains("byte offset 25"), "{text}");
    }
}

#[test]
fn a_chunk_that_decodes_to_less_than_it_claims_is_refused() {
    let records = lz4_flex::frame::FrameEncoder::new(Vec::new());
    let mut enc = records;
    std::io::Write::write_all(&mut enc, b"\x05\x00").unwrap();
    let lz4 = enc.finish().unwrap();
    let bytes = file_with_chunk("lz4", 1 << 20, &lz4);
    let text = read_log_bytes(&bytes, "short.mcap")
        .error
        .unwrap()
        .to_string();
    assert!(text.contains("decodes to 2 bytes"), "{text}");
    let bytes = file_with_chunk("brotli", 10, b"0123456789");
    match read_log_bytes(&bytes, "b.mcap").error {
        Some(LogError::Compression { compression, .. }) => assert_eq!(compression, "brotli"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_chunked_writer_option_writes_an_indexed_file_that_reads_the_same() {
    use omnimpc_hw_interface::log::LogWriterOptions;
    let frames = common::awkward_frames(40, 10_000_000);
    let record = |options: LogWriterOptions| record_frames(&frames, options);
    let plain = record(LogWriterOptions::default());
    let chunked = record(LogWriterOptions {
        chunk_size: Some(4096),
        ..LogWriterOptions::default()
    });
    assert!(chunks(&plain).is_empty());
    let found = chunks(&chunked);
    assert!(found.len() >= 3, "{} chunks", found.len());
    let summary = mcap::Summary::read(&chunked).unwrap().unwrap();
    assert_eq!(summary.chunk_indexes.len(), found.len());
    assert_eq!(summary.stats.unwrap().message_count, 80);
    let a = read_log_bytes(&plain, "plain").into_result().unwrap();
    let b = read_log_bytes(&chunked, "chunked").into_result().unwrap();
    assert_eq!(a.sensor_frames.len(), 40);
    assert_same_frames(&a, &b);
}

#[test]
fn compress_log_writes_indexed_zstd_and_lz4_files_that_read_the_same() {
    use omnimpc_hw_interface::log::{
        ChunkCompression, LogWriterOptions, McapRecorder, compress_log,
    };
    let frames = common::awkward_frames(60, 10_000_000);
    let driver = common::FakeDriver::new(frames.clone(), 10_000_000);
    let sink = std::io::Cursor::new(Vec::new());
    let options = LogWriterOptions {
        chunk_size: Some(3000),
        ..LogWriterOptions::default()
    };
    let mut rec = McapRecorder::with_options(driver, sink, "mem", options).unwrap();
    for _ in 0..frames.len() {
        let s = rec.read_sensors().unwrap();
        rec.write_commands(&common::command_for(&s)).unwrap();
    }
    let chunked = rec.finish().unwrap().into_inner();
    let plain = read_log_bytes(&chunked, "chunked").into_result().unwrap();
    for compression in [ChunkCompression::Zstd, ChunkCompression::Lz4] {
        let packed = compress_log(&chunked, "chunked", compression).unwrap();
        let found = chunks(&packed);
        assert!(found.len() >= 3, "{compression:?}");
        assert!(found.iter().all(|(_, c)| c == compression.name()));
        assert!(packed.len() < chunked.len(), "{compression:?}");
        // The mcap crate's own summary reader finds the rewritten indexes.
        let summary = mcap::Summary::read(&packed).unwrap().unwrap();
        assert_eq!(summary.chunk_indexes.len(), found.len());
        for (index, (rec, _)) in summary.chunk_indexes.iter().zip(&found) {
            assert_eq!(index.chunk_start_offset as usize, rec.start);
            assert_eq!(index.chunk_length as usize, rec.end - rec.start);
            assert_eq!(index.compression, compression.name());
        }
        let read = read_log_bytes(&packed, "packed").into_result().unwrap();
        assert_eq!(read.sensor_frames.len(), 60);
        assert_same_frames(&plain, &read);
        assert_eq!(plain.metadata, read.metadata);
    }
}

#[test]
fn the_compressed_writer_option_writes_indexed_zstd_and_lz4_files_that_read_the_same() {
    use omnimpc_hw_interface::log::{ChunkCompression, LogWriterOptions};
    let frames = common::awkward_frames(50, 10_000_000);
    let record = |options: LogWriterOptions| record_frames(&frames, options);
    let plain_bytes = record(LogWriterOptions::default());
    let plain = read_log_bytes(&plain_bytes, "plain").into_result().unwrap();
    for compression in [ChunkCompression::Zstd, ChunkCompression::Lz4] {
        let packed = record(LogWriterOptions {
            chunk_size: Some(2500),
            compression: Some(compression),
        });
        let found = chunks(&packed);
        assert!(found.len() >= 3, "{compression:?}: {} chunks", found.len());
        assert!(found.iter().all(|(_, c)| c == compression.name()));
        // Indexed: the mcap crate's summary reader finds every chunk.
        let summary = mcap::Summary::read(&packed).unwrap().unwrap();
        assert_eq!(summary.chunk_indexes.len(), found.len());
        assert_eq!(summary.stats.unwrap().message_count, 100);
        let read = read_log_bytes(&packed, "packed").into_result().unwrap();
        assert_same_frames(&plain, &read);
        assert_eq!(plain.metadata, read.metadata);
    }
    // Compression without a chunk size: chunked at the default size.
    let packed = record(LogWriterOptions {
        chunk_size: None,
        compression: Some(ChunkCompression::Lz4),
    });
    assert!(!chunks(&packed).is_empty());
    let read = read_log_bytes(&packed, "packed").into_result().unwrap();
    assert_same_frames(&plain, &read);
}

/// `frames` recorded through an `McapRecorder` with `options` (each answered
/// by `common::command_for`): the log's bytes.
fn record_frames(
    frames: &[omnimpc_hw_interface::SensorFrame],
    options: omnimpc_hw_interface::log::LogWriterOptions,
) -> Vec<u8> {
    let driver = common::FakeDriver::new(frames.to_vec(), 10_000_000);
    let sink = std::io::Cursor::new(Vec::new());
    let mut rec =
        omnimpc_hw_interface::log::McapRecorder::with_options(driver, sink, "mem", options)
            .unwrap();
    for _ in 0..frames.len() {
        let s = rec.read_sensors().unwrap();
        rec.write_commands(&common::command_for(&s)).unwrap();
    }
    rec.finish().unwrap().into_inner()
}

/// The same frames, bit for bit, in the same order.
fn assert_same_frames(a: &RecordedLog, b: &RecordedLog) {
    assert_eq!(a.sensor_frames.len(), b.sensor_frames.len());
    assert_eq!(a.command_frames.len(), b.command_frames.len());
    for (x, y) in a.sensor_frames.iter().zip(&b.sensor_frames) {
        assert!(common::same_sensor_bits(x, y));
    }
    for (x, y) in a.command_frames.iter().zip(&b.command_frames) {
        assert!(common::same_command_bits(x, y));
    }
}

#[test]
fn compress_log_refuses_damaged_input_without_panicking() {
    use omnimpc_hw_interface::log::{ChunkCompression, LogWriterOptions, compress_log};
    let frames = common::awkward_frames(10, 10_000_000);
    let driver = common::FakeDriver::new(frames.clone(), 10_000_000);
    let sink = std::io::Cursor::new(Vec::new());
    let options = LogWriterOptions {
        chunk_size: Some(1000),
        ..LogWriterOptions::default()
    };
    let mut rec =
        omnimpc_hw_interface::log::McapRecorder::with_options(driver, sink, "m", options).unwrap();
    for _ in 0..frames.len() {
        let s = rec.read_sensors().unwrap();
        rec.write_commands(&common::command_for(&s)).unwrap();
    }
    let bytes = rec.finish().unwrap().into_inner();
    let cut = compress_log(&bytes[..bytes.len() - 30], "cut", ChunkCompression::Lz4);
    assert!(matches!(cut, Err(LogError::Truncated { .. })), "{cut:?}");
    // Every byte of the summary section flipped in turn: an error or a file
    // that reads, never a panic.
    let summary_start = walk(&bytes)
        .iter()
        .find(|r| r.opcode == 0x0F)
        .map(|r| r.end)
        .unwrap();
    for at in summary_start..bytes.len() {
        let mut damaged = bytes.clone();
        damaged[at] ^= 0xff;
        if let Ok(packed) = compress_log(&damaged, "flip", ChunkCompression::Lz4) {
            let read = read_log_bytes(&packed, "flip").into_result().unwrap();
            assert_eq!(read.sensor_frames.len(), 10, "flip at {at}");
        }
    }
}
