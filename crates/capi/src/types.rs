//! The `#[repr(C)]` types of the ABI and their conversions from and to the
//! controller's frames and diagnostics.

use omnimpc_controller::{CycleFault, Diagnostics, FallbackState, FrameTime, RecoveryDecision};
use omnimpc_hw_interface::{CommandFrame, SensorFrame};
use omnimpc_model::WheelId;
use omnimpc_supervisor::Mode;

/// Version of this ABI; bumped whenever a type or function signature changes.
pub const OMNIMPC_ABI_VERSION: u32 = 3;

/// Index of the front-left wheel (`WheelFL`) in the wheel arrays.
pub const OMNIMPC_WHEEL_FL: usize = 0;
/// Index of the front-right wheel (`WheelFR`) in the wheel arrays.
pub const OMNIMPC_WHEEL_FR: usize = 1;
/// Index of the back wheel (`WheelB`) in the wheel arrays.
pub const OMNIMPC_WHEEL_B: usize = 2;
/// Index of `KneePitch` in the leg joint arrays.
pub const OMNIMPC_KNEE_PITCH: usize = 0;
/// Index of `HipPitch` in the leg joint arrays.
pub const OMNIMPC_HIP_PITCH: usize = 1;
/// Index of `HipRoll` in the leg joint arrays.
pub const OMNIMPC_HIP_ROLL: usize = 2;

/// Result of every `omnimpc_*` call that returns a status.
///
/// The text of the error is given by `omnimpc_last_error(ctl)` (or
/// `omnimpc_last_global_error()` when the call had no usable handle).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OmnimpcStatus {
    /// Success.
    Ok = 0,
    /// A pointer argument was NULL; nothing was done and nothing was written.
    NullPointer = 1,
    /// A numeric argument was invalid (e.g. a non-finite velocity reference);
    /// the controller's state is unchanged.
    InvalidArgument = 2,
    /// The configuration text is invalid (not UTF-8, not TOML, an unknown key,
    /// a value out of range); no handle was created.
    InvalidConfig = 3,
    /// The URDF text (or the URDF file the configuration names) is invalid or
    /// does not fit the configuration; no handle was created.
    InvalidUrdf = 4,
    /// Some sensor values were NaN, infinite or physically impossible (outside
    /// the hw-interface's default `SensorLimits`). The cycle still ran: each
    /// rejected sensor group was held at the observer's prediction and the
    /// commands written are finite and safe to send.
    SensorRejected = 5,
    /// The observer refused the whole frame (timestamp not after the previous
    /// frame's, or closer to it than `observer.min_frame_interval_s`). The
    /// commands written are the controller's fallback (last good plan, then a
    /// decelerated stop): finite and safe to send.
    FrameRejected = 6,
    /// A panic was caught inside this call. The handle is now poisoned (see
    /// `OMNIMPC_STATUS_POISONED`); a step wrote the emergency commands (zero
    /// wheel speeds, the last leg joint targets held).
    Panic = 7,
    /// The handle panicked in an earlier call and can no longer compute; a step
    /// wrote the emergency commands (zero wheel speeds, the last leg joint
    /// targets held). Free the handle and create a new one.
    Poisoned = 8,
    /// The controller produced a non-finite command (a bug); the emergency
    /// commands (zero wheel speeds, the last leg joint targets held) were written.
    Internal = 9,
}

impl OmnimpcStatus {
    /// Every status, in code order.
    pub(crate) const ALL: [Self; 10] = [
        Self::Ok,
        Self::NullPointer,
        Self::InvalidArgument,
        Self::InvalidConfig,
        Self::InvalidUrdf,
        Self::SensorRejected,
        Self::FrameRejected,
        Self::Panic,
        Self::Poisoned,
        Self::Internal,
    ];

    /// The C name of the status, e.g. `"OMNIMPC_STATUS_OK"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ok => "OMNIMPC_STATUS_OK",
            Self::NullPointer => "OMNIMPC_STATUS_NULL_POINTER",
            Self::InvalidArgument => "OMNIMPC_STATUS_INVALID_ARGUMENT",
            Self::InvalidConfig => "OMNIMPC_STATUS_INVALID_CONFIG",
            Self::InvalidUrdf => "OMNIMPC_STATUS_INVALID_URDF",
            Self::SensorRejected => "OMNIMPC_STATUS_SENSOR_REJECTED",
            Self::FrameRejected => "OMNIMPC_STATUS_FRAME_REJECTED",
            Self::Panic => "OMNIMPC_STATUS_PANIC",
            Self::Poisoned => "OMNIMPC_STATUS_POISONED",
            Self::Internal => "OMNIMPC_STATUS_INTERNAL",
        }
    }

    /// The status with this integer code, if any.
    pub fn from_code(code: i32) -> Option<Self> {
        Self::ALL.into_iter().find(|s| *s as i32 == code)
    }
}

/// Which model the plan of the last cycle was computed with.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OmnimpcMode {
    /// No cycle has been stepped yet.
    None = 0,
    /// Three wheels on the ground: tracking with the CoP in the support triangle.
    Balanced = 1,
    /// Tilted about an edge (one wheel in the air): recovery with a planned impact.
    TiltRecovery = 2,
    /// After landing: base velocity to zero with the balanced constraints.
    Landing = 3,
    /// Safe stop.
    SafeStop = 4,
    /// A mode this version of the ABI does not know (a newer controller).
    Other = 99,
}

impl From<Option<Mode>> for OmnimpcMode {
    /// The mode of the controller's diagnostics (`None` before the first cycle).
    fn from(mode: Option<Mode>) -> Self {
        match mode {
            None => Self::None,
            Some(Mode::Balanced) => Self::Balanced,
            Some(Mode::Tilting { .. }) => Self::TiltRecovery,
            Some(Mode::Landing) => Self::Landing,
            Some(Mode::SafeStop) => Self::SafeStop,
        }
    }
}

/// Whether the last cycle used its tilt-recovery plan or declined it for the
/// balanced plan, and why (mirrors the controller's `RecoveryDecision`).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OmnimpcRecoveryDecision {
    /// No tilt recovery was planned (not tilting, or `strategy = "balanced_only"`).
    NotTilting = 0,
    /// The recovery plan predicted a better outcome than the balanced plan and was used.
    Used = 1,
    /// The recovery plan predicted no better outcome: the balanced plan was used.
    DeclinedNoBetter = 2,
    /// The recovery plan was infeasible (it would rock over a wheel, or no
    /// impact lands within the horizon) and no better: the balanced plan was used.
    DeclinedInfeasible = 3,
    /// The balanced QP failed: the recovery plan was used.
    UsedNoBalancedPlan = 4,
    /// The robot rocks over one wheel, not about the mode's edge: the
    /// balanced plan was used, on three-wheel actuation.
    DeclinedOffEdge = 5,
}

impl From<RecoveryDecision> for OmnimpcRecoveryDecision {
    fn from(decision: RecoveryDecision) -> Self {
        match decision {
            RecoveryDecision::NotTilting => Self::NotTilting,
            RecoveryDecision::Used => Self::Used,
            RecoveryDecision::DeclinedNoBetter => Self::DeclinedNoBetter,
            RecoveryDecision::DeclinedInfeasible => Self::DeclinedInfeasible,
            RecoveryDecision::UsedNoBalancedPlan => Self::UsedNoBalancedPlan,
            RecoveryDecision::DeclinedOffEdge => Self::DeclinedOffEdge,
        }
    }
}

/// Why the last cycle did not apply a fresh plan (mirrors the controller's `CycleFault`).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OmnimpcFault {
    /// A fresh plan was computed and applied.
    None = 0,
    /// The observer rejected the frame for its timestamp (see `frame_time`).
    ObserverRejected = 1,
    /// The QP data could not be formed (non-finite state).
    FormulationFailed = 2,
    /// The primary QP solver failed, and the fallback solver too (or it is disabled).
    SolverFailed = 3,
    /// The plan could not be decoded or was not finite.
    PlanInvalid = 4,
}

impl From<CycleFault> for OmnimpcFault {
    fn from(fault: CycleFault) -> Self {
        match fault {
            CycleFault::None => Self::None,
            CycleFault::ObserverRejected => Self::ObserverRejected,
            CycleFault::FormulationFailed => Self::FormulationFailed,
            CycleFault::SolverFailed => Self::SolverFailed,
            CycleFault::PlanInvalid => Self::PlanInvalid,
        }
    }
}

/// How the observer judged the last frame's timestamp (the resynchronisation
/// policy of docs/observer.md, "Time faults").
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OmnimpcFrameTime {
    /// Accepted: a regular interval after the previous accepted frame.
    Regular = 0,
    /// Accepted, re-initialising: the first frame after creation or a reset.
    First = 1,
    /// Accepted, re-initialising: after a gap longer than `observer.max_frame_interval_s`.
    Gap = 2,
    /// Rejected: before the previous accepted frame.
    Backwards = 3,
    /// Rejected: the previous accepted frame's timestamp again.
    Repeated = 4,
    /// Rejected: less than `observer.min_frame_interval_s` after it.
    TooSoon = 5,
    /// Rejected: more than `observer.max_time_jump_s` after it (a clock glitch).
    Jump = 6,
    /// Accepted, re-initialising: the rejected frames before it advanced
    /// regularly (a driver restart); their time base is the new one.
    ResyncTimeline = 7,
    /// Accepted, re-initialising: `observer.max_rejected_frames` frames in a row were rejected.
    ResyncLimit = 8,
}

impl From<FrameTime> for OmnimpcFrameTime {
    fn from(time: FrameTime) -> Self {
        match time {
            FrameTime::Regular => Self::Regular,
            FrameTime::First => Self::First,
            FrameTime::Gap => Self::Gap,
            FrameTime::Backwards => Self::Backwards,
            FrameTime::Repeated => Self::Repeated,
            FrameTime::TooSoon => Self::TooSoon,
            FrameTime::Jump => Self::Jump,
            FrameTime::ResyncTimeline => Self::ResyncTimeline,
            FrameTime::ResyncLimit => Self::ResyncLimit,
        }
    }
}

/// Where the controller's safe fallback is.
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OmnimpcFallback {
    /// Fresh plans are coming.
    Nominal = 0,
    /// Following the last good plan (for `safety.hold_cycles` cycles).
    Holding = 1,
    /// Decelerating to a stop with the body returning upright.
    Stopping = 2,
    /// A state this version of the ABI does not know (a newer controller).
    Other = 99,
}

impl From<Option<FallbackState>> for OmnimpcFallback {
    /// The fallback state of the controller's diagnostics; before the first
    /// cycle (`None`) the controller is nominal.
    fn from(fallback: Option<FallbackState>) -> Self {
        match fallback {
            None | Some(FallbackState::Nominal) => Self::Nominal,
            Some(FallbackState::Holding(_)) => Self::Holding,
            Some(FallbackState::Stopping) => Self::Stopping,
        }
    }
}

/// One sensor frame, SI units, in the driver order of the hw-interface frames.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OmnimpcSensors {
    /// Acquisition time, nanoseconds on a monotonic clock; must increase from
    /// one step to the next (by at least `observer.min_frame_interval_s`).
    pub timestamp_ns: u64,
    /// Measured wheel speeds, rad/s: [WheelFL, WheelFR, WheelB] (`<W>/Speed/Sensor/Value`).
    pub wheel_speeds_rad_s: [f64; 3],
    /// Measured leg joint positions, rad: [KneePitch, HipPitch, HipRoll] (`<J>/Position/Sensor/Value`).
    pub leg_joint_positions_rad: [f64; 3],
    /// Base IMU accelerometer, specific force in m/s², base frame (x forward,
    /// y left, z up): about (0, 0, +9.81) at rest on flat ground.
    pub imu_accelerometer_m_s2: [f64; 3],
    /// Base IMU gyroscope, rad/s, base frame.
    pub imu_gyroscope_rad_s: [f64; 3],
}

impl From<&OmnimpcSensors> for SensorFrame {
    fn from(s: &OmnimpcSensors) -> Self {
        SensorFrame {
            timestamp_ns: s.timestamp_ns,
            wheel_speeds_rad_s: s.wheel_speeds_rad_s,
            leg_joint_positions_rad: s.leg_joint_positions_rad,
            imu_accelerometer_m_s2: s.imu_accelerometer_m_s2,
            imu_gyroscope_rad_s: s.imu_gyroscope_rad_s,
        }
    }
}

/// The actuator targets of one cycle, SI units, in the driver order.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OmnimpcCommands {
    /// The sensor frame's timestamp, ns.
    pub timestamp_ns: u64,
    /// Wheel speed targets, rad/s: [WheelFL, WheelFR, WheelB] (`<W>/Speed/Actuator/Value`).
    pub wheel_speed_targets_rad_s: [f64; 3],
    /// Leg joint position targets, rad: [KneePitch, HipPitch, HipRoll] (`<J>/Position/Actuator/Value`).
    pub leg_joint_targets_rad: [f64; 3],
}

impl From<&CommandFrame> for OmnimpcCommands {
    fn from(c: &CommandFrame) -> Self {
        Self {
            timestamp_ns: c.timestamp_ns,
            wheel_speed_targets_rad_s: c.wheel_speed_targets_rad_s,
            leg_joint_targets_rad: c.leg_joint_targets_rad,
        }
    }
}

impl OmnimpcCommands {
    /// Whether every target is finite.
    pub fn is_finite(&self) -> bool {
        self.wheel_speed_targets_rad_s
            .iter()
            .chain(self.leg_joint_targets_rad.iter())
            .all(|v| v.is_finite())
    }
}

/// What the controller reports about the last cycle, SI units.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OmnimpcDiagnostics {
    /// Timestamp of the sensor frame of the last cycle, ns (0 before the first).
    pub timestamp_ns: u64,
    /// Estimated tilt angle about a support edge, rad (0 on three wheels).
    pub tilt_angle_rad: f64,
    /// Estimated ground inclination, rad.
    pub slope_rad: f64,
    /// Estimated downhill heading (world frame), rad.
    pub slope_heading_rad: f64,
    /// Centre of pressure of the model at the current state, world x, m.
    pub cop_x_m: f64,
    /// Centre of pressure of the model at the current state, world y, m.
    pub cop_y_m: f64,
    /// Smallest distance of the planned CoP from the support triangle's edges over the horizon, m.
    pub min_planned_cop_margin_m: f64,
    /// Largest slack of the softened constraints (SI unit of the constraint).
    pub max_slack: f64,
    /// Wall time of the QP solve, microseconds (monotonic clock).
    pub qp_time_us: f64,
    /// Estimated base-mass velocity, world x, m/s.
    pub base_velocity_x_m_s: f64,
    /// Estimated base-mass velocity, world y, m/s.
    pub base_velocity_y_m_s: f64,
    /// Estimated yaw, rad.
    pub yaw_rad: f64,
    /// Commanded base twist, base frame: forward velocity, m/s.
    pub commanded_vx_m_s: f64,
    /// Commanded base twist, base frame: lateral velocity, m/s.
    pub commanded_vy_m_s: f64,
    /// Commanded base twist: yaw rate, rad/s.
    pub commanded_wz_rad_s: f64,
    /// Factor (<= 1) the wheel speeds were scaled by to respect the wheel speed limit.
    pub wheel_scale: f64,
    /// QP solver iterations.
    pub qp_iterations: u32,
    /// Cycles since the last fresh plan (0 when nominal).
    pub fallback_cycles: u32,
    /// Mode of the last cycle's plan.
    pub mode: OmnimpcMode,
    /// Why the last cycle did not apply a fresh plan (`OMNIMPC_FAULT_NONE` if it did).
    pub fault: OmnimpcFault,
    /// Where the safe fallback is.
    pub fallback: OmnimpcFallback,
    /// Lifted wheel of the estimated tilt (`OMNIMPC_WHEEL_*`), -1 on three wheels.
    pub tilt_lifted_wheel: i32,
    /// How the observer judged the last frame's timestamp.
    pub frame_time: OmnimpcFrameTime,
    /// Frames rejected in a row for their timestamps, up to the last one (0 after an accepted frame).
    pub rejected_frames: u32,
    /// Whether the observer rejected a sensor group in the last cycle.
    pub sensor_rejected: bool,
    /// The leg inverse kinematics failed and the previous joint targets were held.
    pub leg_ik_failed: bool,
    /// Whether the tilt-recovery plan was used or declined, and why.
    pub recovery_decision: OmnimpcRecoveryDecision,
    /// The observer's slip flag: the wheels' odometry disagrees with the IMU.
    pub wheel_slip: bool,
    /// The observer's slip score (the flag from 1 on).
    pub slip_score: f64,
}

impl From<&Diagnostics> for OmnimpcDiagnostics {
    fn from(d: &Diagnostics) -> Self {
        Self {
            timestamp_ns: d.timestamp_ns,
            tilt_angle_rad: d.tilt_angle_rad,
            slope_rad: d.slope_rad,
            slope_heading_rad: d.slope_heading_rad,
            cop_x_m: d.cop_m[0],
            cop_y_m: d.cop_m[1],
            min_planned_cop_margin_m: d.min_planned_cop_margin_m,
            max_slack: d.max_slack,
            qp_time_us: d.qp_time_us,
            base_velocity_x_m_s: d.base_velocity_m_s[0],
            base_velocity_y_m_s: d.base_velocity_m_s[1],
            yaw_rad: d.yaw_rad,
            commanded_vx_m_s: d.commanded_twist[0],
            commanded_vy_m_s: d.commanded_twist[1],
            commanded_wz_rad_s: d.commanded_twist[2],
            wheel_scale: d.wheel_scale,
            qp_iterations: d.qp_iterations,
            fallback_cycles: d.fallback_cycles,
            mode: d.mode.into(),
            fault: d.fault.into(),
            fallback: d.fallback.into(),
            tilt_lifted_wheel: WheelId::index_or_minus_one(d.tilt_lifted_wheel),
            frame_time: d.frame_time.into(),
            rejected_frames: d.rejected_frames,
            sensor_rejected: d.sensor_rejected,
            leg_ik_failed: d.leg_ik_failed,
            recovery_decision: d.recovery_decision.into(),
            wheel_slip: d.wheel_slip,
            slip_score: d.slip_score,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use omnimpc_hw_interface::{LEG_JOINT_NAMES, WHEEL_NAMES};

    #[test]
    fn status_codes_are_distinct_and_named() {
        for (i, s) in OmnimpcStatus::ALL.iter().enumerate() {
            assert_eq!(*s as i32, i as i32);
            assert_eq!(OmnimpcStatus::from_code(i as i32), Some(*s));
            assert!(s.name().starts_with("OMNIMPC_STATUS_"));
        }
        assert_eq!(OmnimpcStatus::from_code(10), None);
        assert_eq!(OmnimpcStatus::from_code(-1), None);
    }

    #[test]
    fn every_mode_maps_to_its_abi_value() {
        let modes = [
            None,
            Some(Mode::Balanced),
            Some(Mode::Tilting {
                lifted_wheel: WheelId::FrontRight,
            }),
            Some(Mode::Landing),
            Some(Mode::SafeStop),
        ];
        let abi: Vec<i32> = modes
            .into_iter()
            .map(|m| OmnimpcMode::from(m) as i32)
            .collect();
        assert_eq!(abi, [0, 1, 2, 3, 4]);
    }

    #[test]
    fn every_recovery_decision_maps_to_its_abi_value() {
        for d in RecoveryDecision::ALL {
            assert_eq!(OmnimpcRecoveryDecision::from(d) as i32 as u32, d.code());
        }
    }

    #[test]
    fn every_fallback_state_maps_to_its_abi_value() {
        let states = [
            None,
            Some(FallbackState::Nominal),
            Some(FallbackState::Holding(3)),
            Some(FallbackState::Stopping),
        ];
        let abi: Vec<i32> = states
            .into_iter()
            .map(|f| OmnimpcFallback::from(f) as i32)
            .collect();
        assert_eq!(abi, [0, 0, 1, 2]);
    }

    #[test]
    fn index_constants_follow_the_driver_order() {
        assert_eq!(WHEEL_NAMES[OMNIMPC_WHEEL_FL], "WheelFL");
        assert_eq!(WHEEL_NAMES[OMNIMPC_WHEEL_FR], "WheelFR");
        assert_eq!(WHEEL_NAMES[OMNIMPC_WHEEL_B], "WheelB");
        assert_eq!(LEG_JOINT_NAMES[OMNIMPC_KNEE_PITCH], "KneePitch");
        assert_eq!(LEG_JOINT_NAMES[OMNIMPC_HIP_PITCH], "HipPitch");
        assert_eq!(LEG_JOINT_NAMES[OMNIMPC_HIP_ROLL], "HipRoll");
    }

    #[test]
    fn frames_convert_field_by_field() {
        let s = OmnimpcSensors {
            timestamp_ns: 7,
            wheel_speeds_rad_s: [1.0, 2.0, 3.0],
            leg_joint_positions_rad: [0.1, 0.2, 0.3],
            imu_accelerometer_m_s2: [0.5, -0.5, 9.8],
            imu_gyroscope_rad_s: [0.01, 0.02, 0.03],
        };
        let f = SensorFrame::from(&s);
        assert_eq!(f.timestamp_ns, 7);
        assert_eq!(f.wheel_speeds_rad_s, [1.0, 2.0, 3.0]);
        assert_eq!(f.leg_joint_positions_rad, [0.1, 0.2, 0.3]);
        assert_eq!(f.imu_accelerometer_m_s2, [0.5, -0.5, 9.8]);
        assert_eq!(f.imu_gyroscope_rad_s, [0.01, 0.02, 0.03]);
        let c = OmnimpcCommands::from(&CommandFrame {
            timestamp_ns: 9,
            wheel_speed_targets_rad_s: [4.0, 5.0, 6.0],
            leg_joint_targets_rad: [-0.1, -0.2, -0.3],
        });
        assert_eq!(c.timestamp_ns, 9);
        assert_eq!(c.wheel_speed_targets_rad_s, [4.0, 5.0, 6.0]);
        assert_eq!(c.leg_joint_targets_rad, [-0.1, -0.2, -0.3]);
        assert!(c.is_finite());
        let bad = OmnimpcCommands {
            leg_joint_targets_rad: [0.0, f64::NAN, 0.0],
            ..c
        };
        assert!(!bad.is_finite());
    }

    #[test]
    fn diagnostics_convert_field_by_field() {
        let d = Diagnostics {
            timestamp_ns: 11,
            mode: Some(Mode::Balanced),
            fault: CycleFault::SolverFailed,
            fallback: Some(FallbackState::Holding(3)),
            fallback_cycles: 3,
            sensor_rejected: true,
            cop_m: [0.01, -0.02],
            tilt_angle_rad: 0.05,
            tilt_lifted_wheel: Some(WheelId::Back),
            slope_rad: 0.1,
            qp_iterations: 12,
            qp_time_us: 85.5,
            commanded_twist: [0.2, 0.0, 0.3],
            recovery_decision: RecoveryDecision::DeclinedInfeasible,
            ..Diagnostics::default()
        };
        let c = OmnimpcDiagnostics::from(&d);
        assert_eq!(
            c.recovery_decision,
            OmnimpcRecoveryDecision::DeclinedInfeasible
        );
        assert_eq!(c.timestamp_ns, 11);
        assert_eq!(c.mode, OmnimpcMode::Balanced);
        assert_eq!(c.fault, OmnimpcFault::SolverFailed);
        assert_eq!(c.fallback, OmnimpcFallback::Holding);
        assert_eq!(c.fallback_cycles, 3);
        assert!(c.sensor_rejected);
        assert_eq!((c.cop_x_m, c.cop_y_m), (0.01, -0.02));
        assert_eq!(c.tilt_angle_rad, 0.05);
        assert_eq!(c.tilt_lifted_wheel, 2);
        assert_eq!(c.slope_rad, 0.1);
        assert_eq!(c.qp_iterations, 12);
        assert_eq!(c.qp_time_us, 85.5);
        assert_eq!(
            (c.commanded_vx_m_s, c.commanded_vy_m_s, c.commanded_wz_rad_s),
            (0.2, 0.0, 0.3)
        );
    }
}
