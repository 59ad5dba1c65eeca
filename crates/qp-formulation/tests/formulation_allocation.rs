//! The per-cycle path of the balanced problem (update, active-set solve,
//! decode) allocates nothing once constructed and prepared.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::Ordering;

use omnimpc_model::{ControllerConfig, RobotModel};
use omnimpc_qp_formulation::{
    ActiveSetSolver, MpcProblem, MpcState, ProblemKind, QpSolver, Reference,
};

struct Counting;

thread_local! {
    static THREAD_ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// Count an allocation for the calling thread only: the test harness's own
/// threads must not make a measurement flaky.
fn count_one() {
    let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

/// The calling thread's allocation count, read and reset like an atomic.
struct ThreadAllocations;

impl ThreadAllocations {
    fn load(&self, _: Ordering) -> usize {
        THREAD_ALLOCATIONS.with(std::cell::Cell::get)
    }
    #[allow(dead_code)]
    fn store(&self, value: usize, _: Ordering) {
        THREAD_ALLOCATIONS.with(|c| c.set(value));
    }
}

static ALLOCATIONS: ThreadAllocations = ThreadAllocations;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn balanced_update_solve_decode_allocates_nothing() {
    let model = RobotModel::pepper().unwrap();
    let config = ControllerConfig::default();
    let mut problem =
        MpcProblem::new(&model, &config, ProblemKind::Balanced, model.flat_gravity()).unwrap();
    let mut solver = ActiveSetSolver::default();
    let mut plan = problem.new_plan();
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
        let before = ALLOCATIONS.load(Ordering::Relaxed);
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
        let after = ALLOCATIONS.load(Ordering::Relaxed);
        if cycle >= 5 {
            counted += after - before;
            cycles += 1;
        }
    }
    assert_eq!(counted, 0, "{counted} allocations in {cycles} cycles");
    // the robot did move: the loop is not trivial
    assert!(state.masses[0].velocity_m_s[0].hypot(state.masses[0].velocity_m_s[1]) > 0.3);
}
