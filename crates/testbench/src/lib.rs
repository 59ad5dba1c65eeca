#![doc = include_str!("../README.md")]

pub mod arm_offsets;
pub mod arms;
pub mod closed_loop;
pub mod courses;
pub mod cpu_bench;
mod error;
pub mod experiments;
pub mod faults;
pub mod horizon_study;
pub mod meters;
pub mod plant_variant;
pub mod preview;
pub mod push;
pub mod push_sweep;
pub mod qp_bench;
pub mod recording;
pub mod replay;
pub mod run_loop;
pub mod script;
pub mod stats;
pub mod step_bench;
pub mod throughput;
pub mod tilting_bench;

pub use arm_offsets::ArmOffsets;
pub use error::TestbenchError;
pub use run_loop::{Cycle, HoldPosture, Meter, Pilot, Plant, run};
pub use script::{References, Script};
