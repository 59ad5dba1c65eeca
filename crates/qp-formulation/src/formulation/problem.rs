//! The MPC problems as dense QPs (see the module documentation of
//! [`crate::formulation`]).

use faer::Mat;
use omnimpc_model::{RobotModel, TiltModel};
use omnimpc_predictive_model::{
    CopPrediction, JerkIntegrator, JerkPrediction, TiltDiscretization, TiltPrediction,
};

use super::types::{
    FormulationError, MassState, MpcState, Plan, PlanSample, ProblemKind, Reference, SlackReport,
};
use crate::qp::DenseQp;
use crate::settings::MpcSettings;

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
}

/// The tilt part of a tilt-recovery problem.
#[derive(Clone, Debug)]
struct TiltPart {
    model: TiltModel,
    prediction: TiltPrediction,
    control_step: TiltDiscretization,
    /// `delta = n . (edge - b)`, m.
    delta_m: f64,
    /// Augmented initial state buffer.
    x0: Vec<f64>,
    /// Free responses (N each).
    angle_free: Vec<f64>,
    rate_free: Vec<f64>,
    /// Current constant term, rad/s².
    constant: f64,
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
    // model data (base yaw frame, relative to the base mass)
    mass_kg: Vec<f64>,
    total_mass_kg: f64,
    sum_mass_height: f64,
    reference_offsets_m: Vec<[f64; 2]>,
    edge_rows: [([f64; 2], f64); 3],
    incentre_m: [f64; 2],
    wheel_rows: [[f64; 3]; 3],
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
    reference: Reference,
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

/// A row's right-hand side as `constant - sum_t weight[t] * f[index[t]]`
/// over the free responses `f` of the cycle ([`MpcProblem::free_all`]:
/// positions, velocities, accelerations of the masses as in `free`, then the
/// CoP's free response per axis, the planned yaw rates and the tilt angle's
/// free response), at most four terms (unused ones have weight 0 at index
/// 0). Built with `C`, since the weights carry the rows' rotated directions.
#[derive(Clone, Copy, Debug, Default)]
struct BoundRecipe {
    constant: f64,
    index: [u32; 4],
    weight: [f64; 4],
}

impl MpcProblem {
    /// The problem `kind` for `model` and `config`, with the CoP map built for
    /// `gravity_m_s2` (ground frame; pass `model.flat_gravity()` on flat ground).
    /// Builds the prediction matrices, `H` and `C` (for a constant-yaw plan;
    /// the first [`update`](Self::update) may rebuild `C`).
    pub fn new(
        model: &RobotModel,
        config: &MpcSettings,
        kind: ProblemKind,
        gravity_m_s2: [f64; 3],
    ) -> Result<Self, FormulationError> {
        config.validate()?;
        if !(gravity_m_s2.iter().all(|g| g.is_finite()) && gravity_m_s2[2] < 0.0) {
            return Err(FormulationError::InvalidInput {
                field: "gravity_m_s2",
                detail: format!("{gravity_m_s2:?}: must be finite with gz < 0"),
            });
        }
        let steps = config.horizon.steps;
        let period_s = config.horizon.sampling_period_s;
        let masses = model.reduced.len();
        let jerk = JerkPrediction::new(period_s, steps)?;
        let coefficients = model.reduced.cop_coefficients(gravity_m_s2);
        let cop = CopPrediction::new(&jerk, &coefficients)?;
        let triangle = model.support_triangle();
        let edge_rows = [0, 1, 2].map(|e| triangle.edges()[e].inside_row());
        let tilt = match kind {
            ProblemKind::TiltRecovery {
                lifted_wheel,
                impact_step,
            } => {
                if impact_step == 0 || impact_step > steps {
                    return Err(FormulationError::ImpactStep { impact_step, steps });
                }
                let edge = *triangle
                    .edge_lifting(lifted_wheel)
                    .ok_or(FormulationError::UnknownEdge(lifted_wheel))?;
                let tilt_model = model
                    .tilt_model(lifted_wheel, gravity_m_s2)
                    .ok_or(FormulationError::UnknownEdge(lifted_wheel))?;
                let prediction = TiltPrediction::new(&tilt_model, period_s, steps)?;
                let control_step =
                    TiltDiscretization::new(&tilt_model, config.horizon.control_period_s)?;
                let s = control_step.state_dimension();
                Some(TiltPart {
                    delta_m: edge.normal[0] * edge.start_m[0] + edge.normal[1] * edge.start_m[1],
                    model: tilt_model,
                    prediction,
                    control_step,
                    x0: vec![0.0; s],
                    angle_free: vec![0.0; steps],
                    rate_free: vec![0.0; steps],
                    constant: 0.0,
                })
            }
            _ => None,
        };
        let sides = config.limits.polygon_sides;
        // With an even number of sides, side `i + sides / 2` is side `i`
        // negated exactly (not through cos/sin of `a + pi`), so the two rows
        // of an opposite pair are exact negatives and the active-set solver
        // merges them into one two-sided row (`ActiveSetSettings::eliminate_slacks`).
        let mut polygon_normals: Vec<[f64; 2]> = Vec::with_capacity(sides);
        for i in 0..sides {
            if sides.is_multiple_of(2) && i >= sides / 2 {
                let [x, y] = polygon_normals[i - sides / 2];
                polygon_normals.push([-x, -y]);
            } else {
                let a = 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / sides as f64;
                polygon_normals.push([a.cos(), a.sin()]);
            }
        }
        let apothem = (std::f64::consts::PI / sides as f64).cos();
        let jerk_variables = 2 * masses * steps;
        let body_rows = masses > 1;
        let mut count = jerk_variables;
        let support = count;
        count += steps;
        let (velocity, acceleration, wheel, body) = (count, count + 1, count + 2, count + 3);
        count += 4;
        let terminal = if tilt.is_some() {
            count += 1;
            Some(count - 1)
        } else {
            None
        };
        let slacks = Slacks {
            support,
            velocity,
            acceleration,
            wheel,
            body,
            terminal,
        };
        let n = count;

        // 0-based sample of the impact (tilt recovery), past the horizon otherwise
        let impact = match kind {
            ProblemKind::TiltRecovery { impact_step, .. } => impact_step - 1,
            _ => usize::MAX,
        };
        // objective rows
        let w = &config.weights;
        let mut objectives = Vec::new();
        let mut objective_weights = Vec::new();
        let mut push = |o: Objective, weight: f64| {
            if weight > 0.0 {
                objectives.push(o);
                objective_weights.push(weight);
            }
        };
        for k in 0..steps {
            for a in 0..2 {
                match kind {
                    ProblemKind::Balanced | ProblemKind::Landing => {
                        let velocity_weight = if kind == ProblemKind::Balanced {
                            w.velocity_tracking
                        } else {
                            w.landing_velocity
                        };
                        push(Objective::BaseVelocity(a, k), velocity_weight);
                        if kind == ProblemKind::Balanced {
                            push(Objective::BasePosition(a, k), w.position_tracking);
                        }
                        push(Objective::CopCentering(a, k), w.cop_centering);
                        for j in 1..masses {
                            push(Objective::Posture(j, a, k), w.posture);
                        }
                    }
                    ProblemKind::TiltRecovery { .. } if k > impact => {
                        // three wheels again: the landing objectives
                        push(Objective::BaseVelocity(a, k), w.landing_velocity);
                        push(Objective::CopCentering(a, k), w.cop_centering);
                        for j in 1..masses {
                            push(Objective::Posture(j, a, k), w.posture);
                        }
                    }
                    ProblemKind::TiltRecovery { .. } => {}
                }
            }
            if tilt.is_some() && k <= impact {
                push(Objective::TiltAngle(k), w.tilt_angle);
                push(Objective::TiltRate(k), w.tilt_rate);
            }
        }
        // constraint rows
        let mut rows = Vec::new();
        for k in 0..steps {
            if tilt.is_some() && k <= impact {
                // psi >= 0 up to the impact sample and psi <= 0 at it: psi = 0
                // there. An impact at the first sample (k = 0) keeps only
                // psi <= 0: the robot may land anywhere within that first
                // interval (an impact closer than one sample), which no
                // sampled impact time fits exactly.
                if k < impact || impact > 0 {
                    rows.push(Row::TiltNonNegative(k));
                }
                if k == impact {
                    rows.push(Row::TiltTerminal);
                }
            } else {
                for e in 0..3 {
                    rows.push(Row::Cop(e, k));
                }
            }
            for i in 0..sides {
                rows.push(Row::Velocity(i, k));
            }
            for i in 0..sides {
                rows.push(Row::Acceleration(i, k));
            }
            for wheel_index in 0..3 {
                for sign in 0..2 {
                    rows.push(Row::Wheel(wheel_index, sign, k));
                }
            }
            if body_rows {
                for j in 1..masses {
                    for a in 0..2 {
                        for sign in 0..2 {
                            rows.push(Row::Body(j, a, sign, k));
                        }
                    }
                }
            }
        }
        let m = rows.len();
        let base = model.base_mass_position_m();
        let cop_markov = cop
            .forced
            .iter()
            .map(|u| (0..steps).map(|m| u[(m, 0)]).collect())
            .collect();
        let mut problem = Self {
            kind,
            steps,
            impact,
            period_s,
            control_period_s: config.horizon.control_period_s,
            masses,
            control_step: JerkIntegrator::new(config.horizon.control_period_s),
            sample_step: JerkIntegrator::new(period_s),
            markov: [&jerk.position, &jerk.velocity, &jerk.acceleration]
                .map(|c| (0..steps).map(|m| c.forced[0][(m, 0)]).collect()),
            cop_markov,
            cop_position: coefficients.position.clone(),
            cop_acceleration: coefficients.acceleration.clone(),
            cop_offset_m: [0.0; 2],
            tilt,
            mass_kg: model.reduced.masses.iter().map(|p| p.mass_kg).collect(),
            total_mass_kg: model.reduced.total_mass_kg(),
            sum_mass_height: model.reduced.sum_mass_height(),
            reference_offsets_m: model.reference_offsets_m(),
            edge_rows,
            incentre_m: triangle.incircle().0,
            wheel_rows: model.omniwheel.twist_to_wheels,
            base_mass_offset_m: base,
            weights: config.weights.clone(),
            limits: config.limits.clone(),
            yaw_tolerance_rad: config.horizon.yaw_replan_tolerance_rad,
            polygon_normals,
            velocity_apothem_m_s: config.limits.base_velocity_m_s * apothem,
            acceleration_apothem_m_s2: config.limits.base_acceleration_m_s2 * apothem,
            jerk_variables,
            slacks,
            objective_rows: Mat::zeros(objectives.len(), n),
            tilt_objectives: objectives
                .iter()
                .enumerate()
                .filter(|(_, o)| matches!(o, Objective::TiltAngle(_) | Objective::TiltRate(_)))
                .map(|(r, _)| r)
                .collect(),
            residual: vec![0.0; objectives.len()],
            raw_residual: vec![0.0; objectives.len()],
            adjoint: vec![[0.0; 3]; jerk_variables],
            target_velocity: vec![[0.0; 2]; steps],
            target_position: vec![[0.0; 2]; steps],
            objectives,
            objective_weights,
            rows,
            row_normal: vec![[0.0; 2]; m],
            bound_recipes: vec![BoundRecipe::default(); m],
            free_all: vec![0.0; (3 * 2 * masses + 4) * steps],
            qp: DenseQp::zeros(n, m),
            plan_rate: vec![0.0; steps],
            plan_yaw: vec![0.0; steps],
            plan_cos: vec![1.0; steps],
            plan_sin: vec![0.0; steps],
            candidate_rate: vec![0.0; steps],
            candidate_yaw: vec![0.0; steps],
            constraints_changed: true,
            updated_once: false,
            origin_m: [0.0; 2],
            yaw0_rad: 0.0,
            yaw_rate0_rad_s: 0.0,
            yaw_acceleration0_rad_s2: 0.0,
            x0: vec![[0.0; 3]; 2 * masses],
            free: vec![0.0; 3 * 2 * masses * steps],
            cop_free: vec![0.0; 2 * steps],
            gravity_h: gravity_m_s2,
            lean_m: [0.0; 2],
            scratch: vec![0.0; n],
            row_scratch: vec![0.0; ROW_GROUP * n],
            reference: Reference::default(),
        };
        problem.build_objective();
        problem.build_constraints();
        Ok(problem)
    }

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

    fn var(&self, mass: usize, axis: usize, t: usize) -> usize {
        (2 * mass + axis) * self.steps + t
    }

    /// Adds `scale * q(mass, axis, sample k)`'s jerk coefficients to `row`.
    fn add_mass(
        &self,
        row: &mut [f64],
        q: Quantity,
        mass: usize,
        axis: usize,
        k: usize,
        scale: f64,
    ) {
        let markov = match q {
            Quantity::Position => &self.markov[0],
            Quantity::Velocity => &self.markov[1],
            Quantity::Acceleration => &self.markov[2],
        };
        add_toeplitz(&mut row[self.var(mass, axis, 0)..], markov, k, scale);
    }

    fn add_cop(&self, row: &mut [f64], axis: usize, k: usize, scale: f64) {
        for j in 0..self.masses {
            add_toeplitz(
                &mut row[self.var(j, axis, 0)..],
                &self.cop_markov[j],
                k,
                scale,
            );
        }
    }

    fn add_tilt(&self, row: &mut [f64], rate: bool, k: usize, scale: f64) {
        if let Some(tilt) = &self.tilt {
            let c = if rate {
                &tilt.prediction.rate
            } else {
                &tilt.prediction.angle
            };
            let normal = tilt.model.edge.normal;
            for j in 0..self.masses {
                let u = &c.forced[j];
                for axis in 0..2 {
                    for t in 0..=k {
                        row[self.var(j, axis, t)] += scale * normal[axis] * u[(k, t)];
                    }
                }
            }
        }
    }

    fn free_index(&self, q: Quantity, mass: usize, axis: usize, k: usize) -> usize {
        let qi = match q {
            Quantity::Position => 0,
            Quantity::Velocity => 1,
            Quantity::Acceleration => 2,
        };
        ((qi * self.masses + mass) * 2 + axis) * self.steps + k
    }

    fn free_of(&self, q: Quantity, mass: usize, axis: usize, k: usize) -> f64 {
        self.free[self.free_index(q, mass, axis, k)]
    }

    fn objective_row(&self, o: Objective, row: &mut [f64]) {
        row.iter_mut().for_each(|v| *v = 0.0);
        match o {
            Objective::BaseVelocity(a, k) => self.add_mass(row, Quantity::Velocity, 0, a, k, 1.0),
            Objective::BasePosition(a, k) => self.add_mass(row, Quantity::Position, 0, a, k, 1.0),
            Objective::CopCentering(a, k) => {
                self.add_cop(row, a, k, 1.0);
                self.add_mass(row, Quantity::Position, 0, a, k, -1.0);
            }
            Objective::Posture(j, a, k) => {
                self.add_mass(row, Quantity::Position, j, a, k, 1.0);
                self.add_mass(row, Quantity::Position, 0, a, k, -1.0);
            }
            Objective::TiltAngle(k) => self.add_tilt(row, false, k, 1.0),
            Objective::TiltRate(k) => self.add_tilt(row, true, k, 1.0),
        }
    }

    fn build_objective(&mut self) {
        let n = self.qp.n();
        let mut row = std::mem::take(&mut self.scratch);
        let mut h = Mat::<f64>::zeros(n, n);
        for r in 0..self.objectives.len() {
            self.objective_row(self.objectives[r], &mut row);
            let w = self.objective_weights[r];
            for (i, &ai) in row.iter().enumerate() {
                self.objective_rows[(r, i)] = ai;
            }
            for j in 0..n {
                let aj = row[j];
                if aj != 0.0 {
                    for i in 0..n {
                        h[(i, j)] += w * row[i] * aj;
                    }
                }
            }
        }
        for i in 0..self.jerk_variables {
            h[(i, i)] += self.weights.jerk;
        }
        for i in self.jerk_variables..n {
            h[(i, i)] += self.weights.slack;
            self.qp.gradient[i] = self.weights.slack_linear;
        }
        // exact symmetry
        for j in 0..n {
            for i in 0..j {
                let v = 0.5 * (h[(i, j)] + h[(j, i)]);
                h[(i, j)] = v;
                h[(j, i)] = v;
            }
        }
        self.qp.hessian = h;
        self.scratch = row;
        // bounds: slacks >= 0, base jerk box
        for i in self.jerk_variables..n {
            self.qp.bounds_lower[i] = 0.0;
        }
        let limit = self.limits.base_jerk_m_s3;
        for a in 0..2 {
            for t in 0..self.steps {
                let i = self.var(0, a, t);
                self.qp.bounds_lower[i] = -limit;
                self.qp.bounds_upper[i] = limit;
            }
        }
    }

    /// Adds the coefficient row of constraint `r` (yaw plan in use) to `row`
    /// (zero on entry). Its nonzeros are among the jerks of samples
    /// `0..=k` of every mass and axis and one slack: returns `k` and that slack.
    fn constraint_row(&self, r: Row, row: &mut [f64]) -> (usize, Option<usize>) {
        let rot = |k: usize, v: [f64; 2]| rotate(self.plan_cos[k], self.plan_sin[k], v);
        match r {
            Row::Cop(e, k) => {
                let n = rot(k, self.edge_rows[e].0);
                for a in 0..2 {
                    self.add_cop(row, a, k, n[a]);
                    self.add_mass(row, Quantity::Position, 0, a, k, -n[a]);
                }
                row[self.slacks.support + k] = -1.0;
                (k, Some(self.slacks.support + k))
            }
            Row::Velocity(i, k) | Row::Acceleration(i, k) => {
                let n = rot(k, self.polygon_normals[i]);
                let (q, slack) = match r {
                    Row::Velocity(..) => (Quantity::Velocity, self.slacks.velocity),
                    _ => (Quantity::Acceleration, self.slacks.acceleration),
                };
                for a in 0..2 {
                    self.add_mass(row, q, 0, a, k, n[a]);
                }
                row[slack] = -1.0;
                (k, Some(slack))
            }
            Row::Wheel(w, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let n = rot(k, [self.wheel_rows[w][0], self.wheel_rows[w][1]]);
                for a in 0..2 {
                    self.add_mass(row, Quantity::Velocity, 0, a, k, s * n[a]);
                }
                row[self.slacks.wheel] = -1.0;
                (k, Some(self.slacks.wheel))
            }
            Row::Body(j, axis, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let mut e = [0.0; 2];
                e[axis] = 1.0;
                let n = rot(k, e);
                for a in 0..2 {
                    self.add_mass(row, Quantity::Position, j, a, k, s * n[a]);
                    self.add_mass(row, Quantity::Position, 0, a, k, -s * n[a]);
                }
                row[self.slacks.body] = -1.0;
                (k, Some(self.slacks.body))
            }
            Row::TiltNonNegative(k) => {
                self.add_tilt(row, false, k, -1.0);
                row[self.slacks.support + k] = -1.0;
                (k, Some(self.slacks.support + k))
            }
            Row::TiltTerminal => {
                self.add_tilt(row, false, self.impact, 1.0);
                if let Some(t) = self.slacks.terminal {
                    row[t] = -1.0;
                }
                (self.impact, self.slacks.terminal)
            }
        }
    }

    /// The direction of row `r`'s bound, rotated by the yaw plan in use.
    fn row_direction(&self, r: Row) -> [f64; 2] {
        let rot = |k: usize, v: [f64; 2]| rotate(self.plan_cos[k], self.plan_sin[k], v);
        match r {
            Row::Cop(e, k) => rot(k, self.edge_rows[e].0),
            Row::Velocity(i, k) | Row::Acceleration(i, k) => rot(k, self.polygon_normals[i]),
            Row::Wheel(w, _, k) => rot(k, [self.wheel_rows[w][0], self.wheel_rows[w][1]]),
            Row::Body(_, axis, _, k) => {
                let mut e = [0.0; 2];
                e[axis] = 1.0;
                rot(k, e)
            }
            Row::TiltNonNegative(_) | Row::TiltTerminal => [0.0; 2],
        }
    }

    /// (Re)builds `C` in place for the yaw plan in use. Allocates nothing.
    /// Writes only the entries that can be nonzero (jerks of samples `0..=k`
    /// and the row's slack; in a group of [`ROW_GROUP`] rows, the jerks up
    /// to the group's largest `k`, zeros included): the others are zero
    /// since construction.
    fn build_constraints(&mut self) {
        let n = self.qp.n();
        let mut rows = std::mem::take(&mut self.row_scratch);
        rows.iter_mut().for_each(|v| *v = 0.0);
        let m = self.rows.len();
        let mut first = 0;
        while first < m {
            let count = (m - first).min(ROW_GROUP);
            let mut k_max = 0;
            let mut slacks = [None; ROW_GROUP];
            for t in 0..count {
                let r = first + t;
                let (k, slack) = self.constraint_row(self.rows[r], &mut rows[t * n..(t + 1) * n]);
                k_max = k_max.max(k);
                slacks[t] = slack;
                self.qp.lower[r] = f64::NEG_INFINITY;
                self.row_normal[r] = self.row_direction(self.rows[r]);
                self.bound_recipes[r] = self.bound_recipe(self.rows[r], self.row_normal[r]);
            }
            for block in 0..2 * self.masses {
                let start = block * self.steps;
                for col in start..=start + k_max {
                    let dst = &mut self.qp.constraints.col_as_slice_mut(col)[first..first + count];
                    for (t, d) in dst.iter_mut().enumerate() {
                        let v = &mut rows[t * n + col];
                        *d = *v;
                        *v = 0.0;
                    }
                }
            }
            for (t, slack) in slacks[..count].iter().enumerate() {
                if let Some(i) = *slack {
                    let v = &mut rows[t * n + i];
                    self.qp.constraints[(first + t, i)] = *v;
                    *v = 0.0;
                }
            }
            first += count;
        }
        self.row_scratch = rows;
        self.constraints_changed = true;
    }

    /// The yaw plan for this cycle into the candidate buffers.
    fn plan_yaw(&mut self, state: &MpcState, reference: &Reference) {
        let limit = self.limits.yaw_rate_rad_s;
        let target = match self.kind {
            ProblemKind::Balanced => reference.yaw_rate_rad_s.clamp(-limit, limit),
            ProblemKind::Landing => 0.0,
            ProblemKind::TiltRecovery { .. } => {
                // the tilt model is time-invariant only at constant yaw
                self.candidate_rate.iter_mut().for_each(|v| *v = 0.0);
                self.candidate_yaw.iter_mut().for_each(|v| *v = 0.0);
                self.yaw_acceleration0_rad_s2 = 0.0;
                return;
            }
        };
        let step = self.limits.yaw_acceleration_rad_s2 * self.period_s;
        let mut rate = state.yaw_rate_rad_s;
        let mut yaw = 0.0;
        for k in 0..self.steps {
            let next = rate + (target - rate).clamp(-step, step);
            if k == 0 {
                self.yaw_acceleration0_rad_s2 = (next - rate) / self.period_s;
            }
            yaw += 0.5 * (rate + next) * self.period_s;
            rate = next;
            self.candidate_rate[k] = rate;
            self.candidate_yaw[k] = yaw;
        }
    }

    /// Update `g`, the bounds, `lower` and `upper` from `state` and
    /// `reference` (ignored outside the balanced problem). Allocates nothing.
    /// When the yaw plan changed (see [`constraints_changed`](Self::constraints_changed)),
    /// `C` is rebuilt in place and the solver must be prepared again.
    pub fn update(
        &mut self,
        state: &MpcState,
        reference: &Reference,
    ) -> Result<(), FormulationError> {
        self.check_input(state, reference)?;
        self.constraints_changed = false;
        self.reference = *reference;
        // horizon frame
        let (s0, c0) = state.yaw_rad.sin_cos();
        self.yaw0_rad = state.yaw_rad;
        self.yaw_rate0_rad_s = state.yaw_rate_rad_s;
        self.origin_m = state.masses[0].position_m;
        for (j, m) in state.masses.iter().enumerate() {
            let p = rotate(
                c0,
                -s0,
                [
                    m.position_m[0] - self.origin_m[0],
                    m.position_m[1] - self.origin_m[1],
                ],
            );
            let v = rotate(c0, -s0, m.velocity_m_s);
            let a = rotate(c0, -s0, m.acceleration_m_s2);
            for axis in 0..2 {
                self.x0[2 * j + axis] = [p[axis], v[axis], a[axis]];
            }
        }
        let g = rotate(c0, -s0, [state.gravity_m_s2[0], state.gravity_m_s2[1]]);
        self.gravity_h = [g[0], g[1], state.gravity_m_s2[2]];
        // yaw plan
        self.plan_yaw(state, reference);
        let moved = self
            .candidate_yaw
            .iter()
            .zip(&self.plan_yaw)
            .any(|(a, b)| (a - b).abs() > self.yaw_tolerance_rad);
        if moved || !self.updated_once {
            self.updated_once = true;
            self.plan_yaw.copy_from_slice(&self.candidate_yaw);
            for k in 0..self.steps {
                let (s, c) = self.plan_yaw[k].sin_cos();
                self.plan_sin[k] = s;
                self.plan_cos[k] = c;
            }
            self.build_constraints();
        }
        // the yaw rates are not in C: use this cycle's plan for the wheel bounds
        self.plan_rate.copy_from_slice(&self.candidate_rate);
        self.free_responses()?;
        if let Some(t) = state.tilt.filter(|_| self.tilt.is_some()) {
            self.tilt_initial(t.angle_rad, t.rate_rad_s)?;
        }
        self.update_gradient();
        self.update_bounds();
        Ok(())
    }

    fn check_input(&self, state: &MpcState, reference: &Reference) -> Result<(), FormulationError> {
        if state.masses.len() != self.masses {
            return Err(FormulationError::InvalidInput {
                field: "state.masses",
                detail: format!(
                    "{} masses, the model has {}",
                    state.masses.len(),
                    self.masses
                ),
            });
        }
        for m in &state.masses {
            finite2("state.masses[..].position_m", m.position_m)?;
            finite2("state.masses[..].velocity_m_s", m.velocity_m_s)?;
            finite2("state.masses[..].acceleration_m_s2", m.acceleration_m_s2)?;
        }
        finite2(
            "state.yaw_rad/yaw_rate_rad_s",
            [state.yaw_rad, state.yaw_rate_rad_s],
        )?;
        let g = state.gravity_m_s2;
        if !(g.iter().all(|v| v.is_finite()) && g[2] < 0.0) {
            return Err(FormulationError::InvalidInput {
                field: "state.gravity_m_s2",
                detail: format!("{g:?}: must be finite with gz < 0"),
            });
        }
        finite2("reference.velocity_m_s", reference.velocity_m_s)?;
        finite2("reference.yaw_rate_rad_s", [reference.yaw_rate_rad_s, 0.0])?;
        if let Some(p) = reference.position_m {
            finite2("reference.position_m", p)?;
        }
        if let ProblemKind::TiltRecovery { lifted_wheel, .. } = self.kind {
            match state.tilt {
                Some(t) if t.lifted_wheel == lifted_wheel => {
                    finite2("state.tilt", [t.angle_rad, t.rate_rad_s])?;
                }
                other => {
                    return Err(FormulationError::TiltStateMismatch {
                        expected: lifted_wheel,
                        got: other,
                    });
                }
            }
        }
        Ok(())
    }

    fn free_responses(&mut self) -> Result<(), FormulationError> {
        // The free responses (zero jerk) by recurrence of the triple
        // integrator over the sampling period, and the CoP's from them.
        let n = self.steps;
        let gz = -self.gravity_h[2];
        for axis in 0..2 {
            let offset = self.sum_mass_height * self.gravity_h[axis] / (self.total_mass_kg * gz);
            self.cop_offset_m[axis] = offset;
            self.cop_free[axis * n..(axis + 1) * n]
                .iter_mut()
                .for_each(|v| *v = offset);
        }
        for j in 0..self.masses {
            let (weight_p, weight_a) = (self.cop_position[j], self.cop_acceleration[j]);
            for axis in 0..2 {
                let mut x = self.x0[2 * j + axis];
                for k in 0..n {
                    x = self.sample_step.step(x, 0.0);
                    for (q, &v) in x.iter().enumerate() {
                        self.free[((q * self.masses + j) * 2 + axis) * n + k] = v;
                    }
                    self.cop_free[axis * n + k] += weight_p * x[0] + weight_a * x[2];
                }
            }
        }
        // slope lean of the non-base masses: cancels the CoP offset
        let upper_mass: f64 = self.mass_kg.iter().skip(1).sum();
        self.lean_m = [0.0; 2];
        if upper_mass > 0.0 {
            let limits = [self.limits.body_offset_x_m, self.limits.body_offset_y_m];
            for axis in 0..2 {
                let offset =
                    self.sum_mass_height * self.gravity_h[axis] / (self.total_mass_kg * gz);
                self.lean_m[axis] =
                    (-offset * self.total_mass_kg / upper_mass).clamp(-limits[axis], limits[axis]);
            }
        }
        if let Some(tilt) = &mut self.tilt {
            let normal = tilt.model.edge.normal;
            for j in 0..self.masses {
                for q in 0..3 {
                    tilt.x0[3 * j + q] =
                        normal[0] * self.x0[2 * j][q] + normal[1] * self.x0[2 * j + 1][q];
                }
            }
            let g_n = normal[0] * self.gravity_h[0] + normal[1] * self.gravity_h[1];
            tilt.constant = (self.sum_mass_height * g_n - gz * self.total_mass_kg * tilt.delta_m)
                / tilt.model.inertia_kg_m2;
        }
        Ok(())
    }

    fn tilt_initial(&mut self, angle: f64, rate: f64) -> Result<(), FormulationError> {
        if let Some(tilt) = &mut self.tilt {
            let s = 3 * self.masses;
            tilt.x0[s] = angle;
            tilt.x0[s + 1] = rate;
            tilt.prediction
                .angle
                .apply_free(&tilt.x0, tilt.constant, &mut tilt.angle_free)?;
            tilt.prediction
                .rate
                .apply_free(&tilt.x0, tilt.constant, &mut tilt.rate_free)?;
        }
        Ok(())
    }

    /// Residual `free - target` of objective row `o`.
    fn objective_residual(&self, o: Objective) -> f64 {
        let rot = |k: usize, v: [f64; 2]| rotate(self.plan_cos[k], self.plan_sin[k], v);
        match o {
            Objective::BaseVelocity(a, k) => {
                self.free_of(Quantity::Velocity, 0, a, k) - self.target_velocity[k][a]
            }
            Objective::BasePosition(a, k) => {
                self.free_of(Quantity::Position, 0, a, k) - self.target_position[k][a]
            }
            Objective::CopCentering(a, k) => {
                self.cop_free[a * self.steps + k]
                    - self.free_of(Quantity::Position, 0, a, k)
                    - rot(k, self.incentre_m)[a]
            }
            Objective::Posture(j, a, k) => {
                let target = rot(k, self.reference_offsets_m[j])[a] + self.lean_m[a];
                self.free_of(Quantity::Position, j, a, k)
                    - self.free_of(Quantity::Position, 0, a, k)
                    - target
            }
            Objective::TiltAngle(k) => self.tilt.as_ref().map_or(0.0, |t| t.angle_free[k]),
            Objective::TiltRate(k) => self.tilt.as_ref().map_or(0.0, |t| t.rate_free[k]),
        }
    }

    /// Reference velocity of the base mass at sample `k`, horizon frame.
    fn reference_velocity(&self, k: usize) -> [f64; 2] {
        let wz = self.plan_rate[k];
        let r = self.base_mass_offset_m;
        let v = self.reference.velocity_m_s;
        rotate(
            self.plan_cos[k],
            self.plan_sin[k],
            [v[0] - wz * r[1], v[1] + wz * r[0]],
        )
    }

    /// This cycle's targets of the base mass (horizon frame): the reference
    /// velocity per sample (balanced problem; zero otherwise) and the position
    /// target, or the reference velocity's running integral.
    fn update_targets(&mut self) {
        let position = self.reference.position_m.map(|p| {
            let (s0, c0) = self.yaw0_rad.sin_cos();
            rotate(c0, -s0, [p[0] - self.origin_m[0], p[1] - self.origin_m[1]])
        });
        let mut x = [0.0; 2];
        for k in 0..self.steps {
            let v = self.reference_velocity(k);
            self.target_velocity[k] = match self.kind {
                ProblemKind::Balanced => v,
                _ => [0.0; 2],
            };
            for a in 0..2 {
                x[a] += v[a] * self.period_s;
            }
            self.target_position[k] = position.unwrap_or(x);
        }
    }

    /// `g = A' W (free - target)` over the objective rows: the rows on the
    /// masses' positions, velocities and accelerations (every row but the
    /// tilt's) through the adjoint of the triple integrator, backwards over
    /// the samples (`O(N)` per mass and axis; `A` is lower triangular
    /// Toeplitz with entries `c' A^(k-t) B`), the tilt rows from their stored
    /// coefficients.
    fn update_gradient(&mut self) {
        self.update_targets();
        self.adjoint.iter_mut().for_each(|e| *e = [0.0; 3]);
        let steps = self.steps;
        let block = |j: usize, a: usize, k: usize| (2 * j + a) * steps + k;
        for r in 0..self.objectives.len() {
            let o = self.objectives[r];
            let raw = self.objective_residual(o);
            let w = self.objective_weights[r] * raw;
            self.raw_residual[r] = raw;
            self.residual[r] = w;
            match o {
                Objective::BaseVelocity(a, k) => self.adjoint[block(0, a, k)][1] += w,
                Objective::BasePosition(a, k) => self.adjoint[block(0, a, k)][0] += w,
                Objective::CopCentering(a, k) => {
                    for j in 0..self.masses {
                        let e = &mut self.adjoint[block(j, a, k)];
                        e[0] += self.cop_position[j] * w;
                        e[2] += self.cop_acceleration[j] * w;
                    }
                    self.adjoint[block(0, a, k)][0] -= w;
                }
                Objective::Posture(j, a, k) => {
                    self.adjoint[block(j, a, k)][0] += w;
                    self.adjoint[block(0, a, k)][0] -= w;
                }
                Objective::TiltAngle(_) | Objective::TiltRate(_) => {}
            }
        }
        let (ta, tb) = (self.sample_step.a, self.sample_step.b);
        let jerks = &mut self.qp.gradient[..self.jerk_variables];
        for (g, e) in jerks
            .chunks_exact_mut(steps)
            .zip(self.adjoint.chunks_exact(steps))
        {
            // mu_t = e_t + A' mu_(t+1), g_t = B . mu_t
            let mut mu = [0.0; 3];
            for (gt, et) in g.iter_mut().zip(e).rev() {
                mu = [
                    et[0] + ta[0][0] * mu[0],
                    et[1] + ta[0][1] * mu[0] + ta[1][1] * mu[1],
                    et[2] + ta[0][2] * mu[0] + ta[1][2] * mu[1] + ta[2][2] * mu[2],
                ];
                *gt = tb[0] * mu[0] + tb[1] * mu[1] + tb[2] * mu[2];
            }
        }
        for &r in &self.tilt_objectives {
            let w = self.residual[r];
            for (i, g) in self.qp.gradient[..self.jerk_variables]
                .iter_mut()
                .enumerate()
            {
                *g += self.objective_rows[(r, i)] * w;
            }
        }
    }

    /// The rows' right-hand sides from their recipes (`O(1)` per row).
    fn update_bounds(&mut self) {
        let steps = self.steps;
        let (free, rest) = self.free_all.split_at_mut(self.free.len());
        let (cop, rest) = rest.split_at_mut(2 * steps);
        let (rate, angle) = rest.split_at_mut(steps);
        free.copy_from_slice(&self.free);
        cop.copy_from_slice(&self.cop_free);
        rate.copy_from_slice(&self.plan_rate);
        if let Some(t) = &self.tilt {
            angle.copy_from_slice(&t.angle_free);
        }
        let f = &self.free_all;
        for (u, recipe) in self.qp.upper.iter_mut().zip(&self.bound_recipes) {
            let [i0, i1, i2, i3] = recipe.index.map(|i| i as usize);
            let w = recipe.weight;
            *u = recipe.constant - ((w[0] * f[i0] + w[1] * f[i1]) + (w[2] * f[i2] + w[3] * f[i3]));
        }
    }

    /// The recipe of row `r` (rotated direction `n`): the terms of
    /// [`row_upper`](Self::row_upper) on the free responses, with the
    /// indices of [`free_all`](Self::free_all).
    fn bound_recipe(&self, r: Row, n: [f64; 2]) -> BoundRecipe {
        let steps = self.steps;
        let fi = |q: Quantity, mass: usize, axis: usize, k: usize| {
            self.free_index(q, mass, axis, k) as u32
        };
        let cop = |axis: usize, k: usize| (self.free.len() + axis * steps + k) as u32;
        let rate = |k: usize| (self.free.len() + 2 * steps + k) as u32;
        let angle = |k: usize| (self.free.len() + 3 * steps + k) as u32;
        let pos = Quantity::Position;
        let (constant, index, weight) = match r {
            Row::Cop(e, k) => (
                self.edge_rows[e].1,
                [cop(0, k), cop(1, k), fi(pos, 0, 0, k), fi(pos, 0, 1, k)],
                [n[0], n[1], -n[0], -n[1]],
            ),
            Row::Velocity(_, k) | Row::Acceleration(_, k) => {
                let (q, limit) = match r {
                    Row::Velocity(..) => (Quantity::Velocity, self.velocity_apothem_m_s),
                    _ => (Quantity::Acceleration, self.acceleration_apothem_m_s2),
                };
                (
                    limit,
                    [fi(q, 0, 0, k), fi(q, 0, 1, k), 0, 0],
                    [n[0], n[1], 0.0, 0.0],
                )
            }
            Row::Wheel(w, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let row = self.wheel_rows[w];
                let r = self.base_mass_offset_m;
                let yaw = row[0] * r[1] - row[1] * r[0] + row[2];
                let vel = Quantity::Velocity;
                (
                    self.limits.wheel_speed_rad_s,
                    [fi(vel, 0, 0, k), fi(vel, 0, 1, k), rate(k), 0],
                    [s * n[0], s * n[1], s * yaw, 0.0],
                )
            }
            Row::Body(j, axis, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let limit = [self.limits.body_offset_x_m, self.limits.body_offset_y_m][axis];
                (
                    limit + s * self.reference_offsets_m[j][axis],
                    [
                        fi(pos, j, 0, k),
                        fi(pos, j, 1, k),
                        fi(pos, 0, 0, k),
                        fi(pos, 0, 1, k),
                    ],
                    [s * n[0], s * n[1], -s * n[0], -s * n[1]],
                )
            }
            Row::TiltNonNegative(k) => (0.0, [angle(k), 0, 0, 0], [-1.0, 0.0, 0.0, 0.0]),
            Row::TiltTerminal => (0.0, [angle(self.impact), 0, 0, 0], [1.0, 0.0, 0.0, 0.0]),
        };
        BoundRecipe {
            constant,
            index,
            weight,
        }
    }

    /// Right-hand side of row `r` (rotated direction `n`, see
    /// [`row_direction`](Self::row_direction)): its bound minus its free
    /// response. The reference for [`bound_recipe`](Self::bound_recipe)
    /// (a unit test compares them).
    #[cfg(test)]
    fn row_upper(&self, r: Row, n: [f64; 2]) -> f64 {
        match r {
            Row::Cop(e, k) => {
                let bound = self.edge_rows[e].1;
                let mut free = 0.0;
                for a in 0..2 {
                    free += n[a]
                        * (self.cop_free[a * self.steps + k]
                            - self.free_of(Quantity::Position, 0, a, k));
                }
                bound - free
            }
            Row::Velocity(_, k) | Row::Acceleration(_, k) => {
                let (q, limit) = match r {
                    Row::Velocity(..) => (Quantity::Velocity, self.velocity_apothem_m_s),
                    _ => (Quantity::Acceleration, self.acceleration_apothem_m_s2),
                };
                limit - (0..2).map(|a| n[a] * self.free_of(q, 0, a, k)).sum::<f64>()
            }
            Row::Wheel(w, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let row = self.wheel_rows[w];
                let r = self.base_mass_offset_m;
                // wheel speed = K_xy . (v_b - wz z x r_b) + K_z wz
                let wz = self.plan_rate[k];
                let yaw_part = wz * (row[0] * r[1] - row[1] * r[0] + row[2]);
                let free: f64 = (0..2)
                    .map(|a| n[a] * self.free_of(Quantity::Velocity, 0, a, k))
                    .sum();
                self.limits.wheel_speed_rad_s - s * (free + yaw_part)
            }
            Row::Body(j, axis, sign, k) => {
                let s = if sign == 0 { 1.0 } else { -1.0 };
                let limit = [self.limits.body_offset_x_m, self.limits.body_offset_y_m][axis];
                let free: f64 = (0..2)
                    .map(|a| {
                        n[a] * (self.free_of(Quantity::Position, j, a, k)
                            - self.free_of(Quantity::Position, 0, a, k))
                    })
                    .sum();
                limit + s * self.reference_offsets_m[j][axis] - s * free
            }
            Row::TiltNonNegative(k) => self.tilt.as_ref().map_or(0.0, |t| t.angle_free[k]),
            Row::TiltTerminal => self
                .tilt
                .as_ref()
                .map_or(0.0, |t| -t.angle_free[self.impact]),
        }
    }

    /// A plan with buffers sized for this problem (allocates; call once).
    pub fn new_plan(&self) -> Plan {
        let masses = vec![MassState::default(); self.masses];
        Plan {
            kind: self.kind,
            samples: vec![
                PlanSample {
                    masses: masses.clone(),
                    ..PlanSample::default()
                };
                self.steps
            ],
            first_jerks_m_s3: vec![[0.0; 2]; self.masses],
            next_state: MpcState {
                masses,
                yaw_rad: 0.0,
                yaw_rate_rad_s: 0.0,
                gravity_m_s2: [0.0, 0.0, -9.81],
                tilt: None,
            },
            slacks: SlackReport::default(),
        }
    }

    /// Decode `solution` (of the QP last [`update`](Self::update)d) into `plan`
    /// (from [`new_plan`](Self::new_plan)): every sample in the ground frame,
    /// and the state after one control period. `state` must be the state
    /// given to the last update. Allocates nothing.
    pub fn decode(
        &self,
        solution: &[f64],
        state: &MpcState,
        plan: &mut Plan,
    ) -> Result<(), FormulationError> {
        if solution.len() != self.qp.n() {
            return Err(FormulationError::SolutionLength {
                expected: self.qp.n(),
                got: solution.len(),
            });
        }
        if plan.samples.len() != self.steps
            || plan.first_jerks_m_s3.len() != self.masses
            || plan.next_state.masses.len() != self.masses
            || plan.samples.iter().any(|s| s.masses.len() != self.masses)
        {
            return Err(FormulationError::InvalidInput {
                field: "plan",
                detail: "not sized for this problem (use MpcProblem::new_plan)".into(),
            });
        }
        let (s0, c0) = self.yaw0_rad.sin_cos();
        let to_ground = |v: [f64; 2]| rotate(c0, s0, v);
        let origin = self.origin_m;
        plan.kind = self.kind;
        // The masses by recurrence of the triple integrator over the sampling
        // period (the same prediction as the condensed matrices, O(N) per
        // coordinate); the CoP (horizon frame) accumulated in `cop_m`.
        for (k, sample) in plan.samples.iter_mut().enumerate() {
            sample.time_s = (k + 1) as f64 * self.period_s;
            sample.cop_m = self.cop_offset_m;
        }
        for j in 0..self.masses {
            let (weight_p, weight_a) = (self.cop_position[j], self.cop_acceleration[j]);
            let mut x = self.x0[2 * j];
            let mut y = self.x0[2 * j + 1];
            let jerks_x = &solution[self.var(j, 0, 0)..][..self.steps];
            let jerks_y = &solution[self.var(j, 1, 0)..][..self.steps];
            for ((sample, &jx), &jy) in plan.samples.iter_mut().zip(jerks_x).zip(jerks_y) {
                x = self.sample_step.step(x, jx);
                y = self.sample_step.step(y, jy);
                let p = to_ground([x[0], y[0]]);
                sample.masses[j] = MassState {
                    position_m: [origin[0] + p[0], origin[1] + p[1]],
                    velocity_m_s: to_ground([x[1], y[1]]),
                    acceleration_m_s2: to_ground([x[2], y[2]]),
                };
                sample.cop_m[0] += weight_p * x[0] + weight_a * x[2];
                sample.cop_m[1] += weight_p * y[0] + weight_a * y[2];
            }
        }
        for (k, sample) in plan.samples.iter_mut().enumerate() {
            let d = to_ground(sample.cop_m);
            sample.cop_m = [origin[0] + d[0], origin[1] + d[1]];
            sample.yaw_rad = self.yaw0_rad + self.plan_yaw[k];
            sample.yaw_rate_rad_s = self.plan_rate[k];
            let (angle, rate) = match &self.tilt {
                Some(t) if k <= self.impact => {
                    let mut angle = t.angle_free[k];
                    let mut rate = t.rate_free[k];
                    for j in 0..self.masses {
                        for a in 0..2 {
                            for tt in 0..=k {
                                let x = t.model.edge.normal[a] * solution[self.var(j, a, tt)];
                                angle += t.prediction.angle.forced[j][(k, tt)] * x;
                                rate += t.prediction.rate.forced[j][(k, tt)] * x;
                            }
                        }
                    }
                    (angle, rate)
                }
                _ => (0.0, 0.0),
            };
            sample.tilt_angle_rad = angle;
            sample.tilt_rate_rad_s = rate;
        }
        // first jerks and the state after one control period
        for j in 0..self.masses {
            let jerk = [solution[self.var(j, 0, 0)], solution[self.var(j, 1, 0)]];
            plan.first_jerks_m_s3[j] = to_ground(jerk);
            let x = self.control_step.step(self.x0[2 * j], jerk[0]);
            let y = self.control_step.step(self.x0[2 * j + 1], jerk[1]);
            let p = to_ground([x[0], y[0]]);
            plan.next_state.masses[j] = MassState {
                position_m: [origin[0] + p[0], origin[1] + p[1]],
                velocity_m_s: to_ground([x[1], y[1]]),
                acceleration_m_s2: to_ground([x[2], y[2]]),
            };
        }
        let dt = self.control_period_s;
        plan.next_state.yaw_rad = self.yaw0_rad
            + self.yaw_rate0_rad_s * dt
            + 0.5 * self.yaw_acceleration0_rad_s2 * dt * dt;
        plan.next_state.yaw_rate_rad_s = self.yaw_rate0_rad_s + self.yaw_acceleration0_rad_s2 * dt;
        plan.next_state.gravity_m_s2 = state.gravity_m_s2;
        plan.next_state.tilt = None;
        if let (Some(t), Some(tilt_state)) = (&self.tilt, state.tilt) {
            // the two tilt rows of the exact one-period discretization
            let d = &t.control_step;
            let row = |r: usize| {
                let mut v = t.constant * d.k_unit[r];
                for (i, x) in t.x0.iter().enumerate() {
                    v += d.a[(r, i)] * x;
                }
                for j in 0..self.masses {
                    let jerk = t.model.edge.normal[0] * solution[self.var(j, 0, 0)]
                        + t.model.edge.normal[1] * solution[self.var(j, 1, 0)];
                    v += d.b[(r, j)] * jerk;
                }
                v
            };
            let mut next_tilt = tilt_state;
            next_tilt.angle_rad = row(d.angle_index());
            next_tilt.rate_rad_s = row(d.rate_index());
            plan.next_state.tilt = Some(next_tilt);
        }
        let sl = &self.slacks;
        let mut support: f64 = 0.0;
        let mut negative_tilt: f64 = 0.0;
        for k in 0..self.steps {
            let v = solution[sl.support + k];
            if self.tilt.is_some() && k <= self.impact {
                negative_tilt = negative_tilt.max(v);
            } else {
                support = support.max(v);
            }
        }
        plan.slacks = SlackReport {
            support,
            negative_tilt_rad: negative_tilt,
            velocity_m_s: solution[sl.velocity],
            acceleration_m_s2: solution[sl.acceleration],
            wheel_speed_rad_s: solution[sl.wheel],
            body_offset_m: solution[sl.body],
            terminal_tilt_rad: sl.terminal.map_or(0.0, |t| solution[t]),
        };
        Ok(())
    }

    /// Tilt recovery: whether `plan` brings the tilt back to 0 at the impact
    /// sample under the hard constraints. The row `psi_impact <= 0` and the
    /// rows `psi_k >= 0` are soft with an exact penalty, so their slacks are
    /// zero when the recovery is feasible
    /// (and `weights.slack_linear` exceeds their multipliers; near the limit
    /// the test is conservative). A slack above `tolerance_rad` gives
    /// [`FormulationError::HorizonTooShort`]. Always `Ok` for the other problems.
    pub fn check_recovery(&self, plan: &Plan, tolerance_rad: f64) -> Result<(), FormulationError> {
        if self.tilt.is_none() {
            return Ok(());
        }
        let s = plan.slacks;
        if s.terminal_tilt_rad > tolerance_rad || s.negative_tilt_rad > tolerance_rad {
            return Err(FormulationError::HorizonTooShort {
                steps: self.steps,
                horizon_s: self.steps as f64 * self.period_s,
                terminal_tilt_rad: s.terminal_tilt_rad,
                negative_tilt_rad: s.negative_tilt_rad,
            });
        }
        Ok(())
    }

    /// The constant the QP's objective leaves out for this cycle's
    /// [`update`](Self::update): `1/2 sum_r w_r (free_r - target_r)^2` over
    /// the objective rows (the cost of doing nothing). The full cost of a
    /// solution is its QP objective plus this; compare full costs, not QP
    /// objectives, between problems whose objective rows differ (tilt
    /// recoveries with different impact samples: MATH.md section 8).
    pub fn objective_constant(&self) -> f64 {
        self.raw_residual
            .iter()
            .zip(&self.objective_weights)
            .map(|(&r, &w)| 0.5 * w * r.powi(2))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formulation::types::TiltState;

    fn setup(kind: ProblemKind) -> (RobotModel, MpcProblem) {
        let model = RobotModel::pepper().unwrap();
        let problem =
            MpcProblem::new(&model, &MpcSettings::default(), kind, model.flat_gravity()).unwrap();
        (model, problem)
    }

    #[test]
    fn dimensions_follow_the_layout() {
        let (_, p) = setup(ProblemKind::Balanced);
        let n = 16;
        assert_eq!(p.jerk_variables(), 4 * n);
        // 4N jerks + N support slacks + 4 shared slacks
        assert_eq!(p.qp().n(), 4 * n + n + 4);
        // per sample: 3 CoP + 8 + 8 polygon sides + 6 wheel + 4 body rows
        assert_eq!(p.qp().m(), n * (3 + 8 + 8 + 6 + 4));
        assert_eq!(p.jerk_index(1, 1, 3), 3 * n + 3);
        let h = &p.qp().hessian;
        for i in 0..h.nrows() {
            assert!(h[(i, i)] > 0.0);
            for j in 0..i {
                assert_eq!(h[(i, j)], h[(j, i)]);
            }
        }
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let (model, mut p) = setup(ProblemKind::Balanced);
        let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
        let reference = Reference::default();
        state.masses[1].velocity_m_s[0] = f64::NAN;
        assert!(matches!(
            p.update(&state, &reference),
            Err(FormulationError::InvalidInput { .. })
        ));
        let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
        state.gravity_m_s2 = [0.0, 0.0, 9.81];
        assert!(matches!(
            p.update(&state, &reference),
            Err(FormulationError::InvalidInput { .. })
        ));
        let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
        state.masses.pop();
        assert!(matches!(
            p.update(&state, &reference),
            Err(FormulationError::InvalidInput { .. })
        ));
        let state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
        p.update(&state, &reference).unwrap();
        let mut plan = p.new_plan();
        assert!(matches!(
            p.decode(&[0.0; 3], &state, &mut plan),
            Err(FormulationError::SolutionLength { .. })
        ));
    }

    #[test]
    fn tilt_problems_check_edge_impact_and_state() {
        let model = RobotModel::pepper().unwrap();
        let config = MpcSettings::default();
        let g = model.flat_gravity();
        let kind = |lifted_wheel, impact_step| ProblemKind::TiltRecovery {
            lifted_wheel,
            impact_step,
        };
        assert!(matches!(
            MpcProblem::new(&model, &config, kind(0, 0), g),
            Err(FormulationError::ImpactStep { .. })
        ));
        assert!(matches!(
            MpcProblem::new(&model, &config, kind(0, 17), g),
            Err(FormulationError::ImpactStep { .. })
        ));
        assert!(matches!(
            MpcProblem::new(&model, &config, kind(5, 3), g),
            Err(FormulationError::UnknownEdge(5))
        ));
        let mut p = MpcProblem::new(&model, &config, kind(1, 4), g).unwrap();
        let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
        assert!(matches!(
            p.update(&state, &Reference::default()),
            Err(FormulationError::TiltStateMismatch {
                expected: 1,
                got: None
            })
        ));
        state.tilt = Some(TiltState {
            lifted_wheel: 2,
            angle_rad: 0.01,
            rate_rad_s: 0.0,
        });
        assert!(matches!(
            p.update(&state, &Reference::default()),
            Err(FormulationError::TiltStateMismatch { .. })
        ));
        state.tilt = Some(TiltState {
            lifted_wheel: 1,
            angle_rad: 0.01,
            rate_rad_s: 0.0,
        });
        p.update(&state, &Reference::default()).unwrap();
        // rows: 4 x (psi >= 0) + 1 terminal + 12 x 3 CoP, plus the limits
        let per_sample_limits = 8 + 8 + 6 + 4;
        assert_eq!(p.qp().m(), 4 + 1 + 12 * 3 + 16 * per_sample_limits);
    }

    #[test]
    fn bound_recipes_give_the_rows_right_hand_sides() {
        // every row kind (balanced, landing, tilt recovery), a moving and
        // turning state on a slope, a yaw plan that rotates the rows
        let model = RobotModel::pepper().unwrap();
        let config = MpcSettings::default();
        let mut state = MpcState::at_rest(&model, [0.3, -0.1], 0.4);
        state.masses[0].velocity_m_s = [0.3, 0.1];
        state.masses[1].acceleration_m_s2 = [0.5, -0.3];
        state.yaw_rate_rad_s = 0.3;
        state.gravity_m_s2 = [0.4, -0.2, -9.78];
        let reference = Reference {
            velocity_m_s: [0.4, -0.1],
            yaw_rate_rad_s: 0.6,
            position_m: None,
        };
        let kinds = [
            ProblemKind::Balanced,
            ProblemKind::Landing,
            ProblemKind::TiltRecovery {
                lifted_wheel: 1,
                impact_step: 5,
            },
        ];
        for kind in kinds {
            let mut p = MpcProblem::new(&model, &config, kind, state.gravity_m_s2).unwrap();
            state.tilt = matches!(kind, ProblemKind::TiltRecovery { .. }).then_some(TiltState {
                lifted_wheel: 1,
                angle_rad: 0.05,
                rate_rad_s: 0.4,
            });
            for _ in 0..3 {
                p.update(&state, &reference).unwrap();
                if kind == ProblemKind::Balanced {
                    assert!(p.plan_rate.iter().any(|&w| w != 0.0));
                }
                for (r, row) in p.rows.iter().enumerate() {
                    let expect = p.row_upper(*row, p.row_normal[r]);
                    let got = p.qp.upper[r];
                    assert!(
                        (got - expect).abs() <= 1e-12 * expect.abs().max(1.0),
                        "{kind:?} row {r} {row:?}: {got} vs {expect}"
                    );
                }
                state.yaw_rad += 0.2;
                state.masses[0].velocity_m_s[1] += 0.05;
            }
        }
    }

    /// The tilt rows, evaluated at an arbitrary decision vector, are the
    /// decoded plan's tilt: `-psi_k - s_k` for `psi_k >= 0` (bound 0) and
    /// `psi_k* - s_term` at the impact sample (bound 0), for every impact sample.
    #[test]
    fn tilt_rows_are_the_decoded_tilt_at_their_samples() {
        let model = RobotModel::pepper().unwrap();
        let config = MpcSettings::default();
        let steps = config.horizon.steps;
        let mut state = MpcState::at_rest(&model, [0.3, -0.1], 0.4);
        state.masses[0].velocity_m_s = [0.2, 0.1];
        state.masses[1].acceleration_m_s2 = [0.5, -0.3];
        for impact_step in [1, 3, 8, steps - 1, steps] {
            let kind = ProblemKind::TiltRecovery {
                lifted_wheel: 0,
                impact_step,
            };
            let mut p = MpcProblem::new(&model, &config, kind, model.flat_gravity()).unwrap();
            state.tilt = Some(TiltState {
                lifted_wheel: 0,
                angle_rad: 0.05,
                rate_rad_s: 0.4,
            });
            p.update(&state, &Reference::default()).unwrap();
            let n = p.qp().n();
            let x: Vec<f64> = (0..n)
                .map(|i| {
                    if i < p.jerk_variables() {
                        ((i * 7 % 11) as f64 - 5.0) * 0.3
                    } else {
                        0.0
                    }
                })
                .collect();
            let mut plan = p.new_plan();
            p.decode(&x, &state, &mut plan).unwrap();
            let value = |r: usize| -> f64 {
                (0..n)
                    .map(|i| p.qp().constraints[(r, i)] * x[i])
                    .sum::<f64>()
                    - p.qp().upper[r]
            };
            let mut checked = 0;
            for (r, row) in p.rows.iter().enumerate() {
                let expected = match *row {
                    Row::TiltNonNegative(k) => -plan.samples[k].tilt_angle_rad,
                    Row::TiltTerminal => plan.samples[impact_step - 1].tilt_angle_rad,
                    _ => continue,
                };
                let got = value(r);
                assert!(
                    (got - expected).abs() <= 1e-9 * expected.abs().max(1.0),
                    "impact {impact_step}, {row:?}: row value {got}, decoded tilt {expected}"
                );
                checked += 1;
            }
            // psi >= 0 before the impact sample and at it, psi <= 0 at it; an
            // impact at the first sample keeps only psi <= 0.
            let expected_rows = if impact_step == 1 { 1 } else { impact_step + 1 };
            assert_eq!(checked, expected_rows);
        }
    }
}
