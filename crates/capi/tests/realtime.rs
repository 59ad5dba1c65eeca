//! The real-time contract: after construction, `omnimpc_controller_step`
//! (including its error paths), `omnimpc_controller_set_velocity`,
//! `omnimpc_controller_set_trajectory`,
//! `omnimpc_controller_diagnostics` and `omnimpc_last_error` do not touch the
//! heap. Counted with `omnimpc-alloc-counter` (this thread's allocations only).

use std::ptr;

use omnimpc::*;
use omnimpc_alloc_counter::count_allocations;

omnimpc_alloc_counter::install!();

/// A controller on the defaults, the sensors of a robot standing still and
/// a command buffer.
fn standing_controller() -> (*mut OmnimpcController, OmnimpcSensors, OmnimpcCommands) {
    // SAFETY: defaults.
    let ctl = unsafe { omnimpc_controller_new(ptr::null(), ptr::null()) };
    assert!(!ctl.is_null());
    let sensors = OmnimpcSensors {
        imu_accelerometer_m_s2: [0.0, 0.0, 9.81],
        ..OmnimpcSensors::default()
    };
    (ctl, sensors, OmnimpcCommands::default())
}

#[test]
fn the_cycle_path_does_not_allocate() {
    let (ctl, mut sensors, mut out) = standing_controller();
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
    let ((), during) = count_allocations(|| {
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
        // (`sensors` carries the last cycle's timestamp, set by `step`.)
        let frame = sensors;
        // SAFETY: live handle, valid frame and output.
        let s = unsafe { omnimpc_controller_step(ctl, &frame, &mut out) };
        statuses[s as usize] += 1;
    });
    // SAFETY: live handle.
    unsafe { omnimpc_controller_free(ctl) };
    assert_eq!(statuses[OmnimpcStatus::SensorRejected as usize], 10);
    assert_eq!(statuses[OmnimpcStatus::InvalidArgument as usize], 1);
    assert_eq!(statuses[OmnimpcStatus::FrameRejected as usize], 1);
    assert_eq!(statuses[OmnimpcStatus::Ok as usize], 1 + 990 + 1000);
    assert_eq!(during, 0, "{during} heap allocations on the cycle path");
}

/// `omnimpc_controller_set_trajectory` of the first `len` samples.
fn set_trajectory(ctl: *mut OmnimpcController, v: &[[f64; 17]; 3], len: usize) -> OmnimpcStatus {
    // SAFETY: live handle, arrays of 17 doubles, no positions.
    unsafe {
        omnimpc_controller_set_trajectory(
            ctl,
            v[0].as_ptr(),
            v[1].as_ptr(),
            v[2].as_ptr(),
            ptr::null(),
            ptr::null(),
            len.min(17),
        )
    }
}

/// `omnimpc_controller_set_trajectory` every cycle (full and shortened
/// horizons, and its refusals: a NaN, a length beyond the horizon) with the
/// steps does not touch the heap.
#[test]
fn a_trajectory_every_cycle_does_not_allocate() {
    let (ctl, mut sensors, mut out) = standing_controller();
    let mut v = [[0.0; 17], [0.0; 17], [0.1; 17]];
    let mut statuses = [0_u32; 16];
    let mut cycles = |from: u64, to: u64, v: &mut [[f64; 17]; 3], statuses: &mut [u32; 16]| {
        for cycle in from..to {
            for (k, x) in v[0].iter_mut().enumerate() {
                *x = if (cycle / 100 + k as u64).is_multiple_of(3) {
                    0.3
                } else {
                    0.0
                };
            }
            let len = if cycle.is_multiple_of(2) { 16 } else { 5 };
            statuses[set_trajectory(ctl, v, len) as usize] += 1;
            sensors.timestamp_ns = cycle * 10_000_000;
            // SAFETY: live handle, valid frame and output.
            let s = unsafe { omnimpc_controller_step(ctl, &sensors, &mut out) };
            statuses[s as usize] += 1;
            sensors.wheel_speeds_rad_s = out.wheel_speed_targets_rad_s;
            sensors.leg_joint_positions_rad = out.leg_joint_targets_rad;
        }
    };
    cycles(1, 21, &mut v, &mut statuses);
    let ((), during) = count_allocations(|| {
        cycles(21, 521, &mut v, &mut statuses);
        v[2][3] = f64::NAN;
        for len in [16, 17] {
            statuses[set_trajectory(ctl, &v, len) as usize] += 1;
        }
    });
    // SAFETY: live handle.
    unsafe { omnimpc_controller_free(ctl) };
    assert_eq!(statuses[OmnimpcStatus::InvalidArgument as usize], 2);
    assert_eq!(statuses[OmnimpcStatus::Ok as usize], 2 * 520);
    assert_eq!(during, 0, "{during} heap allocations");
}

/// `omnimpc_controller_set_arm_offsets` every cycle (a gesture over the
/// horizon, shortened, none, and its refusals: a NaN, a length beyond the
/// horizon) with the steps does not touch the heap, and the offsets reach
/// the plan (the commands differ from those without).
#[test]
fn arm_offsets_every_cycle_do_not_allocate() {
    let (ctl, mut sensors, mut out) = standing_controller();
    let (plain, mut plain_sensors, mut plain_out) = standing_controller();
    let mut x = [0.0; 17];
    let y = [0.0; 17];
    let mut statuses = [0_u32; 16];
    let mut differ = false;
    let mut cycles = |from: u64, to: u64, x: &mut [f64; 17], statuses: &mut [u32; 16]| {
        for cycle in from..to {
            for (k, v) in x.iter_mut().enumerate() {
                let t = (cycle as f64) * 0.01 + (k + 1) as f64 * 0.1;
                *v = 0.04 * (1.0 - (std::f64::consts::PI * t).cos());
            }
            let len = [16, 5, 0][(cycle % 3) as usize];
            // SAFETY: live handle, arrays of 17 doubles.
            let s = unsafe { omnimpc_controller_set_arm_offsets(ctl, x.as_ptr(), y.as_ptr(), len) };
            statuses[s as usize] += 1;
            sensors.timestamp_ns = cycle * 10_000_000;
            plain_sensors.timestamp_ns = sensors.timestamp_ns;
            // SAFETY: live handle, valid frame and output.
            let s = unsafe { omnimpc_controller_step(ctl, &sensors, &mut out) };
            statuses[s as usize] += 1;
            // SAFETY: as above.
            let _ = unsafe { omnimpc_controller_step(plain, &plain_sensors, &mut plain_out) };
            differ |= out.leg_joint_targets_rad != plain_out.leg_joint_targets_rad;
            sensors.wheel_speeds_rad_s = out.wheel_speed_targets_rad_s;
            sensors.leg_joint_positions_rad = out.leg_joint_targets_rad;
            plain_sensors.wheel_speeds_rad_s = plain_out.wheel_speed_targets_rad_s;
            plain_sensors.leg_joint_positions_rad = plain_out.leg_joint_targets_rad;
        }
    };
    cycles(1, 22, &mut x, &mut statuses);
    let ((), during) = count_allocations(|| {
        cycles(22, 322, &mut x, &mut statuses);
        x[3] = f64::NAN;
        for len in [16, 17] {
            // SAFETY: live handle, arrays of 17 doubles.
            let s = unsafe { omnimpc_controller_set_arm_offsets(ctl, x.as_ptr(), y.as_ptr(), len) };
            statuses[s as usize] += 1;
        }
    });
    // SAFETY: live handles.
    unsafe {
        omnimpc_controller_free(ctl);
        omnimpc_controller_free(plain);
    }
    assert_eq!(statuses[OmnimpcStatus::InvalidArgument as usize], 2);
    assert_eq!(statuses[OmnimpcStatus::Ok as usize], 2 * 321);
    assert_eq!(during, 0, "{during} heap allocations");
    assert!(differ, "the offsets did not reach the commands");
}
