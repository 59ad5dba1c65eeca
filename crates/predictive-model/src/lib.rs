//! Discretized jerk-controlled and tilt-mode models and their condensed
//! prediction matrices over the MPC horizon (MATH.md section 6).

pub mod jerk;

pub use jerk::{JerkIntegrator, integrate_jerk};
