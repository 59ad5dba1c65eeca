//! Plausibility limits for sensor and command frames, and the error that names
//! the offending field.

use serde::{Deserialize, Serialize};

use crate::{CommandFrame, LEG_JOINT_NAMES, SensorFrame, WHEEL_NAMES};

/// Standard gravity, m/s² (used to express the accelerometer range in g).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

/// Pepper's leg joint limits from the URDF, rad, order [`LEG_JOINT_NAMES`]
/// (KneePitch ±0.514872, HipPitch ±1.03847, HipRoll ±0.514872).
pub const PEPPER_LEG_JOINT_LIMITS_RAD: [f64; 3] = [0.514872, 1.03847, 0.514872];

/// Why a frame (or a set of limits) was rejected. Every variant names the frame
/// field and, for arrays, the index and the device at that index.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum FrameError {
    /// A value is NaN or infinite.
    #[error("{frame}.{field}[{index}] ({device}) is not finite: {value}")]
    NotFinite {
        /// `SensorFrame` or `CommandFrame`.
        frame: &'static str,
        /// Field name, e.g. `wheel_speeds_rad_s`.
        field: &'static str,
        /// Array index.
        index: usize,
        /// Device at that index, e.g. `WheelFR` or `AccelerometerZ`.
        device: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A finite value lies outside what the device can physically produce or accept.
    #[error("{frame}.{field}[{index}] ({device}) = {value} is out of range [{min}, {max}]")]
    OutOfRange {
        /// `SensorFrame` or `CommandFrame`.
        frame: &'static str,
        /// Field name.
        field: &'static str,
        /// Array index.
        index: usize,
        /// Device at that index.
        device: &'static str,
        /// The offending value.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// A limit in the settings is not a finite, non-negative number.
    #[error("limit {settings}.{field} = {value} must be finite and >= 0")]
    BadLimit {
        /// `SensorLimits` or `CommandLimits`.
        settings: &'static str,
        /// Setting name (with index for arrays, e.g. `leg_joint_limits_rad[1]`).
        field: String,
        /// The offending value.
        value: f64,
    },
}

/// IMU axis names in array order (index 0, 1, 2 = x, y, z).
const ACCEL_AXES: [&str; 3] = ["AccelerometerX", "AccelerometerY", "AccelerometerZ"];
const GYRO_AXES: [&str; 3] = ["GyroscopeX", "GyroscopeY", "GyroscopeZ"];

/// What a [`SensorFrame`] may contain before it is rejected as impossible.
///
/// The defaults come from `docs/pepper.md`: the URDF joint limits plus a small
/// tolerance (encoders read slightly past the soft limits), and sensor ranges
/// well beyond what Pepper can do but below what a broken sensor reports.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorLimits {
    /// Largest accepted |measured wheel speed|, rad/s. Default `25.0`
    /// (1.75 m/s at the 0.07 m rim, above the fastest published Pepper base
    /// speed of 1.4 m/s; a lifted wheel can spin faster than its command).
    pub max_wheel_speed_rad_s: f64,
    /// Leg joint limits (symmetric, ±), rad, order [`LEG_JOINT_NAMES`].
    /// Default `[0.514872, 1.03847, 0.514872]` (URDF).
    pub leg_joint_limits_rad: [f64; 3],
    /// Accepted excursion of a measured joint angle beyond its limit, rad. Default `0.05`.
    pub leg_joint_tolerance_rad: f64,
    /// Largest accepted |accelerometer component|, m/s². Default `156.9064` (16 g).
    pub max_accelerometer_m_s2: f64,
    /// Largest accepted |gyroscope component|, rad/s. Default `35.0` (about 2000 °/s).
    pub max_gyroscope_rad_s: f64,
}

impl Default for SensorLimits {
    fn default() -> Self {
        Self {
            max_wheel_speed_rad_s: 25.0,
            leg_joint_limits_rad: PEPPER_LEG_JOINT_LIMITS_RAD,
            leg_joint_tolerance_rad: 0.05,
            max_accelerometer_m_s2: 16.0 * STANDARD_GRAVITY_M_S2,
            max_gyroscope_rad_s: 35.0,
        }
    }
}

/// What a [`CommandFrame`] may contain before the driver refuses it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CommandLimits {
    /// Largest accepted |wheel speed target|, rad/s. Default `20.0` (1.4 m/s at
    /// the 0.07 m rim, the fastest published Pepper base speed; the URDF's
    /// 6.28 rad/s is unverified, see `docs/pepper.md`).
    pub max_wheel_speed_target_rad_s: f64,
    /// Leg joint limits (symmetric, ±), rad, order [`LEG_JOINT_NAMES`].
    /// Default `[0.514872, 1.03847, 0.514872]` (URDF).
    pub leg_joint_limits_rad: [f64; 3],
    /// Accepted excursion of a joint target beyond its limit, rad. Default `0.0`
    /// (the controller must clamp its targets).
    pub leg_joint_tolerance_rad: f64,
}

impl Default for CommandLimits {
    fn default() -> Self {
        Self {
            max_wheel_speed_target_rad_s: 20.0,
            leg_joint_limits_rad: PEPPER_LEG_JOINT_LIMITS_RAD,
            leg_joint_tolerance_rad: 0.0,
        }
    }
}

fn check_limit(settings: &'static str, field: String, value: f64) -> Result<(), FrameError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(FrameError::BadLimit {
            settings,
            field,
            value,
        })
    }
}

fn check_joint_limits(settings: &'static str, limits: &[f64; 3]) -> Result<(), FrameError> {
    for (i, &limit) in limits.iter().enumerate() {
        check_limit(settings, format!("leg_joint_limits_rad[{i}]"), limit)?;
    }
    Ok(())
}

impl SensorLimits {
    /// Checks that every limit is finite and non-negative.
    pub fn validate(&self) -> Result<(), FrameError> {
        const S: &str = "SensorLimits";
        check_limit(
            S,
            "max_wheel_speed_rad_s".into(),
            self.max_wheel_speed_rad_s,
        )?;
        check_joint_limits(S, &self.leg_joint_limits_rad)?;
        check_limit(
            S,
            "leg_joint_tolerance_rad".into(),
            self.leg_joint_tolerance_rad,
        )?;
        check_limit(
            S,
            "max_accelerometer_m_s2".into(),
            self.max_accelerometer_m_s2,
        )?;
        check_limit(S, "max_gyroscope_rad_s".into(), self.max_gyroscope_rad_s)
    }
}

impl CommandLimits {
    /// Checks that every limit is finite and non-negative.
    pub fn validate(&self) -> Result<(), FrameError> {
        const S: &str = "CommandLimits";
        check_limit(
            S,
            "max_wheel_speed_target_rad_s".into(),
            self.max_wheel_speed_target_rad_s,
        )?;
        check_joint_limits(S, &self.leg_joint_limits_rad)?;
        check_limit(
            S,
            "leg_joint_tolerance_rad".into(),
            self.leg_joint_tolerance_rad,
        )
    }
}

/// Checks each element of `values` is finite and within `±bound[i]`.
fn check_array(
    frame: &'static str,
    field: &'static str,
    devices: &[&'static str; 3],
    values: &[f64; 3],
    bound: impl Fn(usize) -> f64,
) -> Result<(), FrameError> {
    for (index, &value) in values.iter().enumerate() {
        let device = devices[index];
        if !value.is_finite() {
            return Err(FrameError::NotFinite {
                frame,
                field,
                index,
                device,
                value,
            });
        }
        let max = bound(index);
        if value.abs() > max {
            return Err(FrameError::OutOfRange {
                frame,
                field,
                index,
                device,
                value,
                min: -max,
                max,
            });
        }
    }
    Ok(())
}

impl SensorFrame {
    /// Checks every value is finite and physically possible under `limits`.
    ///
    /// Fields are checked in declaration order, elements in driver order; the
    /// first failure is returned. Does not allocate.
    ///
    /// ```
    /// use omnimpc_hw_interface::{SensorFrame, SensorLimits};
    /// let mut frame = SensorFrame::default();
    /// frame.imu_accelerometer_m_s2 = [0.0, 0.0, 9.81];
    /// assert!(frame.validate(&SensorLimits::default()).is_ok());
    /// frame.wheel_speeds_rad_s[1] = f64::NAN;
    /// let err = frame.validate(&SensorLimits::default()).unwrap_err();
    /// assert!(err.to_string().contains("wheel_speeds_rad_s[1] (WheelFR)"));
    /// ```
    pub fn validate(&self, limits: &SensorLimits) -> Result<(), FrameError> {
        const F: &str = "SensorFrame";
        check_array(
            F,
            "wheel_speeds_rad_s",
            &WHEEL_NAMES,
            &self.wheel_speeds_rad_s,
            |_| limits.max_wheel_speed_rad_s,
        )?;
        check_array(
            F,
            "leg_joint_positions_rad",
            &LEG_JOINT_NAMES,
            &self.leg_joint_positions_rad,
            |i| limits.leg_joint_limits_rad[i] + limits.leg_joint_tolerance_rad,
        )?;
        check_array(
            F,
            "imu_accelerometer_m_s2",
            &ACCEL_AXES,
            &self.imu_accelerometer_m_s2,
            |_| limits.max_accelerometer_m_s2,
        )?;
        check_array(
            F,
            "imu_gyroscope_rad_s",
            &GYRO_AXES,
            &self.imu_gyroscope_rad_s,
            |_| limits.max_gyroscope_rad_s,
        )
    }
}

impl CommandFrame {
    /// Checks every target is finite and acceptable under `limits`.
    ///
    /// Fields are checked in declaration order, elements in driver order; the
    /// first failure is returned. Does not allocate.
    pub fn validate(&self, limits: &CommandLimits) -> Result<(), FrameError> {
        const F: &str = "CommandFrame";
        check_array(
            F,
            "wheel_speed_targets_rad_s",
            &WHEEL_NAMES,
            &self.wheel_speed_targets_rad_s,
            |_| limits.max_wheel_speed_target_rad_s,
        )?;
        check_array(
            F,
            "leg_joint_targets_rad",
            &LEG_JOINT_NAMES,
            &self.leg_joint_targets_rad,
            |i| limits.leg_joint_limits_rad[i] + limits.leg_joint_tolerance_rad,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_limits_are_valid_and_match_pepper() {
        let s = SensorLimits::default();
        s.validate().unwrap();
        CommandLimits::default().validate().unwrap();
        assert!((s.max_accelerometer_m_s2 / STANDARD_GRAVITY_M_S2 - 16.0).abs() < 1e-12);
        // A frame exactly at the URDF limits plus tolerance passes, just beyond fails.
        let mut f = SensorFrame::default();
        f.leg_joint_positions_rad[1] = 1.03847 + 0.05;
        assert!(f.validate(&s).is_ok());
        f.leg_joint_positions_rad[1] = 1.03847 + 0.0501;
        assert!(matches!(
            f.validate(&s),
            Err(FrameError::OutOfRange {
                index: 1,
                device: "HipPitch",
                ..
            })
        ));
    }

    #[test]
    fn bad_limit_is_named() {
        let s = SensorLimits {
            leg_joint_limits_rad: [0.5, -1.0, 0.5],
            ..SensorLimits::default()
        };
        let e = s.validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "limit SensorLimits.leg_joint_limits_rad[1] = -1 must be finite and >= 0"
        );
        let c = CommandLimits {
            max_wheel_speed_target_rad_s: f64::INFINITY,
            ..CommandLimits::default()
        };
        assert!(matches!(c.validate(), Err(FrameError::BadLimit { .. })));
    }

    #[test]
    fn limits_deserialize_with_defaults_and_reject_unknown_keys() {
        let s: SensorLimits = serde_json::from_str(r#"{"max_gyroscope_rad_s": 10.0}"#).unwrap();
        assert_eq!(s.max_gyroscope_rad_s, 10.0);
        assert_eq!(
            s.max_wheel_speed_rad_s,
            SensorLimits::default().max_wheel_speed_rad_s
        );
        let e = serde_json::from_str::<SensorLimits>(r#"{"max_gyro": 10.0}"#).unwrap_err();
        assert!(e.to_string().contains("max_gyro"));
    }
}
