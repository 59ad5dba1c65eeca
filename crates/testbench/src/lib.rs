//! The closed loop of omnimpc on the simulated Pepper: the course runner, the
//! push runner, plants that differ from the model, the log replay and the QP
//! sequences of the solver bench. Used by `cargo xtask` and by the acceptance
//! tests under `tests/`.

pub mod closed_loop;
mod error;
pub mod experiments;
pub mod plant_variant;
pub mod push;
pub mod qp_bench;
pub mod replay;

pub use error::TestbenchError;
