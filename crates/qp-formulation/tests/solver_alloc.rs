//! The active-set solver allocates nothing per solve after `prepare`: a
//! counting global allocator counts the allocations made on this thread while
//! `solve` runs over a closed-loop MPC-like sequence, warm, cold and with
//! periodic refactorization.

#[path = "solver_mpc_like.rs"]
#[allow(clippy::duplicate_mod)]
mod mpc_like;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use omnimpc_qp_formulation::{ActiveSetSettings, ActiveSetSolver, QpSolver};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn note() {
    if COUNTING.with(|c| c.get()) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: every method forwards to the system allocator with the same
// arguments; the only addition is a relaxed counter increment.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations on this thread while `f` runs.
fn count<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (ALLOCATIONS.load(Ordering::Relaxed) - before, r)
}

#[test]
fn counter_sees_an_allocation() {
    let (n, v) = count(|| vec![1u8; 100]);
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
            let (allocations, result) = count(|| solver.solve(&qp));
            let info = result.unwrap();
            total_iterations += info.iterations;
            assert_eq!(allocations, 0, "{label}: solve allocated");
        }
        // the sequence does exercise the active set
        assert!(total_iterations > 0, "{label}");
    }
}
