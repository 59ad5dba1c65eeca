#![doc = include_str!("../README.md")]

mod error;
mod gesture;
mod plant;
mod robot;
pub mod scenario;
mod settings;
mod truth;

pub use error::SimError;
pub use gesture::ArmGesture;
pub use plant::PepperSim;
pub use settings::{Push, SensorNoise, SimSettings, SlopeRamp};
pub use truth::{GroundTruth, SupportEdge};
