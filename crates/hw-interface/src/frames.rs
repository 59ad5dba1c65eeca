//! Sensor and command frames, in driver units and driver order.

use serde::{Deserialize, Serialize};

/// Wheel names in driver order (index 0, 1, 2 of every wheel array).
pub const WHEEL_NAMES: [&str; 3] = ["WheelFL", "WheelFR", "WheelB"];

/// Leg joint names in driver order (index 0, 1, 2 of every joint array).
pub const LEG_JOINT_NAMES: [&str; 3] = ["KneePitch", "HipPitch", "HipRoll"];

/// One reading of every sensor the controller uses, in driver units.
///
/// Signs follow the URDF (`data/pepper.urdf`): wheel speeds are positive about
/// each wheel's `+x` joint axis, joint angles are those of the torso-down chain.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorFrame {
    /// Acquisition time, nanoseconds on the driver's monotonic clock.
    pub timestamp_ns: u64,
    /// Measured wheel speeds (rad/s), order [`WHEEL_NAMES`].
    pub wheel_speeds_rad_s: [f64; 3],
    /// Measured leg joint positions (rad), order [`LEG_JOINT_NAMES`].
    pub leg_joint_positions_rad: [f64; 3],
    /// Base IMU accelerometer: specific force (m/s²) in the base frame
    /// (x forward, y left, z up); reads about `(0, 0, +9.81)` at rest on flat ground.
    pub imu_accelerometer_m_s2: [f64; 3],
    /// Base IMU gyroscope: angular velocity (rad/s) in the base frame.
    pub imu_gyroscope_rad_s: [f64; 3],
}

/// One set of actuator targets, in driver units.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommandFrame {
    /// Time the command was computed for, nanoseconds (the sensor frame's timestamp).
    pub timestamp_ns: u64,
    /// Wheel speed targets (rad/s), order [`WHEEL_NAMES`].
    pub wheel_speed_targets_rad_s: [f64; 3],
    /// Leg joint position targets (rad), order [`LEG_JOINT_NAMES`].
    pub leg_joint_targets_rad: [f64; 3],
}
