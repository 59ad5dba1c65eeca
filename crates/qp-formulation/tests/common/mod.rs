//! Setup shared by the formulation tests (each test crate uses a part of it).

#![allow(dead_code)]

use omnimpc_model::{ControllerConfig, RobotModel};
use omnimpc_qp_formulation::{ActiveSetSolver, MpcProblem, Plan, ProblemKind};

/// The balanced problem of the built-in Pepper on flat ground with the default
/// configuration: the model, the problem, a fresh active-set solver and an
/// empty plan.
pub fn balanced() -> (RobotModel, MpcProblem, ActiveSetSolver, Plan) {
    balanced_with(&ControllerConfig::default())
}

/// [`balanced`] with `config`.
pub fn balanced_with(config: &ControllerConfig) -> (RobotModel, MpcProblem, ActiveSetSolver, Plan) {
    let model = RobotModel::pepper().unwrap();
    let problem =
        MpcProblem::new(&model, config, ProblemKind::Balanced, model.flat_gravity()).unwrap();
    let plan = problem.new_plan();
    (model, problem, ActiveSetSolver::default(), plan)
}
