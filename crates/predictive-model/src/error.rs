//! The crate's error type.

/// Why a prediction could not be built or applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PredictionError {
    /// The sampling period is not a finite positive number.
    #[error("{what}: period {value} s must be finite and > 0")]
    InvalidPeriod {
        /// Which period (e.g. `"sampling period"`).
        what: &'static str,
        /// The value given, s.
        value: f64,
    },
    /// The horizon has no step, or more than [`crate::MAX_STEPS`].
    #[error("horizon of {steps} steps: must be in 1..={max}")]
    InvalidSteps {
        /// Steps requested.
        steps: usize,
        /// Largest supported.
        max: usize,
    },
    /// A model parameter or state entry is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NotFinite {
        /// Which quantity.
        what: String,
        /// The value.
        value: f64,
    },
    /// A caller buffer or state has the wrong length.
    #[error("{what}: length {got}, expected {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Length expected.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// The tilt model has no mass or inconsistent gains.
    #[error("tilt model: {0}")]
    TiltModel(String),
}
