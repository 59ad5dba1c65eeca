//! Ground truth: what the simulated robot really does (for tests and reports).

use serde::{Deserialize, Serialize};

/// A support edge of the wheel triangle, named by its side of the base.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SupportEdge {
    /// WheelFL–WheelFR: the robot tips forward, the back wheel lifts.
    Front,
    /// WheelFL–WheelB: the robot tips to the left, WheelFR lifts.
    Left,
    /// WheelFR–WheelB: the robot tips to the right, WheelFL lifts.
    Right,
}

/// The true state of the simulated robot, in the ground frame (x forward
/// along the ground, z normal to it). Wheel arrays follow
/// [`omnimpc_hw_interface::WHEEL_NAMES`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Simulated time, s.
    pub time_s: f64,
    /// Position of `base_footprint` (ground point under the base centre when upright), m.
    pub base_position_m: [f64; 3],
    /// Base yaw about the ground normal, rad.
    pub base_yaw_rad: f64,
    /// Base pitch (ZYX Euler angles), rad; positive: nose down.
    pub base_pitch_rad: f64,
    /// Base roll (ZYX Euler angles), rad; positive: left side up.
    pub base_roll_rad: f64,
    /// Velocity of the `base_footprint` point, ground frame, m/s.
    pub base_velocity_m_s: [f64; 3],
    /// Base angular velocity, ground frame, rad/s.
    pub base_angular_velocity_rad_s: [f64; 3],
    /// Base twist `(vx, vy, wz)` in the base's heading frame (m/s, m/s, rad/s).
    pub base_twist_in_heading: [f64; 3],
    /// Inclination of the base from the ground normal, rad (the tilt about the
    /// support edge when on two wheels).
    pub tilt_rad: f64,
    /// The edge the robot stands on when exactly two wheels touch.
    pub tilt_edge: Option<SupportEdge>,
    /// Which wheels touch the ground.
    pub wheels_touching: [bool; 3],
    /// Normal contact force on each wheel, N (from the last physics step).
    pub wheel_normal_forces_n: [f64; 3],
    /// Traction force of each wheel's drive along its drive direction, N.
    pub wheel_traction_forces_n: [f64; 3],
    /// Each wheel's contact point (lowest point of its rim), ground frame, m.
    pub wheel_contact_points_m: [[f64; 3]; 3],
    /// Centre of pressure from the wheels' normal forces, ground frame (x, y), m;
    /// `None` when no wheel touches.
    pub cop_m: Option<[f64; 2]>,
    /// Whole-robot centre of mass, ground frame, m.
    pub com_m: [f64; 3],
    /// True leg joint angles (URDF signs), rad, order `KneePitch, HipPitch, HipRoll`.
    pub leg_joint_positions_rad: [f64; 3],
    /// Whether the skirt or trunk touches the ground now.
    pub hull_touching_ground: bool,
    /// Latched: the tilt exceeded the fall threshold or the hull touched the ground.
    pub fallen: bool,
    /// Each wheel's slip: its commanded rim speed minus the speed of the
    /// ground under its contact along its drive direction, m/s (0 for a
    /// wheel off the ground).
    pub wheel_slip_m_s: [f64; 3],
    /// Each wheel's sliding: the speed of its rim (what its encoder reads)
    /// minus the speed of the ground under its contact, along its drive
    /// direction, m/s; 0 while it grips (and for a wheel off the ground).
    pub wheel_sliding_m_s: [f64; 3],
}
