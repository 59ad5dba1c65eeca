//! MCAP recording and replay of the frames (format: `docs/log-format.md`).
//!
//! - [`McapLogWriter`] writes a log: `/sensors` and `/commands` frames plus
//!   extra channels registered by the controller (diagnostics) and the
//!   run's velocity references ([`REFERENCE_TOPIC`], [`ReferenceMessage`]) and
//!   arm offsets ([`ARM_OFFSET_TOPIC`], [`ArmOffsetMessage`]);
//!   a recorded run holds its configuration in [`CONFIG_METADATA_NAME`].
//! - [`McapRecorder`] wraps any [`RobotDriver`](crate::RobotDriver) and records
//!   every frame that passes through it.
//! - [`read_log_bytes`] / [`read_log_file`] read a log, keeping every complete
//!   message before any damage and reporting the damage with its byte offset;
//!   chunks may be uncompressed, zstd or lz4.
//! - [`McapReplay`] plays a log back as a [`RobotDriver`](crate::RobotDriver).
//! - [`compress_log`] compresses the chunks of a chunked log
//!   ([`LogWriterOptions::chunk_size`]) with zstd or lz4, in pure Rust.
//!
//! Messages are JSON (every `f64` round-trips exactly), schemas are JSON
//! schemas with versioned names, and `log_time = publish_time = timestamp_ns`:
//! there is no wall clock anywhere, so a recording is reproducible byte for byte.

mod arm_offset;
mod chunk;
mod compress;
mod error;
mod layout;
mod reader;
mod replay;
mod schema;
mod writer;

pub use arm_offset::{
    ARM_OFFSET_JSON_SCHEMA, ARM_OFFSET_SCHEMA_NAME, ARM_OFFSET_TOPIC, ArmOffsetMessage,
};
pub use compress::{ChunkCompression, compress_log};
pub use error::LogError;
pub use reader::{LogRead, LoggedMessage, RecordedLog, read_log_bytes, read_log_file};
pub use replay::McapReplay;
pub use schema::{
    COMMAND_FRAME_JSON_SCHEMA, COMMAND_FRAME_SCHEMA_NAME, COMMANDS_TOPIC, CONFIG_METADATA_NAME,
    CONFIG_TOML_KEY, CYCLE_PERIOD_KEY, DIAGNOSTICS_TOPIC, FORMAT_VERSION, FORMAT_VERSION_KEY,
    LOG_METADATA_NAME, MESSAGE_ENCODING, PROFILE, PreviewSample, REFERENCE_JSON_SCHEMA,
    REFERENCE_SCHEMA_NAME, REFERENCE_TOPIC, ReferenceMessage, SCHEMA_ENCODING,
    SENSOR_FRAME_JSON_SCHEMA, SENSOR_FRAME_SCHEMA_NAME, SENSORS_TOPIC, TimeJson,
    command_frame_json, parse_command_frame_json, parse_sensor_frame_json, sensor_frame_json,
};
pub use writer::{
    ChannelHandle, DEFAULT_COMPRESSED_CHUNK_SIZE, LIBRARY, LogWriterOptions, McapLogWriter,
    McapRecorder,
};
