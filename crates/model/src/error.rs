//! The model crate's error type.

/// Everything that can go wrong while building or using the robot model.
///
/// Messages name the source (file or `<built-in>`), the element (link, joint,
/// TOML key) and what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A file could not be read.
    #[error("cannot read {path}: {reason}")]
    Io {
        /// The path that was tried.
        path: String,
        /// The operating system's reason.
        reason: String,
    },
    /// The URDF text is not a well-formed URDF document.
    #[error("{source_name}: not a valid URDF document: {reason}")]
    UrdfParse {
        /// File name, or `<built-in>` / `<string>`.
        source_name: String,
        /// The XML parser's message.
        reason: String,
    },
    /// The URDF parsed but describes something the model cannot use.
    #[error("{source_name}: {element}: {problem}")]
    UrdfContent {
        /// File name, or `<built-in>` / `<string>`.
        source_name: String,
        /// `link 'Name'` or `joint 'Name'`.
        element: String,
        /// What is wrong.
        problem: String,
    },
    /// A named link or joint that the configuration asks for is missing.
    #[error("{source_name}: no {kind} named '{name}' ({needed_for})")]
    Missing {
        /// File name, or `<built-in>` / `<string>`.
        source_name: String,
        /// `link` or `joint`.
        kind: &'static str,
        /// The missing name.
        name: String,
        /// Which setting asked for it.
        needed_for: String,
    },
    /// A configuration value is out of its valid range.
    #[error("config key `{key}` = {value}: {problem}")]
    ConfigValue {
        /// Dotted key, e.g. `robot.gravity_m_s2`.
        key: String,
        /// The offending value, as text.
        value: String,
        /// What is wrong and what is expected.
        problem: String,
    },
    /// The leg inverse kinematics has no solution within the joint limits.
    #[error("leg IK: target c - b = ({target_x_m:.4}, {target_y_m:.4}) m out of reach: {reason}")]
    OutOfReach {
        /// Requested forward offset of the upper body from the base (m).
        target_x_m: f64,
        /// Requested lateral offset (m).
        target_y_m: f64,
        /// Which limit stops it, or the residual left.
        reason: String,
    },
    /// A numerical input is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NotFinite {
        /// Which input.
        what: String,
        /// Its value.
        value: f64,
    },
    /// The wheel geometry makes the omniwheel map singular.
    #[error(
        "omniwheel map is singular (determinant {determinant:e}): the wheels' drive lines are concurrent or parallel"
    )]
    SingularWheelMap {
        /// The map's determinant.
        determinant: f64,
    },
    /// The wheel contacts do not form a proper triangle.
    #[error("support polygon is degenerate: {0}")]
    DegenerateSupport(String),
}
