//! The controller's configuration, loaded from TOML.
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

/// The MPC's time grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HorizonSettings {
    /// MPC sampling period `T`, s. Default 0.1.
    pub sampling_period_s: f64,
    /// Number of samples `N` in the horizon. Default 16.
    pub steps: usize,
    /// Control cycle period (the QP is re-solved every cycle), s. Default 0.01.
    pub control_period_s: f64,
    /// The planned yaw along the horizon is re-planned (and the QP's constraint
    /// matrix rebuilt) only when the new plan differs from the one in use by more
    /// than this at some sample, rad. Default 5e-3 (0.29°): a row built for a
    /// yaw off by `delta` moves a support-triangle edge by at most `r delta`
    /// (`r` the farthest vertex from the base mass, about 0.25 m on Pepper:
    /// 1.3 mm against the 20 mm edge margins) and changes a planned wheel speed
    /// by at most `delta` relative; the difference is largest at the far
    /// samples, where the yaw prediction itself is less certain than that.
    pub yaw_replan_tolerance_rad: f64,
}

impl Default for HorizonSettings {
    fn default() -> Self {
        Self {
            sampling_period_s: 0.1,
            steps: 16,
            control_period_s: 0.01,
            yaw_replan_tolerance_rad: 5e-3,
        }
    }
}

/// Motion limits of the base and the body (PEPPER.md "Motion limits").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LimitSettings {
    /// Largest horizontal base speed, m/s (Aldebaran's MaxVelXY maximum). Default 0.55.
    pub base_velocity_m_s: f64,
    /// Largest horizontal base acceleration, m/s² (MaxAccXY maximum). Default 0.55.
    pub base_acceleration_m_s2: f64,
    /// Largest base jerk, m/s³ (MaxJerkXY maximum). Default 5.0.
    pub base_jerk_m_s3: f64,
    /// Largest yaw rate, rad/s (MaxVelTheta maximum). Default 2.0.
    pub yaw_rate_rad_s: f64,
    /// Largest yaw acceleration, rad/s² (MaxAccTheta maximum). Default 3.0.
    pub yaw_acceleration_rad_s2: f64,
    /// Largest wheel speed, rad/s (URDF; *unverified* on the robot). Default 6.28319.
    pub wheel_speed_rad_s: f64,
    /// Largest forward/backward offset `|c - b|_x` of the upper body from the base, m. Default 0.08.
    pub body_offset_x_m: f64,
    /// Largest lateral offset `|c - b|_y`, m. Default 0.04.
    pub body_offset_y_m: f64,
    /// Sides of the polygon that approximates the speed and acceleration disks from inside. Default 8.
    pub polygon_sides: usize,
}

impl Default for LimitSettings {
    fn default() -> Self {
        Self {
            base_velocity_m_s: 0.55,
            base_acceleration_m_s2: 0.55,
            base_jerk_m_s3: 5.0,
            yaw_rate_rad_s: 2.0,
            yaw_acceleration_rad_s2: 3.0,
            wheel_speed_rad_s: 6.28319,
            body_offset_x_m: 0.08,
            body_offset_y_m: 0.04,
            polygon_sides: 8,
        }
    }
}

/// Weights of the MPC objectives (MATH.md section 7); all dimensionless multipliers
/// of squared SI errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WeightSettings {
    /// Base velocity tracking. Default 1.0.
    pub velocity_tracking: f64,
    /// Base position tracking (when a position target is set). Default 0.0.
    pub position_tracking: f64,
    /// CoP to the centre of the support triangle. Default 0.1.
    pub cop_centering: f64,
    /// Posture `c - b` to its reference. Default 1.0.
    pub posture: f64,
    /// Jerk of every mass. Default 1e-4.
    pub jerk: f64,
    /// Tilt angle in recovery. Default 100.0.
    pub tilt_angle: f64,
    /// Tilt rate in recovery. Default 10.0.
    pub tilt_rate: f64,
    /// Base velocity to zero in landing. Default 1.0.
    pub landing_velocity: f64,
    /// Slack of the softened constraints (quadratic weight). Default 1e5.
    pub slack: f64,
    /// Linear weight of the slacks (makes the penalty exact: a slack stays 0
    /// whenever the hard problem is feasible and this exceeds the row's multiplier). Default 1e3.
    pub slack_linear: f64,
}

impl Default for WeightSettings {
    fn default() -> Self {
        Self {
            velocity_tracking: 1.0,
            position_tracking: 0.0,
            cop_centering: 0.1,
            posture: 1.0,
            jerk: 1e-4,
            tilt_angle: 100.0,
            tilt_rate: 10.0,
            landing_velocity: 1.0,
            slack: 1e5,
            slack_linear: 1e3,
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

/// The whole controller configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    /// `[robot]`: description and reduction.
    pub robot: RobotSettings,
    /// `[horizon]`: MPC time grid.
    pub horizon: HorizonSettings,
    /// `[limits]`: motion limits.
    pub limits: LimitSettings,
    /// `[weights]`: objective weights.
    pub weights: WeightSettings,
    /// `[support]`: support polygon margins.
    pub support: SupportSettings,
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

impl HorizonSettings {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), ModelError> {
        check(
            "horizon.sampling_period_s",
            self.sampling_period_s,
            self.sampling_period_s > 0.0 && self.sampling_period_s <= 1.0,
            "must be in (0, 1] s",
        )?;
        if self.steps == 0 || self.steps > 200 {
            return Err(ModelError::ConfigValue {
                key: "horizon.steps".into(),
                value: self.steps.to_string(),
                problem: "must be in 1..=200".into(),
            });
        }
        check(
            "horizon.control_period_s",
            self.control_period_s,
            self.control_period_s > 0.0 && self.control_period_s <= self.sampling_period_s,
            "must be in (0, sampling_period_s] s",
        )?;
        check(
            "horizon.yaw_replan_tolerance_rad",
            self.yaw_replan_tolerance_rad,
            (0.0..0.1).contains(&self.yaw_replan_tolerance_rad),
            "must be in [0, 0.1) rad",
        )
    }
}

impl LimitSettings {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (key, v) in [
            ("limits.base_velocity_m_s", self.base_velocity_m_s),
            ("limits.base_acceleration_m_s2", self.base_acceleration_m_s2),
            ("limits.base_jerk_m_s3", self.base_jerk_m_s3),
            ("limits.yaw_rate_rad_s", self.yaw_rate_rad_s),
            (
                "limits.yaw_acceleration_rad_s2",
                self.yaw_acceleration_rad_s2,
            ),
            ("limits.wheel_speed_rad_s", self.wheel_speed_rad_s),
            ("limits.body_offset_x_m", self.body_offset_x_m),
            ("limits.body_offset_y_m", self.body_offset_y_m),
        ] {
            check(key, v, v > 0.0, "must be > 0")?;
        }
        if !(3..=64).contains(&self.polygon_sides) {
            return Err(ModelError::ConfigValue {
                key: "limits.polygon_sides".into(),
                value: self.polygon_sides.to_string(),
                problem: "must be in 3..=64".into(),
            });
        }
        Ok(())
    }
}

impl WeightSettings {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (key, v) in [
            ("weights.velocity_tracking", self.velocity_tracking),
            ("weights.position_tracking", self.position_tracking),
            ("weights.cop_centering", self.cop_centering),
            ("weights.posture", self.posture),
            ("weights.tilt_angle", self.tilt_angle),
            ("weights.tilt_rate", self.tilt_rate),
            ("weights.landing_velocity", self.landing_velocity),
        ] {
            check(key, v, v >= 0.0, "must be >= 0")?;
        }
        check(
            "weights.jerk",
            self.jerk,
            self.jerk > 0.0,
            "must be > 0 (keeps the QP strictly convex)",
        )?;
        check("weights.slack", self.slack, self.slack > 0.0, "must be > 0")?;
        check(
            "weights.slack_linear",
            self.slack_linear,
            self.slack_linear >= 0.0,
            "must be >= 0",
        )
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

impl ControllerConfig {
    /// Check every section.
    pub fn validate(&self) -> Result<(), ModelError> {
        self.robot.validate()?;
        self.horizon.validate()?;
        self.limits.validate()?;
        self.weights.validate()?;
        self.support.validate()
    }

    /// Parse TOML text (`source_name` names it in errors) and validate it.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, ModelError> {
        let config: Self = toml::from_str(text).map_err(|e| ModelError::ConfigParse {
            source_name: source_name.to_string(),
            reason: e.to_string().trim_end().to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// Read, parse and validate a TOML file.
    pub fn from_toml_file(path: impl AsRef<std::path::Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The configuration as TOML text.
    pub fn to_toml_string(&self) -> Result<String, ModelError> {
        toml::to_string(self).map_err(|e| ModelError::ConfigParse {
            source_name: "<serialize>".into(),
            reason: e.to_string(),
        })
    }
}
