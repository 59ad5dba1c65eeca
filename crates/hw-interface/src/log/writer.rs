//! Writing MCAP logs: the standalone [`McapLogWriter`] and the [`McapRecorder`]
//! that wraps any driver.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Cursor, Seek, SeekFrom, Write};
use std::path::Path;

use mcap::records::{MessageHeader, Metadata};
use mcap::{WriteOptions, Writer};
use serde::Serialize;

use super::LogError;
use super::compress::{ChunkCompression, compress_log};
use super::schema::{
    COMMAND_FRAME_JSON_SCHEMA, COMMAND_FRAME_SCHEMA_NAME, COMMANDS_TOPIC, CYCLE_PERIOD_KEY,
    FORMAT_VERSION, FORMAT_VERSION_KEY, LOG_METADATA_NAME, MESSAGE_ENCODING, PROFILE,
    SCHEMA_ENCODING, SENSOR_FRAME_JSON_SCHEMA, SENSOR_FRAME_SCHEMA_NAME, SENSORS_TOPIC,
    encode_command_frame, encode_sensor_frame,
};
use crate::{CommandFrame, HwError, LEG_JOINT_NAMES, RobotDriver, SensorFrame, WHEEL_NAMES};

/// Library string written in the MCAP header (this crate and its version).
pub const LIBRARY: &str = concat!("omnimpc-hw-interface/", env!("CARGO_PKG_VERSION"));

/// Initial capacity of the JSON scratch buffer, bytes (a sensor frame is about 400).
const SCRATCH_CAPACITY: usize = 4096;

/// How [`McapLogWriter`] lays out the file.
///
/// The default is the crash-safe layout: no chunks, every record written as it
/// comes, so a file cut short keeps every message before the cut.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LogWriterOptions {
    /// `None` (default): unchunked. `Some(n)`: records are grouped in
    /// uncompressed chunks of about `n` bytes, each followed by its message
    /// indexes, and the summary holds chunk indexes and statistics (an
    /// indexed file, as the official MCAP writers make). A crash loses the
    /// chunk being filled.
    pub chunk_size: Option<u64>,
    /// `None` (default): chunks stay uncompressed. `Some(c)`: the file is
    /// chunked (`chunk_size`, or [`DEFAULT_COMPRESSED_CHUNK_SIZE`] if that is
    /// `None`) and every chunk is compressed with `c` when the log is
    /// finished: the log is kept in memory until
    /// [`finish`](McapLogWriter::finish), which writes the compressed,
    /// indexed file ([`compress_log`]) to the sink. A crash before `finish`
    /// loses the whole log: use it for logs that are finished normally
    /// (recorded runs to share), not for a robot's flight recorder.
    pub compression: Option<ChunkCompression>,
}

/// Chunk size of a compressed log whose [`LogWriterOptions::chunk_size`] is
/// `None`, bytes (1 MiB).
pub const DEFAULT_COMPRESSED_CHUNK_SIZE: u64 = 1 << 20;

/// Where the MCAP writer's bytes go: straight to the sink, or into memory
/// until the log is finished and compressed.
enum Sink<W> {
    Direct(W),
    Buffered { buffer: Cursor<Vec<u8>>, sink: W },
}

impl<W: Write> Write for Sink<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Self::Direct(w) => w.write(buf),
            Self::Buffered { buffer, .. } => buffer.write(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Self::Direct(w) => w.flush(),
            Self::Buffered { .. } => Ok(()),
        }
    }
}

impl<W: Seek> Seek for Sink<W> {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        match self {
            Self::Direct(w) => w.seek(pos),
            Self::Buffered { buffer, .. } => buffer.seek(pos),
        }
    }
}

/// A channel registered with [`McapLogWriter::register_channel`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChannelHandle {
    id: u16,
    index: usize,
}

impl ChannelHandle {
    /// The channel id in the MCAP file.
    pub fn channel_id(&self) -> u16 {
        self.id
    }
}

#[derive(Debug)]
struct ExtraChannel {
    id: u16,
    topic: String,
    next_sequence: u32,
}

/// Writes an omnimpc log (MCAP, JSON messages; unchunked unless
/// [`LogWriterOptions::chunk_size`] says otherwise) to any seekable sink.
///
/// Construction writes the header, the `/sensors` and `/commands` schemas and
/// channels and the `omnimpc.log` metadata record. By default messages are
/// written as they come, unchunked, so a file cut short still holds every
/// message written before the cut. The output depends only on the calls made: two
/// writers fed the same calls produce the same bytes.
///
/// ```
/// use std::io::Cursor;
/// use omnimpc_hw_interface::{SensorFrame, log::{McapLogWriter, read_log_bytes}};
/// let mut log = McapLogWriter::new(Cursor::new(Vec::new()), "doc", Some(10_000_000))?;
/// let diag = log.register_channel("/diagnostics", "example.Diag.v1",
///     r#"{"type":"object","properties":{"cost":{"type":"number"}}}"#)?;
/// log.write_sensor_frame(&SensorFrame { timestamp_ns: 5, ..SensorFrame::default() })?;
/// log.write_message(diag, 5, &serde_json::json!({"cost": 0.5}))?;
/// let bytes = log.finish()?.into_inner();
/// let read = read_log_bytes(&bytes, "doc");
/// assert!(read.error.is_none());
/// assert_eq!(read.log.sensor_frames.len(), 1);
/// assert_eq!(read.log.messages_on("/diagnostics").count(), 1);
/// # Ok::<(), omnimpc_hw_interface::log::LogError>(())
/// ```
pub struct McapLogWriter<W: Write + Seek> {
    writer: Writer<Sink<W>>,
    compression: Option<ChunkCompression>,
    target: String,
    scratch: Vec<u8>,
    sensors_channel: u16,
    commands_channel: u16,
    sensor_sequence: u32,
    command_sequence: u32,
    extra: Vec<ExtraChannel>,
}

impl<W: Write + Seek> std::fmt::Debug for McapLogWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapLogWriter")
            .field("target", &self.target)
            .field("sensor_sequence", &self.sensor_sequence)
            .field("command_sequence", &self.command_sequence)
            .field("extra", &self.extra)
            .finish_non_exhaustive()
    }
}

impl McapLogWriter<BufWriter<File>> {
    /// Creates (or truncates) the file at `path` and starts a log in it.
    pub fn create(path: impl AsRef<Path>, cycle_period_ns: Option<u64>) -> Result<Self, LogError> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|source| LogError::Create {
            path: path.to_owned(),
            source,
        })?;
        Self::new(
            BufWriter::new(file),
            &path.display().to_string(),
            cycle_period_ns,
        )
    }
}

impl<W: Write + Seek> McapLogWriter<W> {
    /// Starts a log in `sink`. `target` names the sink in error messages (a path,
    /// or e.g. `"memory"`). `cycle_period_ns` is stored in the metadata so a
    /// replay knows the cycle; `None` leaves it to the replay to infer.
    pub fn new(sink: W, target: &str, cycle_period_ns: Option<u64>) -> Result<Self, LogError> {
        Self::with_options(sink, target, cycle_period_ns, LogWriterOptions::default())
    }

    /// As [`new`](Self::new), with the file layout of `options`.
    pub fn with_options(
        sink: W,
        target: &str,
        cycle_period_ns: Option<u64>,
        layout: LogWriterOptions,
    ) -> Result<Self, LogError> {
        let target = target.to_owned();
        let werr = |what: &str| {
            let target = target.clone();
            let what = what.to_owned();
            move |source| LogError::Write {
                target,
                what,
                source,
            }
        };
        let chunk_size = match layout.compression {
            Some(_) => Some(layout.chunk_size.unwrap_or(DEFAULT_COMPRESSED_CHUNK_SIZE)),
            None => layout.chunk_size,
        };
        let options = WriteOptions::new()
            .compression(None)
            .use_chunks(chunk_size.is_some())
            .chunk_size(chunk_size)
            .profile(PROFILE)
            .library(LIBRARY);
        let sink = match layout.compression {
            Some(_) => Sink::Buffered {
                buffer: Cursor::new(Vec::new()),
                sink,
            },
            None => Sink::Direct(sink),
        };
        let mut writer = Writer::with_options(sink, options).map_err(werr("header"))?;
        let empty = BTreeMap::new();
        // A JSON schema and one channel of it on `topic`.
        let mut add = |schema_name: &str, json_schema: &str, topic: &str| {
            let schema = writer
                .add_schema(schema_name, SCHEMA_ENCODING, json_schema.as_bytes())
                .map_err(werr(&format!("schema {schema_name}")))?;
            writer
                .add_channel(schema, topic, MESSAGE_ENCODING, &empty)
                .map_err(werr(&format!("channel {topic}")))
        };
        let sensors_channel = add(
            SENSOR_FRAME_SCHEMA_NAME,
            SENSOR_FRAME_JSON_SCHEMA,
            SENSORS_TOPIC,
        )?;
        let commands_channel = add(
            COMMAND_FRAME_SCHEMA_NAME,
            COMMAND_FRAME_JSON_SCHEMA,
            COMMANDS_TOPIC,
        )?;
        let mut meta = BTreeMap::new();
        meta.insert(FORMAT_VERSION_KEY.to_owned(), FORMAT_VERSION.to_owned());
        if let Some(period) = cycle_period_ns {
            meta.insert(CYCLE_PERIOD_KEY.to_owned(), period.to_string());
        }
        meta.insert("robot".to_owned(), "pepper".to_owned());
        meta.insert("wheel_names".to_owned(), WHEEL_NAMES.join(","));
        meta.insert("leg_joint_names".to_owned(), LEG_JOINT_NAMES.join(","));
        writer
            .write_metadata(&Metadata {
                name: LOG_METADATA_NAME.to_owned(),
                metadata: meta,
            })
            .map_err(werr("metadata omnimpc.log"))?;
        Ok(Self {
            writer,
            compression: layout.compression,
            target,
            scratch: Vec::with_capacity(SCRATCH_CAPACITY),
            sensors_channel,
            commands_channel,
            sensor_sequence: 0,
            command_sequence: 0,
            extra: Vec::new(),
        })
    }

    /// The label naming this writer's sink in errors.
    pub fn target(&self) -> &str {
        &self.target
    }

    /// Registers an extra channel (e.g. controller diagnostics) with its JSON
    /// schema. `schema_name` should be versioned (`omnimpc.Diagnostics.v1`); the
    /// schema should be flat (see `docs/log-format.md`). Allocates; call at
    /// construction time.
    pub fn register_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
    ) -> Result<ChannelHandle, LogError> {
        let bad = |reason: String| LogError::BadChannel {
            target: self.target.clone(),
            topic: topic.to_owned(),
            reason,
        };
        if topic.is_empty() {
            return Err(bad("the topic is empty".into()));
        }
        if topic == SENSORS_TOPIC
            || topic == COMMANDS_TOPIC
            || self.extra.iter().any(|c| c.topic == topic)
        {
            return Err(bad("the topic is already registered".into()));
        }
        if schema_name.is_empty() {
            return Err(bad("the schema name is empty".into()));
        }
        match serde_json::from_str::<serde_json::Value>(json_schema) {
            Ok(serde_json::Value::Object(_)) => {}
            Ok(_) => return Err(bad("the JSON schema is not a JSON object".into())),
            Err(e) => return Err(bad(format!("the JSON schema is not valid JSON: {e}"))),
        }
        let target = self.target.clone();
        let what = format!("channel {topic}");
        let schema = self
            .writer
            .add_schema(schema_name, SCHEMA_ENCODING, json_schema.as_bytes())
            .map_err(|source| LogError::Write {
                target: target.clone(),
                what: what.clone(),
                source,
            })?;
        let id = self
            .writer
            .add_channel(schema, topic, MESSAGE_ENCODING, &BTreeMap::new())
            .map_err(|source| LogError::Write {
                target,
                what,
                source,
            })?;
        self.extra.push(ExtraChannel {
            id,
            topic: topic.to_owned(),
            next_sequence: 0,
        });
        Ok(ChannelHandle {
            id,
            index: self.extra.len() - 1,
        })
    }

    /// Writes a metadata record (e.g. the controller configuration). The name
    /// `omnimpc.log` is reserved.
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        if name == LOG_METADATA_NAME {
            return Err(LogError::BadChannel {
                target: self.target.clone(),
                topic: format!("metadata {name}"),
                reason: "this metadata name is reserved for the log description".into(),
            });
        }
        self.writer
            .write_metadata(&Metadata {
                name: name.to_owned(),
                metadata: entries.clone(),
            })
            .map_err(|source| LogError::Write {
                target: self.target.clone(),
                what: format!("metadata {name}"),
                source,
            })
    }

    /// Writes one sensor frame to `/sensors`, `log_time = publish_time = timestamp_ns`.
    pub fn write_sensor_frame(&mut self, frame: &SensorFrame) -> Result<(), LogError> {
        let (channel, sequence) = (self.sensors_channel, self.sensor_sequence);
        self.write_frame(
            SENSORS_TOPIC,
            channel,
            sequence,
            frame.timestamp_ns,
            |out| encode_sensor_frame(frame, out),
        )?;
        self.sensor_sequence = sequence.wrapping_add(1);
        Ok(())
    }

    /// Writes one command frame to `/commands`, `log_time = publish_time = timestamp_ns`.
    pub fn write_command_frame(&mut self, frame: &CommandFrame) -> Result<(), LogError> {
        let (channel, sequence) = (self.commands_channel, self.command_sequence);
        self.write_frame(
            COMMANDS_TOPIC,
            channel,
            sequence,
            frame.timestamp_ns,
            |out| encode_command_frame(frame, out),
        )?;
        self.command_sequence = sequence.wrapping_add(1);
        Ok(())
    }

    /// Encodes one frame into the scratch buffer with `encode` and writes it
    /// on `channel` (of `topic`) as message `sequence`.
    fn write_frame(
        &mut self,
        topic: &str,
        channel: u16,
        sequence: u32,
        timestamp_ns: u64,
        encode: impl FnOnce(&mut Vec<u8>) -> serde_json::Result<()>,
    ) -> Result<(), LogError> {
        self.scratch.clear();
        if let Err(source) = encode(&mut self.scratch) {
            return Err(self.encode_error(topic, sequence, source));
        }
        self.write_scratch(channel, sequence, timestamp_ns)
    }

    /// Writes `value` as JSON on a registered channel, with
    /// `log_time = publish_time = log_time_ns`.
    ///
    /// serde_json writes a non-finite `f64` as `null`: encode such values
    /// yourself if they matter. Does not allocate once the scratch buffer is
    /// large enough (unless `value`'s `Serialize` does).
    pub fn write_message<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelHandle,
        log_time_ns: u64,
        value: &T,
    ) -> Result<(), LogError> {
        let Some(extra) = self.extra.get(channel.index).filter(|c| c.id == channel.id) else {
            return Err(LogError::UnknownChannelHandle {
                target: self.target.clone(),
                channel_id: channel.id,
            });
        };
        let sequence = extra.next_sequence;
        self.scratch.clear();
        if let Err(source) = serde_json::to_writer(&mut self.scratch, value) {
            let topic = extra.topic.clone();
            return Err(self.encode_error(&topic, sequence, source));
        }
        self.write_scratch(channel.id, sequence, log_time_ns)?;
        if let Some(extra) = self.extra.get_mut(channel.index) {
            extra.next_sequence = sequence.wrapping_add(1);
        }
        Ok(())
    }

    fn encode_error(&self, topic: &str, sequence: u32, source: serde_json::Error) -> LogError {
        LogError::Encode {
            target: self.target.clone(),
            topic: topic.to_owned(),
            sequence,
            source,
        }
    }

    fn topic_of(&self, channel_id: u16) -> &str {
        if channel_id == self.sensors_channel {
            SENSORS_TOPIC
        } else if channel_id == self.commands_channel {
            COMMANDS_TOPIC
        } else {
            self.extra
                .iter()
                .find(|c| c.id == channel_id)
                .map_or("?", |c| c.topic.as_str())
        }
    }

    fn write_scratch(
        &mut self,
        channel_id: u16,
        sequence: u32,
        time_ns: u64,
    ) -> Result<(), LogError> {
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        match self.writer.write_to_known_channel(&header, &self.scratch) {
            Ok(()) => Ok(()),
            Err(source) => Err(LogError::Write {
                target: self.target.clone(),
                what: format!("message {sequence} on {}", self.topic_of(channel_id)),
                source,
            }),
        }
    }

    /// Writes the data end, summary and footer (and, with
    /// [`LogWriterOptions::compression`], the compressed file), flushes the
    /// sink and returns it.
    pub fn finish(mut self) -> Result<W, LogError> {
        if let Err(source) = self.writer.finish() {
            return Err(LogError::Write {
                target: self.target,
                what: "summary and footer".into(),
                source,
            });
        }
        let mut sink = match (self.writer.into_inner(), self.compression) {
            (Sink::Direct(sink), _) => sink,
            (Sink::Buffered { buffer, mut sink }, Some(compression)) => {
                let packed = compress_log(buffer.get_ref(), &self.target, compression)?;
                sink.write_all(&packed).map_err(|source| LogError::Write {
                    target: self.target.clone(),
                    what: format!("{} chunks", compression.name()),
                    source: mcap::McapError::Io(source),
                })?;
                sink
            }
            (Sink::Buffered { sink, .. }, None) => sink,
        };
        sink.flush().map_err(|source| LogError::Flush {
            target: self.target,
            source,
        })?;
        Ok(sink)
    }
}

/// Wraps any [`RobotDriver`] and records every sensor frame it delivers and
/// every command frame it is given, plus whatever the controller writes on
/// its own channels.
///
/// A logging failure never interrupts control: the first [`LogError`] is
/// kept (see [`log_error`](Self::log_error)), recording stops, the frames
/// still flow, and [`finish`](Self::finish) returns that error. Errors of the
/// wrapped driver pass through unchanged and are not recorded.
///
/// ```
/// use std::io::Cursor;
/// use omnimpc_hw_interface::{CommandFrame, HwError, RobotDriver, SensorFrame};
/// use omnimpc_hw_interface::log::{McapRecorder, McapReplay};
///
/// struct Still { t_ns: u64 }
/// impl RobotDriver for Still {
///     fn cycle_period_ns(&self) -> u64 { 10_000_000 }
///     fn read_sensors(&mut self) -> Result<SensorFrame, HwError> {
///         Ok(SensorFrame { timestamp_ns: self.t_ns, ..SensorFrame::default() })
///     }
///     fn write_commands(&mut self, _: &CommandFrame) -> Result<(), HwError> {
///         self.t_ns += 10_000_000;
///         Ok(())
///     }
/// }
///
/// let mut rec = McapRecorder::new(Still { t_ns: 0 }, Cursor::new(Vec::new()), "doc")?;
/// for _ in 0..3 {
///     let s = rec.read_sensors().unwrap();
///     rec.write_commands(&CommandFrame { timestamp_ns: s.timestamp_ns, ..CommandFrame::default() }).unwrap();
/// }
/// let bytes = rec.finish()?.into_inner();
/// let mut replay = McapReplay::from_bytes(&bytes, "doc")?;
/// assert_eq!(replay.cycle_period_ns(), 10_000_000);
/// assert_eq!(replay.read_sensors().unwrap().timestamp_ns, 0);
/// # Ok::<(), omnimpc_hw_interface::log::LogError>(())
/// ```
pub struct McapRecorder<D: RobotDriver, W: Write + Seek> {
    driver: D,
    log: McapLogWriter<W>,
    error: Option<LogError>,
}

impl<D: RobotDriver, W: Write + Seek> std::fmt::Debug for McapRecorder<D, W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapRecorder")
            .field("log", &self.log)
            .field("error", &self.error)
            .finish_non_exhaustive()
    }
}

impl<D: RobotDriver> McapRecorder<D, BufWriter<File>> {
    /// Records `driver` into a new file at `path`.
    pub fn create(driver: D, path: impl AsRef<Path>) -> Result<Self, LogError> {
        let log = McapLogWriter::create(path, Some(driver.cycle_period_ns()))?;
        Ok(Self {
            driver,
            log,
            error: None,
        })
    }
}

impl<D: RobotDriver, W: Write + Seek> McapRecorder<D, W> {
    /// Records `driver` into `sink`; `target` names the sink in errors. The
    /// driver's cycle period goes into the log's metadata.
    pub fn new(driver: D, sink: W, target: &str) -> Result<Self, LogError> {
        Self::with_options(driver, sink, target, LogWriterOptions::default())
    }

    /// As [`new`](Self::new), with the file layout of `options` (e.g. chunked).
    pub fn with_options(
        driver: D,
        sink: W,
        target: &str,
        options: LogWriterOptions,
    ) -> Result<Self, LogError> {
        let period = Some(driver.cycle_period_ns());
        let log = McapLogWriter::with_options(sink, target, period, options)?;
        Ok(Self {
            driver,
            log,
            error: None,
        })
    }

    /// The wrapped driver.
    pub fn driver(&self) -> &D {
        &self.driver
    }

    /// The wrapped driver, mutably (e.g. to inject a push in a simulator).
    pub fn driver_mut(&mut self) -> &mut D {
        &mut self.driver
    }

    /// The first logging error, if recording has stopped.
    pub fn log_error(&self) -> Option<&LogError> {
        self.error.as_ref()
    }

    /// Registers an extra channel; see [`McapLogWriter::register_channel`].
    pub fn register_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &str,
    ) -> Result<ChannelHandle, LogError> {
        self.log.register_channel(topic, schema_name, json_schema)
    }

    /// Writes a metadata record (e.g. the controller configuration); see
    /// [`McapLogWriter::write_metadata`].
    pub fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        self.log.write_metadata(name, entries)
    }

    /// Writes `value` on a registered channel; see [`McapLogWriter::write_message`].
    /// A failure is returned and also stops recording, as for the frames.
    pub fn write_message<T: Serialize + ?Sized>(
        &mut self,
        channel: ChannelHandle,
        log_time_ns: u64,
        value: &T,
    ) -> Result<(), LogError> {
        if let Some(e) = &self.error {
            return Err(LogError::Stopped {
                target: self.log.target().to_owned(),
                reason: e.to_string(),
            });
        }
        match self.log.write_message(channel, log_time_ns, value) {
            Err(e @ LogError::Write { .. }) => {
                let stopped = LogError::Stopped {
                    target: self.log.target().to_owned(),
                    reason: e.to_string(),
                };
                self.error = Some(e);
                Err(stopped)
            }
            other => other,
        }
    }

    /// Finishes the log and returns the sink, or the first logging error.
    pub fn finish(self) -> Result<W, LogError> {
        self.finish_into_parts().1
    }

    /// Finishes the log and returns the driver together with the sink (or the
    /// first logging error).
    pub fn finish_into_parts(self) -> (D, Result<W, LogError>) {
        let result = match self.error {
            Some(e) => Err(e),
            None => self.log.finish(),
        };
        (self.driver, result)
    }

    fn note(&mut self, result: Result<(), LogError>) {
        if let Err(e) = result {
            self.error = Some(e);
        }
    }
}

impl<D: RobotDriver, W: Write + Seek> RobotDriver for McapRecorder<D, W> {
    fn cycle_period_ns(&self) -> u64 {
        self.driver.cycle_period_ns()
    }

    fn read_sensors(&mut self) -> Result<SensorFrame, HwError> {
        let frame = self.driver.read_sensors()?;
        if self.error.is_none() {
            let r = self.log.write_sensor_frame(&frame);
            self.note(r);
        }
        Ok(frame)
    }

    fn write_commands(&mut self, commands: &CommandFrame) -> Result<(), HwError> {
        if self.error.is_none() {
            let r = self.log.write_command_frame(commands);
            self.note(r);
        }
        self.driver.write_commands(commands)
    }
}
