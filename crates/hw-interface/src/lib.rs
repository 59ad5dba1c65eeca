//! The driver boundary: sensor and command frames in driver units, the driver
//! traits that Pepper's motor and IMU drivers (or a simulator, or a recorded
//! log) sit behind, and MCAP recording and replay of those frames.
//!
//! One control cycle is: [`RobotDriver::read_sensors`], the controller's
//! computation, then [`RobotDriver::write_commands`]. A driver advances its
//! clock by one [`RobotDriver::cycle_period_ns`] after each `write_commands`
//! (a simulator steps its physics, a real driver waits for the next DCM cycle).
//!
//! A driver that has separate motor and IMU parts implements [`MotorDriver`]
//! and [`ImuDriver`] and is combined into a [`RobotDriver`] by
//! [`CombinedDriver`], which rejects readings too far apart in time.
//!
//! Frames can be checked with [`SensorFrame::validate`] and
//! [`CommandFrame::validate`] against [`SensorLimits`] / [`CommandLimits`].
//! The NAOqi DCM key of every frame field is listed in `docs/dcm-keys.md`.
//! Recording and replay live in [`log`].

mod frames;

pub use frames::{CommandFrame, LEG_JOINT_NAMES, SensorFrame, WHEEL_NAMES};
mod driver;

pub use driver::{
    CombinedDriver, HwError, ImuDriver, ImuReading, MotorDriver, MotorReading, RobotDriver,
};
mod limits;

pub use limits::{
    CommandLimits, FrameError, PEPPER_LEG_JOINT_LIMITS_RAD, STANDARD_GRAVITY_M_S2, SensorLimits,
};
pub mod log;
