//! The per-cycle path of the balanced problem (update, active-set solve,
//! decode) allocates nothing once constructed and prepared.

mod common;

use common::balanced;
use omnimpc_alloc_counter::count_allocations;
use omnimpc_qp_formulation::{MpcState, QpSolver, Reference};

omnimpc_alloc_counter::install!();

#[test]
fn balanced_update_solve_decode_allocates_nothing() {
    let (model, mut problem, mut solver, mut plan) = balanced();
    let mut state = MpcState::at_rest(&model, [0.0, 0.0], 0.3);
    let reference = Reference {
        velocity_m_s: [0.4, 0.1],
        ..Reference::default()
    };
    problem.update(&state, &reference).unwrap();
    solver.prepare(problem.qp()).unwrap();
    let mut counted = 0;
    let mut cycles = 0;
    for cycle in 0..200 {
        let ((), allocations) = count_allocations(|| {
            problem.update(&state, &reference).unwrap();
            assert!(
                !problem.constraints_changed(),
                "cycle {cycle}: constant yaw plan must keep C"
            );
            solver.solve(problem.qp()).unwrap();
            problem
                .decode(solver.solution(), &state, &mut plan)
                .unwrap();
            // (a derived `clone_from` allocates: copy the fields)
            state.masses.copy_from_slice(&plan.next_state.masses);
            state.yaw_rad = plan.next_state.yaw_rad;
            state.yaw_rate_rad_s = plan.next_state.yaw_rate_rad_s;
        });
        if cycle >= 5 {
            counted += allocations;
            cycles += 1;
        }
    }
    assert_eq!(counted, 0, "{counted} allocations in {cycles} cycles");
    // the robot did move: the loop is not trivial
    assert!(state.masses[0].velocity_m_s[0].hypot(state.masses[0].velocity_m_s[1]) > 0.3);
}
