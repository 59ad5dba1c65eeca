//! A physics plant of Pepper behind the hw-interface traits: rigid bodies with
//! real wheel contacts, pushes, slopes, sensor defects.
//!
//! [`PepperSim`] loads `data/pepper.urdf`, builds a free-floating chain of four
//! rigid bodies on rapier3d-f64 (torso, Hip, Pelvis and the base with its
//! wheels, joined by the three leg joints) standing on
//! a ground plane, and implements [`omnimpc_hw_interface::RobotDriver`]: each
//! `write_commands` advances one control period. [`GroundTruth`] exposes what
//! the robot really does. [`scenario`] holds the open-loop runs of
//! `cargo xtask sim`. See `docs/sim.md` for the modelling choices.

mod error;
mod plant;
mod robot;
pub mod scenario;
mod settings;
mod truth;

pub use error::SimError;
pub use plant::PepperSim;
pub use settings::{Push, SensorNoise, SimSettings, SlopeRamp};
pub use truth::{GroundTruth, SupportEdge};
