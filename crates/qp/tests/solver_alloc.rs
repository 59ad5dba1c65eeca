//! The active-set solver allocates nothing per solve after `prepare`: the
//! counting allocator of `omnimpc-alloc-counter` counts the allocations made on
//! this thread while `solve` runs over a closed-loop MPC-like sequence, warm, cold and with
//! periodic refactorization.

#[path = "solver_mpc_like.rs"]
#[allow(clippy::duplicate_mod)]
mod mpc_like;

use omnimpc_alloc_counter::count_allocations;
use omnimpc_qp::{ActiveSetSettings, ActiveSetSolver, QpSolver};

omnimpc_alloc_counter::install!();

#[test]
fn counter_sees_an_allocation() {
    let (v, n) = count_allocations(|| vec![1u8; 100]);
    assert_eq!(v.len(), 100);
    assert!(n >= 1);
}

#[test]
fn solve_allocates_nothing_after_prepare() {
    let (mut qp, data) = mpc_like::closed_loop(20, 150).expect("closed loop");
    for (label, settings, cold) in [
        ("warm", ActiveSetSettings::default(), false),
        ("cold", ActiveSetSettings::default(), true),
        (
            "refactor every 3",
            ActiveSetSettings {
                refactor_interval: 3,
                ..ActiveSetSettings::default()
            },
            false,
        ),
    ] {
        let mut solver = ActiveSetSolver::new(settings).unwrap();
        solver.prepare(&qp).unwrap();
        let mut total_iterations = 0;
        for cycle in &data {
            mpc_like::load(&mut qp, cycle);
            if cold {
                solver.reset_warm_start();
            }
            let (result, allocations) = count_allocations(|| solver.solve(&qp));
            let info = result.unwrap();
            total_iterations += info.iterations;
            assert_eq!(allocations, 0, "{label}: solve allocated");
        }
        // the sequence does exercise the active set
        assert!(total_iterations > 0, "{label}");
    }
}
