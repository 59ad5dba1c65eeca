//! The MPC problems as dense QPs (see the module documentation of
//! [`crate::formulation`]).

use faer::Mat;
use omnimpc_model::TiltModel;
use omnimpc_predictive_model::{JerkIntegrator, TiltDiscretization, TiltPrediction};
use omnimpc_qp::DenseQp;

use super::types::{FormulationError, ProblemKind, Reference, TiltDisturbance};
use bounds::BoundRecipe;

mod arms;
mod bounds;
mod build;
mod constraints;
mod decode;
mod gradient;
mod objective;
mod traction;
mod turn;
mod update;

#[cfg(test)]
mod tests;

/// Which kinematic quantity of a mass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Quantity {
    Position,
    Velocity,
    Acceleration,
}

/// One objective row `w/2 (a.J + free - target)^2`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Objective {
    /// Base mass velocity, axis, sample.
    BaseVelocity(usize, usize),
    /// Base mass position, axis, sample.
    BasePosition(usize, usize),
    /// `D - B` to the incentre, axis, sample.
    CopCentering(usize, usize),
    /// `p_j - b` to its reference: mass, axis, sample.
    Posture(usize, usize, usize),
    /// Tilt angle at a sample.
    TiltAngle(usize),
    /// Tilt rate at a sample.
    TiltRate(usize),
}

/// One constraint row `a.J - slack <= upper` (every row is one-sided).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Row {
    /// Edge, sample.
    Cop(usize, usize),
    /// Polygon side, sample.
    Velocity(usize, usize),
    /// Polygon side, sample.
    Acceleration(usize, usize),
    /// Wheel, sign (0: +, 1: -), sample.
    Wheel(usize, usize, usize),
    /// Mass, axis, sign, sample.
    Body(usize, usize, usize, usize),
    /// `-psi_k <= 0` at a sample.
    TiltNonNegative(usize),
    /// `psi_N <= 0`.
    TiltTerminal,
    /// Tilt recovery, up to the impact: the CoP along the tilting edge
    /// between its two wheels (sign 0: towards the edge's end vertex, 1:
    /// towards its start), sample.
    EdgeCop(usize, usize),
    /// Balanced problem with `limits.traction_mu > 0`: a wheel's traction
    /// within its friction cap (sign 0: `+f`, 1: `-f`): wheel, sign, sample.
    Traction(usize, usize, usize),
}

/// Indices of the slack variables.
#[derive(Clone, Copy, Debug)]
struct Slacks {
    /// First of the `N` per-sample support slacks.
    support: usize,
    velocity: usize,
    acceleration: usize,
    wheel: usize,
    body: usize,
    /// Tilt recovery only.
    terminal: Option<usize>,
    /// Tilt recovery only: the CoP along the edge (shared over the tilt phase).
    edge_cop: Option<usize>,
    /// Traction rows only (the last slack), in units of the normal load.
    traction: Option<usize>,
}

/// The tilt part of a tilt-recovery problem.
#[derive(Clone, Debug)]
struct TiltPart {
    model: TiltModel,
    prediction: TiltPrediction,
    control_step: TiltDiscretization,
    /// `delta = n . (edge - b)`, m.
    delta_m: f64,
    /// The rows `t . (d - b) <= bound` and `-t . (d - b) <= bound` of the CoP
    /// along the edge (tangent `t` from the start vertex to the end, both
    /// ends shrunk by `limits.edge_cop_margin_m`), base yaw frame.
    edge_cop_rows: [([f64; 2], f64); 2],
    /// The wheel that lifts off (out of the wheel rows up to the impact).
    lifted_wheel: usize,
    /// Augmented initial state buffer.
    x0: Vec<f64>,
    /// Free responses (N each).
    angle_free: Vec<f64>,
    rate_free: Vec<f64>,
    /// Current constant term, rad/s².
    constant: f64,
    /// This cycle's external tilt acceleration (on top of `constant`).
    disturbance: TiltDisturbance,
}

/// One MPC problem (balanced, tilt recovery or landing) as a dense QP whose
/// `H` and `C` are built at construction and whose `g`, bounds, `lower`,
/// `upper` are updated in place by [`update`](Self::update).
#[derive(Clone, Debug)]
pub struct MpcProblem {
    kind: ProblemKind,
    steps: usize,
    /// 0-based impact sample (tilt recovery; `usize::MAX` otherwise).
    impact: usize,
    period_s: f64,
    control_period_s: f64,
    masses: usize,
    control_step: JerkIntegrator,
    /// One sampling period of the triple integrator (decodes the plan by recurrence).
    sample_step: JerkIntegrator,
    /// First columns of the Toeplitz `U_p`, `U_v`, `U_a` (`U[(k, t)] = markov[k - t]`).
    markov: [Vec<f64>; 3],
    /// First columns of the CoP's `forced[j]`, per mass.
    cop_markov: Vec<Vec<f64>>,
    /// Per mass, the CoP map's position and acceleration weights.
    cop_position: Vec<f64>,
    cop_acceleration: Vec<f64>,
    /// This cycle's slope offset of the CoP (horizon frame), m.
    cop_offset_m: [f64; 2],
    tilt: Option<TiltPart>,
    /// The traction rows (balanced problem with `limits.traction_mu > 0`).
    traction: Option<traction::TractionPart>,
    // model data (base yaw frame, relative to the base mass)
    mass_kg: Vec<f64>,
    total_mass_kg: f64,
    sum_mass_height: f64,
    reference_offsets_m: Vec<[f64; 2]>,
    edge_rows: [([f64; 2], f64); 3],
    incentre_m: [f64; 2],
    wheel_rows: [[f64; 3]; 3],
    omniwheel: omnimpc_model::OmniwheelKinematics,
    base_mass_offset_m: [f64; 2],
    // settings
    weights: crate::settings::WeightSettings,
    limits: crate::settings::LimitSettings,
    yaw_tolerance_rad: f64,
    polygon_normals: Vec<[f64; 2]>,
    velocity_apothem_m_s: f64,
    acceleration_apothem_m_s2: f64,
    // layout
    jerk_variables: usize,
    slacks: Slacks,
    objectives: Vec<Objective>,
    objective_weights: Vec<f64>,
    objective_rows: Mat<f64>,
    /// The tilt objective rows (their gradient is taken from `objective_rows`;
    /// the others' by the adjoint recurrence of the triple integrator).
    tilt_objectives: Vec<usize>,
    rows: Vec<Row>,
    /// The rows' layout for a yaw replan in place.
    turn: turn::TurnLayout,
    /// Per row, its direction rotated by the yaw plan in use (built with `C`).
    row_normal: Vec<[f64; 2]>,
    /// Per row, its right-hand side as a linear function of this cycle's
    /// free responses (built with `C`, see [`BoundRecipe`]).
    bound_recipes: Vec<BoundRecipe>,
    /// This cycle's free responses in one vector (the layout of
    /// [`BoundRecipe`]).
    free_all: Vec<f64>,
    qp: DenseQp,
    // yaw plan in use (built into C): rate and yaw change at samples 1..=N
    plan_rate: Vec<f64>,
    plan_yaw: Vec<f64>,
    plan_cos: Vec<f64>,
    plan_sin: Vec<f64>,
    candidate_rate: Vec<f64>,
    candidate_yaw: Vec<f64>,
    constraints_changed: bool,
    /// The last rebuild of `C` turned an entry zero or nonzero (or it is
    /// the first): see [`constraint_pattern_changed`](Self::constraint_pattern_changed).
    pattern_changed: bool,
    updated_once: bool,
    // per-cycle buffers (horizon frame: ground frame rotated by the current yaw,
    // origin at the current base mass)
    origin_m: [f64; 2],
    yaw0_rad: f64,
    yaw_rate0_rad_s: f64,
    yaw_acceleration0_rad_s2: f64,
    x0: Vec<[f64; 3]>,
    free: Vec<f64>,
    cop_free: Vec<f64>,
    gravity_h: [f64; 3],
    lean_m: [f64; 2],
    /// Tilt recovery: the posture targets' shift (every sample), the ray
    /// from the reach box's centre against the edge's normal to the box's
    /// border (base yaw frame), m; zero otherwise.
    tilt_body_shift_m: [f64; 2],
    /// Weighted residual `w_r (free_r - target_r)` per objective row.
    residual: Vec<f64>,
    /// Residual `free_r - target_r` per objective row.
    raw_residual: Vec<f64>,
    /// Per mass, axis and sample: the weighted residuals on its
    /// (position, velocity, acceleration) (the adjoint's inputs).
    adjoint: Vec<[f64; 3]>,
    /// This cycle's velocity and position targets of the base mass per sample
    /// (horizon frame).
    target_velocity: Vec<[f64; 2]>,
    target_position: Vec<[f64; 2]>,
    scratch: Vec<f64>,
    /// [`ROW_GROUP`] dense rows, row after row: the rows of `C` are built
    /// here a group at a time.
    row_scratch: Vec<f64>,
    /// This cycle's reference per sample (balanced: made feasible for the
    /// wheels), `N` of them: the preview, its last sample held.
    references: Vec<Reference>,
    /// Per objective row, its term (indices worked out at construction).
    gradient_terms: Vec<gradient::Term>,
    /// The planned offset of the upper body's CoM per sample (base frame at
    /// the sample, last given sample held), m: [`MpcProblem::set_upper_body_offsets`].
    arm_offsets_m: Vec<[f64; 2]>,
    /// Whether offsets are set (else the CoP has no arm term at all).
    arm_active: bool,
    /// This cycle's CoP term of the offsets per sample (horizon frame), m.
    arm_cop_m: Vec<[f64; 2]>,
}

/// Rows of `C` built together: written column by column, one cache line of
/// the column-major `C` per column and group instead of one per entry.
const ROW_GROUP: usize = 8;

/// `row[t] += scale * markov[k - t]` for `t = 0..=k` (row `k` of a lower
/// triangular Toeplitz matrix with first column `markov`).
fn add_toeplitz(row: &mut [f64], markov: &[f64], k: usize, scale: f64) {
    for (v, &u) in row[..=k].iter_mut().zip(markov[..=k].iter().rev()) {
        *v += scale * u;
    }
}

fn rotate(c: f64, s: f64, v: [f64; 2]) -> [f64; 2] {
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

fn finite2(field: &'static str, v: [f64; 2]) -> Result<(), FormulationError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(FormulationError::InvalidInput {
            field,
            detail: format!("{v:?} is not finite"),
        })
    }
}

impl MpcProblem {
    /// The problem kind.
    pub fn kind(&self) -> ProblemKind {
        self.kind
    }

    /// Horizon steps `N`.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The QP (valid after [`update`](Self::update)).
    pub fn qp(&self) -> &DenseQp {
        &self.qp
    }

    /// Whether the last [`update`](Self::update) rebuilt `C` (the yaw plan
    /// changed by more than `horizon.yaw_replan_tolerance_rad`, or this is the
    /// first update): the solver must then be [`prepare`](crate::QpSolver::prepare)d
    /// again before solving. Always `true` before the first update.
    pub fn constraints_changed(&self) -> bool {
        self.constraints_changed
    }

    /// Whether the last [`update`](Self::update) that rebuilt `C` (see
    /// [`constraints_changed`](Self::constraints_changed)) changed its
    /// nonzero pattern: an entry turned zero or nonzero (e.g. a row along an
    /// axis turned off it), or it was the first build. When `false`, the
    /// solver may take the new `C` by
    /// [`update_constraint_values`](omnimpc_qp::QpSolver::update_constraint_values),
    /// which keeps the rows' structure. Meaningful only when
    /// `constraints_changed()` is `true`.
    pub fn constraint_pattern_changed(&self) -> bool {
        self.pattern_changed
    }

    /// The bases and angles the last [`update`](Self::update) turned the
    /// rows of `C` with, when it turned them (not after a rebuild): a solver
    /// may take the new rows by
    /// [`update_turned_rows`](omnimpc_qp::QpSolver::update_turned_rows)
    /// (when the pattern is unchanged). Meaningful only when
    /// `constraints_changed()` is `true`.
    pub fn row_turn(&self) -> Option<&omnimpc_qp::RowTurn> {
        self.turn.rows.as_ref().filter(|_| self.turn.turned)
    }

    /// The bases the yaw replans turn the rows with (from construction on;
    /// none for the problems whose replans rebuild `C`), for a solver's
    /// [`tabulate_turned_pattern`](omnimpc_qp::QpSolver::tabulate_turned_pattern).
    pub fn row_bases(&self) -> Option<&omnimpc_qp::RowTurn> {
        self.turn.rows.as_ref()
    }

    /// Index of the jerk of `mass` along `axis` (0 = x, 1 = y of the horizon
    /// frame) at step `step` in the decision vector.
    pub fn jerk_index(&self, mass: usize, axis: usize, step: usize) -> usize {
        (2 * mass + axis) * self.steps + step
    }

    /// Number of jerk variables `2 n N` (the slacks follow them).
    pub fn jerk_variables(&self) -> usize {
        self.jerk_variables
    }

    /// The yaw changes `phi_k - phi_0` at samples `1..=N` the constraint rows are built for, rad.
    pub fn planned_yaw_change_rad(&self) -> &[f64] {
        &self.plan_yaw
    }

    /// The rows the in-place yaw replan turns: all but the traction rows
    /// (the last ones).
    fn turn_rows(&self) -> usize {
        self.traction
            .as_ref()
            .map_or(self.rows.len(), |t| t.first_row)
    }

    fn var(&self, mass: usize, axis: usize, t: usize) -> usize {
        (2 * mass + axis) * self.steps + t
    }
}
