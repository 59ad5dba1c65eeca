//! Compressing the chunks of a finished, chunked log with pure-Rust encoders
//! (`ruzstd` for zstd, `lz4_flex` for lz4), keeping it indexed: every offset in
//! the summary (chunk, message index, metadata and attachment indexes, summary
//! offsets, footer) and both CRCs are rewritten for the new layout.

use std::collections::BTreeMap;

use mcap::records::op;

use super::LogError;

/// The compression [`compress_log`] applies to every chunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChunkCompression {
    /// zstd (`ruzstd`, its fastest level).
    Zstd,
    /// The LZ4 frame format (`lz4_flex`).
    Lz4,
}

impl ChunkCompression {
    /// The chunk's `compression` string.
    pub fn name(self) -> &'static str {
        match self {
            Self::Zstd => "zstd",
            Self::Lz4 => "lz4",
        }
    }

    fn compress(self, data: &[u8]) -> Vec<u8> {
        match self {
            Self::Zstd => {
                ruzstd::encoding::compress_to_vec(data, ruzstd::encoding::CompressionLevel::Fastest)
            }
            Self::Lz4 => {
                let mut enc = lz4_flex::frame::FrameEncoder::new(Vec::new());
                // Writing to a Vec cannot fail.
                let _ = std::io::Write::write_all(&mut enc, data);
                enc.finish().unwrap_or_default()
            }
        }
    }
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    b.get(at..at + 8)
        .and_then(|s| s.try_into().ok())
        .map_or(0, u64::from_le_bytes)
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    b.get(at..at + 4)
        .and_then(|s| s.try_into().ok())
        .map_or(0, u32::from_le_bytes)
}

fn push_record(out: &mut Vec<u8>, opcode: u8, body: &[u8]) {
    out.push(opcode);
    out.extend((body.len() as u64).to_le_bytes());
    out.extend(body);
}

/// Rewrites a complete, undamaged chunked log (e.g. written with
/// [`LogWriterOptions::chunk_size`](super::LogWriterOptions)) with every
/// uncompressed chunk compressed by `compression`. The messages, their order
/// and the summary's content are unchanged; offsets and CRCs are recomputed.
/// `source_name` names the log in errors.
pub fn compress_log(
    bytes: &[u8],
    source_name: &str,
    compression: ChunkCompression,
) -> Result<Vec<u8>, LogError> {
    let read = super::read_log_bytes(bytes, source_name);
    if let Some(e) = read.error {
        return Err(e);
    }
    let magic = mcap::MAGIC;
    let mut out = magic.to_vec();
    // Old record offset -> new record offset, for every record.
    let mut moved: BTreeMap<u64, u64> = BTreeMap::new();
    let mut records = Vec::new();
    let mut pos = magic.len();
    // The reader accepted the file: the framing is sound up to the Footer.
    loop {
        let opcode = bytes[pos];
        let len = u64_at(bytes, pos + 1) as usize;
        let body = &bytes[pos + 9..pos + 9 + len];
        records.push((pos, opcode, body));
        pos += 9 + len;
        if opcode == op::FOOTER {
            break;
        }
    }
    let mut summary_start = None;
    for &(at, opcode, body) in &records {
        moved.insert(at as u64, out.len() as u64);
        match opcode {
            op::CHUNK if summary_start.is_none() => {
                let name_len = u32_at(body, 28) as usize;
                let start = 32 + name_len + 8;
                let mut new = body[..28].to_vec();
                if name_len == 0 {
                    let packed = compression.compress(&body[start..]);
                    new.extend((compression.name().len() as u32).to_le_bytes());
                    new.extend(compression.name().as_bytes());
                    new.extend((packed.len() as u64).to_le_bytes());
                    new.extend(packed);
                } else {
                    new = body.to_vec();
                }
                push_record(&mut out, opcode, &new);
            }
            op::DATA_END => {
                let crc = crc32fast::hash(&out);
                push_record(&mut out, opcode, &crc.to_le_bytes());
                summary_start = Some(out.len() as u64);
            }
            op::FOOTER => {}
            _ if summary_start.is_some() => {}
            _ => push_record(&mut out, opcode, body),
        }
    }
    let summary_start = summary_start.unwrap_or(out.len() as u64);
    rewrite_summary(&records, &mut moved, &mut out, summary_start, source_name)?;
    Ok(out)
}

/// Writes the summary section after `out`'s data section (which ends at
/// `summary_start`), with every offset moved to the new layout, then the
/// Footer and the closing magic.
fn rewrite_summary(
    records: &[(usize, u8, &[u8])],
    moved: &mut BTreeMap<u64, u64>,
    out: &mut Vec<u8>,
    summary_start: u64,
    source_name: &str,
) -> Result<(), LogError> {
    let bad = |at: usize, record: &'static str, reason: &str| LogError::Record {
        source_name: source_name.to_owned(),
        record,
        offset: at as u64,
        reason: format!("cannot be rewritten: {reason}"),
    };
    let footer_old = records.last().map_or(&[][..], |r| r.2);
    let old_summary_offset_start = u64_at(footer_old, 8);
    // The old summary starts after the old DataEnd record.
    let old_summary_start = records
        .iter()
        .find(|r| r.1 == op::DATA_END)
        .map_or(u64::MAX, |r| (r.0 + 9 + r.2.len()) as u64);
    for &(at, opcode, body) in records {
        if (at as u64) < old_summary_start || opcode == op::FOOTER {
            continue;
        }
        moved.insert(at as u64, out.len() as u64);
        let map = |old: u64| moved.get(&old).copied().unwrap_or(old);
        let mut new = body.to_vec();
        match opcode {
            op::CHUNK_INDEX => match chunk_index(body, map, out) {
                Some(index) => new = index,
                None => {
                    return Err(bad(
                        at,
                        "ChunkIndex",
                        "it does not describe a chunk of the file",
                    ));
                }
            },
            op::METADATA_INDEX | op::ATTACHMENT_INDEX => {
                new[0..8].copy_from_slice(&map(u64_at(body, 0)).to_le_bytes());
            }
            op::SUMMARY_OFFSET => {
                let (start, len) = (u64_at(body, 1), u64_at(body, 9));
                let new_start = map(start);
                let new_end = map(start + len);
                new[1..9].copy_from_slice(&new_start.to_le_bytes());
                let Some(len) = new_end.checked_sub(new_start) else {
                    return Err(bad(at, "SummaryOffset", "its group ends before it starts"));
                };
                new[9..17].copy_from_slice(&len.to_le_bytes());
            }
            _ => {}
        }
        push_record(out, opcode, &new);
    }
    let new_summary_offset_start = match old_summary_offset_start {
        0 => 0,
        old => moved.get(&old).copied().unwrap_or(out.len() as u64),
    };
    let summary_start = if out.len() as u64 == summary_start {
        0
    } else {
        summary_start
    };
    out.push(op::FOOTER);
    out.extend(20u64.to_le_bytes());
    let crc_from = out.len() - 9;
    out.extend(summary_start.to_le_bytes());
    out.extend(new_summary_offset_start.to_le_bytes());
    let from = if summary_start == 0 {
        crc_from
    } else {
        summary_start as usize
    };
    let crc = crc32fast::hash(&out[from..]);
    out.extend(crc.to_le_bytes());
    out.extend(mcap::MAGIC);
    Ok(())
}

/// A ChunkIndex body pointing at the rewritten chunk in `out`, or `None` if
/// the index does not describe a chunk of the file.
fn chunk_index(body: &[u8], map: impl Fn(u64) -> u64, out: &[u8]) -> Option<Vec<u8>> {
    let chunk = usize::try_from(map(u64_at(body, 16))).ok()?;
    if out.get(chunk) != Some(&op::CHUNK) {
        return None;
    }
    let chunk_len = u64_at(out, chunk + 1).checked_add(9)?;
    let mut new = body.get(..16)?.to_vec();
    new.extend((chunk as u64).to_le_bytes());
    new.extend(chunk_len.to_le_bytes());
    let map_len = u32_at(body, 32) as usize;
    new.extend(body.get(32..36)?);
    let entries = body.get(36..36usize.checked_add(map_len)?)?;
    if !map_len.is_multiple_of(10) {
        return None;
    }
    for entry in entries.chunks_exact(10) {
        new.extend(&entry[..2]);
        new.extend(map(u64_at(entry, 2)).to_le_bytes());
    }
    let tail = 36 + map_len;
    new.extend(body.get(tail..tail + 8)?);
    let old_name = u32_at(body, tail + 8) as usize;
    let name_at = chunk + 9 + 28;
    let name_len = u32_at(out, name_at) as usize;
    new.extend(out.get(name_at..name_at + 4 + name_len + 8)?);
    new.extend(body.get(tail + 12 + old_name + 8..)?);
    Some(new)
}
