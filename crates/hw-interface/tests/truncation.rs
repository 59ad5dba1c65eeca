//! A log cut at any byte gives exactly the messages complete before the cut,
//! and a `Truncated` error whose offset is where the incomplete record starts.

mod common;

use common::{Rec, awkward_frames, command_for, record, same_command_bits, same_sensor_bits, walk};
use omnimpc_hw_interface::log::{LogError, McapReplay, read_log_bytes};
use omnimpc_hw_interface::{HwError, RobotDriver};

const PERIOD_NS: u64 = 10_000_000;

struct Expected {
    /// Records of the full file (independent framing walk).
    records: Vec<Rec>,
    /// Message records, in file order.
    messages: Vec<Rec>,
}

fn expected(bytes: &[u8]) -> Expected {
    let records = walk(bytes);
    let messages = records
        .iter()
        .copied()
        .filter(|r| r.opcode == 0x05)
        .collect();
    Expected { records, messages }
}

/// Offset the reader must report for a cut at `cut`: the start of the last
/// record (or of the closing magic) that begins at or before the cut.
fn expected_offset(e: &Expected, cut: usize) -> usize {
    if cut < 8 {
        return 0;
    }
    let closing_magic = e.records.last().unwrap().end;
    e.records
        .iter()
        .map(|r| r.start)
        .chain(std::iter::once(closing_magic))
        .filter(|&s| s <= cut)
        .max()
        .unwrap()
}

fn check_cut(bytes: &[u8], e: &Expected, frames: &[omnimpc_hw_interface::SensorFrame], cut: usize) {
    let read = read_log_bytes(&bytes[..cut], "cut.mcap");
    // Messages alternate sensor, command, sensor, ... in the recording.
    let complete = e.messages.iter().filter(|m| m.end <= cut).count();
    let n_sensors = complete.div_ceil(2);
    let n_commands = complete / 2;
    assert_eq!(read.log.sensor_frames.len(), n_sensors, "cut at {cut}");
    assert_eq!(read.log.command_frames.len(), n_commands, "cut at {cut}");
    for (a, b) in frames.iter().zip(&read.log.sensor_frames) {
        assert!(same_sensor_bits(a, b), "cut at {cut}");
    }
    for (s, c) in frames.iter().zip(&read.log.command_frames) {
        assert!(same_command_bits(&command_for(s), c), "cut at {cut}");
    }
    match read.error {
        Some(LogError::Truncated {
            source_name,
            offset,
            what,
        }) => {
            assert_eq!(source_name, "cut.mcap");
            assert_eq!(
                offset as usize,
                expected_offset(e, cut),
                "cut at {cut}: {what}"
            );
        }
        other => panic!("cut at {cut}: expected Truncated, got {other:?}"),
    }
}

#[test]
fn every_cut_near_the_end_keeps_the_complete_messages() {
    let frames = awkward_frames(30, PERIOD_NS);
    let bytes = record(&frames, PERIOD_NS);
    let e = expected(&bytes);
    assert_eq!(e.messages.len(), 60);
    // The last 1500 bytes cover the last messages, DataEnd, the summary,
    // the footer and the closing magic.
    let start = bytes.len().saturating_sub(1500);
    for cut in start..bytes.len() {
        check_cut(&bytes, &e, &frames, cut);
    }
    // The complete file has no error.
    assert!(read_log_bytes(&bytes, "full").error.is_none());
}

#[test]
fn cuts_over_the_whole_file_keep_the_complete_messages() {
    let frames = awkward_frames(30, PERIOD_NS);
    let bytes = record(&frames, PERIOD_NS);
    let e = expected(&bytes);
    for cut in (0..bytes.len()).step_by(13).chain(0..64) {
        check_cut(&bytes, &e, &frames, cut);
    }
    // Cuts exactly at record boundaries, and one byte past them.
    for r in &e.records {
        check_cut(&bytes, &e, &frames, r.start);
        check_cut(&bytes, &e, &frames, r.start + 1);
        check_cut(&bytes, &e, &frames, r.end - 1);
    }
}

#[test]
fn a_truncated_log_replays_up_to_the_damage_then_says_where() {
    let frames = awkward_frames(10, PERIOD_NS);
    let bytes = record(&frames, PERIOD_NS);
    let e = expected(&bytes);
    // Cut in the middle of the 6th sensor message (message index 10).
    let m = e.messages[10];
    let cut = (m.start + m.end) / 2;
    let mut replay = McapReplay::from_bytes(&bytes[..cut], "cut.mcap").unwrap();
    let mut n = 0;
    let end = loop {
        match replay.read_sensors() {
            Ok(s) => {
                assert!(same_sensor_bits(&s, &frames[n]));
                replay.write_commands(&command_for(&s)).unwrap();
                n += 1;
            }
            Err(err) => break err,
        }
    };
    assert_eq!(n, 5);
    let HwError::EndOfData(msg) = end else {
        panic!("expected EndOfData, got {end:?}")
    };
    assert!(
        msg.contains(&format!("truncated at byte offset {}", m.start)),
        "{msg}"
    );
    assert!(msg.contains("cut.mcap"), "{msg}");
    assert!(matches!(replay.damage(), Some(LogError::Truncated { .. })));
    // A cut before the first sensor frame cannot be replayed: the error says where.
    let err = McapReplay::from_bytes(&bytes[..e.messages[0].start + 3], "early.mcap").unwrap_err();
    assert!(
        matches!(err, LogError::Truncated { offset, .. } if offset as usize == e.messages[0].start)
    );
}
