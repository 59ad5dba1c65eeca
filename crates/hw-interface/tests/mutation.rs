//! Mutated copies of a valid log (bit flips, truncations at every length
//! class, byte insertions and deletions, records swapped, dropped or
//! repeated): the reader never panics, its error text names the file, and a log
//! it reads without complaint holds exactly the recorded frames.

mod common;

use common::{Rec, awkward_frames, record, same_command_bits, same_sensor_bits, walk};
use omnimpc_hw_interface::log::{LogRead, McapReplay, read_log_bytes};
use proptest::prelude::*;

const PERIOD_NS: u64 = 10_000_000;

fn original() -> (Vec<u8>, LogRead) {
    let bytes = record(&awkward_frames(4, PERIOD_NS), PERIOD_NS);
    let read = read_log_bytes(&bytes, "original.mcap");
    assert!(read.error.is_none(), "{:?}", read.error);
    (bytes, read)
}

/// Reads `bytes` and checks what the reader must guarantee for any input.
fn check(bytes: &[u8], original: &LogRead, what: &str) {
    let read = read_log_bytes(bytes, "mutated.mcap");
    match &read.error {
        Some(e) => {
            let text = e.to_string();
            assert!(!text.trim().is_empty(), "{what}: empty error text");
            assert!(
                text.contains("mutated.mcap"),
                "{what}: {text} names no file"
            );
            assert!(
                !text.contains('\x1b') && !text.contains('\n'),
                "{what}: {text:?} is not one plain line"
            );
        }
        None => {
            // Nothing reported: nothing may have changed silently.
            let (a, b) = (&read.log, &original.log);
            assert_eq!(a.sensor_frames.len(), b.sensor_frames.len(), "{what}");
            assert_eq!(a.command_frames.len(), b.command_frames.len(), "{what}");
            for (x, y) in a.sensor_frames.iter().zip(&b.sensor_frames) {
                assert!(same_sensor_bits(x, y), "{what}: a sensor frame changed");
            }
            for (x, y) in a.command_frames.iter().zip(&b.command_frames) {
                assert!(same_command_bits(x, y), "{what}: a command frame changed");
            }
        }
    }
    if let Err(e) = McapReplay::from_log_read(read) {
        assert!(
            !e.to_string().trim().is_empty(),
            "{what}: empty replay error"
        );
    }
}

/// The file rebuilt from its magic, `records` (in the given order) and the
/// closing magic.
fn assemble(bytes: &[u8], records: &[Rec]) -> Vec<u8> {
    let mut out = bytes[..8].to_vec();
    for r in records {
        out.extend_from_slice(&bytes[r.start..r.end]);
    }
    out.extend_from_slice(&bytes[bytes.len() - 8..]);
    out
}

#[test]
fn every_truncation_length_is_read_without_panic() {
    let (bytes, read) = original();
    for cut in 0..bytes.len() {
        check(&bytes[..cut], &read, &format!("cut at {cut}"));
    }
}

#[test]
fn every_single_bit_flip_in_the_framing_is_read_without_panic() {
    let (bytes, read) = original();
    // Every bit of every record header (opcode and length), where a flip
    // makes a record claim a wrong kind or a wrong, possibly huge, size.
    for r in walk(&bytes) {
        for byte in r.start..r.start + 9 {
            for bit in 0..8 {
                let mut m = bytes.clone();
                m[byte] ^= 1 << bit;
                check(&m, &read, &format!("bit {bit} of byte {byte}"));
            }
        }
    }
}

#[test]
fn swapping_dropping_or_repeating_records_is_read_without_panic() {
    let (bytes, read) = original();
    let records = walk(&bytes);
    let n = records.len();
    for i in 0..n {
        for j in i + 1..n {
            let mut swapped = records.clone();
            swapped.swap(i, j);
            check(&assemble(&bytes, &swapped), &read, &format!("swap {i} {j}"));
        }
        let mut dropped = records.clone();
        dropped.remove(i);
        check(&assemble(&bytes, &dropped), &read, &format!("drop {i}"));
        let mut repeated = records.clone();
        repeated.insert(i, records[i]);
        check(&assemble(&bytes, &repeated), &read, &format!("repeat {i}"));
    }
}

/// One edit of a byte string.
#[derive(Clone, Debug)]
enum Edit {
    Flip {
        at: usize,
        bit: u8,
    },
    Insert {
        at: usize,
        byte: u8,
    },
    Delete {
        at: usize,
        len: usize,
    },
    Truncate {
        at: usize,
    },
    /// A record length field set to an extreme value.
    Length {
        record: usize,
        value: u64,
    },
}

fn edit() -> impl Strategy<Value = Edit> {
    let length = prop_oneof![
        Just(u64::MAX),
        Just(1u64 << 63),
        Just(1u64 << 62),
        Just(0u64),
        0u64..64
    ];
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Edit::Flip { at, bit }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Edit::Insert { at, byte }),
        (any::<usize>(), 1usize..32).prop_map(|(at, len)| Edit::Delete { at, len }),
        any::<usize>().prop_map(|at| Edit::Truncate { at }),
        (any::<usize>(), length).prop_map(|(record, value)| Edit::Length { record, value }),
    ]
}

fn apply(bytes: &mut Vec<u8>, records: &[Rec], e: &Edit) {
    if bytes.is_empty() {
        return;
    }
    let len = bytes.len();
    match *e {
        Edit::Flip { at, bit } => bytes[at % len] ^= 1 << bit,
        Edit::Insert { at, byte } => bytes.insert(at % (len + 1), byte),
        Edit::Delete { at, len: n } => {
            let at = at % len;
            bytes.drain(at..(at + n).min(len));
        }
        Edit::Truncate { at } => bytes.truncate(at % len),
        Edit::Length { record, value } => {
            let at = records[record % records.len()].start + 1;
            if at + 8 <= len {
                bytes[at..at + 8].copy_from_slice(&value.to_le_bytes());
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn random_edits_are_read_without_panic(edits in prop::collection::vec(edit(), 1..6)) {
        let (bytes, read) = original();
        let records = walk(&bytes);
        let mut m = bytes.clone();
        for e in &edits {
            apply(&mut m, &records, e);
        }
        check(&m, &read, &format!("{edits:?}"));
    }
}
