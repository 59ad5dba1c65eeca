#![doc = include_str!("../README.md")]

mod error;
mod filter;
mod inclination;
mod observer;
mod odometry;
mod settings;
mod slip;
mod state;
mod timing;

pub use error::ObserverError;
pub use filter::FeedbackGains;
pub use observer::Observer;
pub use odometry::PlanarPose;
pub use settings::{AccelerometerCompensation, ObserverSettings};
pub use slip::SlipSettings;
pub use state::{
    AppliedCommand, EstimatedState, MassState, ObserverDiagnostics, ObserverFlags, ObserverReset,
    SlopeEstimate, TiltEstimate,
};
pub use timing::FrameTime;
