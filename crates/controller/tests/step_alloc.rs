//! `Controller::step` allocates nothing after construction (counting allocator),
//! over a course with acceleration, turning (the yaw plan changes, so the
//! constraint matrix is rebuilt) and a stop, on the simulator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, Ordering};

use omnimpc_controller::{Config, Controller, Course};
use omnimpc_hw_interface::RobotDriver;
use omnimpc_sim::{PepperSim, SimSettings};

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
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
        if COUNTING.load(Ordering::Relaxed) {
            count_one();
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            count_one();
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_allocates_nothing_over_a_course() {
    let mut sim =
        PepperSim::from_urdf_str(omnimpc_model::PEPPER_URDF, "pepper", SimSettings::default())
            .expect("sim");
    let mut controller = Controller::new(Config::default()).expect("controller");
    let course = Course::standard();
    let mut per_cycle = Vec::with_capacity(1000);
    for k in 0..1000u32 {
        let t = f64::from(k) * 0.01;
        let r = course.reference_at(t);
        controller
            .set_velocity_reference(r[0], r[1], r[2])
            .expect("finite");
        let frame = sim.read_sensors().expect("sensors");
        ALLOCATIONS.store(0, Ordering::SeqCst);
        COUNTING.store(true, Ordering::SeqCst);
        let commands = controller.step(&frame);
        COUNTING.store(false, Ordering::SeqCst);
        per_cycle.push(ALLOCATIONS.load(Ordering::SeqCst));
        sim.write_commands(&commands).expect("step");
    }
    let allocating: Vec<(usize, usize)> = per_cycle
        .iter()
        .copied()
        .enumerate()
        .filter(|&(_, n)| n > 0)
        .collect();
    assert!(
        allocating.is_empty(),
        "cycles that allocated (cycle, count): {allocating:?}"
    );
}
