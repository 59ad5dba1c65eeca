//! Scripted closed-loop runs of the MPC problems on the reduced model itself:
//! every control cycle the problem of the current mode is updated and solved,
//! and the plan's state after one control period becomes the next state.
//! Used by `cargo xtask qp-export` and by the formulation tests.

use omnimpc_model::{RobotModel, gravity_on_slope};

use crate::formulation::{
    FormulationError, MpcProblem, MpcState, Plan, ProblemKind, RecoverySearch, Reference, TiltState,
};
use crate::qp::{DenseQp, QpSolveInfo, QpSolver};
use crate::settings::MpcSettings;

/// The scripted scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// Flat ground: accelerate to 0.5 m/s forward for 3 s, then stop (reference 0) for 2 s.
    Ramp,
    /// Flat ground: a velocity step to 2 m/s (beyond every limit) for 3 s.
    Infeasible,
    /// 5° slope descending towards +x: stand for 1.5 s, then 0.2 m/s uphill for 1.5 s.
    Slope,
    /// Tilted forward about the front edge (back wheel lifted) from
    /// `psi = 3°, psi' = 0.2 rad/s`: tilt recovery (impact-time search) until
    /// the tilt returns to 0, then landing until 2.5 s.
    Tilt,
}

impl Scenario {
    /// All scenarios.
    pub const ALL: [Scenario; 4] = [
        Scenario::Ramp,
        Scenario::Infeasible,
        Scenario::Slope,
        Scenario::Tilt,
    ];

    /// Command-line name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Ramp => "ramp",
            Self::Infeasible => "infeasible",
            Self::Slope => "slope",
            Self::Tilt => "tilt",
        }
    }

    /// From a command-line name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        match self {
            Self::Ramp => 5.0,
            Self::Infeasible | Self::Slope => 3.0,
            Self::Tilt => 2.5,
        }
    }

    /// Ground-frame gravity of the scenario.
    pub fn gravity(&self, model: &RobotModel) -> [f64; 3] {
        match self {
            Self::Slope => gravity_on_slope(model.gravity_m_s2, 5f64.to_radians(), 0.0),
            _ => model.flat_gravity(),
        }
    }

    /// The reference at time `t_s`.
    pub fn reference(&self, t_s: f64) -> Reference {
        let vx = match self {
            Self::Ramp if t_s < 3.0 => 0.5,
            Self::Infeasible => 2.0,
            Self::Slope if t_s >= 1.5 => -0.2,
            _ => 0.0,
        };
        Reference {
            velocity_m_s: [vx, 0.0],
            ..Reference::default()
        }
    }
}

/// Edge of the tilt scenario: the back wheel lifts (forward tilt).
pub const TILT_LIFTED_WHEEL: usize = 2;

/// Slack (rad) above which the scenario's recovery search counts a recovery as infeasible.
pub const RECOVERY_TOLERANCE_RAD: f64 = 1e-6;

/// What a cycle hands to the observer.
pub struct Cycle<'a> {
    /// Cycle index from 0.
    pub index: usize,
    /// Time at the start of the cycle, s.
    pub time_s: f64,
    /// The mode solved.
    pub kind: ProblemKind,
    /// The state the cycle started from.
    pub state: &'a MpcState,
    /// The reference.
    pub reference: &'a Reference,
    /// The QP solved.
    pub qp: &'a DenseQp,
    /// The solver's solution.
    pub solution: &'a [f64],
    /// The solver's report.
    pub info: QpSolveInfo,
    /// The decoded plan.
    pub plan: &'a Plan,
    /// The problem (for its layout).
    pub problem: &'a MpcProblem,
    /// Tilt recovery: whether the impact-time search found a feasible
    /// recovery (`false`: the least violating candidate is used). `None` in
    /// the other modes.
    pub recovery_feasible: Option<bool>,
}

/// Run `scenario`, calling `observe` after every cycle. The balanced and
/// landing problems get one solver each from `make_solver`; tilt recovery is
/// the impact-time search ([`RecoverySearch`], one solver per impact sample).
/// Returns the number of cycles. Any failure (update, solve, decode) stops
/// the run with its error, except an infeasible recovery, whose least
/// violating plan is used (and reported through `observe`).
pub fn run_scenario(
    scenario: Scenario,
    model: &RobotModel,
    config: &MpcSettings,
    make_solver: &mut dyn FnMut() -> Box<dyn QpSolver>,
    observe: &mut dyn FnMut(&Cycle<'_>),
) -> Result<usize, FormulationError> {
    let gravity = scenario.gravity(model);
    let mut balanced = MpcProblem::new(model, config, ProblemKind::Balanced, gravity)?;
    let mut landing = MpcProblem::new(model, config, ProblemKind::Landing, gravity)?;
    let mut balanced_solver = make_solver();
    let mut landing_solver = make_solver();
    let mut search = match scenario {
        Scenario::Tilt => Some(RecoverySearch::new(
            model,
            config,
            TILT_LIFTED_WHEEL,
            gravity,
            make_solver,
            RECOVERY_TOLERANCE_RAD,
        )?),
        _ => None,
    };
    let mut plan_balanced = balanced.new_plan();
    let mut plan_landing = landing.new_plan();
    let mut state = MpcState::at_rest(model, [0.0, 0.0], 0.0);
    state.gravity_m_s2 = gravity;
    let mut tilted = false;
    if scenario == Scenario::Tilt {
        state.tilt = Some(TiltState {
            lifted_wheel: TILT_LIFTED_WHEEL,
            angle_rad: 3f64.to_radians(),
            rate_rad_s: 0.2,
        });
        tilted = true;
    }
    let mut landed = false;
    let dt = config.horizon.control_period_s;
    let cycles = (scenario.duration_s() / dt).round() as usize;
    let mut prepared = [false; 2];
    for index in 0..cycles {
        let time_s = index as f64 * dt;
        let reference = scenario.reference(time_s);
        match (&mut search, tilted) {
            (Some(search), true) => {
                let mut feasible = true;
                let chosen = match search.solve(&state) {
                    Ok(i) => i,
                    Err(FormulationError::HorizonTooShort { .. }) => {
                        feasible = false;
                        (0..search.len())
                            .min_by(|&a, &b| {
                                let v = |i: usize| {
                                    search
                                        .plan(i)
                                        .map_or(f64::INFINITY, |p| p.slacks.terminal_tilt_rad)
                                };
                                v(a).total_cmp(&v(b))
                            })
                            .unwrap_or(0)
                    }
                    Err(e) => return Err(e),
                };
                let (Some(problem), Some(plan), Some(solution)) = (
                    search.problem(chosen),
                    search.plan(chosen),
                    search.solution(chosen),
                ) else {
                    return Err(FormulationError::InvalidInput {
                        field: "recovery search",
                        detail: format!("no candidate {chosen}"),
                    });
                };
                observe(&Cycle {
                    index,
                    time_s,
                    kind: problem.kind(),
                    state: &state,
                    reference: &reference,
                    qp: problem.qp(),
                    solution,
                    info: QpSolveInfo {
                        iterations: 0,
                        objective: search.objective(chosen),
                    },
                    plan,
                    problem,
                    recovery_feasible: Some(feasible),
                });
                state.clone_from(&plan.next_state);
            }
            _ => {
                let (problem, plan, solver, ready) = if landed {
                    (
                        &mut landing,
                        &mut plan_landing,
                        &mut landing_solver,
                        &mut prepared[1],
                    )
                } else {
                    (
                        &mut balanced,
                        &mut plan_balanced,
                        &mut balanced_solver,
                        &mut prepared[0],
                    )
                };
                problem.update(&state, &reference)?;
                if problem.constraints_changed() || !*ready {
                    solver.prepare(problem.qp())?;
                    *ready = true;
                }
                let info = solver.solve(problem.qp())?;
                problem.decode(solver.solution(), &state, plan)?;
                observe(&Cycle {
                    index,
                    time_s,
                    kind: problem.kind(),
                    state: &state,
                    reference: &reference,
                    qp: problem.qp(),
                    solution: solver.solution(),
                    info,
                    plan,
                    problem,
                    recovery_feasible: None,
                });
                state.clone_from(&plan.next_state);
            }
        }
        // the tilt scenario lands when the tilt returns to 0 (inelastic impact)
        if tilted && state.tilt.is_none_or(|t| t.angle_rad <= 0.0) {
            state.tilt = None;
            tilted = false;
            landed = true;
        }
    }
    Ok(cycles)
}
