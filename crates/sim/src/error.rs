//! The simulator's error type.

/// Everything that can go wrong when building or running the simulator.
///
/// Every message names what was wrong and where (file, URDF link/joint, settings field).
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The URDF file could not be read or parsed.
    #[error("cannot read URDF {path}: {reason}")]
    UrdfRead {
        /// The file (or `<string>` for in-memory text).
        path: String,
        /// What the parser said.
        reason: String,
    },
    /// The URDF lacks something the plant needs (a joint, link, collider...).
    #[error("URDF {path}: {what}")]
    UrdfContent {
        /// The file (or `<string>`).
        path: String,
        /// What is missing or malformed, naming the link or joint.
        what: String,
    },
    /// A settings field has an invalid value.
    #[error("invalid sim setting `{field}` = {value}: {reason}")]
    InvalidSetting {
        /// The field path, e.g. `pushes[1].duration_s`.
        field: String,
        /// The offending value, as text.
        value: String,
        /// Why it is invalid.
        reason: String,
    },
    /// The settings text (TOML/JSON) could not be decoded.
    #[error("cannot decode sim settings: {0}")]
    SettingsDecode(String),
    /// A command frame carried a non-finite value.
    #[error("command field `{field}` is not finite ({value})")]
    NonFiniteCommand {
        /// The command field, e.g. `wheel_speed_targets_rad_s[1]`.
        field: String,
        /// The offending value.
        value: f64,
    },
    /// The physics state became non-finite (diverged).
    #[error("physics state diverged at t = {time_s} s ({what})")]
    Diverged {
        /// Simulated time of the detection, s.
        time_s: f64,
        /// Which quantity became non-finite.
        what: String,
    },
    /// A driver wrapped around the plant (e.g. a recorder) failed.
    #[error("driver around the simulator failed: {0}")]
    Driver(String),
}
