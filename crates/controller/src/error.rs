//! The controller crate's error type: each layer's error is kept as the
//! source, with the key or the part of the configuration it concerns.

use omnimpc_hw_interface::HwError;
use omnimpc_model::ModelError;
use omnimpc_observer::ObserverError;
use omnimpc_qp_formulation::{FormulationError, QpError};
use omnimpc_supervisor::SupervisorError;

/// What can go wrong building or running the controller.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The robot model could not be built (URDF, `[robot]`, `[support]`).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A `[horizon]`, `[limits]` or `[weights]` value is out of range (the
    /// error names the key).
    #[error(transparent)]
    InvalidSettings(FormulationError),
    /// An MPC problem could not be built or primed for this model and these settings.
    #[error("config key `horizon/limits/weights` ({problem} problem): {source}")]
    Formulation {
        /// Which problem: `"balanced"`, `"landing"`.
        problem: &'static str,
        /// The formulation's error.
        #[source]
        source: FormulationError,
    },
    /// The observer rejected its settings (`[observer]`).
    #[error("config key `observer`: {0}")]
    Observer(#[from] ObserverError),
    /// The supervisor or its impact search could not be built (`[supervisor]`).
    #[error("config key `supervisor`: {0}")]
    Supervisor(#[from] SupervisorError),
    /// A QP solver rejected its settings or the problem (`[solver]`).
    #[error("config key `{key}`: {source}")]
    Solver {
        /// Dotted key of the solver's section (`solver.active_set`, `solver.clarabel`, `solver`).
        key: &'static str,
        /// The solver's error.
        #[source]
        source: QpError,
    },
    /// A configuration value or an argument is invalid (checked by this crate).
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
    /// A configuration read from a file or text named `source_name` is
    /// invalid: the validation error, with the name in front.
    #[error("{source_name}: {source}")]
    InFile {
        /// File name or `<string>`.
        source_name: String,
        /// The validation error (never another `InFile`).
        #[source]
        source: Box<ControllerError>,
    },
    /// The configuration file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The path that was tried.
        path: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The driver failed.
    #[error("driver: {0}")]
    Driver(#[from] HwError),
}

impl ControllerError {
    /// The error itself, without the file name of [`ControllerError::InFile`]
    /// (for matching on what went wrong).
    pub fn cause(&self) -> &ControllerError {
        match self {
            ControllerError::InFile { source, .. } => source,
            other => other,
        }
    }
}
