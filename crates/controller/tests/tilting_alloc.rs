//! `Controller::step` allocates nothing in the tilting and landing modes
//! either, with the exhaustive impact search on its thread pool. The counter
//! here counts the allocations of *every* thread while a step runs (the
//! search's workers solve inside `step`), so this file holds a single test:
//! no other test thread runs while it counts.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use omnimpc_controller::{Config, Controller, StdClock};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_sim::{PepperSim, Push, SimSettings};
use omnimpc_supervisor::RecoveryStrategy;

struct AllThreads;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: defers to the system allocator; only counts.
unsafe impl GlobalAlloc for AllThreads {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: AllThreads = AllThreads;

#[test]
fn step_allocates_nothing_while_tilting_and_landing_on_any_thread() {
    let settings = SimSettings {
        pushes: vec![Push {
            force_n: 60.0,
            duration_s: 0.2,
            height_m: 0.9,
            direction_deg: 0.0,
            start_s: 0.5,
            ramp_s: 0.0,
        }],
        ..SimSettings::default()
    };
    let mut sim =
        PepperSim::from_urdf_str(omnimpc_model::PEPPER_URDF, "pepper", settings).expect("sim");
    let mut config = Config::default();
    config.supervisor.strategy = RecoveryStrategy::Unified;
    config.supervisor.threads = 2;
    let mut controller = Controller::new(config).expect("controller");
    // The real clock: the tilting cycles' search runs against its deadline
    // (and skips candidates when the budget is spent) without allocating.
    controller.set_clock(std::sync::Arc::new(StdClock::new()));
    let mut allocating = Vec::new();
    let mut modes_seen = Vec::new();
    for k in 0..300u32 {
        let frame = sim.read_sensors().expect("sensors");
        ALLOCATIONS.store(0, Ordering::SeqCst);
        COUNTING.store(true, Ordering::SeqCst);
        let commands = controller.step(&frame);
        COUNTING.store(false, Ordering::SeqCst);
        let n = ALLOCATIONS.load(Ordering::SeqCst);
        let mode = controller.diagnostics().mode_name();
        if n > 0 {
            allocating.push((k, mode, n));
        }
        if !modes_seen.contains(&mode) {
            modes_seen.push(mode);
        }
        sim.write_commands(&commands).expect("step");
    }
    // the run must have exercised the recovery modes
    assert!(
        modes_seen.contains(&"tilting") && modes_seen.contains(&"landing"),
        "modes visited: {modes_seen:?}"
    );
    assert!(
        allocating.is_empty(),
        "cycles that allocated (cycle, mode, count): {allocating:?}"
    );
}
