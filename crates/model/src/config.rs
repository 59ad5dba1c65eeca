//! The model's settings: the `[robot]` and `[support]` sections of the
//! controller's TOML configuration (the controller's `Config` composes them
//! with the sections of the crates above).
//!
//! Every section and field has a default that reproduces Pepper;
//! `data/pepper.toml` writes all of them out. Unknown keys are errors.

use serde::{Deserialize, Serialize};

use crate::error::ModelError;
use crate::tilt::TiltInertia;

/// How the robot's links are lumped into point masses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MassModel {
    /// One mass: the whole robot at its CoM, rigid with the base.
    One,
    /// Two masses: the base (below `base_joint`) and the upper body (default).
    #[default]
    Two,
    /// The base, the upper body without the `mass_groups`, and one mass per group.
    Custom,
}

/// A group of upper-body links lumped into their own point mass (`mass_model = "custom"`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MassGroup {
    /// Name of the point mass. Default: empty (must be set).
    pub name: String,
    /// URDF link names in the group. Default: empty (must be set).
    pub links: Vec<String>,
}

/// The robot description and how it is reduced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotSettings {
    /// URDF file; relative paths are relative to the working directory.
    /// Default: none, the built-in `data/pepper.urdf`.
    pub urdf: Option<String>,
    /// Link that is the ground frame (x forward, y left, z up, on the ground). Default `"base_footprint"`.
    pub ground_frame: String,
    /// Leg joints in driver order. Default `["KneePitch", "HipPitch", "HipRoll"]`.
    pub leg_joints: [String; 3],
    /// The leg joint below which all links form the mobile base. Default `"KneePitch"`.
    pub base_joint: String,
    /// Wheel joints in driver order. Default `["WheelFL", "WheelFR", "WheelB"]`.
    pub wheel_joints: [String; 3],
    /// Wheel radius, m. Default: none, the wheel centres' mean height above the ground frame (0.07 m).
    pub wheel_radius_m: Option<f64>,
    /// Point-mass partition. Default `"two"`.
    pub mass_model: MassModel,
    /// Extra point masses split off the upper body for `mass_model = "custom"`. Default: none.
    pub mass_groups: Vec<MassGroup>,
    /// Gravity's magnitude, m/s². Default 9.81.
    pub gravity_m_s2: f64,
    /// Inertia used by the tilt model. Default `"with_edge_distance"`.
    pub tilt_inertia: TiltInertia,
    /// Forward pitch of the torso held by the leg inverse kinematics, rad. Default 0 (upright).
    pub torso_pitch_rad: f64,
}

impl Default for RobotSettings {
    fn default() -> Self {
        Self {
            urdf: None,
            ground_frame: "base_footprint".into(),
            leg_joints: ["KneePitch".into(), "HipPitch".into(), "HipRoll".into()],
            base_joint: "KneePitch".into(),
            wheel_joints: ["WheelFL".into(), "WheelFR".into(), "WheelB".into()],
            wheel_radius_m: None,
            mass_model: MassModel::Two,
            mass_groups: Vec::new(),
            gravity_m_s2: 9.81,
            tilt_inertia: TiltInertia::WithEdgeDistance,
            torso_pitch_rad: 0.0,
        }
    }
}

/// The support polygon's safety margins.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupportSettings {
    /// Margin of each edge, m, indexed by the wheel (driver order) that lifts
    /// when the robot tilts about that edge: `[rear-right edge, rear-left edge,
    /// front edge]` on Pepper. Default `[0.02, 0.02, 0.02]`.
    pub edge_margins_m: [f64; 3],
}

impl Default for SupportSettings {
    fn default() -> Self {
        Self {
            edge_margins_m: [0.02; 3],
        }
    }
}

fn check(key: &str, value: f64, ok: bool, problem: &str) -> Result<(), ModelError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::ConfigValue {
            key: key.to_string(),
            value: value.to_string(),
            problem: problem.to_string(),
        })
    }
}

impl RobotSettings {
    /// The defaults with Pepper's three-mass model (`mass_model = "custom"`):
    /// the base, the hip and thigh (`Hip`, `Pelvis`: the upper body without
    /// the group) and the torso (the group `torso`: `torso`, `Head`, `LArm`,
    /// `RArm`), in that order, the torso the top mass.
    pub fn pepper_three_masses() -> Self {
        Self {
            mass_model: MassModel::Custom,
            mass_groups: vec![MassGroup {
                name: "torso".into(),
                links: ["torso", "Head", "LArm", "RArm"].map(String::from).to_vec(),
            }],
            ..Self::default()
        }
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<(), ModelError> {
        if let Some(r) = self.wheel_radius_m {
            check(
                "robot.wheel_radius_m",
                r,
                r > 0.0 && r < 1.0,
                "must be in (0, 1) m",
            )?;
        }
        check(
            "robot.gravity_m_s2",
            self.gravity_m_s2,
            self.gravity_m_s2 > 0.0,
            "must be > 0",
        )?;
        check(
            "robot.torso_pitch_rad",
            self.torso_pitch_rad,
            self.torso_pitch_rad.abs() < 1.0,
            "must be within ±1 rad",
        )?;
        if self.mass_model == MassModel::Custom && self.mass_groups.is_empty() {
            return Err(ModelError::ConfigValue {
                key: "robot.mass_groups".into(),
                value: "[]".into(),
                problem: "mass_model = \"custom\" needs at least one group".into(),
            });
        }
        for (k, g) in self.mass_groups.iter().enumerate() {
            if g.name.is_empty() || g.links.is_empty() {
                return Err(ModelError::ConfigValue {
                    key: format!("robot.mass_groups[{k}]"),
                    value: format!("{g:?}"),
                    problem: "a group needs a name and at least one link".into(),
                });
            }
        }
        Ok(())
    }
}

impl SupportSettings {
    /// Check ranges (the margins are also checked against the triangle's size
    /// when the robot model is built).
    pub fn validate(&self) -> Result<(), ModelError> {
        for (k, &m) in self.edge_margins_m.iter().enumerate() {
            check(
                &format!("support.edge_margins_m[{k}]"),
                m,
                (0.0..0.2).contains(&m),
                "must be in [0, 0.2) m",
            )?;
        }
        Ok(())
    }
}
