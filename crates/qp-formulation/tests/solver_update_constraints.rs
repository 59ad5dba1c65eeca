//! `update_constraints` (new `C`, same `H`) keeps the warm start and gives the
//! same answer as a fresh `prepare`, on the balanced MPC while the planned yaw
//! rotates the CoP rows.

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{
    ActiveSetSolver, MpcProblem, MpcState, ProblemKind, QpSolver, Reference,
};

#[test]
fn warm_update_of_the_rows_matches_a_fresh_prepare() {
    let model = RobotModel::pepper().expect("model");
    let config = MpcSettings::default();
    let mut problem = MpcProblem::new(&model, &config, ProblemKind::Balanced, model.flat_gravity())
        .expect("problem");
    let mut warm = ActiveSetSolver::default();
    let mut plan = problem.new_plan();
    let mut state = MpcState::at_rest(&model, model.base_mass_position_m(), 0.0);
    let mut changes = 0;
    for k in 0..120 {
        // Drive forward, then start turning: the yaw plan changes for a while.
        let reference = Reference {
            velocity_m_s: [0.3, 0.0],
            yaw_rate_rad_s: if k < 40 { 0.0 } else { 0.8 },
            position_m: None,
        };
        problem.update(&state, &reference).expect("update");
        if k == 0 {
            warm.prepare(problem.qp()).expect("prepare");
        } else if problem.constraints_changed() {
            warm.update_constraints(problem.qp()).expect("update rows");
            changes += 1;
        }
        let warm_info = warm.solve(problem.qp()).expect("warm solve");
        let mut fresh = ActiveSetSolver::default();
        fresh.prepare(problem.qp()).expect("fresh prepare");
        let fresh_info = fresh.solve(problem.qp()).expect("fresh solve");
        let scale = fresh_info.objective.abs().max(1.0);
        assert!(
            (warm_info.objective - fresh_info.objective).abs() <= 1e-8 * scale,
            "cycle {k}: {} vs {}",
            warm_info.objective,
            fresh_info.objective
        );
        for (a, b) in warm.solution().iter().zip(fresh.solution()) {
            assert!((a - b).abs() < 1e-6, "cycle {k}: solution differs");
        }
        problem
            .decode(warm.solution(), &state, &mut plan)
            .expect("decode");
        state = plan.next_state.clone();
    }
    assert!(changes > 0, "the yaw plan never changed the rows");
}
