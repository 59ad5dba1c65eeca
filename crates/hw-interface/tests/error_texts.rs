//! Every record kind with a malformed length gives a one-line error naming
//! the file, the record, its byte offset and the field, with no ANSI escapes
//! or parser internals.

use omnimpc_hw_interface::log::read_log_bytes;

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut out = vec![opcode];
    out.extend((body.len() as u64).to_le_bytes());
    out.extend(body);
    out
}

/// `fixed` zero bytes, then a u32 length of 1,000,000 and four bytes.
fn long_field(fixed: usize) -> Vec<u8> {
    let mut body = vec![0u8; fixed];
    body.extend(1_000_000u32.to_le_bytes());
    body.extend(b"abcd");
    body
}

/// (opcode, record name, field named in the error, body)
fn cases() -> Vec<(u8, &'static str, &'static str, Vec<u8>)> {
    vec![
        (0x01, "Header", "profile", long_field(0)),
        (0x03, "Schema", "name", long_field(2)),
        (0x04, "Channel", "topic", long_field(4)),
        (0x05, "Message", "log_time", vec![0u8; 10]),
        (0x06, "Chunk", "compression", long_field(28)),
        (0x07, "MessageIndex", "records", long_field(2)),
        (0x08, "ChunkIndex", "message_index_offsets", long_field(32)),
        (0x09, "Attachment", "name", long_field(16)),
        (0x0C, "Metadata", "name", long_field(0)),
        (0x0B, "Statistics", "channel_count", vec![0u8; 12]),
        (0x0E, "SummaryOffset", "group_start", vec![0u8; 3]),
        (0x02, "Footer", "summary_offset_start", vec![0u8; 12]),
        (0x0F, "DataEnd", "data_section_crc", vec![0u8; 2]),
    ]
}

#[test]
fn each_record_kind_with_a_malformed_length_gives_a_one_line_error() {
    let header = record(0x01, &[0u8; 8]);
    for (opcode, name, field, body) in cases() {
        let mut bytes = MAGIC.to_vec();
        let offset = if opcode == 0x01 {
            8
        } else {
            bytes.extend(&header);
            8 + header.len()
        };
        bytes.extend(record(opcode, &body));
        check_names(&bytes, "bad.mcap", name, offset, field);
    }
}

/// Reads `bytes` as `file` and checks the error is one line, free of escapes
/// and source paths, and names the record, its offset and the field.
fn check_names(bytes: &[u8], file: &str, name: &str, offset: usize, field: &str) {
    let text = match read_log_bytes(bytes, file).error {
        Some(e) => e.to_string(),
        None => panic!("{name}: no error"),
    };
    assert!(!text.contains('\n'), "{name}: {text}");
    assert!(!text.contains('\x1b'), "{name}: {text}");
    assert!(!text.contains(".rs:"), "{name}: {text}");
    let expected =
        format!("{file}: malformed {name} record at byte offset {offset}: field {field}");
    assert!(text.starts_with(&expected), "{name}: {text}");
}

#[test]
fn a_schema_name_running_past_the_file_is_one_line() {
    // The record length reaches the end of the file; the name length runs past it.
    let mut bytes = MAGIC.to_vec();
    bytes.extend(record(0x01, &[0u8; 8]));
    let mut body = vec![1u8, 0];
    body.extend(u32::MAX.to_le_bytes());
    body.extend(b"omnimpc");
    bytes.extend(record(0x03, &body));
    let text = read_log_bytes(&bytes, "schema.mcap")
        .error
        .unwrap()
        .to_string();
    assert_eq!(
        text,
        "schema.mcap: malformed Schema record at byte offset 25: field name: length 4294967295 at byte offset 36 runs past the record's end (7 bytes remain)"
    );
}

#[test]
fn the_same_records_in_the_summary_section_are_named_too() {
    let header = record(0x01, &[0u8; 8]);
    let data_end = record(0x0F, &[0u8; 4]);
    for (opcode, name, field, body) in cases() {
        if opcode == 0x01 {
            continue;
        }
        let mut bytes = MAGIC.to_vec();
        bytes.extend(&header);
        bytes.extend(&data_end);
        let offset = bytes.len();
        bytes.extend(record(opcode, &body));
        check_names(&bytes, "sum.mcap", name, offset, field);
    }
}

#[test]
fn a_field_the_mcap_parser_refuses_gives_its_first_line_only() {
    // The layout fits, but the name is not UTF-8: the mcap crate's parser refuses it.
    let mut bytes = MAGIC.to_vec();
    bytes.extend(record(0x01, &[0u8; 8]));
    let mut body = vec![1u8, 0];
    body.extend(2u32.to_le_bytes());
    body.extend([0xff, 0xfe]);
    body.extend(0u32.to_le_bytes());
    body.extend(0u32.to_le_bytes());
    bytes.extend(record(0x03, &body));
    let text = read_log_bytes(&bytes, "utf8.mcap")
        .error
        .unwrap()
        .to_string();
    assert!(
        text.starts_with("utf8.mcap: malformed Schema record at byte offset 25: "),
        "{text}"
    );
    assert!(!text.contains('\n') && !text.contains('\x1b'), "{text}");
    assert!(
        !text.contains(".rs") && !text.contains("Backtrace"),
        "{text}"
    );
    assert!(text.contains("utf-8"), "{text}");
}

#[test]
fn a_metadata_string_running_past_its_map_is_refused_before_parsing() {
    // The record and its map fit, but a value claims 4 GiB (the fuzzer's
    // finding: the mcap crate reserved the claimed length before reading).
    for (opcode, name, prefix) in [
        (0x0C, "Metadata", b"\x01\x00\x00\x00m".to_vec()),
        (0x04, "Channel", {
            let mut p = vec![1u8, 0, 0, 0];
            p.extend(1u32.to_le_bytes());
            p.push(b't');
            p.extend(0u32.to_le_bytes());
            p
        }),
    ] {
        let mut bytes = MAGIC.to_vec();
        bytes.extend(record(0x01, &[0u8; 8]));
        let mut body = prefix.clone();
        let mut map = Vec::new();
        map.extend(1u32.to_le_bytes());
        map.push(b'k');
        map.extend(u32::MAX.to_le_bytes());
        map.extend(b"v");
        body.extend((map.len() as u32).to_le_bytes());
        body.extend(&map);
        bytes.extend(record(opcode, &body));
        let text = read_log_bytes(&bytes, "meta.mcap")
            .error
            .unwrap()
            .to_string();
        let map_at = 25 + 9 + prefix.len() + 4;
        assert_eq!(
            text,
            format!(
                "meta.mcap: malformed {name} record at byte offset 25: field metadata: entry 0's value length 4294967295 at byte offset {} runs past the map's end (1 bytes remain)",
                map_at + 5
            )
        );
    }
}
