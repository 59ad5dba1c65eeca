//! Replaying a recorded log as a [`RobotDriver`].

use std::path::Path;

use super::LogError;
use super::reader::{LogRead, RecordedLog, read_log_bytes, read_log_file};
use crate::{CommandFrame, HwError, RobotDriver, SensorFrame};

/// A [`RobotDriver`] that plays back the `/sensors` frames of a log.
///
/// `read_sensors` returns the current frame (the same one until the next
/// `write_commands`); `write_commands` stores the commands (see
/// [`written_commands`](Self::written_commands)) and advances to the next
/// frame. After the last frame both return [`HwError::EndOfData`]; if the log
/// was damaged, that error's text says where (the [`LogError`] is also in
/// [`damage`](Self::damage)). The cycle period comes from the log's metadata,
/// else the median timestamp difference ([`RecordedLog::cycle_period_ns`]).
///
/// Construction allocates; the cycle does not.
#[derive(Debug)]
pub struct McapReplay {
    log: RecordedLog,
    damage: Option<LogError>,
    cycle_period_ns: u64,
    next: usize,
    written: Vec<CommandFrame>,
}

impl McapReplay {
    /// Opens the log at `path`. A damaged file is accepted as long as at
    /// least one sensor frame precedes the damage.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, LogError> {
        Self::from_log_read(read_log_file(path)?)
    }

    /// Replays a log held in memory; `source_name` names it in errors.
    pub fn from_bytes(bytes: &[u8], source_name: &str) -> Result<Self, LogError> {
        Self::from_log_read(read_log_bytes(bytes, source_name))
    }

    /// Replays what a reader returned. Fails if there is no sensor frame
    /// (returning the damage if there was one) or no cycle period.
    pub fn from_log_read(read: LogRead) -> Result<Self, LogError> {
        let LogRead { log, error } = read;
        if log.sensor_frames.is_empty()
            && let Some(e) = error
        {
            return Err(e);
        }
        let cycle_period_ns = log.cycle_period_ns()?;
        let written = Vec::with_capacity(log.sensor_frames.len());
        Ok(Self {
            log,
            damage: error,
            cycle_period_ns,
            next: 0,
            written,
        })
    }

    /// The log being replayed.
    pub fn log(&self) -> &RecordedLog {
        &self.log
    }

    /// The recorded `/sensors` frames, in log-time order.
    pub fn sensor_frames(&self) -> &[SensorFrame] {
        &self.log.sensor_frames
    }

    /// The recorded `/commands` frames, in log-time order.
    pub fn recorded_commands(&self) -> &[CommandFrame] {
        &self.log.command_frames
    }

    /// The commands given to [`write_commands`](RobotDriver::write_commands) so far.
    pub fn written_commands(&self) -> &[CommandFrame] {
        &self.written
    }

    /// Where and why the log was damaged, if it was.
    pub fn damage(&self) -> Option<&LogError> {
        self.damage.as_ref()
    }

    /// Number of frames already consumed (cycles completed).
    pub fn position(&self) -> usize {
        self.next
    }

    fn end(&self) -> HwError {
        let n = self.log.sensor_frames.len();
        match &self.damage {
            None => HwError::EndOfData(format!(
                "{}: all {n} sensor frames replayed",
                self.log.source
            )),
            Some(e) => HwError::EndOfData(format!(
                "{n} sensor frames replayed, then the log is damaged: {e}"
            )),
        }
    }
}

impl RobotDriver for McapReplay {
    fn cycle_period_ns(&self) -> u64 {
        self.cycle_period_ns
    }

    fn read_sensors(&mut self) -> Result<SensorFrame, HwError> {
        match self.log.sensor_frames.get(self.next) {
            Some(frame) => Ok(*frame),
            None => Err(self.end()),
        }
    }

    fn write_commands(&mut self, commands: &CommandFrame) -> Result<(), HwError> {
        if self.next >= self.log.sensor_frames.len() {
            return Err(self.end());
        }
        self.written.push(*commands);
        self.next += 1;
        Ok(())
    }
}
