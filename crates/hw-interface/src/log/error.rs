//! Errors of MCAP recording and replay.

use std::path::PathBuf;

/// Why a log could not be written or read. Every variant names the file (or
/// the writer's label), and where applicable the channel, the byte offset and
/// the message sequence number.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// A log file could not be opened for reading.
    #[error("cannot open log {path}: {source}")]
    Open {
        /// The path that was asked for.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A log file could not be read.
    #[error("cannot read log {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A log file could not be created.
    #[error("cannot create log {path}: {source}")]
    Create {
        /// The path that was asked for.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Writing a record failed (I/O error underneath, or the MCAP writer refused).
    #[error("{target}: writing {what} failed: {}", mcap_detail(.source))]
    Write {
        /// The file or writer label.
        target: String,
        /// Which record: e.g. `message 12 on /sensors`, `footer`.
        what: String,
        /// The MCAP writer's error.
        source: mcap::McapError,
    },
    /// Flushing the finished log to its sink failed.
    #[error("{target}: flushing the finished log failed: {source}")]
    Flush {
        /// The file or writer label.
        target: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A value could not be encoded as JSON.
    #[error("{target}: encoding message {sequence} on {topic} as JSON failed: {source}")]
    Encode {
        /// The file or writer label.
        target: String,
        /// Channel topic.
        topic: String,
        /// Sequence number the message would have had.
        sequence: u32,
        /// serde_json's error.
        source: serde_json::Error,
    },
    /// A channel handle that this writer did not hand out.
    #[error("{target}: no channel with id {channel_id} was registered on this writer")]
    UnknownChannelHandle {
        /// The file or writer label.
        target: String,
        /// The handle's id.
        channel_id: u16,
    },
    /// Recording stopped after an earlier write error (the recorder keeps the first error).
    #[error("{target}: recording stopped after an earlier error: {reason}")]
    Stopped {
        /// The file or writer label.
        target: String,
        /// The earlier error.
        reason: String,
    },
    /// A channel was registered with an invalid topic or schema.
    #[error("{target}: cannot register channel {topic}: {reason}")]
    BadChannel {
        /// The file or writer label.
        target: String,
        /// Channel topic.
        topic: String,
        /// What is wrong.
        reason: String,
    },
    /// The file does not start with the MCAP magic, or does not end with it.
    #[error("{source_name}: bad MCAP magic at byte offset {offset}")]
    BadMagic {
        /// The file (or the label given for in-memory bytes).
        source_name: String,
        /// Where the magic was expected.
        offset: u64,
    },
    /// The file ends in the middle of a record, or before its footer.
    #[error("{source_name}: truncated at byte offset {offset}: {what}")]
    Truncated {
        /// The file (or the label given for in-memory bytes).
        source_name: String,
        /// Start of the incomplete record (or end of file if the cut is between records).
        offset: u64,
        /// What was missing.
        what: String,
    },
    /// A record's content is malformed.
    #[error("{source_name}: malformed {record} record at byte offset {offset}: {reason}")]
    Record {
        /// The file (or the label given for in-memory bytes).
        source_name: String,
        /// Record kind, e.g. `Channel`, `Message`.
        record: &'static str,
        /// Start of the record.
        offset: u64,
        /// What is wrong.
        reason: String,
    },
    /// A channel this crate interprets has the wrong schema or encoding.
    #[error("{source_name}: channel {topic} (id {channel_id}) at byte offset {offset}: {reason}")]
    Channel {
        /// The file (or the label given for in-memory bytes).
        source_name: String,
        /// Channel topic.
        topic: String,
        /// Channel id in the file.
        channel_id: u16,
        /// Start of the channel record.
        offset: u64,
        /// What is wrong.
        reason: String,
    },
    /// A message does not parse against its channel's schema.
    #[error(
        "{source_name}: message {sequence} on channel {topic} (schema {schema}) at byte offset {offset} is invalid: {reason}"
    )]
    Message {
        /// The file (or the label given for in-memory bytes).
        source_name: String,
        /// Channel topic.
        topic: String,
        /// Schema name of the channel.
        schema: String,
        /// The message's sequence number.
        sequence: u32,
        /// Start of the message record.
        offset: u64,
        /// What is wrong.
        reason: String,
    },
    /// A stored CRC does not match the bytes it covers.
    #[error(
        "{source_name}: {section} CRC mismatch (stored {stored:08x}, computed {computed:08x}) checked at byte offset {offset}"
    )]
    Crc {
        /// The file (or the label given for in-memory bytes).
        source_name: String,
        /// `data section` or `chunk`.
        section: &'static str,
        /// Offset of the record holding the CRC.
        offset: u64,
        /// CRC stored in the file.
        stored: u32,
        /// CRC of the bytes read.
        computed: u32,
    },
    /// A chunk uses a compression this build cannot read.
    #[error(
        "{source_name}: Chunk record at byte offset {offset}: field compression: {compression:?} cannot be decoded (this reader decodes \"\" (none), \"zstd\" and \"lz4\")"
    )]
    Compression {
        /// The file (or the label given for in-memory bytes).
        source_name: String,
        /// Start of the chunk record.
        offset: u64,
        /// The chunk's compression string.
        compression: String,
    },
    /// A metadata value has the wrong form or an unsupported version.
    #[error("{source_name}: metadata {name}.{key} = {value:?}: {reason}")]
    Metadata {
        /// The file (or the label given for in-memory bytes).
        source_name: String,
        /// Metadata record name.
        name: String,
        /// Key in the record.
        key: String,
        /// The value found.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// Bytes follow the closing magic.
    #[error(
        "{source_name}: {count} unexpected bytes after the closing magic at byte offset {offset}"
    )]
    TrailingBytes {
        /// The file (or the label given for in-memory bytes).
        source_name: String,
        /// First extra byte.
        offset: u64,
        /// Number of extra bytes.
        count: u64,
    },
    /// The cycle period is neither in the metadata nor derivable from the frames.
    #[error("{source_name}: no cycle period: {reason}")]
    NoCyclePeriod {
        /// The file (or the label given for in-memory bytes).
        source_name: String,
        /// Why it could not be derived.
        reason: String,
    },
}

/// The MCAP error with the underlying I/O or parse error spelled out, on one
/// line: the parser's root cause (its backtrace, with colours and source
/// paths, is dropped), first line only, without control characters.
pub(crate) fn mcap_detail(e: &mcap::McapError) -> String {
    let text = match e {
        mcap::McapError::Io(io) => format!("I/O error: {io}"),
        // The root cause, without binrw's backtrace (source paths, colours).
        mcap::McapError::Parse(parse) => {
            format!("the MCAP parser: {}", parse.root_cause())
        }
        other => other.to_string(),
    };
    let first = text
        .lines()
        .map(super::chunk::one_line)
        .find(|l| !l.is_empty())
        .unwrap_or_default();
    first.chars().take(200).collect()
}
