//! Setup shared by the formulation tests (each test crate uses a part of it).

#![allow(dead_code)]

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{
    ActiveSetSettings, ActiveSetSolver, DenseQp, MpcProblem, Plan, ProblemKind, QpSolver,
};
use omnimpc_supervisor::SendSolver;
use omnimpc_supervisor::scenario::{Scenario, run_scenario};

/// The balanced problem of the built-in Pepper on flat ground with the default
/// configuration: the model, the problem, a fresh active-set solver and an
/// empty plan.
pub fn balanced() -> (RobotModel, MpcProblem, ActiveSetSolver, Plan) {
    balanced_with(&MpcSettings::default())
}

/// [`balanced`] with `config`.
pub fn balanced_with(config: &MpcSettings) -> (RobotModel, MpcProblem, ActiveSetSolver, Plan) {
    let model = RobotModel::pepper().unwrap();
    let problem =
        MpcProblem::new(&model, config, ProblemKind::Balanced, model.flat_gravity()).unwrap();
    let plan = problem.new_plan();
    (model, problem, ActiveSetSolver::default(), plan)
}

/// One cycle: update `problem` from `state` and `reference`, prepare
/// `solver` when the constraints changed, solve and decode into `plan`.
pub fn solve_cycle(
    problem: &mut MpcProblem,
    solver: &mut ActiveSetSolver,
    state: &omnimpc_qp_formulation::MpcState,
    reference: &omnimpc_qp_formulation::Reference,
    plan: &mut Plan,
) {
    problem.update(state, reference).unwrap();
    if problem.constraints_changed() {
        solver.prepare(problem.qp()).unwrap();
    }
    solver.solve(problem.qp()).unwrap();
    problem.decode(solver.solution(), state, plan).unwrap();
}

// The random instances of the solver tests (splitmix64 `Rng`, `random_spd`).
#[path = "../../../qp/tests/common/mod.rs"]
mod solver;
#[allow(unused_imports)]
pub use solver::{Rng, max_abs_diff, random_spd, slack_solver};

/// The QP of every cycle of `scenario` at horizon `steps`, with its mode.
pub fn scenario_sequence(scenario: Scenario, steps: usize) -> Vec<(&'static str, DenseQp)> {
    let mut config = MpcSettings::default();
    config.horizon.steps = steps;
    let model = RobotModel::pepper().unwrap();
    let mut make = || -> SendSolver { Box::new(ActiveSetSolver::default()) };
    let mut qps = Vec::new();
    run_scenario(scenario, &model, &config, &mut make, &mut |c| {
        qps.push((c.kind.name(), c.qp.clone()))
    })
    .unwrap();
    qps
}

/// Solve `qps` warm with a solver of settings `a` and one of settings `b`
/// (one pair per mode), calling `update_constraints` when a mode's rows
/// change; every solve must give the same iteration count and a
/// bit-identical solution (or the same error). Returns the number of solves
/// compared.
pub fn compare_solvers(
    qps: &[(&'static str, DenseQp)],
    a: &ActiveSetSettings,
    b: &ActiveSetSettings,
    what: &str,
) -> usize {
    let mut pairs: Vec<(&str, ActiveSetSolver, ActiveSetSolver, DenseQp)> = Vec::new();
    for (cycle, (mode, qp)) in qps.iter().enumerate() {
        let slot = match pairs.iter().position(|p| p.0 == *mode) {
            Some(i) => {
                let p = &mut pairs[i];
                if p.3.constraints != qp.constraints {
                    p.1.update_constraints(qp).unwrap();
                    p.2.update_constraints(qp).unwrap();
                    p.3 = qp.clone();
                }
                i
            }
            None => {
                let mut on = ActiveSetSolver::new(a.clone()).unwrap();
                let mut off = ActiveSetSolver::new(b.clone()).unwrap();
                on.prepare(qp).unwrap();
                off.prepare(qp).unwrap();
                pairs.push((mode, on, off, qp.clone()));
                pairs.len() - 1
            }
        };
        let (_, on, off, _) = &mut pairs[slot];
        let a = on.solve(qp);
        let b = off.solve(qp);
        match (a, b) {
            (Ok(a), Ok(b)) => {
                assert_eq!(
                    a.iterations, b.iterations,
                    "{what} cycle {cycle} ({mode}): iterations"
                );
                for (j, (x, y)) in on.solution().iter().zip(off.solution()).enumerate() {
                    assert_eq!(
                        x.to_bits(),
                        y.to_bits(),
                        "{what} cycle {cycle} ({mode}): x[{j}] = {x} vs {y}"
                    );
                }
            }
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{what} cycle {cycle}"),
            (a, b) => panic!("{what} cycle {cycle} ({mode}): {a:?} vs {b:?}"),
        }
    }
    qps.len()
}
