//! The simulated robot with a fault: a driver around [`PepperSim`] that
//! alters what the controller reads (sensor faults, clock faults, dropped
//! frames, an irregular period) or what the robot does with the commands
//! (slip, a saturated motor).

use omnimpc_hw_interface::{CommandFrame, HwError, RobotDriver, SensorFrame};
use omnimpc_sim::{GroundTruth, PepperSim};

use super::{Fault, SensorGroup};
use crate::run_loop::Plant;

/// How long a NaN burst lasts, s.
pub(super) const NAN_BURST_S: f64 = 0.1;
/// How long the floor is slippery, s.
pub(super) const SLIP_S: f64 = 1.0;
/// Friction coefficient of the slippery floor.
pub(super) const SLIP_MU: f64 = 0.2;
/// How long the wheel motor saturates, s.
pub(super) const MOTOR_SATURATION_S: f64 = 1.5;
/// Largest speed the saturated wheel motor reaches, rad/s.
pub(super) const MOTOR_SATURATION_RAD_S: f64 = 2.0;
/// The gyroscope's range in the saturation fault, rad/s.
pub(super) const GYRO_RANGE_RAD_S: f64 = 0.3;
/// Accelerometer bias of the IMU bias fault, m/s² (x, y, z).
pub(super) const ACCELEROMETER_BIAS_M_S2: [f64; 3] = [0.3, -0.2, 0.1];
/// Gyroscope bias of the IMU bias fault, rad/s (x, y, z).
pub(super) const GYROSCOPE_BIAS_RAD_S: [f64; 3] = [0.01, -0.01, 0.02];
/// Gyroscope drift of the IMU drift fault, rad/s per s (x, y, z).
pub(super) const GYROSCOPE_DRIFT_RAD_S2: [f64; 3] = [0.002, 0.002, 0.005];
/// Accelerometer drift of the IMU drift fault, m/s² per s (x, y, z).
pub(super) const ACCELEROMETER_DRIFT_M_S3: [f64; 3] = [0.05, 0.05, 0.0];
/// The forward clock glitch, ns.
pub(super) const GLITCH_FORWARD_NS: u64 = 10_000_000_000;
/// The backward clock glitch, ns.
pub(super) const GLITCH_BACK_NS: u64 = 1_000_000_000;
/// Where the restarted driver's clock starts again, ns.
pub(super) const RESTART_CLOCK_NS: u64 = 1_000_000;
/// The jittered period's range, ms (Pepper's 10 ms DCM cycle arriving every 11–13 ms).
pub(super) const JITTER_MS: [u64; 2] = [11, 13];
/// The nominal control period, ns.
pub(super) const PERIOD_NS: u64 = 10_000_000;
/// The physics step, ns (the jittered plant advances in these).
const MS_NS: u64 = 1_000_000;

/// [`PepperSim`] under one [`Fault`] from `start_s` (simulated time) on.
pub struct FaultyPlant {
    sim: PepperSim,
    fault: Fault,
    start_s: f64,
    /// The frozen reading of a stuck encoder.
    stuck: Option<f64>,
    /// Whether a one-off fault (dropout, clock glitch) has happened.
    done: bool,
    /// State of the jitter's pseudo-random sequence.
    jitter_state: u64,
    /// Commands that were not finite (replaced by zero before the robot).
    non_finite_commands: u64,
    /// The floor's friction coefficient outside the slip.
    base_mu: f64,
}

impl FaultyPlant {
    /// `sim` (whose control period is the physics step for [`Fault::PeriodJitter`],
    /// the nominal period otherwise) under `fault` from `start_s`.
    pub fn new(sim: PepperSim, fault: Fault, start_s: f64) -> Self {
        Self {
            base_mu: sim.settings().wheel_friction_mu,
            sim,
            fault,
            start_s,
            stuck: None,
            done: false,
            jitter_state: 0x9E37_79B9_7F4A_7C15,
            non_finite_commands: 0,
        }
    }

    /// Commands with a non-finite value seen so far.
    pub fn non_finite_commands(&self) -> u64 {
        self.non_finite_commands
    }

    /// Whether `t_s` is inside the fault's window `[start, start + length)`.
    fn within(&self, t_s: f64, length_s: f64) -> bool {
        t_s >= self.start_s && t_s < self.start_s + length_s
    }

    fn next_jitter_ms(&mut self) -> u64 {
        // xorshift64: a fixed, repeatable sequence.
        let mut x = self.jitter_state;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.jitter_state = x;
        JITTER_MS[0] + x % (JITTER_MS[1] - JITTER_MS[0] + 1)
    }

    /// Alter the frame read at simulated time `t_s`.
    fn alter(&mut self, t_s: f64, frame: &mut SensorFrame) {
        let active = t_s >= self.start_s;
        let since = (t_s - self.start_s).max(0.0);
        match self.fault {
            Fault::NanBurst(group) if self.within(t_s, NAN_BURST_S) => {
                group.values(frame).fill(f64::NAN);
            }
            Fault::StuckWheelEncoder if active => {
                let v = *self.stuck.get_or_insert(frame.wheel_speeds_rad_s[0]);
                frame.wheel_speeds_rad_s[0] = v;
            }
            Fault::StuckJointEncoder if active => {
                let v = *self.stuck.get_or_insert(frame.leg_joint_positions_rad[0]);
                frame.leg_joint_positions_rad[0] = v;
            }
            Fault::ImuBias if active => {
                for i in 0..3 {
                    frame.imu_accelerometer_m_s2[i] += ACCELEROMETER_BIAS_M_S2[i];
                    frame.imu_gyroscope_rad_s[i] += GYROSCOPE_BIAS_RAD_S[i];
                }
            }
            Fault::ImuDrift if active => {
                for i in 0..3 {
                    frame.imu_accelerometer_m_s2[i] += ACCELEROMETER_DRIFT_M_S3[i] * since;
                    frame.imu_gyroscope_rad_s[i] += GYROSCOPE_DRIFT_RAD_S2[i] * since;
                }
            }
            Fault::GyroSaturation if active => {
                for w in &mut frame.imu_gyroscope_rad_s {
                    *w = w.clamp(-GYRO_RANGE_RAD_S, GYRO_RANGE_RAD_S);
                }
            }
            Fault::ClockForward if active && !self.done => {
                self.done = true;
                frame.timestamp_ns += GLITCH_FORWARD_NS;
            }
            Fault::ClockBack if active && !self.done => {
                self.done = true;
                frame.timestamp_ns = frame.timestamp_ns.saturating_sub(GLITCH_BACK_NS);
            }
            Fault::DriverRestart if active => {
                let start_ns = (self.start_s * 1e9) as u64;
                frame.timestamp_ns =
                    frame.timestamp_ns - start_ns.min(frame.timestamp_ns) + RESTART_CLOCK_NS;
            }
            _ => {}
        }
    }
}

impl SensorGroup {
    /// The group's values in `frame`.
    fn values(self, frame: &mut SensorFrame) -> &mut [f64; 3] {
        match self {
            SensorGroup::Wheels => &mut frame.wheel_speeds_rad_s,
            SensorGroup::LegJoints => &mut frame.leg_joint_positions_rad,
            SensorGroup::Accelerometer => &mut frame.imu_accelerometer_m_s2,
            SensorGroup::Gyroscope => &mut frame.imu_gyroscope_rad_s,
        }
    }
}

impl Plant for FaultyPlant {
    fn ground_truth(&self) -> Option<GroundTruth> {
        Some(self.sim.ground_truth())
    }
}

impl RobotDriver for FaultyPlant {
    fn cycle_period_ns(&self) -> u64 {
        match self.fault {
            // The loop's clock: the mean of the jittered periods.
            Fault::PeriodJitter => (JITTER_MS[0] + JITTER_MS[1]) / 2 * MS_NS,
            _ => self.sim.cycle_period_ns(),
        }
    }

    fn read_sensors(&mut self) -> Result<SensorFrame, HwError> {
        let mut frame = self.sim.read_sensors()?;
        self.alter(self.sim.time_s(), &mut frame);
        Ok(frame)
    }

    fn write_commands(&mut self, commands: &CommandFrame) -> Result<(), HwError> {
        let mut commands = *commands;
        let finite = commands
            .wheel_speed_targets_rad_s
            .iter()
            .chain(&commands.leg_joint_targets_rad)
            .all(|v| v.is_finite());
        if !finite {
            self.non_finite_commands += 1;
            commands.wheel_speed_targets_rad_s = [0.0; 3];
            commands.leg_joint_targets_rad = self.sim.ground_truth().leg_joint_positions_rad;
        }
        let t = self.sim.time_s();
        let mut periods = 1;
        match self.fault {
            Fault::Dropout { ms } if t >= self.start_s && !self.done => {
                // No frame for `ms`: the robot keeps the last command meanwhile.
                self.done = true;
                periods += ms * MS_NS / PERIOD_NS;
            }
            Fault::WheelSlip => {
                let mu = if self.within(t, SLIP_S) {
                    SLIP_MU
                } else {
                    self.base_mu
                };
                self.sim.set_wheel_friction_mu(mu);
            }
            Fault::MotorSaturation if self.within(t, MOTOR_SATURATION_S) => {
                let w = &mut commands.wheel_speed_targets_rad_s[0];
                *w = w.clamp(-MOTOR_SATURATION_RAD_S, MOTOR_SATURATION_RAD_S);
            }
            Fault::PeriodJitter => {
                // The plant steps in milliseconds: 10 of them before the
                // fault, 11 to 13 after.
                periods = if t >= self.start_s {
                    self.next_jitter_ms()
                } else {
                    PERIOD_NS / MS_NS
                };
            }
            _ => {}
        }
        for _ in 0..periods {
            self.sim.write_commands(&commands)?;
        }
        Ok(())
    }
}
