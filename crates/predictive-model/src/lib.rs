//! Discretized jerk-controlled and tilt-mode models and their condensed
//! prediction matrices over the MPC horizon (MATH.md section 6).
//!
//! - [`JerkPrediction`]: `P = S_p x0 + U_p J`, `V = S_v x0 + U_v J`,
//!   `A = S_a x0 + U_a J` of one coordinate of one jerk-controlled mass;
//! - [`CopPrediction`]: the CoP of every sample for the n-mass model;
//! - [`TiltDiscretization`] / [`TiltPrediction`]: the tilt-mode augmented system
//!   about one edge, discretized exactly (zero-order hold, [`expm`]) and condensed,
//!   `Psi = S_psi x0 + U_psi J + k_psi`.
//!
//! Matrices are built once per (mode, parameters); per cycle only the free
//! responses change, computed into caller buffers by the allocation-free
//! `apply_free` functions.
//!
//! The tilt mode is controllable for every horizon (`N >= 1`): the "horizon too
//! short" limit is the feasibility of the recovery under the constraints,
//! which the QP formulation detects (`omnimpc-qp-formulation`).

mod condensed;
mod error;
mod expm;
mod horizon;
pub mod jerk;
mod tilt;

pub use condensed::{Condensed, MAX_STEPS};
pub use error::PredictionError;
pub use expm::expm;
pub use horizon::{CopPrediction, JerkPrediction};
pub use jerk::{JerkIntegrator, MassState, integrate_jerk};
pub use tilt::{ContinuousTiltSystem, TiltDiscretization, TiltPrediction};
