//! The three MPC problems of docs/math.md §7 as dense QPs.
//!
//! Decision vector: the jerks of every point mass along x and y of the
//! *horizon frame* (the ground frame rotated by the current base yaw, origin
//! at the current base mass) over the `N` steps, mass by mass, x then y
//! (`J_bx, J_by, J_cx, J_cy` for two masses, [`MpcProblem::jerk_index`]),
//! followed by the slack variables: `N` per-sample support slacks (CoP rows,
//! or `psi >= 0` rows in tilt recovery), one slack shared over the horizon for
//! each of the velocity polygon, acceleration polygon, wheel-speed rows and
//! body box, and in tilt recovery one for the terminal row `psi_N <= 0`.
//!
//! Cost `1/2 J'HJ + g'J` with every objective a weighted half square; slacks
//! cost `weights.slack / 2 s^2 + weights.slack_linear s` and are `>= 0`.
//! `H` and `C` are built by [`MpcProblem::new`]; [`MpcProblem::update`]
//! rewrites `g`, the bounds and `upper` from the state and reference without
//! allocating. The yaw is planned before the QP (the commanded yaw rate
//! integrated within the yaw rate and acceleration limits) and the rows that
//! live in the base frame are rotated by the planned yaw change of each
//! sample; `C` therefore changes when that plan changes by more than
//! `horizon.yaw_replan_tolerance_rad`: `update` then rebuilds `C` in place and
//! [`MpcProblem::constraints_changed`] tells the caller to `prepare` the
//! solver again. At a constant commanded yaw rate `C` is constant.
//!
//! Tilt recovery is one problem per planned impact sample (docs/math.md §8);
//! `omnimpc_supervisor::ImpactSearch` solves them and keeps the cheapest
//! feasible one.
//!
//! See `docs/formulation.md` for every objective and constraint.
//!
//! ```
//! use omnimpc_model::RobotModel;
//! use omnimpc_qp_formulation::{ClarabelSolver, MpcProblem, MpcSettings, MpcState, ProblemKind, QpSolver, Reference};
//! let model = RobotModel::pepper()?;
//! let config = MpcSettings::default();
//! let mut problem = MpcProblem::new(&model, &config, ProblemKind::Balanced, model.flat_gravity())?;
//! let state = MpcState::at_rest(&model, [0.0, 0.0], 0.0);
//! let reference = Reference { velocity_m_s: [0.3, 0.0], ..Reference::default() };
//! problem.update(&state, &reference)?;
//! let mut solver = ClarabelSolver::new(Default::default())?;
//! solver.prepare(problem.qp())?;
//! solver.solve(problem.qp())?;
//! let mut plan = problem.new_plan();
//! problem.decode(solver.solution(), &state, &mut plan)?;
//! assert!(plan.samples[15].masses[0].velocity_m_s[0] > 0.1);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod problem;
mod types;
mod wheel_forces;

pub use problem::MpcProblem;
pub use types::{
    FormulationError, MassState, MpcState, Plan, PlanSample, ProblemKind, Reference, SlackReport,
    TiltDisturbance, TiltState,
};
