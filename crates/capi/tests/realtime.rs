//! The real-time contract: after construction, `omnimpc_controller_step`
//! (including its error paths), `omnimpc_controller_set_velocity`,
//! `omnimpc_controller_diagnostics` and `omnimpc_last_error` do not touch the
//! heap. Counted with a global allocator that counts this thread's allocations.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ptr;

use omnimpc::*;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards to the system allocator; the counter is a const-initialised
// thread-local `Cell` that does not allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded contract.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, p: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: forwarded contract.
        unsafe { System.realloc(p, layout, new_size) }
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        // SAFETY: forwarded contract.
        unsafe { System.dealloc(p, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn the_cycle_path_does_not_allocate() {
    // SAFETY: defaults.
    let ctl = unsafe { omnimpc_controller_new(ptr::null(), ptr::null()) };
    assert!(!ctl.is_null());
    let mut sensors = OmnimpcSensors {
        imu_accelerometer_m_s2: [0.0, 0.0, 9.81],
        ..OmnimpcSensors::default()
    };
    let mut out = OmnimpcCommands::default();
    // SAFETY: zeroed bytes are a valid `OmnimpcDiagnostics`.
    let mut diagnostics: OmnimpcDiagnostics = unsafe { std::mem::zeroed() };
    let mut statuses = [0_u32; 16];
    let mut cycle = 0_u64;
    let mut step = |sensors: &mut OmnimpcSensors, out: &mut OmnimpcCommands, garbage: bool| {
        cycle += 1;
        sensors.timestamp_ns = cycle * 10_000_000;
        let mut frame = *sensors;
        if garbage {
            frame.imu_gyroscope_rad_s[(cycle % 3) as usize] = f64::NAN;
            frame.wheel_speeds_rad_s[0] = 1e300;
        }
        // SAFETY: live handle, valid frame and output.
        let s = unsafe { omnimpc_controller_step(ctl, &frame, out) };
        sensors.wheel_speeds_rad_s = out.wheel_speed_targets_rad_s;
        sensors.leg_joint_positions_rad = out.leg_joint_targets_rad;
        s
    };
    // Warm-up: the first cycles may fill lazily initialised state.
    for _ in 0..20 {
        assert_eq!(step(&mut sensors, &mut out, false), OmnimpcStatus::Ok);
    }
    let before = allocations();
    // SAFETY: live handle.
    let s = unsafe { omnimpc_controller_set_velocity(ctl, 0.2, 0.0, 0.1) };
    statuses[s as usize] += 1;
    for k in 0..1000 {
        let s = step(&mut sensors, &mut out, k % 100 == 50);
        statuses[s as usize] += 1;
        // SAFETY: live handle, valid output.
        let d = unsafe { omnimpc_controller_diagnostics(ctl, &mut diagnostics) };
        statuses[d as usize] += 1;
        // SAFETY: live handle.
        let _text = unsafe { omnimpc_last_error(ctl) };
    }
    // SAFETY: live handle; a non-finite argument is refused.
    let s = unsafe { omnimpc_controller_set_velocity(ctl, f64::NAN, 0.0, 0.0) };
    statuses[s as usize] += 1;
    // A repeated timestamp: the frame-rejected path.
    let mut frame = sensors;
    frame.timestamp_ns = cycle * 10_000_000;
    // SAFETY: live handle, valid frame and output.
    let s = unsafe { omnimpc_controller_step(ctl, &frame, &mut out) };
    statuses[s as usize] += 1;
    let during = allocations() - before;
    // SAFETY: live handle.
    unsafe { omnimpc_controller_free(ctl) };
    assert_eq!(statuses[OmnimpcStatus::SensorRejected as usize], 10);
    assert_eq!(statuses[OmnimpcStatus::InvalidArgument as usize], 1);
    assert_eq!(statuses[OmnimpcStatus::FrameRejected as usize], 1);
    assert_eq!(statuses[OmnimpcStatus::Ok as usize], 1 + 990 + 1000);
    assert_eq!(during, 0, "{during} heap allocations on the cycle path");
}
