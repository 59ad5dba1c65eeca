//! `update_constraints` (new `C` after a yaw replan: rows copied, runs,
//! masks, blocks rebuilt, working set refactored) allocates nothing after
//! `prepare`, and neither does the warm solve after it: the balanced MPC
//! while the planned yaw rotates the CoP rows, under the counting allocator.

use omnimpc_alloc_counter::count_allocations;
use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{
    ActiveSetSolver, MpcProblem, MpcState, ProblemKind, QpSolver, Reference,
};

omnimpc_alloc_counter::install!();

#[test]
fn update_constraints_allocates_nothing_after_prepare() {
    let model = RobotModel::pepper().expect("model");
    let config = MpcSettings::default();
    let mut problem = MpcProblem::new(&model, &config, ProblemKind::Balanced, model.flat_gravity())
        .expect("problem");
    let mut solver = ActiveSetSolver::default();
    let mut plan = problem.new_plan();
    let mut state = MpcState::at_rest(&model, model.base_mass_position_m(), 0.0);
    let mut changes = 0;
    for k in 0..100 {
        let reference = Reference {
            velocity_m_s: [0.3, 0.0],
            yaw_rate_rad_s: if k < 30 { 0.0 } else { 0.8 },
            position_m: None,
        };
        // a replan turns the rows in place
        let (result, allocations) = count_allocations(|| problem.update(&state, &reference));
        result.expect("update");
        if k > 0 {
            assert_eq!(allocations, 0, "cycle {k}: update allocated");
        }
        if k == 0 {
            solver.prepare(problem.qp()).expect("prepare");
        } else if problem.constraints_changed() {
            // the path the controller takes: the values only when the
            // pattern of `C` is unchanged
            let (result, allocations) = count_allocations(|| {
                if problem.constraint_pattern_changed() {
                    solver.update_constraints(problem.qp())
                } else if let Some(turn) = problem.row_turn() {
                    // the rows from the turn's bases
                    solver.update_turned_rows(problem.qp(), turn)
                } else {
                    solver.update_constraint_values(problem.qp())
                }
            });
            result.expect("update rows");
            assert_eq!(allocations, 0, "cycle {k}: updating the rows allocated");
            changes += 1;
        }
        let (result, allocations) = count_allocations(|| solver.solve(problem.qp()));
        result.expect("solve");
        if k > 0 {
            assert_eq!(allocations, 0, "cycle {k}: solve allocated");
        }
        problem
            .decode(solver.solution(), &state, &mut plan)
            .expect("decode");
        state = plan.next_state.clone();
    }
    assert!(changes > 0, "the yaw plan never changed the rows");
}
