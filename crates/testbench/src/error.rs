//! The testbench's error type.

use std::path::PathBuf;

/// What can go wrong running the closed loop, recording or replaying a log.
#[derive(Debug, thiserror::Error)]
pub enum TestbenchError {
    /// The simulated plant could not be built or stepped.
    #[error("simulated plant: {0}")]
    Sim(#[from] omnimpc_sim::SimError),
    /// The controller could not be built or rejected an input.
    #[error("controller: {0}")]
    Controller(#[from] omnimpc_controller::ControllerError),
    /// The driver failed to deliver sensors or accept commands.
    #[error("driver: {0}")]
    Driver(#[from] omnimpc_hw_interface::HwError),
    /// A log could not be written or read.
    #[error("log: {0}")]
    Log(#[from] omnimpc_hw_interface::log::LogError),
    /// The controller configuration could not be written as TOML for the log's metadata.
    #[error("writing the controller configuration as TOML: {0}")]
    ConfigToml(#[from] toml::ser::Error),
    /// A recorded message could not be decoded.
    #[error("{}: {topic} message {sequence} at offset {offset}: {source}", log.display())]
    Message {
        /// The log file.
        log: PathBuf,
        /// The message's topic.
        topic: &'static str,
        /// Its sequence number.
        sequence: u32,
        /// Byte offset of its record.
        offset: u64,
        /// serde_json's error.
        source: serde_json::Error,
    },
    /// The preview floor's QP failed.
    #[error("preview floor QP: {0}")]
    PreviewFloor(#[from] omnimpc_qp_formulation::QpError),
    /// A plant variant could not be built.
    #[error(transparent)]
    PlantVariant(#[from] crate::plant_variant::PlantVariantError),
}
