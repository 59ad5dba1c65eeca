//! The C ABI crate's error type and its mapping to [`OmnimpcStatus`].

use std::any::Any;
use std::fmt;
use std::str::Utf8Error;

use omnimpc_controller::ControllerError;
use omnimpc_hw_interface::FrameError;
use omnimpc_model::ModelError;

use crate::types::OmnimpcStatus;

/// Which text argument of `omnimpc_controller_new` an error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextArgument {
    /// `config_toml`.
    Config,
    /// `urdf`.
    Urdf,
}

impl fmt::Display for TextArgument {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Config => "config_toml",
            Self::Urdf => "urdf",
        })
    }
}

/// The sensor groups replaced by the observer's prediction in one cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SensorGroups {
    /// `wheel_speeds_rad_s`.
    pub wheel_speeds: bool,
    /// `leg_joint_positions_rad`.
    pub leg_joints: bool,
    /// `imu_accelerometer_m_s2`.
    pub accelerometer: bool,
    /// `imu_gyroscope_rad_s`.
    pub gyroscope: bool,
}

impl SensorGroups {
    /// Whether any group is set.
    pub fn any(&self) -> bool {
        self.wheel_speeds || self.leg_joints || self.accelerometer || self.gyroscope
    }
}

impl fmt::Display for SensorGroups {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names = [
            (self.wheel_speeds, "wheel_speeds_rad_s"),
            (self.leg_joints, "leg_joint_positions_rad"),
            (self.accelerometer, "imu_accelerometer_m_s2"),
            (self.gyroscope, "imu_gyroscope_rad_s"),
        ];
        let mut first = true;
        for (set, name) in names {
            if set {
                if !first {
                    f.write_str(", ")?;
                }
                f.write_str(name)?;
                first = false;
            }
        }
        Ok(())
    }
}

/// The payload of a caught panic.
pub struct PanicPayload(pub Box<dyn Any + Send>);

impl fmt::Debug for PanicPayload {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PanicPayload({self})")
    }
}

impl fmt::Display for PanicPayload {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(s) = self.0.downcast_ref::<&'static str>() {
            f.write_str(s)
        } else if let Some(s) = self.0.downcast_ref::<String>() {
            f.write_str(s)
        } else {
            f.write_str("(a panic payload that is not text)")
        }
    }
}

/// Everything an ABI call can report. Each variant maps to one [`OmnimpcStatus`].
#[derive(Debug, thiserror::Error)]
pub enum CapiError {
    /// A pointer argument was NULL.
    #[error("{function}: argument `{argument}` is NULL")]
    NullPointer {
        /// The exported function.
        function: &'static str,
        /// The argument's name.
        argument: &'static str,
    },
    /// A text argument is not UTF-8.
    #[error("{argument} is not valid UTF-8: {source}")]
    NotUtf8 {
        /// Which argument.
        argument: TextArgument,
        /// Where the decoding failed.
        source: Utf8Error,
    },
    /// A velocity reference component is NaN or infinite.
    #[error("velocity reference {component} = {value} is not finite; the reference is unchanged")]
    NonFiniteVelocity {
        /// `vx_m_s`, `vy_m_s` or `wz_rad_s`.
        component: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A trajectory of no sample or longer than the horizon.
    #[error(
        "trajectory of {len} samples: give 1 to {steps} (horizon.steps); the reference is unchanged"
    )]
    TrajectoryLength {
        /// The length given.
        len: usize,
        /// The horizon's samples.
        steps: usize,
    },
    /// Arm offsets longer than the horizon.
    #[error(
        "arm offsets of {len} samples: give 0 to {steps} (horizon.steps); the offsets are unchanged"
    )]
    ArmOffsetLength {
        /// The length given.
        len: usize,
        /// The horizon's samples.
        steps: usize,
    },
    /// An arm offset value is NaN or infinite.
    #[error(
        "arm offset sample {sample} {component} = {value} is not finite; the offsets are unchanged"
    )]
    NonFiniteArmOffset {
        /// The sample index.
        sample: usize,
        /// `x_m` or `y_m`.
        component: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A trajectory value is NaN or infinite.
    #[error(
        "trajectory sample {sample} {component} = {value} is not finite; the reference is unchanged"
    )]
    NonFiniteTrajectory {
        /// The sample's index.
        sample: usize,
        /// `vx_m_s`, `vy_m_s`, `wz_rad_s`, `x_m` or `y_m`.
        component: &'static str,
        /// The offending value.
        value: f64,
    },
    /// The configuration could not be used.
    #[error("invalid configuration: {0}")]
    Config(#[source] ControllerError),
    /// The URDF could not be used.
    #[error("invalid URDF: {0}")]
    Urdf(#[source] ControllerError),
    /// The controller refused an argument for another reason.
    #[error("controller: {0}")]
    Controller(#[source] ControllerError),
    /// Sensor values outside the hw-interface's default limits.
    #[error(
        "sensor frame rejected: {first}; rejected groups ({groups}) were held at the observer's prediction, the commands are finite"
    )]
    SensorRejected {
        /// The first offending value, with its field and device.
        #[source]
        first: FrameError,
        /// Every rejected group.
        groups: SensorGroups,
    },
    /// The observer rejected sensor groups that passed the default limits (its
    /// own configured limits are tighter).
    #[error(
        "the observer rejected sensor groups ({groups}) outside its configured limits ([observer] section); they were held at its prediction, the commands are finite"
    )]
    ObserverRejectedSensors {
        /// Every rejected group.
        groups: SensorGroups,
    },
    /// The observer refused the whole frame.
    #[error(
        "sensor frame at {timestamp_ns} ns rejected by the observer (last accepted frame: {previous}): the timestamp is implausible (backwards, repeated, sooner than observer.min_frame_interval_s or later than observer.max_time_jump_s); the commands are the controller's fallback"
    )]
    FrameRejected {
        /// The frame's timestamp.
        timestamp_ns: u64,
        /// The last accepted frame's timestamp, as text (`none` before the first).
        previous: LastTimestamp,
    },
    /// The caller's header does not match the library (`omnimpc_abi_compatible`).
    #[error(
        "ABI mismatch: the caller's {what} is {caller}, the library's {library}; rebuild against the library's include/omnimpc.h"
    )]
    AbiMismatch {
        /// What differs (`OMNIMPC_ABI_VERSION`, `sizeof(OmnimpcSensors)`, ...).
        what: &'static str,
        /// The caller's value.
        caller: usize,
        /// The library's value.
        library: usize,
    },
    /// A panic was caught.
    #[error("panic caught in {function}: {payload}; the handle is poisoned")]
    Panic {
        /// The exported function.
        function: &'static str,
        /// What the panic said.
        payload: PanicPayload,
    },
    /// A previous call panicked.
    #[error("the handle is poisoned by a panic in an earlier call; free it and create a new one")]
    Poisoned,
    /// The controller returned a non-finite command.
    #[error(
        "the controller produced a non-finite command (a bug); the emergency commands were written"
    )]
    NonFiniteCommand,
}

/// The timestamp of the last frame the observer accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LastTimestamp(pub Option<u64>);

impl fmt::Display for LastTimestamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(ns) => write!(f, "{ns} ns"),
            None => f.write_str("none"),
        }
    }
}

impl CapiError {
    /// The status code of this error.
    pub fn status(&self) -> OmnimpcStatus {
        match self {
            Self::NullPointer { .. } => OmnimpcStatus::NullPointer,
            Self::NotUtf8 {
                argument: TextArgument::Config,
                ..
            }
            | Self::Config(_) => OmnimpcStatus::InvalidConfig,
            Self::NotUtf8 {
                argument: TextArgument::Urdf,
                ..
            }
            | Self::Urdf(_) => OmnimpcStatus::InvalidUrdf,
            Self::NonFiniteVelocity { .. }
            | Self::TrajectoryLength { .. }
            | Self::ArmOffsetLength { .. }
            | Self::NonFiniteArmOffset { .. }
            | Self::NonFiniteTrajectory { .. }
            | Self::Controller(_) => OmnimpcStatus::InvalidArgument,
            Self::SensorRejected { .. } | Self::ObserverRejectedSensors { .. } => {
                OmnimpcStatus::SensorRejected
            }
            Self::FrameRejected { .. } => OmnimpcStatus::FrameRejected,
            Self::AbiMismatch { .. } => OmnimpcStatus::InvalidArgument,
            Self::Panic { .. } => OmnimpcStatus::Panic,
            Self::Poisoned => OmnimpcStatus::Poisoned,
            Self::NonFiniteCommand => OmnimpcStatus::Internal,
        }
    }

    /// Classify an error of `Controller::from_text`: problems of the robot
    /// description are URDF errors, everything else configuration errors.
    pub fn from_construction(error: ControllerError) -> Self {
        match error.cause() {
            ControllerError::Model(
                ModelError::UrdfParse { .. }
                | ModelError::UrdfContent { .. }
                | ModelError::Missing { .. }
                | ModelError::Io { .. },
            ) => Self::Urdf(error),
            _ => Self::Config(error),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn construction_errors_are_classified() {
        let urdf = ControllerError::Model(ModelError::UrdfParse {
            source_name: "<urdf text>".into(),
            reason: "bad".into(),
        });
        assert_eq!(
            CapiError::from_construction(urdf).status(),
            OmnimpcStatus::InvalidUrdf
        );
        let missing = ControllerError::Model(ModelError::Missing {
            source_name: "<urdf text>".into(),
            kind: "link",
            name: "base".into(),
            needed_for: "robot.ground_frame".into(),
        });
        assert_eq!(
            CapiError::from_construction(missing).status(),
            OmnimpcStatus::InvalidUrdf
        );
        let value = ControllerError::Model(ModelError::ConfigValue {
            key: "horizon.steps".into(),
            value: "0".into(),
            problem: "must be > 0".into(),
        });
        assert_eq!(
            CapiError::from_construction(value).status(),
            OmnimpcStatus::InvalidConfig
        );
        let parse = ControllerError::ConfigParse {
            source_name: "<config text>".into(),
            reason: "unknown field".into(),
        };
        let e = CapiError::from_construction(parse);
        assert_eq!(e.status(), OmnimpcStatus::InvalidConfig);
        assert_eq!(
            e.to_string(),
            "invalid configuration: <config text>: unknown field"
        );
    }

    #[test]
    fn groups_list_in_frame_order() {
        let g = SensorGroups {
            wheel_speeds: true,
            gyroscope: true,
            ..SensorGroups::default()
        };
        assert_eq!(g.to_string(), "wheel_speeds_rad_s, imu_gyroscope_rad_s");
        assert!(g.any());
        assert!(!SensorGroups::default().any());
    }

    #[test]
    fn panic_payload_text() {
        assert_eq!(PanicPayload(Box::new("boom")).to_string(), "boom");
        assert_eq!(
            PanicPayload(Box::new(String::from("bang"))).to_string(),
            "bang"
        );
        assert_eq!(
            PanicPayload(Box::new(3_u8)).to_string(),
            "(a panic payload that is not text)"
        );
    }
}
