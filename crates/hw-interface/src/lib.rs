//! The driver boundary: sensor and command frames in driver units, the driver
//! traits that Pepper's motor and IMU drivers (or a simulator, or a recorded
//! log) sit behind, and MCAP recording and replay of those frames.
//!
//! One control cycle is: [`RobotDriver::read_sensors`], the controller's
//! computation, then [`RobotDriver::write_commands`]. A driver advances its
//! clock by one [`RobotDriver::cycle_period_ns`] after each `write_commands`
//! (a simulator steps its physics, a real driver waits for the next DCM cycle).

mod frames;

pub use frames::{CommandFrame, LEG_JOINT_NAMES, SensorFrame, WHEEL_NAMES};
mod driver;

pub use driver::{HwError, RobotDriver};
