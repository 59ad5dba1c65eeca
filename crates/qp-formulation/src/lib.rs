//! Objectives and constraints of the balanced, tilt-recovery and landing modes
//! as dense QPs (MATH.md section 7), the solver interface, a real-time dense
//! dual active-set solver and a clarabel backend.

pub mod qp;

pub use qp::{DenseQp, QpError, QpSolveInfo, QpSolver};
