//! Reading omnimpc MCAP logs, tolerant of truncation and corruption.
//!
//! The reader walks the MCAP records itself (opcode, length, body) so that it
//! knows every record's byte offset, and uses the `mcap` crate to parse each
//! record body. It keeps every complete, valid message before the first
//! damage and reports the damage as a [`LogError`] with its byte offset.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::records::{Record, op};

use super::schema::{
    COMMAND_FRAME_SCHEMA_NAME, COMMANDS_TOPIC, CYCLE_PERIOD_KEY, FORMAT_VERSION,
    FORMAT_VERSION_KEY, LOG_METADATA_NAME, MESSAGE_ENCODING, SENSOR_FRAME_SCHEMA_NAME,
    SENSORS_TOPIC, decode_command_frame, decode_sensor_frame,
};
use super::{LogError, chunk, layout};
use crate::{CommandFrame, SensorFrame};

/// Record framing: 1 byte opcode + 8 bytes little-endian length.
const RECORD_HEADER_LEN: usize = 9;

/// A message on a channel this crate does not interpret (e.g. diagnostics).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoggedMessage {
    /// Channel topic.
    pub topic: String,
    /// Schema name of the channel (empty if the channel has no schema).
    pub schema_name: String,
    /// Message encoding of the channel (`json` for this crate's writers).
    pub message_encoding: String,
    /// Sequence number.
    pub sequence: u32,
    /// Log time, ns.
    pub log_time_ns: u64,
    /// Publish time, ns.
    pub publish_time_ns: u64,
    /// Byte offset of the message record in the file.
    pub offset: u64,
    /// The message bytes (JSON text for `json` channels).
    pub data: Vec<u8>,
}

/// Everything complete and valid that was read from a log.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordedLog {
    /// File path or the label given for in-memory bytes.
    pub source: String,
    /// `/sensors` frames, in log-time order (stable: equal times keep file order).
    pub sensor_frames: Vec<SensorFrame>,
    /// `/commands` frames, in log-time order (stable).
    pub command_frames: Vec<CommandFrame>,
    /// Messages on every other channel, in file order.
    pub other_messages: Vec<LoggedMessage>,
    /// Metadata records, by name (a later record of the same name replaces an earlier one).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// The MCAP header's profile string.
    pub profile: String,
    /// The MCAP header's library string.
    pub library: String,
    /// The cycle period from the `omnimpc.log` metadata, ns, if present.
    pub metadata_cycle_period_ns: Option<u64>,
}

impl RecordedLog {
    /// Messages on `topic` among [`other_messages`](Self::other_messages), in file order.
    pub fn messages_on<'a>(&'a self, topic: &'a str) -> impl Iterator<Item = &'a LoggedMessage> {
        self.other_messages.iter().filter(move |m| m.topic == topic)
    }

    /// The control cycle period, ns: the `cycle_period_ns` of the `omnimpc.log`
    /// metadata record if present, else the median of the differences between
    /// consecutive sensor timestamps (the lower median for an even count).
    pub fn cycle_period_ns(&self) -> Result<u64, LogError> {
        if let Some(p) = self.metadata_cycle_period_ns {
            return Ok(p);
        }
        let no_period = |reason: String| LogError::NoCyclePeriod {
            source_name: self.source.clone(),
            reason,
        };
        if self.sensor_frames.len() < 2 {
            return Err(no_period(format!(
                "no {CYCLE_PERIOD_KEY} in the {LOG_METADATA_NAME} metadata and only {} sensor frame(s)",
                self.sensor_frames.len()
            )));
        }
        let mut diffs: Vec<u64> = self
            .sensor_frames
            .windows(2)
            .map(|w| w[1].timestamp_ns - w[0].timestamp_ns)
            .collect();
        diffs.sort_unstable();
        let median = diffs[(diffs.len() - 1) / 2];
        if median == 0 {
            return Err(no_period(
                "the median difference between sensor timestamps is 0".into(),
            ));
        }
        Ok(median)
    }
}

/// The outcome of reading a log: what was read, and the damage if any.
#[derive(Debug)]
pub struct LogRead {
    /// Every complete, valid message before the damage (all of them if `error` is `None`).
    pub log: RecordedLog,
    /// Where and why reading stopped early, or a CRC mismatch found at the end.
    pub error: Option<LogError>,
}

impl LogRead {
    /// The log, or the error if the file was damaged anywhere.
    pub fn into_result(self) -> Result<RecordedLog, LogError> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.log),
        }
    }
}

/// Reads the log file at `path`. Fails only if the file cannot be read; damage
/// inside the file is reported in [`LogRead::error`].
pub fn read_log_file(path: impl AsRef<Path>) -> Result<LogRead, LogError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| {
        if source.kind() == std::io::ErrorKind::NotFound {
            LogError::Open {
                path: path.to_owned(),
                source,
            }
        } else {
            LogError::Read {
                path: path.to_owned(),
                source,
            }
        }
    })?;
    Ok(read_log_bytes(&bytes, &path.display().to_string()))
}

/// Reads a log held in memory; `source_name` names it in errors. Never panics.
pub fn read_log_bytes(bytes: &[u8], source_name: &str) -> LogRead {
    let mut parser = Parser {
        bytes,
        source: source_name,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        log: RecordedLog {
            source: source_name.to_owned(),
            ..RecordedLog::default()
        },
    };
    let error = parser.run().err();
    let mut log = parser.log;
    log.sensor_frames.sort_by_key(|f| f.timestamp_ns);
    log.command_frames.sort_by_key(|f| f.timestamp_ns);
    LogRead { log, error }
}

struct SchemaInfo {
    name: String,
    encoding: String,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Sensors,
    Commands,
    Other,
}

struct ChannelInfo {
    topic: String,
    schema_name: String,
    message_encoding: String,
    kind: Kind,
    /// The channel record's identity, to detect conflicting redefinitions.
    schema_id: u16,
}

struct Parser<'a> {
    bytes: &'a [u8],
    source: &'a str,
    schemas: BTreeMap<u16, SchemaInfo>,
    channels: BTreeMap<u16, ChannelInfo>,
    log: RecordedLog,
}

fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "Header",
        op::FOOTER => "Footer",
        op::SCHEMA => "Schema",
        op::CHANNEL => "Channel",
        op::MESSAGE => "Message",
        op::CHUNK => "Chunk",
        op::MESSAGE_INDEX => "MessageIndex",
        op::CHUNK_INDEX => "ChunkIndex",
        op::ATTACHMENT => "Attachment",
        op::ATTACHMENT_INDEX => "AttachmentIndex",
        op::STATISTICS => "Statistics",
        op::METADATA => "Metadata",
        op::METADATA_INDEX => "MetadataIndex",
        op::SUMMARY_OFFSET => "SummaryOffset",
        op::DATA_END => "DataEnd",
        _ => "unknown",
    }
}

fn mcap_reason(e: mcap::McapError) -> String {
    super::error::mcap_detail(&e)
}

/// One framed record: opcode, body, start offset and offset just past it
/// (offsets relative to the buffer the record was framed in).
struct Framed<'b> {
    opcode: u8,
    body: &'b [u8],
    next: usize,
}

/// Frames the record starting at `pos` in `buf`, or describes why it is incomplete.
fn frame(buf: &[u8], pos: usize) -> Result<Framed<'_>, String> {
    let remaining = buf.len().saturating_sub(pos);
    if remaining < RECORD_HEADER_LEN {
        let kind = buf.get(pos).map_or("a record".to_owned(), |&o| {
            format!("the {} record", record_name(o))
        });
        return Err(format!(
            "{kind} header needs {RECORD_HEADER_LEN} bytes, {remaining} remain"
        ));
    }
    let opcode = buf[pos];
    let mut len_bytes = [0u8; 8];
    len_bytes.copy_from_slice(&buf[pos + 1..pos + RECORD_HEADER_LEN]);
    let len = u64::from_le_bytes(len_bytes);
    let available = remaining - RECORD_HEADER_LEN;
    if len > available as u64 {
        return Err(format!(
            "the {} record (opcode {opcode:#04x}) needs {len} body bytes, {available} remain",
            record_name(opcode)
        ));
    }
    // len <= available <= usize::MAX here.
    let start = pos + RECORD_HEADER_LEN;
    let next = start + len as usize;
    Ok(Framed {
        opcode,
        body: &buf[start..next],
        next,
    })
}

/// The fields of a chunk record, read from a body that may be cut short.
struct ChunkHead<'b> {
    uncompressed_size: u64,
    uncompressed_crc: u32,
    compression: &'b str,
    /// The records length the chunk claims.
    records_len: u64,
    /// The records bytes present (all of them unless the file is cut).
    records: &'b [u8],
    /// Offset of the records from the start of the record (header included).
    records_start: usize,
}

/// A chunk's records bytes, and why decoding stopped early if it did.
struct ChunkPayload<'b> {
    data: std::borrow::Cow<'b, [u8]>,
    damage: Option<String>,
}

fn le_u64(b: &[u8]) -> u64 {
    let mut raw = [0u8; 8];
    raw[..b.len()].copy_from_slice(b);
    u64::from_le_bytes(raw)
}

/// Reads a chunk's fields from `body` (which may end early inside the records).
fn chunk_head(body: &[u8]) -> Result<ChunkHead<'_>, String> {
    const FIXED: usize = 8 + 8 + 8 + 4;
    let short = |field: &str| format!("the chunk's field {field} is not complete");
    if body.len() < FIXED + 4 {
        return Err(short("compression"));
    }
    let uncompressed_size = le_u64(&body[16..24]);
    let uncompressed_crc = le_u64(&body[24..28]) as u32;
    let name_len = le_u64(&body[28..32]) as usize;
    let name_end = (FIXED + 4).saturating_add(name_len);
    if body.len() < name_end.saturating_add(8) {
        return Err(short("compression or records length"));
    }
    let compression = std::str::from_utf8(&body[FIXED + 4..name_end])
        .map_err(|_| "field compression is not UTF-8".to_owned())?;
    let records_len = le_u64(&body[name_end..name_end + 8]);
    let start = name_end + 8;
    let end = start.saturating_add(usize::try_from(records_len).unwrap_or(usize::MAX));
    Ok(ChunkHead {
        uncompressed_size,
        uncompressed_crc,
        compression,
        records_len,
        records: &body[start..end.min(body.len())],
        records_start: RECORD_HEADER_LEN + start,
    })
}

impl Parser<'_> {
    fn truncated(&self, offset: usize, what: String) -> LogError {
        LogError::Truncated {
            source_name: self.source.to_owned(),
            offset: offset as u64,
            what,
        }
    }

    fn malformed(&self, opcode: u8, offset: usize, reason: String) -> LogError {
        LogError::Record {
            source_name: self.source.to_owned(),
            record: record_name(opcode),
            offset: offset as u64,
            reason,
        }
    }

    /// Checks the record's field layout, then parses it with the `mcap` crate.
    fn parse<'b>(&self, opcode: u8, body: &'b [u8], offset: usize) -> Result<Record<'b>, LogError> {
        self.check_layout(opcode, body, offset)?;
        mcap::parse_record(opcode, body).map_err(|e| self.malformed(opcode, offset, mcap_reason(e)))
    }

    fn check_layout(&self, opcode: u8, body: &[u8], offset: usize) -> Result<(), LogError> {
        layout::check(opcode, body, offset + RECORD_HEADER_LEN)
            .map(|_| ())
            .map_err(|reason| self.malformed(opcode, offset, reason))
    }

    fn run(&mut self) -> Result<(), LogError> {
        let bytes = self.bytes;
        let magic = mcap::MAGIC;
        if bytes.len() < magic.len() {
            return if magic.starts_with(bytes) {
                Err(self.truncated(
                    0,
                    format!(
                        "the file has {} bytes, less than the 8-byte MCAP magic",
                        bytes.len()
                    ),
                ))
            } else {
                Err(LogError::BadMagic {
                    source_name: self.source.to_owned(),
                    offset: 0,
                })
            };
        }
        if &bytes[..magic.len()] != magic {
            return Err(LogError::BadMagic {
                source_name: self.source.to_owned(),
                offset: 0,
            });
        }
        let mut pos = magic.len();
        let mut first = true;
        let mut in_summary = false;
        loop {
            if pos == bytes.len() {
                return Err(self.truncated(
                    pos,
                    if in_summary {
                        "the file ends inside the summary section, before the Footer".into()
                    } else {
                        "the file ends before the DataEnd record".into()
                    },
                ));
            }
            let framed = match frame(bytes, pos) {
                Ok(framed) => framed,
                Err(what) if bytes[pos] == op::CHUNK && !first && !in_summary => {
                    let body = bytes.get(pos + RECORD_HEADER_LEN..).unwrap_or_default();
                    return Err(self.cut_chunk(body, pos, what));
                }
                Err(what) => return Err(self.truncated(pos, what)),
            };
            let opcode = framed.opcode;
            if first && opcode != op::HEADER {
                return Err(self.malformed(
                    opcode,
                    pos,
                    "the first record must be a Header".into(),
                ));
            }
            match opcode {
                op::HEADER => {
                    if !first {
                        return Err(self.malformed(opcode, pos, "a second Header record".into()));
                    }
                    if let Record::Header(h) = self.parse(opcode, framed.body, pos)? {
                        self.log.profile = h.profile;
                        self.log.library = h.library;
                    }
                }
                op::FOOTER => {
                    self.parse(opcode, framed.body, pos)?;
                    return self.closing_magic(framed.next);
                }
                _ if in_summary => self.check_layout(opcode, framed.body, pos)?,
                op::DATA_END => {
                    if let Record::DataEnd(end) = self.parse(opcode, framed.body, pos)? {
                        let stored = end.data_section_crc;
                        if stored != 0 {
                            let computed = crc32fast::hash(&bytes[..pos]);
                            if computed != stored {
                                return Err(LogError::Crc {
                                    source_name: self.source.to_owned(),
                                    section: "data section",
                                    offset: pos as u64,
                                    stored,
                                    computed,
                                });
                            }
                        }
                    }
                    in_summary = true;
                }
                op::CHUNK => self.chunk(framed.body, pos)?,
                op::SCHEMA | op::CHANNEL | op::MESSAGE | op::METADATA => {
                    self.data_record(opcode, framed.body, pos)?
                }
                // Indexes, attachments, statistics, private and unknown records
                // are skipped once their fields are seen to fit.
                _ => self.check_layout(opcode, framed.body, pos)?,
            }
            first = false;
            pos = framed.next;
        }
    }

    fn closing_magic(&self, pos: usize) -> Result<(), LogError> {
        let rest = &self.bytes[pos..];
        let magic = mcap::MAGIC;
        if rest.len() < magic.len() {
            return if magic.starts_with(rest) {
                Err(self.truncated(
                    pos,
                    format!("the closing magic has {} of its 8 bytes", rest.len()),
                ))
            } else {
                Err(LogError::BadMagic {
                    source_name: self.source.to_owned(),
                    offset: pos as u64,
                })
            };
        }
        if &rest[..magic.len()] != magic {
            return Err(LogError::BadMagic {
                source_name: self.source.to_owned(),
                offset: pos as u64,
            });
        }
        if rest.len() > magic.len() {
            return Err(LogError::TrailingBytes {
                source_name: self.source.to_owned(),
                offset: (pos + magic.len()) as u64,
                count: (rest.len() - magic.len()) as u64,
            });
        }
        Ok(())
    }

    fn chunk(&mut self, body: &[u8], offset: usize) -> Result<(), LogError> {
        self.check_layout(op::CHUNK, body, offset)?;
        let head = chunk_head(body).map_err(|r| self.malformed(op::CHUNK, offset, r))?;
        let records = self.chunk_payload(&head, offset)?;
        let damage = records.damage.clone();
        if damage.is_none() && head.uncompressed_crc != 0 {
            let computed = crc32fast::hash(&records.data);
            if computed != head.uncompressed_crc {
                return Err(LogError::Crc {
                    source_name: self.source.to_owned(),
                    section: "chunk",
                    offset: offset as u64,
                    stored: head.uncompressed_crc,
                    computed,
                });
            }
        }
        let base = (head.compression.is_empty()).then_some(offset + head.records_start);
        let cut = self.chunk_records(&records.data, offset, base)?;
        let reason = match (damage, cut) {
            (None, None) => return Ok(()),
            (Some(damage), None) => damage,
            (None, Some(cut)) => format!("the records end inside a record {cut}"),
            (Some(damage), Some(cut)) => format!("{damage}; the last record is cut {cut}"),
        };
        Err(self.malformed(op::CHUNK, offset, reason))
    }

    /// A chunk record that the end of the file cuts short: reads the complete
    /// records of the part that is there, then reports the cut.
    fn cut_chunk(&mut self, body: &[u8], offset: usize, what: String) -> LogError {
        let head = match chunk_head(body) {
            Ok(head) => head,
            Err(reason) => return self.truncated(offset, format!("{what}; {reason}")),
        };
        let records = match self.chunk_payload(&head, offset) {
            Ok(records) => records,
            Err(e) => return e,
        };
        let base = (head.compression.is_empty()).then_some(offset + head.records_start);
        match self.chunk_records(&records.data, offset, base) {
            Err(e) => e,
            Ok(cut) => {
                let n = self.log.sensor_frames.len() + self.log.command_frames.len();
                let at = cut.unwrap_or_else(|| "at the end of the bytes decoded".into());
                self.truncated(
                    offset,
                    format!("{what}; the chunk's complete records before the cut were read ({n} frames so far); the cut is {at}"),
                )
            }
        }
    }

    /// The chunk's records bytes: borrowed when uncompressed, else decoded
    /// (bounded by the claimed size and [`chunk::MAX_CHUNK_BYTES`]).
    fn chunk_payload<'b>(
        &self,
        head: &ChunkHead<'b>,
        offset: usize,
    ) -> Result<ChunkPayload<'b>, LogError> {
        let bad = |reason: String| self.malformed(op::CHUNK, offset, reason);
        if head.compression.is_empty() {
            if head.uncompressed_size != head.records_len {
                return Err(bad(format!(
                    "field uncompressed_size: {} differs from the {} bytes of records of an uncompressed chunk",
                    head.uncompressed_size, head.records_len
                )));
            }
            return Ok(ChunkPayload {
                data: std::borrow::Cow::Borrowed(head.records),
                damage: None,
            });
        }
        if head.uncompressed_size > chunk::MAX_CHUNK_BYTES {
            return Err(bad(format!(
                "field uncompressed_size: {} bytes exceeds the reader's limit of {} bytes",
                head.uncompressed_size,
                chunk::MAX_CHUNK_BYTES
            )));
        }
        let inflated = chunk::inflate(head.compression, head.records, head.uncompressed_size)
            .map_err(|_| LogError::Compression {
                source_name: self.source.to_owned(),
                offset: offset as u64,
                compression: head.compression.to_owned(),
            })?;
        Ok(ChunkPayload {
            data: std::borrow::Cow::Owned(inflated.data),
            damage: inflated.damage,
        })
    }

    /// Reads the records of a chunk (`base`: their file offset if the chunk is
    /// uncompressed). `Ok(Some(where))` if the bytes end inside a record.
    fn chunk_records(
        &mut self,
        records: &[u8],
        offset: usize,
        base: Option<usize>,
    ) -> Result<Option<String>, LogError> {
        let place = |pos: usize| match base {
            Some(base) => format!("at byte offset {}", base + pos),
            None => format!("at byte {pos} of the chunk's decompressed records"),
        };
        let mut pos = 0;
        while pos < records.len() {
            let framed = match frame(records, pos) {
                Ok(framed) => framed,
                Err(what) => return Ok(Some(format!("{}: {what}", place(pos)))),
            };
            // A record inside a compressed chunk is named by the chunk's offset.
            let at = base.map_or(offset, |b| b + pos);
            match framed.opcode {
                op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                    self.data_record(framed.opcode, framed.body, at)?
                }
                other => {
                    return Err(self.malformed(
                        other,
                        at,
                        format!(
                            "{}: only Schema, Channel and Message records may appear in a chunk",
                            place(pos)
                        ),
                    ));
                }
            }
            pos = framed.next;
        }
        Ok(None)
    }

    fn data_record(&mut self, opcode: u8, body: &[u8], offset: usize) -> Result<(), LogError> {
        match self.parse(opcode, body, offset)? {
            Record::Schema { header, .. } => {
                if header.id == 0 {
                    return Err(self.malformed(opcode, offset, "schema id 0 is reserved".into()));
                }
                self.schemas.insert(
                    header.id,
                    SchemaInfo {
                        name: header.name,
                        encoding: header.encoding,
                    },
                );
            }
            Record::Channel(c) => self.channel(c, offset)?,
            Record::Message { header, data } => self.message(header, &data, offset)?,
            Record::Metadata(m) => self.metadata(m)?,
            _ => {}
        }
        Ok(())
    }

    fn channel(&mut self, c: mcap::records::Channel, offset: usize) -> Result<(), LogError> {
        let channel_error = |reason: String| LogError::Channel {
            source_name: self.source.to_owned(),
            topic: c.topic.clone(),
            channel_id: c.id,
            offset: offset as u64,
            reason,
        };
        let (schema_name, schema_encoding) = if c.schema_id == 0 {
            (String::new(), String::new())
        } else {
            match self.schemas.get(&c.schema_id) {
                Some(s) => (s.name.clone(), s.encoding.clone()),
                None => {
                    return Err(channel_error(format!(
                        "refers to schema id {} which no earlier Schema record defines",
                        c.schema_id
                    )));
                }
            }
        };
        let expected = match c.topic.as_str() {
            SENSORS_TOPIC => Some((Kind::Sensors, SENSOR_FRAME_SCHEMA_NAME)),
            COMMANDS_TOPIC => Some((Kind::Commands, COMMAND_FRAME_SCHEMA_NAME)),
            _ => None,
        };
        let kind = match expected {
            Some((kind, name)) => {
                if schema_name != name {
                    return Err(channel_error(format!(
                        "schema {schema_name:?} is not supported (this reader reads {name})"
                    )));
                }
                if c.message_encoding != MESSAGE_ENCODING {
                    return Err(channel_error(format!(
                        "message encoding {:?} is not supported (expected {MESSAGE_ENCODING:?})",
                        c.message_encoding
                    )));
                }
                if schema_encoding != super::schema::SCHEMA_ENCODING {
                    return Err(channel_error(format!(
                        "schema encoding {schema_encoding:?} is not supported (expected \"jsonschema\")"
                    )));
                }
                if self
                    .channels
                    .iter()
                    .any(|(&id, ch)| ch.kind == kind && id != c.id)
                {
                    return Err(channel_error(format!(
                        "a second channel on {} (only one is allowed)",
                        c.topic
                    )));
                }
                kind
            }
            None => Kind::Other,
        };
        if let Some(old) = self.channels.get(&c.id) {
            if old.topic != c.topic
                || old.schema_id != c.schema_id
                || old.message_encoding != c.message_encoding
            {
                return Err(channel_error(format!(
                    "redefines channel id {} (was {} with schema id {})",
                    c.id, old.topic, old.schema_id
                )));
            }
            return Ok(());
        }
        self.channels.insert(
            c.id,
            ChannelInfo {
                topic: c.topic,
                schema_name,
                message_encoding: c.message_encoding,
                kind,
                schema_id: c.schema_id,
            },
        );
        Ok(())
    }

    fn message(
        &mut self,
        header: mcap::records::MessageHeader,
        data: &[u8],
        offset: usize,
    ) -> Result<(), LogError> {
        let Some(channel) = self.channels.get(&header.channel_id) else {
            return Err(self.malformed(
                op::MESSAGE,
                offset,
                format!(
                    "message {} refers to channel id {} which no earlier Channel record defines",
                    header.sequence, header.channel_id
                ),
            ));
        };
        let invalid = |reason: String| LogError::Message {
            source_name: self.source.to_owned(),
            topic: channel.topic.clone(),
            schema: channel.schema_name.clone(),
            sequence: header.sequence,
            offset: offset as u64,
            reason,
        };
        let check_times = |timestamp_ns: u64| {
            if header.log_time != timestamp_ns || header.publish_time != timestamp_ns {
                Err(invalid(format!(
                    "log_time {} and publish_time {} must both equal timestamp_ns {}",
                    header.log_time, header.publish_time, timestamp_ns
                )))
            } else {
                Ok(())
            }
        };
        match channel.kind {
            Kind::Sensors => {
                let frame = decode_sensor_frame(data).map_err(invalid)?;
                check_times(frame.timestamp_ns)?;
                self.log.sensor_frames.push(frame);
            }
            Kind::Commands => {
                let frame = decode_command_frame(data).map_err(invalid)?;
                check_times(frame.timestamp_ns)?;
                self.log.command_frames.push(frame);
            }
            Kind::Other => {
                if channel.message_encoding == MESSAGE_ENCODING
                    && let Err(e) = serde_json::from_slice::<serde::de::IgnoredAny>(data)
                {
                    return Err(invalid(format!("not valid JSON: {e}")));
                }
                let message = LoggedMessage {
                    topic: channel.topic.clone(),
                    schema_name: channel.schema_name.clone(),
                    message_encoding: channel.message_encoding.clone(),
                    sequence: header.sequence,
                    log_time_ns: header.log_time,
                    publish_time_ns: header.publish_time,
                    offset: offset as u64,
                    data: data.to_vec(),
                };
                self.log.other_messages.push(message);
            }
        }
        Ok(())
    }

    fn metadata(&mut self, m: mcap::records::Metadata) -> Result<(), LogError> {
        if m.name == LOG_METADATA_NAME {
            let bad = |key: &str, value: &str, reason: String| LogError::Metadata {
                source_name: self.source.to_owned(),
                name: m.name.clone(),
                key: key.to_owned(),
                value: value.to_owned(),
                reason,
            };
            match m.metadata.get(FORMAT_VERSION_KEY) {
                Some(v) if v == FORMAT_VERSION => {}
                Some(v) => {
                    return Err(bad(
                        FORMAT_VERSION_KEY,
                        v,
                        format!("unsupported format version (this reader reads {FORMAT_VERSION})"),
                    ));
                }
                None => return Err(bad(FORMAT_VERSION_KEY, "", "missing".into())),
            }
            if let Some(v) = m.metadata.get(CYCLE_PERIOD_KEY) {
                match v.parse::<u64>() {
                    Ok(p) if p > 0 => self.log.metadata_cycle_period_ns = Some(p),
                    _ => {
                        return Err(bad(
                            CYCLE_PERIOD_KEY,
                            v,
                            "expected a positive decimal integer (ns)".into(),
                        ));
                    }
                }
            }
        }
        self.log.metadata.insert(m.name, m.metadata);
        Ok(())
    }
}
