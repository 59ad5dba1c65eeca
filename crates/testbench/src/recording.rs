//! Recording a run to MCAP: the frames, the controller's diagnostics, the
//! velocity references and the configuration (format: `docs/log-format.md`;
//! the topics and records are defined in [`omnimpc_hw_interface::log`], the
//! diagnostics schema by the controller).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use omnimpc_controller::{Config, DIAGNOSTICS_SCHEMA_NAME, diagnostics_json_schema};
use omnimpc_hw_interface::log::{
    ARM_OFFSET_JSON_SCHEMA, ARM_OFFSET_SCHEMA_NAME, ARM_OFFSET_TOPIC, ArmOffsetMessage,
    ChannelHandle, McapLogWriter, PreviewSample,
};
pub use omnimpc_hw_interface::log::{
    CONFIG_METADATA_NAME, CONFIG_TOML_KEY, DIAGNOSTICS_TOPIC, REFERENCE_JSON_SCHEMA,
    REFERENCE_SCHEMA_NAME, REFERENCE_TOPIC, ReferenceMessage,
};

use crate::TestbenchError;
use crate::run_loop::{Boundary, Cycle, Meter};

/// What a recording holds besides the frames and the diagnostics.
#[derive(Clone, Copy, Debug, Default)]
pub struct RecordingContent<'a> {
    /// Record each cycle's velocity reference on [`REFERENCE_TOPIC`] and its
    /// arm offsets, if any, on `/arm_offset` (needed to replay the run).
    pub references: bool,
    /// Write this configuration in the [`CONFIG_METADATA_NAME`] record.
    pub config: Option<&'a Config>,
}

/// A meter that records every cycle: the sensor frame, the command frame,
/// the reference (if asked) and the controller's diagnostics on
/// [`DIAGNOSTICS_TOPIC`]. The log is finished when the run finishes.
pub struct Recording<W: Write + Seek> {
    log: Option<McapLogWriter<W>>,
    sink: Option<W>,
    diagnostics: ChannelHandle,
    reference: Option<ChannelHandle>,
    /// The reference message, reused every cycle.
    message: ReferenceMessage,
    /// The arm offsets' channel, registered at the first cycle with
    /// offsets (a run without any writes the log it always did).
    arm_offset: Option<ChannelHandle>,
    /// Whether to record the arm offsets (with the references).
    arm_offsets_wanted: bool,
    /// The arm offset message, reused every cycle.
    arm_message: ArmOffsetMessage,
}

impl Recording<BufWriter<File>> {
    /// A recording into a new file at `path`, of cycles of `cycle_period_ns`.
    pub fn create(
        path: &Path,
        cycle_period_ns: u64,
        content: RecordingContent<'_>,
    ) -> Result<Self, TestbenchError> {
        Self::new(McapLogWriter::create(path, Some(cycle_period_ns))?, content)
    }
}

impl<W: Write + Seek> Recording<W> {
    /// A recording into `log` (channels and metadata written now).
    pub fn new(
        mut log: McapLogWriter<W>,
        content: RecordingContent<'_>,
    ) -> Result<Self, TestbenchError> {
        let diagnostics = log.register_channel(
            DIAGNOSTICS_TOPIC,
            DIAGNOSTICS_SCHEMA_NAME,
            &diagnostics_json_schema(),
        )?;
        let reference = if content.references {
            Some(log.register_channel(
                REFERENCE_TOPIC,
                REFERENCE_SCHEMA_NAME,
                REFERENCE_JSON_SCHEMA,
            )?)
        } else {
            None
        };
        if let Some(config) = content.config {
            let mut entry = BTreeMap::new();
            entry.insert(CONFIG_TOML_KEY.to_string(), toml::to_string(config)?);
            log.write_metadata(CONFIG_METADATA_NAME, &entry)?;
        }
        Ok(Self {
            log: Some(log),
            sink: None,
            diagnostics,
            reference,
            message: ReferenceMessage::default(),
            arm_offset: None,
            arm_offsets_wanted: content.references,
            arm_message: ArmOffsetMessage::default(),
        })
    }

    /// The sink of the finished log (`None` before the run has finished).
    pub fn into_sink(self) -> Option<W> {
        self.sink
    }
}

impl<W: Write + Seek> Meter for Recording<W> {
    fn cycle(&mut self, cycle: &Cycle<'_>) -> Result<(), TestbenchError> {
        let Some(log) = self.log.as_mut() else {
            return Ok(());
        };
        log.write_sensor_frame(cycle.sensors)?;
        log.write_command_frame(cycle.commands)?;
        if let Some(c) = cycle.controller {
            let stamp = c.diagnostics().timestamp_ns;
            if let Some(channel) = self.reference {
                let r = c.reference();
                self.message.timestamp_ns = stamp;
                self.message.vx_m_s = r.velocity_m_s[0];
                self.message.vy_m_s = r.velocity_m_s[1];
                self.message.wz_rad_s = r.yaw_rate_rad_s;
                self.message.preview.clear();
                self.message
                    .preview
                    .extend(c.trajectory().iter().map(|s| PreviewSample {
                        vx_m_s: s.velocity_m_s[0],
                        vy_m_s: s.velocity_m_s[1],
                        wz_rad_s: s.yaw_rate_rad_s,
                        position_m: s.position_m,
                    }));
                log.write_message(channel, stamp, &self.message)?;
            }
            if self.arm_offsets_wanted && self.arm_offset.is_none() && !c.arm_offsets().is_empty() {
                self.arm_offset = Some(log.register_channel(
                    ARM_OFFSET_TOPIC,
                    ARM_OFFSET_SCHEMA_NAME,
                    ARM_OFFSET_JSON_SCHEMA,
                )?);
            }
            if let Some(channel) = self.arm_offset.filter(|_| !c.arm_offsets().is_empty()) {
                self.arm_message.timestamp_ns = stamp;
                self.arm_message.offsets_m.clear();
                self.arm_message
                    .offsets_m
                    .extend_from_slice(c.arm_offsets());
                log.write_message(channel, stamp, &self.arm_message)?;
            }
            log.write_message(self.diagnostics, stamp, c.diagnostics())?;
        }
        Ok(())
    }

    fn finish(&mut self, _end: &Boundary<'_>) -> Result<(), TestbenchError> {
        if let Some(log) = self.log.take() {
            self.sink = Some(log.finish()?);
        }
        Ok(())
    }
}
