#![doc = include_str!("../README.md")]

mod condensed;
pub mod controllability;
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
