//! Chunk payloads: decompression with pure-Rust decoders (`ruzstd` for zstd,
//! `lz4_flex` for the LZ4 frame format), bounded so that a chunk cannot make
//! the reader allocate more than it claims or more than [`MAX_CHUNK_BYTES`].

use std::io::Read;

/// The largest uncompressed chunk the reader accepts, bytes (1 GiB; the
/// official MCAP writers make chunks of about 1 MiB).
pub(crate) const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// The compressions the reader decodes, as written in a chunk's `compression` field.
pub(crate) const SUPPORTED: &str = "\"\" (none), \"zstd\" and \"lz4\"";

/// What decompressing a chunk gave.
pub(crate) struct Inflated {
    /// The records bytes decoded (all of them, or those before the damage).
    pub data: Vec<u8>,
    /// Why decoding stopped before `uncompressed_size` bytes, if it did.
    pub damage: Option<String>,
}

/// Decodes a chunk's records with its `compression`, reading at most
/// `uncompressed_size` bytes (the caller has checked it against
/// [`MAX_CHUNK_BYTES`]). Memory grows with the bytes actually decoded, never
/// with the size claimed. `Err` for an unknown compression.
pub(crate) fn inflate(
    compression: &str,
    compressed: &[u8],
    uncompressed_size: u64,
) -> Result<Inflated, String> {
    // Reserve what the claim allows, but no more than a plausible expansion.
    let reserve = uncompressed_size.min(compressed.len() as u64 * 8) as usize;
    let mut data = Vec::with_capacity(reserve);
    // One byte more than claimed, to detect a chunk that decodes to more.
    let limit = uncompressed_size.saturating_add(1);
    let result = match compression {
        "zstd" => match ruzstd::decoding::StreamingDecoder::new(compressed) {
            Ok(decoder) => decoder
                .take(limit)
                .read_to_end(&mut data)
                .map_err(|e| format!("zstd: {}", one_line(&e.to_string()))),
            Err(e) => Err(format!("zstd frame header: {}", one_line(&e.to_string()))),
        },
        "lz4" => lz4_flex::frame::FrameDecoder::new(compressed)
            .take(limit)
            .read_to_end(&mut data)
            .map_err(|e| format!("lz4: {}", one_line(&e.to_string()))),
        other => {
            return Err(format!(
                "compression {other:?} is not supported (this reader decodes {SUPPORTED})"
            ));
        }
    };
    let damage = match result {
        Err(e) => Some(format!(
            "decoding stopped after {} of {uncompressed_size} bytes: {e}",
            data.len()
        )),
        Ok(_) if data.len() as u64 > uncompressed_size => {
            data.truncate(uncompressed_size as usize);
            Some(format!(
                "decodes to more than the {uncompressed_size} bytes of its uncompressed size"
            ))
        }
        Ok(_) if (data.len() as u64) < uncompressed_size => Some(format!(
            "decodes to {} bytes, less than its uncompressed size {uncompressed_size}",
            data.len()
        )),
        Ok(_) => None,
    };
    Ok(Inflated { data, damage })
}

/// `text` on one line, without control characters (ANSI escapes included).
pub(crate) fn one_line(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\x1b' {
            // CSI sequence: ESC [ parameters final-byte.
            if chars.peek() == Some(&'[') {
                chars.next();
                for d in chars.by_ref() {
                    if ('@'..='~').contains(&d) {
                        break;
                    }
                }
            }
        } else if c == '\n' || c == '\r' || c == '\t' {
            if !out.ends_with(' ') && !out.is_empty() {
                out.push(' ');
            }
        } else if !c.is_control() {
            out.push(c);
        }
    }
    out.trim().to_owned()
}
