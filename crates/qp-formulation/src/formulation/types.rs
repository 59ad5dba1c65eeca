//! The state, reference and plan exchanged with the controller, and the error type.

use omnimpc_model::ModelError;
use omnimpc_predictive_model::PredictionError;

use omnimpc_qp::QpError;

/// Which of the three problems of docs/math.md §7.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProblemKind {
    /// Three wheels on the ground: tracking, CoP in the triangle (7.1).
    Balanced,
    /// Tilted about the edge that `lifted_wheel` (driver order) lifts off (7.2),
    /// with the impact (the lifted wheel back on the ground) planned at sample
    /// `impact_step` (1..=N, docs/math.md §8): the tilt model with `psi >= 0`
    /// up to that sample, `psi = 0` at it, the three-wheel model with the CoP
    /// rows after it.
    TiltRecovery {
        /// The wheel in the air.
        lifted_wheel: usize,
        /// Sample of the planned impact, 1..=N.
        impact_step: usize,
    },
    /// After landing: base velocity to zero with the balanced constraints (7.3).
    Landing,
}

impl ProblemKind {
    /// Short name (`"balanced"`, `"tilt_recovery"`, `"landing"`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Balanced => "balanced",
            Self::TiltRecovery { .. } => "tilt_recovery",
            Self::Landing => "landing",
        }
    }
}

pub use omnimpc_predictive_model::MassState;

/// Tilt about one edge.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TiltState {
    /// The wheel in the air (driver order).
    pub lifted_wheel: usize,
    /// Tilt angle `psi >= 0`, rad.
    pub angle_rad: f64,
    /// Tilt rate `psi'`, rad/s.
    pub rate_rad_s: f64,
}

/// An external tilt acceleration acting now (a push still on), added to
/// the tilt model's constant term over the tilt-recovery plan as
/// `acceleration_rad_s2 * exp(-t / persistence_s)` (docs/math.md §6.2;
/// each sample gets its interval's mean). Zero (the default) or a
/// non-positive persistence: none.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TiltDisturbance {
    /// The disturbance's `psi''` now, rad/s² (positive: tilting further).
    pub acceleration_rad_s2: f64,
    /// Its decay's time constant, s.
    pub persistence_s: f64,
}

impl TiltDisturbance {
    /// Whether it changes the prediction at all.
    pub fn acts(&self) -> bool {
        self.acceleration_rad_s2 != 0.0
            && self.acceleration_rad_s2.is_finite()
            && self.persistence_s > 0.0
            && self.persistence_s.is_finite()
    }

    /// Its mean over `[start_s, start_s + length_s]` (0 when it does not act).
    pub fn mean_over(&self, start_s: f64, length_s: f64) -> f64 {
        if !self.acts() {
            return 0.0;
        }
        let tau = self.persistence_s;
        let fraction = if length_s > 0.0 {
            tau / length_s * (1.0 - (-length_s / tau).exp())
        } else {
            1.0
        };
        self.acceleration_rad_s2 * (-start_s / tau).exp() * fraction
    }
}

/// What the MPC starts from each cycle (ground frame).
#[derive(Clone, Debug, PartialEq)]
pub struct MpcState {
    /// The point masses, base first (as many as the reduced model has).
    pub masses: Vec<MassState>,
    /// Base yaw, rad.
    pub yaw_rad: f64,
    /// Base yaw rate, rad/s.
    pub yaw_rate_rad_s: f64,
    /// Gravity in the ground frame (`gz < 0`), m/s²; gives the slope.
    pub gravity_m_s2: [f64; 3],
    /// The tilt, when on two wheels (required by the tilt-recovery problem).
    pub tilt: Option<TiltState>,
    /// The external tilt acceleration the tilt-recovery problems add to
    /// their tilt model (ignored by the others).
    pub tilt_disturbance: TiltDisturbance,
}

impl MpcState {
    /// Make `self` equal to `other` without allocating when both have the
    /// same number of masses (a derived `clone_from` would allocate).
    pub fn copy_from(&mut self, other: &Self) {
        if self.masses.len() == other.masses.len() {
            self.masses.copy_from_slice(&other.masses);
        } else {
            self.masses.clone_from(&other.masses);
        }
        self.yaw_rad = other.yaw_rad;
        self.yaw_rate_rad_s = other.yaw_rate_rad_s;
        self.gravity_m_s2 = other.gravity_m_s2;
        self.tilt = other.tilt;
        self.tilt_disturbance = other.tilt_disturbance;
    }

    /// At rest at the reference posture of `model`, base mass at `base_position_m`,
    /// on flat ground.
    pub fn at_rest(
        model: &omnimpc_model::RobotModel,
        base_position_m: [f64; 2],
        yaw_rad: f64,
    ) -> Self {
        let (s, c) = yaw_rad.sin_cos();
        let masses = model
            .reference_offsets_m()
            .iter()
            .map(|r| MassState {
                position_m: [
                    base_position_m[0] + c * r[0] - s * r[1],
                    base_position_m[1] + s * r[0] + c * r[1],
                ],
                ..MassState::default()
            })
            .collect();
        Self {
            masses,
            yaw_rad,
            yaw_rate_rad_s: 0.0,
            gravity_m_s2: model.flat_gravity(),
            tilt: None,
            tilt_disturbance: TiltDisturbance::default(),
        }
    }
}

/// What the robot is asked to do (balanced mode; ignored by the others).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reference {
    /// Velocity of the base frame's origin in the base frame (forward, left), m/s.
    pub velocity_m_s: [f64; 2],
    /// Yaw rate, rad/s (integrated within the yaw limits into the yaw plan).
    pub yaw_rate_rad_s: f64,
    /// Ground-frame position target of the base mass (used when
    /// `weights.position_tracking > 0`; without it the target is the path
    /// integrated from the reference velocity), m.
    pub position_m: Option<[f64; 2]>,
}

/// One sample of a plan, ground frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanSample {
    /// Time from now, s (`(k + 1) T`).
    pub time_s: f64,
    /// The masses, base first.
    pub masses: Vec<MassState>,
    /// The CoP (the virtual CoP in tilt recovery), m.
    pub cop_m: [f64; 2],
    /// Planned base yaw, rad.
    pub yaw_rad: f64,
    /// Planned yaw rate, rad/s.
    pub yaw_rate_rad_s: f64,
    /// Tilt angle (0 outside tilt recovery and after the impact), rad.
    pub tilt_angle_rad: f64,
    /// Tilt rate (0 outside tilt recovery and after the impact; at the impact
    /// sample, the rate just before the impact), rad/s.
    pub tilt_rate_rad_s: f64,
}

/// The slack variables of a solution: how much each softened constraint
/// family is violated (0 when the hard problem was feasible).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SlackReport {
    /// Largest per-sample CoP slack (in tilt recovery: after the impact), m.
    pub support: f64,
    /// Tilt recovery: largest `psi >= 0` slack up to the impact, rad.
    pub negative_tilt_rad: f64,
    /// Base velocity polygon, m/s.
    pub velocity_m_s: f64,
    /// Base acceleration polygon, m/s².
    pub acceleration_m_s2: f64,
    /// Wheel speeds, rad/s.
    pub wheel_speed_rad_s: f64,
    /// Body box, m.
    pub body_offset_m: f64,
    /// Tilt recovery: the `psi = 0` row at the impact sample, rad.
    pub terminal_tilt_rad: f64,
    /// Tilt recovery: the CoP along the edge, up to the impact, m.
    pub edge_cop_m: f64,
    /// Traction rows: the largest excess of a wheel's traction over its
    /// cap, in units of the robot's normal load `M g_n`.
    pub traction: f64,
}

impl SlackReport {
    /// The largest slack.
    pub fn max(&self) -> f64 {
        [
            self.support,
            self.negative_tilt_rad,
            self.velocity_m_s,
            self.acceleration_m_s2,
            self.wheel_speed_rad_s,
            self.body_offset_m,
            self.terminal_tilt_rad,
            self.edge_cop_m,
            self.traction,
        ]
        .into_iter()
        .fold(0.0, f64::max)
    }
}

/// A decoded solution.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The problem that produced it.
    pub kind: ProblemKind,
    /// The `N` samples.
    pub samples: Vec<PlanSample>,
    /// The first jerk of every mass (ground frame), m/s³: what is applied now.
    pub first_jerks_m_s3: Vec<[f64; 2]>,
    /// The state after one control period `dt` under the first jerks
    /// (exact integration; tilt through the exact tilt discretization over `dt`).
    pub next_state: MpcState,
    /// The slacks.
    pub slacks: SlackReport,
    /// Traction rows: whether this cycle released the rows that hold the
    /// robot against the slope, because standing still in the current
    /// posture needs more than the cap (`limits.traction_keeps_hold`,
    /// docs/formulation.md "Traction rows").
    pub traction_hold_released: bool,
}

impl PlanSample {
    /// Make `self` equal to `other`, allocating only if the mass counts differ.
    pub fn copy_from(&mut self, other: &Self) {
        if self.masses.len() == other.masses.len() {
            self.masses.copy_from_slice(&other.masses);
        } else {
            self.masses.clone_from(&other.masses);
        }
        self.time_s = other.time_s;
        self.cop_m = other.cop_m;
        self.yaw_rad = other.yaw_rad;
        self.yaw_rate_rad_s = other.yaw_rate_rad_s;
        self.tilt_angle_rad = other.tilt_angle_rad;
        self.tilt_rate_rad_s = other.tilt_rate_rad_s;
    }
}

impl Plan {
    /// Make `self` equal to `other` without allocating when both come from
    /// problems of the same horizon and masses (e.g. two
    /// [`MpcProblem::new_plan`](super::MpcProblem::new_plan)s of one
    /// configuration); otherwise it allocates what differs.
    pub fn copy_from(&mut self, other: &Self) {
        self.kind = other.kind;
        if self.samples.len() == other.samples.len() {
            for (a, b) in self.samples.iter_mut().zip(&other.samples) {
                a.copy_from(b);
            }
        } else {
            self.samples.clone_from(&other.samples);
        }
        if self.first_jerks_m_s3.len() == other.first_jerks_m_s3.len() {
            self.first_jerks_m_s3
                .copy_from_slice(&other.first_jerks_m_s3);
        } else {
            self.first_jerks_m_s3.clone_from(&other.first_jerks_m_s3);
        }
        self.next_state.copy_from(&other.next_state);
        self.slacks = other.slacks;
        self.traction_hold_released = other.traction_hold_released;
    }
}

/// Why a problem could not be built or updated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormulationError {
    /// The robot model or configuration is unusable.
    #[error("model/config: {0}")]
    Model(#[from] ModelError),
    /// A setting of `[horizon]`, `[limits]` or `[weights]` is out of its valid range.
    #[error("config key `{key}` = {value}: {problem}")]
    Setting {
        /// Dotted key, e.g. `horizon.steps`.
        key: String,
        /// The offending value, as text.
        value: String,
        /// What is wrong and what is expected.
        problem: String,
    },
    /// The prediction matrices could not be built.
    #[error("prediction: {0}")]
    Prediction(#[from] PredictionError),
    /// A solver failed.
    #[error("solver: {0}")]
    Solver(#[from] QpError),
    /// A state or reference field is unusable.
    #[error("invalid {field}: {detail}")]
    InvalidInput {
        /// The field (e.g. `"state.masses[1].velocity_m_s"`).
        field: &'static str,
        /// What is wrong.
        detail: String,
    },
    /// An impact sample outside 1..=N.
    #[error("impact step {impact_step} outside 1..={steps}")]
    ImpactStep {
        /// Requested.
        impact_step: usize,
        /// Horizon steps.
        steps: usize,
    },
    /// The tilt-recovery problem was given no tilt, or the tilt of another edge.
    #[error("tilt recovery about the edge lifting wheel {expected}: state has {got:?}")]
    TiltStateMismatch {
        /// The problem's lifted wheel.
        expected: usize,
        /// The state's tilt.
        got: Option<TiltState>,
    },
    /// A wheel index that names no edge.
    #[error("no support edge lifts wheel {0}")]
    UnknownEdge(usize),
    /// A solution vector of the wrong length.
    #[error("solution has {got} entries, the QP has {expected} variables")]
    SolutionLength {
        /// Variables of the QP.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// The tilt cannot be brought back to zero within the horizon under the
    /// hard constraints (for the impact sample tried, or for every one).
    #[error(
        "horizon of {steps} steps ({horizon_s:.2} s) too short to recover the tilt: terminal tilt {terminal_tilt_rad:.4} rad, psi >= 0 violated by {negative_tilt_rad:.4} rad"
    )]
    HorizonTooShort {
        /// Steps `N`.
        steps: usize,
        /// `N T`, s.
        horizon_s: f64,
        /// The terminal slack: how far from 0 the plan ends, rad.
        terminal_tilt_rad: f64,
        /// The largest `psi >= 0` slack, rad.
        negative_tilt_rad: f64,
    },
    /// The tilt-recovery plan's CoP leaves the segment between the two
    /// grounded wheels: the robot would rock over one of them.
    #[error(
        "the planned CoP leaves the tilting edge's segment by {edge_cop_m:.4} m (margin {margin_m:.4} m): it would rock over one wheel"
    )]
    RocksOverWheel {
        /// The slack of the CoP rows along the edge, m.
        edge_cop_m: f64,
        /// `limits.edge_cop_margin_m`.
        margin_m: f64,
    },
}
