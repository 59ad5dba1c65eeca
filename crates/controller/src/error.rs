//! The controller crate's error type.

/// What can go wrong building or running the controller.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The robot model could not be built (URDF, `[robot]`, `[support]`).
    #[error(transparent)]
    Model(#[from] omnimpc_model::ModelError),
    /// A configuration value is invalid.
    #[error("config key `{key}`: {problem}")]
    Config {
        /// Dotted key.
        key: String,
        /// What is wrong.
        problem: String,
    },
    /// The configuration text is not valid TOML or has unknown keys.
    #[error("{source_name}: {reason}")]
    ConfigParse {
        /// File name or `<string>`.
        source_name: String,
        /// Parser message naming the key, line and column.
        reason: String,
    },
    /// The driver failed.
    #[error("driver: {0}")]
    Driver(#[from] omnimpc_hw_interface::HwError),
}
