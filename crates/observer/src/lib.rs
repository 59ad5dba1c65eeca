//! State estimation for the omnimpc controller (MATH.md section 10; seed chapter IV).
//!
//! [`Observer`] turns each [`SensorFrame`](omnimpc_hw_interface::SensorFrame)
//! (wheel speeds, leg encoders, base IMU) and the command applied since the
//! previous frame ([`AppliedCommand`]) into an [`EstimatedState`] for the
//! supervisor and the MPC:
//!
//! - **posture**: `c - b` and the upper body's height from the leg encoders
//!   through [`omnimpc_model::LegKinematics`], with a backlash dead band;
//! - **odometry**: the ground frame's pose integrated from the wheel speeds
//!   through the inverse omniwheel map (exact SE(2) step of the mean twist);
//! - **velocities and accelerations** of the base and upper-body masses: the
//!   jerk-controlled model's prediction ([`omnimpc_predictive_model::JerkIntegrator`])
//!   corrected by the measurements with partial feedback ([`FeedbackGains`]);
//! - **inclination** from the IMU (complementary filter, the base's own
//!   acceleration removed), split into the **ground slope** (slow) and the
//!   **tilt** about an edge of the support triangle (fast);
//! - **delay compensation**: the estimate is extrapolated over the sensor latency.
//!
//! Bad sensor values never poison the state: the affected quantity is held at
//! its prediction and flagged ([`ObserverFlags`]); only an implausible
//! timestamp or a non-finite command is an error ([`ObserverError`]); a run of
//! rejected timestamps ends by resynchronisation ([`FrameTime`]).
//! `docs/observer.md` gives the equations, the choices and the failure modes.

mod error;
mod filter;
mod inclination;
mod observer;
mod odometry;
mod settings;
mod state;
mod timing;

pub use error::ObserverError;
pub use filter::FeedbackGains;
pub use observer::Observer;
pub use odometry::PlanarPose;
pub use settings::{AccelerometerCompensation, ObserverSettings};
pub use state::{
    AppliedCommand, EstimatedState, MassState, ObserverDiagnostics, ObserverFlags, ObserverReset,
    SlopeEstimate, TiltEstimate,
};
pub use timing::FrameTime;
