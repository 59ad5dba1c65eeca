#![doc = include_str!("../README.md")]

mod actuation;
mod clock;
mod config;
mod controller;
mod course;
mod cycle;
mod diagnostics;
mod error;
mod estimation;
mod masses;
mod planner;
mod safety;
mod tilt_decision;
mod tilt_disturbance;

pub use actuation::{Actuation, ActuationReport};
pub use clock::StdClock;
pub use config::{Config, SolverBackend, SolverSettings};
pub use controller::{Clock, Controller};
pub use course::{Course, CourseLeg, RateLimitedReference};
pub use diagnostics::{CycleFault, DIAGNOSTICS_SCHEMA_NAME, Diagnostics, diagnostics_json_schema};
pub use error::ControllerError;
pub use omnimpc_observer::FrameTime;
pub use omnimpc_qp_formulation::Reference;
pub use omnimpc_supervisor::{FakeClock, MonotonicClock};
pub use safety::{FallbackState, MotionSample, SafetySettings, decelerate};
pub use tilt_decision::RecoveryDecision;
