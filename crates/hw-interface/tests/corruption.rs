//! Corrupted logs: the error names the channel, sequence and offset; the
//! messages before the damage are kept; no corruption changes a frame silently.

mod common;

use common::{
    MESSAGE_DATA_OFFSET, awkward_frames, message_channel, record, same_sensor_bits, walk,
};
use omnimpc_hw_interface::log::{LogError, McapReplay, read_log_bytes};

const PERIOD_NS: u64 = 10_000_000;

#[test]
fn a_broken_message_body_names_its_channel_sequence_and_offset() {
    let frames = awkward_frames(8, PERIOD_NS);
    let mut bytes = record(&frames, PERIOD_NS);
    let messages: Vec<_> = walk(&bytes)
        .into_iter()
        .filter(|r| r.opcode == 0x05)
        .collect();
    // Message index 7 is the 4th command (sequence 3); break its JSON.
    let target = messages[7];
    let command_channel = message_channel(&bytes, &target);
    assert_ne!(command_channel, message_channel(&bytes, &messages[6]));
    assert_eq!(bytes[target.start + MESSAGE_DATA_OFFSET], b'{');
    bytes[target.start + MESSAGE_DATA_OFFSET] = b'[';
    let read = read_log_bytes(&bytes, "broken.mcap");
    assert_eq!(read.log.sensor_frames.len(), 4);
    assert_eq!(read.log.command_frames.len(), 3);
    let err = read.error.expect("the damage must be reported");
    let text = err.to_string();
    match err {
        LogError::Message {
            topic,
            schema,
            sequence,
            offset,
            ..
        } => {
            assert_eq!(topic, "/commands");
            assert_eq!(schema, "omnimpc.CommandFrame.v1");
            assert_eq!(sequence, 3);
            assert_eq!(offset as usize, target.start);
        }
        other => panic!("expected a Message error, got {other:?}"),
    }
    assert!(
        text.contains("broken.mcap") && text.contains("/commands"),
        "{text}"
    );
}

#[test]
fn a_message_whose_times_disagree_with_its_timestamp_is_rejected() {
    let frames = awkward_frames(3, PERIOD_NS);
    let mut bytes = record(&frames, PERIOD_NS);
    let first = walk(&bytes).into_iter().find(|r| r.opcode == 0x05).unwrap();
    // log_time is at record start + 9 (header) + 2 (channel) + 4 (sequence).
    bytes[first.start + 15] ^= 0x01;
    let read = read_log_bytes(&bytes, "m");
    assert!(read.log.sensor_frames.is_empty());
    match read.error {
        Some(LogError::Message { topic, reason, .. }) => {
            assert_eq!(topic, "/sensors");
            assert!(reason.contains("log_time"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_valid_looking_change_is_caught_by_the_data_section_crc() {
    let frames = awkward_frames(5, PERIOD_NS);
    let mut bytes = record(&frames, PERIOD_NS);
    let records = walk(&bytes);
    let msg = records.iter().find(|r| r.opcode == 0x05).unwrap();
    // Change one digit inside the JSON: still valid JSON, a different number.
    let body = &bytes[msg.start + MESSAGE_DATA_OFFSET..msg.end];
    let text = std::str::from_utf8(body).unwrap();
    let key = text.find("\"wheel_speeds_rad_s\":[").unwrap() + "\"wheel_speeds_rad_s\":[".len();
    let digit_at = key
        + text[key..]
            .find(|c: char| c.is_ascii_digit() && c != '0')
            .unwrap();
    let pos = msg.start + MESSAGE_DATA_OFFSET + digit_at;
    bytes[pos] = if bytes[pos] == b'9' {
        b'8'
    } else {
        bytes[pos] + 1
    };
    let read = read_log_bytes(&bytes, "m");
    let data_end = records.iter().find(|r| r.opcode == 0x0F).unwrap();
    match read.error {
        Some(LogError::Crc {
            section, offset, ..
        }) => {
            assert_eq!(section, "data section");
            assert_eq!(offset as usize, data_end.start);
        }
        other => panic!("expected a CRC error, got {other:?}"),
    }
    // The altered frame really differs, which is why the error matters.
    assert!(!same_sensor_bits(&read.log.sensor_frames[0], &frames[0]));
}

#[test]
fn no_single_byte_corruption_panics_or_silently_changes_a_frame() {
    let frames = awkward_frames(6, PERIOD_NS);
    let clean = record(&frames, PERIOD_NS);
    let mut undetected = 0usize;
    for pos in 0..clean.len() {
        for flip in [0x01u8, 0x80, 0xFF] {
            let mut bytes = clean.clone();
            bytes[pos] ^= flip;
            let read = read_log_bytes(&bytes, "fuzz");
            if read.error.is_none() {
                undetected += 1;
                // Only bytes outside the frames' content may go unnoticed
                // (e.g. in the summary section, which the reader skips).
                assert_eq!(
                    read.log.sensor_frames.len(),
                    frames.len(),
                    "flip {flip:#x} at {pos}"
                );
                for (a, b) in frames.iter().zip(&read.log.sensor_frames) {
                    assert!(
                        same_sensor_bits(a, b),
                        "flip {flip:#x} at {pos} changed a frame"
                    );
                }
            }
            // Replay construction must not panic either.
            let _ = McapReplay::from_bytes(&bytes, "fuzz");
        }
    }
    // Most flips are detected: everything in the data section is CRC-covered.
    let summary_start = walk(&clean).iter().find(|r| r.opcode == 0x0F).unwrap().end;
    assert!(
        undetected <= 3 * (clean.len() - summary_start),
        "{undetected} undetected"
    );
}

#[test]
fn bad_magic_trailing_bytes_and_garbage_are_reported() {
    let frames = awkward_frames(2, PERIOD_NS);
    let bytes = record(&frames, PERIOD_NS);
    let mut bad = bytes.clone();
    bad[1] = b'X';
    assert!(matches!(
        read_log_bytes(&bad, "m").error,
        Some(LogError::BadMagic { offset: 0, .. })
    ));
    let mut trailing = bytes.clone();
    trailing.extend_from_slice(b"junk");
    match read_log_bytes(&trailing, "m").error {
        Some(LogError::TrailingBytes { offset, count, .. }) => {
            assert_eq!(offset as usize, bytes.len());
            assert_eq!(count, 4);
        }
        other => panic!("{other:?}"),
    }
    let mut bad_end = bytes.clone();
    let n = bad_end.len();
    bad_end[n - 2] = 0;
    assert!(matches!(
        read_log_bytes(&bad_end, "m").error,
        Some(LogError::BadMagic { offset, .. }) if offset as usize == n - 8
    ));
    for garbage in [
        &b""[..],
        b"hello",
        b"\x89MCAP0\r\n\x01\xff\xff\xff\xff\xff\xff\xff\xff",
    ] {
        let read = read_log_bytes(garbage, "g");
        assert!(read.error.is_some());
        assert!(read.log.sensor_frames.is_empty());
        assert!(McapReplay::from_bytes(garbage, "g").is_err());
    }
}
