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

/// One reading of the motor board: wheel speeds and leg joint angles.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorReading {
    /// Acquisition time, ns on the driver's monotonic clock.
    pub timestamp_ns: u64,
    /// Measured wheel speeds (rad/s), order [`WHEEL_NAMES`](crate::WHEEL_NAMES).
    pub wheel_speeds_rad_s: [f64; 3],
    /// Measured leg joint positions (rad), order [`LEG_JOINT_NAMES`](crate::LEG_JOINT_NAMES).
    pub leg_joint_positions_rad: [f64; 3],
}

/// One reading of the base IMU.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuReading {
    /// Acquisition time, ns on the same clock as the motor readings.
    pub timestamp_ns: u64,
    /// Specific force (m/s²) in the base frame (x forward, y left, z up).
    pub accelerometer_m_s2: [f64; 3],
    /// Angular velocity (rad/s) in the base frame.
    pub gyroscope_rad_s: [f64; 3],
}

/// The motor side of Pepper (wheels and leg joints), when it has its own driver.
pub trait MotorDriver {
    /// The control cycle period, ns (the motor board sets the pace).
    fn cycle_period_ns(&self) -> u64;
    /// The newest wheel speeds and leg joint angles.
    fn read_motors(&mut self) -> Result<MotorReading, HwError>;
    /// Send wheel speed and joint targets; the driver then advances one cycle.
    fn write_motors(&mut self, commands: &CommandFrame) -> Result<(), HwError>;
}

/// The base IMU, when it has its own driver.
pub trait ImuDriver {
    /// The newest IMU reading.
    fn read_imu(&mut self) -> Result<ImuReading, HwError>;
}

/// A [`RobotDriver`] made of a [`MotorDriver`] and an [`ImuDriver`].
///
/// The sensor frame takes the motor reading's timestamp. If the two readings'
/// timestamps differ by more than `max_skew_ns`, `read_sensors` returns
/// [`HwError::Stale`] naming the older source (`InertialSensorBase` or `motors`).
#[derive(Debug)]
pub struct CombinedDriver<M, I> {
    motors: M,
    imu: I,
    max_skew_ns: u64,
}

impl<M: MotorDriver, I: ImuDriver> CombinedDriver<M, I> {
    /// Combines `motors` and `imu`, accepting readings at most `max_skew_ns` apart.
    pub fn new(motors: M, imu: I, max_skew_ns: u64) -> Self {
        Self {
            motors,
            imu,
            max_skew_ns,
        }
    }

    /// The motor driver.
    pub fn motors(&mut self) -> &mut M {
        &mut self.motors
    }

    /// The IMU driver.
    pub fn imu(&mut self) -> &mut I {
        &mut self.imu
    }
}

impl<M: MotorDriver, I: ImuDriver> RobotDriver for CombinedDriver<M, I> {
    fn cycle_period_ns(&self) -> u64 {
        self.motors.cycle_period_ns()
    }

    fn read_sensors(&mut self) -> Result<SensorFrame, HwError> {
        let m = self.motors.read_motors()?;
        let i = self.imu.read_imu()?;
        let skew_ns = m.timestamp_ns.abs_diff(i.timestamp_ns);
        if skew_ns > self.max_skew_ns {
            let channel = if i.timestamp_ns < m.timestamp_ns {
                "InertialSensorBase"
            } else {
                "motors"
            };
            return Err(HwError::Stale {
                channel: channel.to_owned(),
                age_ns: skew_ns,
                limit_ns: self.max_skew_ns,
            });
        }
        Ok(SensorFrame {
            timestamp_ns: m.timestamp_ns,
            wheel_speeds_rad_s: m.wheel_speeds_rad_s,
            leg_joint_positions_rad: m.leg_joint_positions_rad,
            imu_accelerometer_m_s2: i.accelerometer_m_s2,
            imu_gyroscope_rad_s: i.gyroscope_rad_s,
        })
    }

    fn write_commands(&mut self, commands: &CommandFrame) -> Result<(), HwError> {
        self.motors.write_motors(commands)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Motors {
        t_ns: u64,
        sent: Vec<CommandFrame>,
    }
    impl MotorDriver for Motors {
        fn cycle_period_ns(&self) -> u64 {
            12_000_000
        }
        fn read_motors(&mut self) -> Result<MotorReading, HwError> {
            Ok(MotorReading {
                timestamp_ns: self.t_ns,
                wheel_speeds_rad_s: [1.0, 2.0, 3.0],
                leg_joint_positions_rad: [0.1, 0.2, 0.3],
            })
        }
        fn write_motors(&mut self, c: &CommandFrame) -> Result<(), HwError> {
            self.sent.push(*c);
            self.t_ns += 12_000_000;
            Ok(())
        }
    }
    struct Imu {
        t_ns: u64,
    }
    impl ImuDriver for Imu {
        fn read_imu(&mut self) -> Result<ImuReading, HwError> {
            Ok(ImuReading {
                timestamp_ns: self.t_ns,
                accelerometer_m_s2: [0.0, 0.0, 9.81],
                gyroscope_rad_s: [0.01, 0.02, 0.03],
            })
        }
    }

    #[test]
    fn combined_driver_merges_readings_and_forwards_commands() {
        let mut d = CombinedDriver::new(
            Motors {
                t_ns: 100,
                sent: Vec::new(),
            },
            Imu { t_ns: 90 },
            20,
        );
        assert_eq!(d.cycle_period_ns(), 12_000_000);
        let s = d.read_sensors().unwrap();
        assert_eq!(s.timestamp_ns, 100);
        assert_eq!(s.wheel_speeds_rad_s, [1.0, 2.0, 3.0]);
        assert_eq!(s.leg_joint_positions_rad, [0.1, 0.2, 0.3]);
        assert_eq!(s.imu_accelerometer_m_s2, [0.0, 0.0, 9.81]);
        assert_eq!(s.imu_gyroscope_rad_s, [0.01, 0.02, 0.03]);
        let c = CommandFrame {
            timestamp_ns: 100,
            ..CommandFrame::default()
        };
        d.write_commands(&c).unwrap();
        assert_eq!(d.motors().sent, vec![c]);
        // The motors moved on 12 ms, the IMU did not: it is now stale.
        assert_eq!(
            d.read_sensors(),
            Err(HwError::Stale {
                channel: "InertialSensorBase".into(),
                age_ns: 12_000_010,
                limit_ns: 20
            })
        );
        // An IMU ahead of the motors means the motor reading is the stale one.
        d.imu().t_ns = 12_000_100 + 21;
        assert!(
            matches!(d.read_sensors(), Err(HwError::Stale { channel, age_ns: 21, .. }) if channel == "motors")
        );
    }
}
