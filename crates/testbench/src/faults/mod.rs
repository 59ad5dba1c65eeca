//! The closed loop on the simulated robot under faults (`cargo xtask
//! faults`): sensor dropouts, NaN bursts, stuck encoders, IMU bias and drift,
//! gyro saturation, an irregular control period, clock glitches, a driver
//! restart, wheel slip, a saturated wheel motor, a capped solver and the
//! configuration's limits at their extremes; each on a course and at a
//! standstill, judged by the simulator's ground truth and the controller's
//! diagnostics (docs/faults.md).

mod meter;
mod plant;

use omnimpc_controller::{Config, Controller, Course, CourseLeg};
use omnimpc_sim::{PepperSim, SimSettings};
use serde::Serialize;

pub use meter::{FaultMeter, FaultRow, Outcome, fault_table};
pub use plant::FaultyPlant;

use crate::TestbenchError;
use crate::meters::CourseMeter;
use crate::script::Script;

/// When the fault begins, s of simulated time.
pub const FAULT_START_S: f64 = 2.8;

/// A group of sensors of the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorGroup {
    /// The three wheel speeds.
    Wheels,
    /// The three leg joint positions.
    LegJoints,
    /// The IMU's accelerometer.
    Accelerometer,
    /// The IMU's gyroscope.
    Gyroscope,
}

impl SensorGroup {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            SensorGroup::Wheels => "wheels",
            SensorGroup::LegJoints => "leg_joints",
            SensorGroup::Accelerometer => "accelerometer",
            SensorGroup::Gyroscope => "gyroscope",
        }
    }
}

/// One fault, from [`Fault::start_s`] on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// Nothing goes wrong (the reference row).
    None,
    /// No sensor frame for `ms` milliseconds (the robot keeps the last command).
    Dropout {
        /// Length of the dropout, ms.
        ms: u64,
    },
    /// One sensor group reads NaN for 0.1 s.
    NanBurst(SensorGroup),
    /// The front-left wheel's encoder keeps its last reading.
    StuckWheelEncoder,
    /// The KneePitch encoder keeps its last reading.
    StuckJointEncoder,
    /// A constant IMU bias (accelerometer 0.3, -0.2, 0.1 m/s²; gyroscope 0.01, -0.01, 0.02 rad/s).
    ImuBias,
    /// A growing IMU bias (accelerometer 0.05 m/s² per s in x and y; gyroscope 0.002, 0.002, 0.005 rad/s per s).
    ImuDrift,
    /// The gyroscope saturates at ±0.3 rad/s.
    GyroSaturation,
    /// The frames arrive every 11 to 13 ms instead of 10.
    PeriodJitter,
    /// One frame's timestamp is 10 s ahead.
    ClockForward,
    /// One frame's timestamp is 1 s behind.
    ClockBack,
    /// The driver restarts: its clock goes back to 1 ms and advances regularly from there.
    DriverRestart,
    /// The floor's friction drops to μ = 0.2 for 1 s.
    WheelSlip,
    /// The front-left wheel motor cannot exceed 2 rad/s for 1.5 s.
    MotorSaturation,
    /// The active-set solver stops after 3 iterations (no Clarabel fallback), the whole run.
    SolverIterationCap,
    /// Every `[limits]` value at 0.001 of its unit (the smallest a sane file would hold) and a triangle for the disks.
    LimitsSmallest,
    /// Every `[limits]` value at 1000 of its unit and 64-sided disks.
    LimitsLargest,
}

impl Fault {
    /// Every fault, in table order.
    pub fn all() -> Vec<Fault> {
        let mut all = vec![
            Fault::None,
            Fault::Dropout { ms: 50 },
            Fault::Dropout { ms: 200 },
            Fault::Dropout { ms: 1000 },
        ];
        all.extend(
            [
                SensorGroup::Wheels,
                SensorGroup::LegJoints,
                SensorGroup::Accelerometer,
                SensorGroup::Gyroscope,
            ]
            .map(Fault::NanBurst),
        );
        all.extend([
            Fault::StuckWheelEncoder,
            Fault::StuckJointEncoder,
            Fault::ImuBias,
            Fault::ImuDrift,
            Fault::GyroSaturation,
            Fault::PeriodJitter,
            Fault::ClockForward,
            Fault::ClockBack,
            Fault::DriverRestart,
            Fault::WheelSlip,
            Fault::MotorSaturation,
            Fault::SolverIterationCap,
            Fault::LimitsSmallest,
            Fault::LimitsLargest,
        ]);
        all
    }

    /// Short name (the table's first column).
    pub fn name(self) -> String {
        match self {
            Fault::None => "none".into(),
            Fault::Dropout { ms } => format!("dropout_{ms}ms"),
            Fault::NanBurst(group) => format!("nan_{}", group.name()),
            Fault::StuckWheelEncoder => "stuck_wheel_encoder".into(),
            Fault::StuckJointEncoder => "stuck_joint_encoder".into(),
            Fault::ImuBias => "imu_bias".into(),
            Fault::ImuDrift => "imu_drift".into(),
            Fault::GyroSaturation => "gyro_saturation".into(),
            Fault::PeriodJitter => "period_jitter".into(),
            Fault::ClockForward => "clock_forward_10s".into(),
            Fault::ClockBack => "clock_back_1s".into(),
            Fault::DriverRestart => "driver_restart".into(),
            Fault::WheelSlip => "wheel_slip".into(),
            Fault::MotorSaturation => "motor_saturation".into(),
            Fault::SolverIterationCap => "solver_iteration_cap".into(),
            Fault::LimitsSmallest => "limits_smallest".into(),
            Fault::LimitsLargest => "limits_largest".into(),
        }
    }

    /// When the fault begins, s of simulated time: [`FAULT_START_S`], or 0
    /// for the configuration faults (they hold the whole run).
    pub fn start_s(self) -> f64 {
        match self {
            Fault::SolverIterationCap | Fault::LimitsSmallest | Fault::LimitsLargest => 0.0,
            _ => FAULT_START_S,
        }
    }

    /// The controller configuration of the run: `base`, changed for the
    /// configuration faults.
    pub fn config(self, base: &Config) -> Config {
        let mut config = base.clone();
        let limits = &mut config.mpc.limits;
        let mut set_limits = |value: f64, sides: usize| {
            for v in [
                &mut limits.base_velocity_m_s,
                &mut limits.base_acceleration_m_s2,
                &mut limits.base_jerk_m_s3,
                &mut limits.yaw_rate_rad_s,
                &mut limits.yaw_acceleration_rad_s2,
                &mut limits.wheel_speed_rad_s,
                &mut limits.body_offset_x_m,
                &mut limits.body_offset_y_m,
            ] {
                *v = value;
            }
            limits.polygon_sides = sides;
        };
        match self {
            Fault::LimitsSmallest => set_limits(1e-3, 3),
            Fault::LimitsLargest => set_limits(1e3, 64),
            Fault::SolverIterationCap => {
                config.solver.active_set.max_iterations = 3;
                config.solver.clarabel_fallback = false;
            }
            _ => {}
        }
        config
    }

    /// The plant's settings: `base`, with a 1 ms control period for
    /// [`Fault::PeriodJitter`] (its driver steps the plant 10 to 13 times a cycle).
    fn sim_settings(self, base: &SimSettings) -> SimSettings {
        let mut sim = base.clone();
        if self == Fault::PeriodJitter {
            sim.control_period_ns = sim.physics_step_ns;
        }
        sim
    }
}

/// Where the robot is asked to go during a fault run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Scenario {
    /// Forward at 0.5 m/s from 0.5 s, 0.3 m/s turning left at 0.6 rad/s
    /// from 3 s, stop at 5 s; 7 s.
    Course,
    /// Zero velocity reference; 5 s.
    Standstill,
}

impl Scenario {
    /// Both.
    pub const ALL: [Scenario; 2] = [Scenario::Course, Scenario::Standstill];

    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Course => "course",
            Scenario::Standstill => "standstill",
        }
    }

    /// The velocity references over the run.
    pub fn course(self) -> Course {
        let leg = |start_s, vx_m_s, wz_rad_s| CourseLeg {
            start_s,
            vx_m_s,
            vy_m_s: 0.0,
            wz_rad_s,
        };
        match self {
            Scenario::Course => Course {
                legs: vec![
                    leg(0.0, 0.0, 0.0),
                    leg(0.5, 0.5, 0.0),
                    leg(3.0, 0.3, 0.6),
                    leg(5.0, 0.0, 0.0),
                ],
                duration_s: 7.0,
            },
            Scenario::Standstill => Course {
                legs: vec![leg(0.0, 0.0, 0.0)],
                duration_s: 5.0,
            },
        }
    }
}

/// Run `fault` in `scenario` with the controller configuration `config` (the
/// configuration faults change it) on the default plant.
pub fn run_fault(
    fault: Fault,
    scenario: Scenario,
    config: &Config,
) -> Result<FaultRow, TestbenchError> {
    let sim_settings = fault.sim_settings(&SimSettings::default());
    let sim = PepperSim::from_urdf_str(
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        sim_settings,
    )?;
    let mut plant = FaultyPlant::new(sim, fault, fault.start_s());
    let mut controller = Controller::new(fault.config(config))?;
    let script = Script::course(&scenario.course());
    let mut meter = FaultMeter::new(fault, scenario);
    let mut course = CourseMeter::for_controller(&controller);
    crate::run(
        &mut controller,
        &mut plant,
        &script,
        &mut [&mut meter, &mut course],
    )?;
    Ok(meter.into_row(plant.non_finite_commands(), course.summary()))
}

/// Every fault in every scenario, in table order (fault, then scenario).
pub fn run_all(config: &Config) -> Result<Vec<FaultRow>, TestbenchError> {
    let mut rows = Vec::new();
    for fault in Fault::all() {
        for scenario in Scenario::ALL {
            rows.push(run_fault(fault, scenario, config)?);
        }
    }
    Ok(rows)
}
