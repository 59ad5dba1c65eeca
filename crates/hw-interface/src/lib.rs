#![doc = include_str!("../README.md")]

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
