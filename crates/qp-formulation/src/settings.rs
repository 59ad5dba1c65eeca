//! The MPC's settings: the `[horizon]`, `[limits]` and `[weights]` sections
//! of the controller's TOML configuration, owned here because only the MPC
//! problems use them. Every field has a default that reproduces Pepper
//! (`data/pepper.toml` writes them out); unknown keys are errors.

use omnimpc_model::WheelPriority;
use serde::{Deserialize, Serialize};

use crate::formulation::FormulationError;

/// Everything the MPC problems are built from besides the robot model:
/// the time grid, the motion limits and the objective weights.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcSettings {
    /// `[horizon]`: MPC time grid. Default: [`HorizonSettings::default`].
    pub horizon: HorizonSettings,
    /// `[limits]`: motion limits. Default: [`LimitSettings::default`].
    pub limits: LimitSettings,
    /// `[weights]`: objective weights. Default: [`WeightSettings::default`].
    pub weights: WeightSettings,
}

impl MpcSettings {
    /// Check every section; the error names the key.
    pub fn validate(&self) -> Result<(), FormulationError> {
        self.horizon.validate()?;
        self.limits.validate()?;
        self.weights.validate()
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

/// Motion limits of the base and the body (docs/pepper.md "Motion limits").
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
    /// Tilt recovery: while tilting, the CoP stays on the segment between the
    /// two grounded wheels shrunk by this at each end, m; a plan whose CoP
    /// leaves the segment itself (it would rock over one wheel) is
    /// infeasible. Default 0.02.
    pub edge_cop_margin_m: f64,
    /// What keeps its value when the reference twist needs more than
    /// `wheel_speed_rad_s` (the balanced problem tracks the best feasible
    /// twist, [`WheelPriority`]): `"yaw_first"`, `"linear_first"` or
    /// `"uniform"`. Default `"yaw_first"`.
    pub wheel_priority: WheelPriority,
    /// Friction coefficient of the floor the traction rows assume: the
    /// balanced problem keeps each wheel's planned traction within
    /// `(traction_mu - traction_margin)` times its planned normal force
    /// (docs/formulation.md "Traction rows"). 0 leaves the rows out.
    /// Default 0 (off).
    pub traction_mu: f64,
    /// Subtracted from `traction_mu` in the traction rows (model error,
    /// the yaw torque and the roller friction the rows leave out). Default 0.05.
    pub traction_margin: f64,
    /// Samples of the horizon, from the first, that carry traction rows
    /// (six per sample: two per wheel; at most the horizon). Default 4.
    pub traction_samples: usize,
    /// Whether the traction rows keep the static hold: on a slope where
    /// standing still needs more than the cap `traction_mu -
    /// traction_margin` at every posture the body box and the support
    /// triangle allow, each sample's rows are relaxed by the least excess
    /// over the cap that standing needs (in the direction that holds the
    /// robot against the slope), so that the plan holds the robot rather
    /// than meeting the cap by accelerating downhill, which the rows'
    /// short horizon cannot see run away (docs/formulation.md "Traction
    /// rows"). Default true.
    pub traction_keeps_hold: bool,
    /// Largest jerk of each upper-body mass, m/s³ (a bound on its jerk
    /// variables; the knee's torque limits how fast the leg shifts the
    /// body). 0: unbounded. Default 0.
    pub body_jerk_m_s3: f64,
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
            edge_cop_margin_m: 0.02,
            wheel_priority: WheelPriority::YawFirst,
            traction_mu: 0.0,
            traction_margin: 0.05,
            traction_samples: 4,
            traction_keeps_hold: true,
            body_jerk_m_s3: 0.0,
        }
    }
}

/// Weights of the MPC objectives (docs/math.md §7); all dimensionless multipliers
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
    /// Jerk of every mass in the tilt-recovery and landing problems.
    /// Default 1e-4.
    pub jerk: f64,
    /// Jerk of every mass in the balanced problem. Default 1e-5 (1e-4 held
    /// the start of a step back: 1.06x the causal floor of issue 23's limits
    /// course against 1.03x, 1.34x against 1.25x at its looser limits;
    /// docs/formulation.md).
    pub balanced_jerk: f64,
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
    /// Tilt recovery, up to the impact: weight of the upper body's offset
    /// `c - b` to the point of the leg's reach box furthest from the tilting
    /// edge (along the edge's inward normal), the shift that raises the
    /// static tip-over angle for a late landing (the physical limit's leg
    /// motion). In a tilt-recovery problem the posture target after the
    /// impact is shifted the same way (weight `posture`). 0 leaves the body
    /// free up to the impact. Default 10.0.
    pub tilt_body_shift: f64,
}

impl Default for WeightSettings {
    fn default() -> Self {
        Self {
            velocity_tracking: 1.0,
            position_tracking: 0.0,
            cop_centering: 0.1,
            posture: 1.0,
            jerk: 1e-4,
            balanced_jerk: 1e-5,
            tilt_angle: 100.0,
            tilt_rate: 10.0,
            landing_velocity: 1.0,
            slack: 1e5,
            slack_linear: 1e3,
            tilt_body_shift: 10.0,
        }
    }
}

fn check(key: &str, value: f64, ok: bool, problem: &str) -> Result<(), FormulationError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(FormulationError::Setting {
            key: key.to_string(),
            value: value.to_string(),
            problem: problem.to_string(),
        })
    }
}

impl HorizonSettings {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), FormulationError> {
        check(
            "horizon.sampling_period_s",
            self.sampling_period_s,
            self.sampling_period_s > 0.0 && self.sampling_period_s <= 1.0,
            "must be in (0, 1] s",
        )?;
        if self.steps == 0 || self.steps > 200 {
            return Err(FormulationError::Setting {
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
    pub fn validate(&self) -> Result<(), FormulationError> {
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
        check(
            "limits.edge_cop_margin_m",
            self.edge_cop_margin_m,
            self.edge_cop_margin_m >= 0.0,
            "must be >= 0",
        )?;
        check(
            "limits.body_jerk_m_s3",
            self.body_jerk_m_s3,
            self.body_jerk_m_s3 >= 0.0,
            "must be >= 0 (0: unbounded)",
        )?;
        if !(3..=64).contains(&self.polygon_sides) {
            return Err(FormulationError::Setting {
                key: "limits.polygon_sides".into(),
                value: self.polygon_sides.to_string(),
                problem: "must be in 3..=64".into(),
            });
        }
        self.validate_traction()
    }

    /// Whether the balanced problem carries traction rows.
    pub fn traction_rows(&self) -> bool {
        self.traction_mu > 0.0
    }

    fn validate_traction(&self) -> Result<(), FormulationError> {
        check(
            "limits.traction_mu",
            self.traction_mu,
            (0.0..=5.0).contains(&self.traction_mu),
            "must be in [0, 5] (0: no traction rows)",
        )?;
        check(
            "limits.traction_margin",
            self.traction_margin,
            self.traction_margin >= 0.0
                && (!self.traction_rows() || self.traction_margin < self.traction_mu),
            "must be >= 0 and below limits.traction_mu",
        )?;
        if self.traction_samples == 0 {
            return Err(FormulationError::Setting {
                key: "limits.traction_samples".into(),
                value: "0".into(),
                problem: "must be >= 1".into(),
            });
        }
        Ok(())
    }
}

impl WeightSettings {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), FormulationError> {
        for (key, v) in [
            ("weights.velocity_tracking", self.velocity_tracking),
            ("weights.position_tracking", self.position_tracking),
            ("weights.cop_centering", self.cop_centering),
            ("weights.posture", self.posture),
            ("weights.tilt_angle", self.tilt_angle),
            ("weights.tilt_rate", self.tilt_rate),
            ("weights.landing_velocity", self.landing_velocity),
            ("weights.tilt_body_shift", self.tilt_body_shift),
        ] {
            check(key, v, v >= 0.0, "must be >= 0")?;
        }
        check(
            "weights.jerk",
            self.jerk,
            self.jerk > 0.0,
            "must be > 0 (keeps the QP strictly convex)",
        )?;
        check(
            "weights.balanced_jerk",
            self.balanced_jerk,
            self.balanced_jerk > 0.0,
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
