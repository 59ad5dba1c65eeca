//! The field layout of every MCAP record kind (MCAP spec, version 0), used to
//! check a record body before it is parsed: a field that runs past the body
//! is reported by name, on one line, whatever the `mcap` crate's parser would
//! have said. Bytes after the last known field are allowed (the spec lets
//! records grow new fields at their end).

use mcap::records::op;

/// One field: its name and how its size is found.
#[derive(Clone, Copy)]
enum Field {
    /// A fixed number of bytes.
    Fixed(&'static str, usize),
    /// A u32 byte length, then that many bytes (string, bytes, map, array).
    Len32(&'static str),
    /// A u64 byte length, then that many bytes.
    Len64(&'static str),
    /// A u32 byte length, then a map of strings: entries of a u32-length
    /// key and a u32-length value that must fit in those bytes (the `mcap`
    /// crate reserves a string's claimed length before it reads it).
    Map32(&'static str),
    /// The rest of the body.
    Rest,
}

use Field::{Fixed, Len32, Len64, Map32, Rest};

const HEADER: &[Field] = &[Len32("profile"), Len32("library")];
const FOOTER: &[Field] = &[
    Fixed("summary_start", 8),
    Fixed("summary_offset_start", 8),
    Fixed("summary_crc", 4),
];
const SCHEMA: &[Field] = &[
    Fixed("id", 2),
    Len32("name"),
    Len32("encoding"),
    Len32("data"),
];
const CHANNEL: &[Field] = &[
    Fixed("id", 2),
    Fixed("schema_id", 2),
    Len32("topic"),
    Len32("message_encoding"),
    Map32("metadata"),
];
const MESSAGE: &[Field] = &[
    Fixed("channel_id", 2),
    Fixed("sequence", 4),
    Fixed("log_time", 8),
    Fixed("publish_time", 8),
    Rest,
];
const CHUNK: &[Field] = &[
    Fixed("message_start_time", 8),
    Fixed("message_end_time", 8),
    Fixed("uncompressed_size", 8),
    Fixed("uncompressed_crc", 4),
    Len32("compression"),
    Len64("records"),
];
const MESSAGE_INDEX: &[Field] = &[Fixed("channel_id", 2), Len32("records")];
const CHUNK_INDEX: &[Field] = &[
    Fixed("message_start_time", 8),
    Fixed("message_end_time", 8),
    Fixed("chunk_start_offset", 8),
    Fixed("chunk_length", 8),
    Len32("message_index_offsets"),
    Fixed("message_index_length", 8),
    Len32("compression"),
    Fixed("compressed_size", 8),
    Fixed("uncompressed_size", 8),
];
const ATTACHMENT: &[Field] = &[
    Fixed("log_time", 8),
    Fixed("create_time", 8),
    Len32("name"),
    Len32("media_type"),
    Len64("data"),
    Fixed("crc", 4),
];
const ATTACHMENT_INDEX: &[Field] = &[
    Fixed("offset", 8),
    Fixed("length", 8),
    Fixed("log_time", 8),
    Fixed("create_time", 8),
    Fixed("data_size", 8),
    Len32("name"),
    Len32("media_type"),
];
const STATISTICS: &[Field] = &[
    Fixed("message_count", 8),
    Fixed("schema_count", 2),
    Fixed("channel_count", 4),
    Fixed("attachment_count", 4),
    Fixed("metadata_count", 4),
    Fixed("chunk_count", 4),
    Fixed("message_start_time", 8),
    Fixed("message_end_time", 8),
    Len32("channel_message_counts"),
];
const METADATA: &[Field] = &[Len32("name"), Map32("metadata")];
const METADATA_INDEX: &[Field] = &[Fixed("offset", 8), Fixed("length", 8), Len32("name")];
const SUMMARY_OFFSET: &[Field] = &[
    Fixed("group_opcode", 1),
    Fixed("group_start", 8),
    Fixed("group_length", 8),
];
const DATA_END: &[Field] = &[Fixed("data_section_crc", 4)];

fn layout(opcode: u8) -> &'static [Field] {
    match opcode {
        op::HEADER => HEADER,
        op::FOOTER => FOOTER,
        op::SCHEMA => SCHEMA,
        op::CHANNEL => CHANNEL,
        op::MESSAGE => MESSAGE,
        op::CHUNK => CHUNK,
        op::MESSAGE_INDEX => MESSAGE_INDEX,
        op::CHUNK_INDEX => CHUNK_INDEX,
        op::ATTACHMENT => ATTACHMENT,
        op::ATTACHMENT_INDEX => ATTACHMENT_INDEX,
        op::STATISTICS => STATISTICS,
        op::METADATA => METADATA,
        op::METADATA_INDEX => METADATA_INDEX,
        op::SUMMARY_OFFSET => SUMMARY_OFFSET,
        op::DATA_END => DATA_END,
        _ => &[],
    }
}

/// Checks that every field of a record of kind `opcode` fits in `body`;
/// `body_offset` is the body's byte offset in the file, for the message.
/// Returns the byte offset just past the last field that was checked.
pub(crate) fn check(opcode: u8, body: &[u8], body_offset: usize) -> Result<usize, String> {
    let mut pos = 0usize;
    for &field in layout(opcode) {
        let remaining = body.len() - pos;
        let at = body_offset + pos;
        let (name, prefix, len) = match field {
            Rest => return Ok(body.len()),
            Fixed(name, size) => (name, 0, size as u64),
            Len32(name) | Len64(name) | Map32(name) => {
                let prefix = if matches!(field, Len64(_)) { 8 } else { 4 };
                if remaining < prefix {
                    return Err(format!(
                        "field {name}: its {prefix}-byte length at byte offset {at} runs past the record's end ({remaining} bytes remain)"
                    ));
                }
                let mut raw = [0u8; 8];
                raw[..prefix].copy_from_slice(&body[pos..pos + prefix]);
                (name, prefix, u64::from_le_bytes(raw))
            }
        };
        let available = (remaining - prefix) as u64;
        if len > available {
            return Err(if prefix == 0 {
                format!(
                    "field {name} ({len} bytes at byte offset {at}) runs past the record's end ({remaining} bytes remain)"
                )
            } else {
                format!(
                    "field {name}: length {len} at byte offset {at} runs past the record's end ({available} bytes remain)"
                )
            });
        }
        // len <= available here.
        if matches!(field, Map32(_)) {
            let start = pos + prefix;
            check_map(
                name,
                &body[start..start + len as usize],
                body_offset + start,
            )?;
        }
        pos += prefix + len as usize;
    }
    Ok(pos)
}

/// Checks that the entries of the string map `map` (field `name`, at byte
/// offset `map_offset`) tile it: each key and value length fits in what
/// remains of the map.
fn check_map(name: &str, map: &[u8], map_offset: usize) -> Result<(), String> {
    let mut pos = 0usize;
    let mut entry = 0usize;
    while pos < map.len() {
        for part in ["key", "value"] {
            let remaining = map.len() - pos;
            let at = map_offset + pos;
            if remaining < 4 {
                return Err(format!(
                    "field {name}: entry {entry}'s {part} length at byte offset {at} runs past the map's end ({remaining} bytes remain)"
                ));
            }
            let len = u32::from_le_bytes([map[pos], map[pos + 1], map[pos + 2], map[pos + 3]]);
            let available = remaining - 4;
            if len as usize > available {
                return Err(format!(
                    "field {name}: entry {entry}'s {part} length {len} at byte offset {at} runs past the map's end ({available} bytes remain)"
                ));
            }
            pos += 4 + len as usize;
        }
        entry += 1;
    }
    Ok(())
}
