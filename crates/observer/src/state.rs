//! What goes into and comes out of the observer.

use crate::timing::FrameTime;
use omnimpc_model::BaseTwist;

/// The command applied during the interval that ends at the frame being
/// processed: the first sample of the previous cycle's plan. The observer's
/// prediction integrates it.
///
/// All jerks are in the world (odometry) frame of the ground plane, the frame
/// of [`EstimatedState`] and of the MPC's decision variables.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AppliedCommand {
    /// Jerk of the base mass `b`, x and y, m/s³.
    pub base_jerk_m_s3: [f64; 2],
    /// Jerk of the upper-body mass `c`, x and y, m/s³.
    pub upper_body_jerk_m_s3: [f64; 2],
    /// Commanded base twist (base frame, ground-frame origin). Used for the
    /// odometry when the wheel speeds are rejected.
    pub base_twist: BaseTwist,
}

/// A known state to restart from (see [`crate::Observer::reset`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObserverReset {
    /// Position of the ground frame's origin (`base_footprint`) in the world frame, m.
    pub ground_origin_m: [f64; 2],
    /// Yaw of the base in the world frame, rad.
    pub yaw_rad: f64,
    /// The ground slope, if known: `(inclination_rad, downhill_heading_rad)`
    /// with the heading in the world frame; the base's initial inclination is
    /// then this slope. `None`: the first accepted accelerometer reading's
    /// inclination is taken as the slope. Either way the robot is assumed to
    /// stand on its three wheels when the observer (re)starts.
    pub slope: Option<(f64, f64)>,
}

pub use omnimpc_predictive_model::MassState;

/// The estimated ground slope: the slowly varying part of the base's inclination.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SlopeEstimate {
    /// Inclination of the ground plane from the horizontal, rad, >= 0.
    pub inclination_rad: f64,
    /// Direction in which the ground descends, world frame, rad (0 = +x; 0 on flat ground).
    pub downhill_heading_rad: f64,
    /// Gravity in the world (ground-plane) frame, m/s²:
    /// [`omnimpc_model::gravity_on_slope`] of the two angles above.
    pub gravity_m_s2: [f64; 3],
    /// Gravity in the base's yaw frame (the frame of
    /// [`omnimpc_model::RobotModel::support_triangle`] and of the tilt model), m/s².
    pub gravity_base_m_s2: [f64; 3],
}

/// The estimated tilt about one edge of the support triangle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TiltEstimate {
    /// Driver index of the wheel that lifts off (0 WheelFL, 1 WheelFR, 2 WheelB):
    /// the edge is the one of [`omnimpc_model::SupportTriangle::edge_lifting`].
    pub lifted_wheel: usize,
    /// The edge's outward unit normal in the base's yaw frame.
    pub edge_normal: [f64; 2],
    /// Tilt angle `psi` about the edge, rad, >= 0.
    pub angle_rad: f64,
    /// Tilt rate `psi'`, rad/s: the gyroscope's rate about the edge.
    pub rate_rad_s: f64,
}

/// What the observer did with this frame's inputs.
///
/// A rejected sensor group (NaN, infinite or out of range) is replaced by the
/// prediction for this cycle; the state never takes a non-finite value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ObserverFlags {
    /// The wheel speeds were rejected: the odometry advanced with the commanded
    /// twist and the base state is the model's prediction.
    pub wheel_speeds_rejected: bool,
    /// The leg joint positions were rejected: the upper-body state is the
    /// model's prediction and `c - b` height is held.
    pub leg_joints_rejected: bool,
    /// The accelerometer was rejected: the inclination is gyro-integrated only.
    pub accelerometer_rejected: bool,
    /// The gyroscope was rejected: the last accepted rate is held.
    pub gyroscope_rejected: bool,
    /// The accelerometer was valid but, after compensation of the base's own
    /// acceleration, too far from `g` to correct the inclination (impact, or an
    /// acceleration the model does not know).
    pub accelerometer_gated: bool,
    /// The slope estimate did not move this cycle (the base rotated about a
    /// horizontal axis faster than the freeze rate).
    pub slope_frozen: bool,
    /// The slope followed the inclination with the fast time constant this
    /// cycle: the gyro had been quiet for the quiet time and the model's CoP was
    /// well inside the support triangle, so a tilt was physically implausible
    /// (`ObserverSettings::slope_fast_time_constant_s`). `false` with
    /// `slope_frozen` also `false`: the slow filter was used.
    pub slope_fast: bool,
    /// Per base-frame axis (x, y): the measured `c - b` stayed within the dead
    /// band of the held value and was ignored (the backlash play absorbed it).
    pub dead_band_active: [bool; 2],
    /// This frame (re)started the observer: the first frame after construction or
    /// reset, the first after a gap longer than the maximum frame interval, or
    /// a frame resynchronising the time base ([`FrameTime::restarts`]).
    pub reinitialized: bool,
    /// How the frame's timestamp was judged (an accepted frame's:
    /// `Regular`, `First`, `Gap`, `ResyncTimeline` or `ResyncLimit`).
    pub frame_time: FrameTime,
    /// The wheels slip: the odometry disagrees with the IMU
    /// (`ObserverDiagnostics::slip_score` >= 1 now or within
    /// `slip.hold_s`); the odometry's velocity then takes the IMU's
    /// correction and the yaw follows the gyroscope.
    pub wheel_slip: bool,
}

/// Intermediate quantities, for logging and for measuring the observer's
/// failure modes (see `docs/observer.md`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObserverDiagnostics {
    /// Time since the previous accepted frame, s (0 on a (re)initialising frame).
    pub frame_interval_s: f64,
    /// The whole inclination of the base (slope + tilt) as a lean vector, world
    /// frame: direction of the lean times its angle, rad.
    pub inclination_lean_rad: [f64; 2],
    /// The fast part (inclination minus slope) as a lean vector in the base's yaw frame, rad.
    pub tilt_lean_rad: [f64; 2],
    /// Rate of change of the slope estimate's lean vector, rad/s. On a constant
    /// slope it decays to 0; a steady value is a slow tilt being absorbed into
    /// the slope (the observer's documented failure mode).
    pub slope_drift_rad_s: f64,
    /// The gyroscope's horizontal rate, low-passed over
    /// `ObserverSettings::slope_quiet_time_s`, rad/s: compared with the quiet rate.
    pub filtered_gyro_rate_rad_s: f64,
    /// Margin of the two-mass model's CoP inside the unshrunk support triangle
    /// (estimated positions and accelerations, gravity of the current
    /// inclination), m; compared with `slope_fast_min_cop_margin_m`. 0 when not
    /// computed (a (re)initialising frame) or not finite.
    pub cop_margin_m: f64,
    /// The accelerometer's specific force after removing the base's estimated
    /// acceleration, base frame, m/s².
    pub compensated_specific_force_m_s2: [f64; 3],
    /// Measured `c - b` from the leg encoders, base frame, m (the last accepted one).
    pub measured_body_offset_m: [f64; 2],
    /// The measured `c - b` after the dead band's play operator, base frame, m:
    /// what the upper-body filter is corrected towards.
    pub held_body_offset_m: [f64; 2],
    /// Measured minus predicted `c - b`, base frame, m (before the dead band).
    pub body_offset_deviation_m: [f64; 2],
    /// Odometry base twist of this frame (the commanded twist if the wheels were rejected).
    pub odometry_twist: BaseTwist,
    /// The slip detector's score: the larger of its residuals over its
    /// threshold (`flags.wheel_slip` from 1 on); 0 on a (re)initialising frame.
    pub slip_score: f64,
    /// The velocity residual: IMU-integrated minus odometry velocity change
    /// (leaky), base frame, m/s; the odometry's correction while slipping.
    pub slip_velocity_m_s: [f64; 2],
    /// The yaw-rate residual: wheels' minus gyroscope's yaw rate, low-passed, rad/s.
    pub slip_yaw_rate_rad_s: f64,
}

/// The observer's estimate of the robot's state, handed to the supervisor and the MPC.
///
/// Positions, velocities and accelerations are in the world frame: the
/// odometry frame in the ground plane (x, y in the plane, z along its normal),
/// with its origin and heading where [`crate::Observer::reset`] put the robot.
/// All quantities are extrapolated to [`valid_at_ns`](Self::valid_at_ns), the
/// measurement time plus the configured sensor latency.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EstimatedState {
    /// Acquisition time of the sensor frame, ns.
    pub measured_at_ns: u64,
    /// Time the estimate is extrapolated to (measurement time + sensor latency), ns.
    pub valid_at_ns: u64,
    /// The base mass `b` (the base's CoM).
    pub base: MassState,
    /// The upper-body mass `c` (the CoM of everything above the knee).
    pub upper_body: MassState,
    /// Position of the ground frame's origin (`base_footprint`), world frame, m.
    pub ground_origin_m: [f64; 2],
    /// Yaw of the base, rad, unwrapped.
    pub yaw_rad: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate_rad_s: f64,
    /// Base twist (base frame, ground-frame origin) from the odometry.
    pub base_twist: BaseTwist,
    /// `c - b`, world frame, m.
    pub body_offset_m: [f64; 2],
    /// `c - b`, base frame (x forward, y left), m.
    pub body_offset_base_m: [f64; 2],
    /// Height of the upper body's CoM above the ground plane (forward kinematics), m.
    pub upper_body_height_m: f64,
    /// The ground slope and the gravity vector for the MPC.
    pub slope: SlopeEstimate,
    /// The tilt about an edge, when its angle is at least the report threshold.
    pub tilt: Option<TiltEstimate>,
    /// What was done with this frame's inputs.
    pub flags: ObserverFlags,
    /// Intermediate quantities.
    pub diagnostics: ObserverDiagnostics,
}
