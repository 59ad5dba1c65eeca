//! The supervisor's error type.

use omnimpc_qp_formulation::{FormulationError, QpError};

/// Why the supervisor or its impact search could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SupervisorError {
    /// A `[supervisor]` setting is out of range.
    #[error("supervisor.{key}: {problem}")]
    Setting {
        /// The key inside `[supervisor]`.
        key: &'static str,
        /// What is wrong with its value.
        problem: String,
    },
    /// A tilt-recovery problem could not be built or primed.
    #[error(
        "impact search, edge lifting wheel {lifted_wheel}, impact sample {impact_step}: {source}"
    )]
    Formulation {
        /// The lifted wheel (driver order).
        lifted_wheel: usize,
        /// The impact sample (1..=N).
        impact_step: usize,
        /// The formulation's error.
        source: FormulationError,
    },
    /// A solver could not take a tilt-recovery problem.
    #[error(
        "impact search, edge lifting wheel {lifted_wheel}, impact sample {impact_step}: solver: {source}"
    )]
    Solver {
        /// The lifted wheel (driver order).
        lifted_wheel: usize,
        /// The impact sample (1..=N).
        impact_step: usize,
        /// The solver's error.
        source: QpError,
    },
    /// A worker thread of the parallel search could not be started.
    #[error("impact search: cannot start worker thread {index}: {reason}")]
    Thread {
        /// Worker index (1-based; 0 is the calling thread).
        index: usize,
        /// The operating system's reason.
        reason: String,
    },
}
