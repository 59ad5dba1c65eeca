//! Clock faults through the C ABI: a timestamp glitch forward (+10 s and
//! +1000 s), a backwards jump, a driver restart (time back near 0, then
//! regular) and `omnimpc_controller_reset`. Each fault is followed by nominal
//! control within a documented number of cycles (docs/observer.md, "Time
//! faults"): status OK, fallback nominal, and the wheel commands within
//! `TOLERANCE_RAD_S` of an undisturbed run's at the same cycle.

use std::ptr;

use omnimpc::*;

const PERIOD_NS: u64 = 10_000_000;
/// Frames before the fault (the sequence: 100 ordinary frames).
const BEFORE: usize = 100;
/// Frames after it (the 299 ordinary frames).
const AFTER: usize = 299;
/// How close the resumed wheel commands are to the undisturbed run's, rad/s.
const TOLERANCE_RAD_S: f64 = 0.02;
/// Cycles after the faulty frame within which control is nominal again (status
/// OK and fallback nominal from then on): a glitch costs its own frame only; a
/// restart costs `observer.resync_regular_frames` (3) rejected frames, the 4th
/// re-initialises.
const RESUME_GLITCH: usize = 1;
/// See [`RESUME_GLITCH`].
const RESUME_RESTART: usize = 3;
/// Cycles after the faulty frame within which the wheel commands are within
/// `TOLERANCE_RAD_S` of the undisturbed run's (and stay so).
const SETTLE_CYCLES: usize = 10;

/// One step's outcome.
#[derive(Clone, Copy, Debug)]
struct Step {
    status: OmnimpcStatus,
    commands: OmnimpcCommands,
    diagnostics: OmnimpcDiagnostics,
}

/// A handle in the crude closed loop of the C example (the commands come back
/// as the measurements), tracking 0.2 m/s forward; `stamp(k)` gives frame
/// `k`'s timestamp (frames 1, 2, ...).
fn run(frames: usize, stamp: impl Fn(usize) -> u64, reset_at: Option<usize>) -> Vec<Step> {
    // SAFETY: NULL texts are the documented defaults.
    let ctl = unsafe { omnimpc_controller_new(ptr::null(), ptr::null()) };
    assert!(!ctl.is_null());
    // SAFETY: live handle.
    assert_eq!(
        unsafe { omnimpc_controller_set_velocity(ctl, 0.2, 0.0, 0.0) },
        OmnimpcStatus::Ok
    );
    let mut sensors = OmnimpcSensors {
        imu_accelerometer_m_s2: [0.0, 0.0, 9.81],
        ..OmnimpcSensors::default()
    };
    let mut steps = Vec::with_capacity(frames);
    for k in 1..=frames {
        if reset_at == Some(k) {
            // SAFETY: live handle.
            assert_eq!(unsafe { omnimpc_controller_reset(ctl) }, OmnimpcStatus::Ok);
        }
        sensors.timestamp_ns = stamp(k);
        let mut commands = OmnimpcCommands::default();
        // SAFETY: live handle, valid frame and output.
        let status = unsafe { omnimpc_controller_step(ctl, &sensors, &mut commands) };
        // SAFETY: zeroed bytes are a valid `OmnimpcDiagnostics`; overwritten.
        let mut diagnostics: OmnimpcDiagnostics = unsafe { std::mem::zeroed() };
        // SAFETY: live handle, valid output.
        unsafe { omnimpc_controller_diagnostics(ctl, &mut diagnostics) };
        assert!(commands.is_finite(), "frame {k}: {commands:?}");
        sensors.wheel_speeds_rad_s = commands.wheel_speed_targets_rad_s;
        sensors.leg_joint_positions_rad = commands.leg_joint_targets_rad;
        steps.push(Step {
            status,
            commands,
            diagnostics,
        });
    }
    // SAFETY: live handle, not used afterwards.
    unsafe { omnimpc_controller_free(ctl) };
    steps
}

fn regular(k: usize) -> u64 {
    k as u64 * PERIOD_NS
}

fn max_wheel_difference(a: &Step, b: &Step) -> f64 {
    (0..3)
        .map(|i| {
            (a.commands.wheel_speed_targets_rad_s[i] - b.commands.wheel_speed_targets_rad_s[i])
                .abs()
        })
        .fold(0.0, f64::max)
}

/// Checks `faulty` against the undisturbed run from the faulty frame
/// (`BEFORE + 1`, index `BEFORE`): nominal from `resume` cycles after it on,
/// commands within the tolerance from `SETTLE_CYCLES` on. Returns (cycles to
/// nominal, cycles to the tolerance).
fn check_recovery(name: &str, faulty: &[Step], resume: usize) -> (usize, usize) {
    let reference = run(faulty.len(), regular, None);
    assert!(
        reference
            .iter()
            .skip(1)
            .all(|s| s.status == OmnimpcStatus::Ok)
    );
    let fault = BEFORE;
    for s in &faulty[..fault] {
        assert_eq!(s.status, OmnimpcStatus::Ok, "{name}: before the fault");
    }
    let nominal_from = (fault..faulty.len())
        .rev()
        .take_while(|&i| {
            faulty[i].status == OmnimpcStatus::Ok
                && faulty[i].diagnostics.fallback == OmnimpcFallback::Nominal
        })
        .last()
        .expect("nominal at the end");
    let close_from = (fault..faulty.len())
        .rev()
        .take_while(|&i| max_wheel_difference(&faulty[i], &reference[i]) <= TOLERANCE_RAD_S)
        .last()
        .expect("close at the end");
    let (to_nominal, to_close) = (nominal_from - fault, close_from - fault);
    eprintln!(
        "{name}: nominal after {to_nominal} cycles, commands within {TOLERANCE_RAD_S} rad/s after {to_close}"
    );
    assert!(
        to_nominal <= resume,
        "{name}: nominal only after {to_nominal} cycles"
    );
    assert!(
        to_close <= SETTLE_CYCLES,
        "{name}: close only after {to_close} cycles"
    );
    // No jump in the wheel commands while it recovers: per cycle at most what
    // the undisturbed run's start from rest needs.
    let start_step = (1..BEFORE)
        .map(|i| max_wheel_difference(&reference[i], &reference[i - 1]))
        .fold(0.0, f64::max);
    let worst = (fault..faulty.len())
        .map(|i| max_wheel_difference(&faulty[i], &faulty[i - 1]))
        .fold(0.0, f64::max);
    assert!(
        worst <= start_step + 1e-9,
        "{name}: a step of {worst} rad/s (start {start_step})"
    );
    (to_nominal, to_close)
}

fn glitch(offset_ns: u64) -> impl Fn(usize) -> u64 {
    move |k| {
        if k == BEFORE + 1 {
            regular(k) + offset_ns
        } else {
            regular(k)
        }
    }
}

#[test]
fn a_frame_ten_seconds_ahead_is_rejected_and_control_goes_on() {
    let steps = run(BEFORE + 1 + AFTER, glitch(10_000_000_000), None);
    let glitched = &steps[BEFORE];
    assert_eq!(glitched.status, OmnimpcStatus::FrameRejected);
    assert_eq!(glitched.diagnostics.frame_time, OmnimpcFrameTime::Jump);
    assert_eq!(glitched.diagnostics.fault, OmnimpcFault::ObserverRejected);
    assert_eq!(glitched.diagnostics.fallback, OmnimpcFallback::Holding);
    assert_eq!(
        steps[BEFORE + 1].diagnostics.frame_time,
        OmnimpcFrameTime::Regular
    );
    check_recovery("+10 s", &steps, RESUME_GLITCH);
}

#[test]
fn a_frame_a_thousand_seconds_ahead_too() {
    let steps = run(BEFORE + 1 + AFTER, glitch(1_000_000_000_000), None);
    assert_eq!(steps[BEFORE].diagnostics.frame_time, OmnimpcFrameTime::Jump);
    check_recovery("+1000 s", &steps, RESUME_GLITCH);
}

#[test]
fn a_frame_from_the_past_is_rejected_and_control_goes_on() {
    let back = |k: usize| {
        if k == BEFORE + 1 {
            regular(k) - 500_000_000
        } else {
            regular(k)
        }
    };
    let steps = run(BEFORE + 1 + AFTER, back, None);
    assert_eq!(steps[BEFORE].status, OmnimpcStatus::FrameRejected);
    assert_eq!(
        steps[BEFORE].diagnostics.frame_time,
        OmnimpcFrameTime::Backwards
    );
    check_recovery("-0.5 s", &steps, RESUME_GLITCH);
}

#[test]
fn a_driver_restart_is_followed_after_the_regular_frames() {
    // From frame BEFORE + 1 on the clock restarts near 0 (3 ms) and advances regularly.
    let restart = |k: usize| {
        if k <= BEFORE {
            regular(k)
        } else {
            3_000_000 + regular(k - BEFORE - 1)
        }
    };
    let steps = run(BEFORE + 1 + AFTER, restart, None);
    for s in &steps[BEFORE..BEFORE + 3] {
        assert_eq!(s.status, OmnimpcStatus::FrameRejected);
        assert_eq!(s.diagnostics.frame_time, OmnimpcFrameTime::Backwards);
    }
    assert_eq!(steps[BEFORE + 2].diagnostics.rejected_frames, 3);
    let resync = &steps[BEFORE + 3];
    assert_eq!(resync.status, OmnimpcStatus::Ok);
    assert_eq!(
        resync.diagnostics.frame_time,
        OmnimpcFrameTime::ResyncTimeline
    );
    assert_eq!(resync.diagnostics.rejected_frames, 0);
    check_recovery("restart", &steps, RESUME_RESTART);
}

#[test]
fn a_clock_stepped_back_for_good_is_followed_too() {
    let stepped = |k: usize| {
        if k <= BEFORE {
            regular(k)
        } else {
            regular(k) - 600_000_000
        }
    };
    let steps = run(BEFORE + 1 + AFTER, stepped, None);
    check_recovery("stepped back 0.6 s", &steps, RESUME_RESTART);
}

#[test]
fn reset_lets_the_next_frame_start_afresh_at_any_time() {
    // The clock restarts at 0 and the caller resets: no frame is rejected.
    let restart = |k: usize| {
        if k <= BEFORE {
            regular(k)
        } else {
            regular(k - BEFORE)
        }
    };
    let steps = run(BEFORE + 1 + AFTER, restart, Some(BEFORE + 1));
    assert!(steps.iter().all(|s| s.status == OmnimpcStatus::Ok));
    assert_eq!(
        steps[BEFORE].diagnostics.frame_time,
        OmnimpcFrameTime::First
    );
    // SAFETY: a NULL handle is the documented NULL_POINTER case.
    assert_eq!(
        unsafe { omnimpc_controller_reset(ptr::null_mut()) },
        OmnimpcStatus::NullPointer
    );
}

#[test]
fn the_header_check_functions_describe_this_library() {
    assert_eq!(omnimpc_abi_version(), OMNIMPC_ABI_VERSION);
    assert_eq!(omnimpc_sizeof_sensors(), size_of::<OmnimpcSensors>());
    assert_eq!(omnimpc_sizeof_commands(), size_of::<OmnimpcCommands>());
    assert_eq!(
        omnimpc_sizeof_diagnostics(),
        size_of::<OmnimpcDiagnostics>()
    );
    // SAFETY: a static NUL-terminated string.
    let version = unsafe { std::ffi::CStr::from_ptr(omnimpc_version()) };
    assert_eq!(version.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
    assert!(omnimpc_abi_compatible(
        OMNIMPC_ABI_VERSION,
        size_of::<OmnimpcSensors>(),
        size_of::<OmnimpcCommands>(),
        size_of::<OmnimpcDiagnostics>()
    ));
    assert!(!omnimpc_abi_compatible(
        OMNIMPC_ABI_VERSION,
        size_of::<OmnimpcSensors>(),
        size_of::<OmnimpcCommands>(),
        size_of::<OmnimpcDiagnostics>() - 8
    ));
    // SAFETY: a NUL-terminated thread-local string.
    let e = unsafe { std::ffi::CStr::from_ptr(omnimpc_last_global_error()) };
    assert!(
        e.to_str().unwrap().contains("sizeof(OmnimpcDiagnostics)"),
        "{e:?}"
    );
}
