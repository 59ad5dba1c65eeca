//! The traits Pepper's drivers sit behind.

use crate::{CommandFrame, SensorFrame};

/// Why a driver could not deliver sensors or accept commands.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum HwError {
    /// The newest sensor data is older than allowed.
    #[error("stale sensor data on {channel}: {age_ns} ns old (limit {limit_ns} ns)")]
    Stale {
        /// Which sensor or key is stale.
        channel: String,
        /// Age of the newest sample, ns.
        age_ns: u64,
        /// Largest accepted age, ns.
        limit_ns: u64,
    },
    /// A value is outside what the device can produce or accept.
    #[error("{field} = {value} is out of range [{min}, {max}]")]
    OutOfRange {
        /// Frame field (or DCM key) that is wrong.
        field: String,
        /// The offending value.
        value: f64,
        /// Smallest valid value.
        min: f64,
        /// Largest valid value.
        max: f64,
    },
    /// The device reported a fault.
    #[error("driver fault on {device}: {reason}")]
    Fault {
        /// Device name (e.g. `WheelFL`, `InertialSensorBase`).
        device: String,
        /// What the driver said.
        reason: String,
    },
    /// The source has no more frames (end of a log, simulator stopped).
    #[error("end of data: {0}")]
    EndOfData(String),
}

/// A robot (real, simulated or replayed) seen from the controller.
///
/// A cycle is `read_sensors`, then the controller's computation, then
/// `write_commands`; the driver advances by one [`cycle_period_ns`](Self::cycle_period_ns)
/// after `write_commands`.
pub trait RobotDriver {
    /// The control cycle period, nanoseconds (10 ms on Pepper's motor board by default).
    fn cycle_period_ns(&self) -> u64;
    /// The newest sensor frame.
    fn read_sensors(&mut self) -> Result<SensorFrame, HwError>;
    /// Send actuator targets; the driver then advances one cycle.
    fn write_commands(&mut self, commands: &CommandFrame) -> Result<(), HwError>;
}

impl From<crate::FrameError> for HwError {
    /// A frame that fails validation is an out-of-range value of the named
    /// field (NaN and infinities keep their value, the bounds are the limits).
    fn from(e: crate::FrameError) -> Self {
        use crate::FrameError as F;
        match e {
            F::NotFinite {
                frame,
                field,
                index,
                device,
                value,
            } => HwError::OutOfRange {
                field: format!("{frame}.{field}[{index}] ({device})"),
                value,
                min: f64::MIN,
                max: f64::MAX,
            },
            F::OutOfRange {
                frame,
                field,
                index,
                device,
                value,
                min,
                max,
            } => HwError::OutOfRange {
                field: format!("{frame}.{field}[{index}] ({device})"),
                value,
                min,
                max,
            },
            F::BadLimit {
                settings,
                field,
                value,
            } => HwError::OutOfRange {
                field: format!("{settings}.{field}"),
                value,
                min: 0.0,
                max: f64::MAX,
            },
        }
    }
}
