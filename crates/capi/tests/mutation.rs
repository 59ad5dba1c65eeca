//! The C ABI under generated abuse: controllers created from mutated
//! configuration text, then streams of frames mixing plausible readings,
//! NaN, ±inf, huge values, subnormals and timestamp glitches (repeats, jumps
//! back and far forward), with velocity references of any float. Every status
//! is one the function documents, every error text readable, and every
//! command finite.

use std::ffi::{CStr, CString, c_char};
use std::ptr;

use omnimpc::*;
use proptest::prelude::*;

const PEPPER_TOML: &str = include_str!("../../../data/pepper.toml");
const PERIOD_NS: u64 = 10_000_000;

fn readable(p: *const c_char, what: &str) {
    assert!(!p.is_null(), "{what}: NULL error text");
    // SAFETY: the library returns NUL-terminated strings.
    let text = unsafe { CStr::from_ptr(p) }.to_string_lossy();
    assert!(!text.trim().is_empty(), "{what}: empty error text");
    assert!(!text.contains('\x1b'), "{what}: ANSI escape in {text:?}");
}

/// A value for one sensor reading: plausible, or one that breaks arithmetic.
fn reading() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -2.0..2.0f64,
        1 => prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(1e308),
            Just(-1e308),
            Just(5e-324),
            Just(-0.0),
        ],
        1 => any::<f64>(),
    ]
}

/// How a frame's timestamp follows the previous one.
#[derive(Clone, Copy, Debug)]
enum Clock {
    Period,
    Jitter(u64),
    Repeat,
    Back(u64),
    Forward(u64),
    Raw(u64),
}

fn clock() -> impl Strategy<Value = Clock> {
    prop_oneof![
        8 => Just(Clock::Period),
        2 => (0u64..5_000_000).prop_map(Clock::Jitter),
        1 => Just(Clock::Repeat),
        1 => (1u64..2_000_000_000_000).prop_map(Clock::Back),
        1 => (1u64..2_000_000_000_000).prop_map(Clock::Forward),
        1 => any::<u64>().prop_map(Clock::Raw),
    ]
}

#[derive(Clone, Debug)]
enum Call {
    Step(Clock, [f64; 12]),
    SetVelocity([f64; 3]),
}

fn call() -> impl Strategy<Value = Call> {
    prop_oneof![
        6 => (clock(), prop::array::uniform12(reading())).prop_map(|(c, v)| Call::Step(c, v)),
        1 => prop::array::uniform3(reading()).prop_map(Call::SetVelocity),
    ]
}

fn next_time(last: u64, clock: Clock) -> u64 {
    match clock {
        Clock::Period => last.saturating_add(PERIOD_NS),
        Clock::Jitter(j) => last.saturating_add(PERIOD_NS + j),
        Clock::Repeat => last,
        Clock::Back(d) => last.saturating_sub(d),
        Clock::Forward(d) => last.saturating_add(d),
        Clock::Raw(t) => t,
    }
}

fn frame(timestamp_ns: u64, v: &[f64; 12]) -> OmnimpcSensors {
    OmnimpcSensors {
        timestamp_ns,
        wheel_speeds_rad_s: [v[0], v[1], v[2]],
        leg_joint_positions_rad: [v[3] * 0.1, v[4] * 0.1, v[5] * 0.1],
        imu_accelerometer_m_s2: [v[6], v[7], 9.81 + v[8]],
        imu_gyroscope_rad_s: [v[9], v[10], v[11]],
    }
}

fn run(ctl: *mut OmnimpcController, calls: &[Call]) {
    let mut last = 1_000_000_000u64;
    for (k, c) in calls.iter().enumerate() {
        match c {
            Call::Step(clock, values) => {
                last = next_time(last, *clock);
                let sensors = frame(last, values);
                let mut out = OmnimpcCommands {
                    wheel_speed_targets_rad_s: [f64::NAN; 3],
                    leg_joint_targets_rad: [f64::NAN; 3],
                    ..OmnimpcCommands::default()
                };
                // SAFETY: live handle, valid frame and output.
                let status = unsafe { omnimpc_controller_step(ctl, &sensors, &mut out) };
                let what = format!("call {k}: step {sensors:?}");
                assert!(
                    matches!(
                        status,
                        OmnimpcStatus::Ok
                            | OmnimpcStatus::SensorRejected
                            | OmnimpcStatus::FrameRejected
                    ),
                    "{what}: status {status:?}"
                );
                assert!(out.is_finite(), "{what}: commands {out:?}");
                if status != OmnimpcStatus::Ok {
                    // SAFETY: live handle.
                    readable(unsafe { omnimpc_last_error(ctl) }, &what);
                }
            }
            Call::SetVelocity([vx, vy, wz]) => {
                // SAFETY: live handle.
                let status = unsafe { omnimpc_controller_set_velocity(ctl, *vx, *vy, *wz) };
                let finite = vx.is_finite() && vy.is_finite() && wz.is_finite();
                let what = format!("call {k}: set_velocity({vx}, {vy}, {wz})");
                match status {
                    OmnimpcStatus::Ok => assert!(finite, "{what}: accepted"),
                    // SAFETY: live handle.
                    OmnimpcStatus::InvalidArgument => {
                        readable(unsafe { omnimpc_last_error(ctl) }, &what)
                    }
                    other => panic!("{what}: status {other:?}"),
                }
            }
        }
    }
}

/// Creates a controller from `config` text; `None` (and a readable global
/// error) if the text is refused.
fn create(config: &str, what: &str) -> Option<*mut OmnimpcController> {
    let text = CString::new(config.replace('\0', "")).expect("NULs removed");
    let mut ctl = ptr::null_mut();
    // SAFETY: NUL-terminated text, valid out-pointer.
    let status = unsafe { omnimpc_controller_create(text.as_ptr(), ptr::null(), &mut ctl) };
    match status {
        OmnimpcStatus::Ok => {
            assert!(!ctl.is_null(), "{what}: OK with a NULL handle");
            Some(ctl)
        }
        OmnimpcStatus::InvalidConfig | OmnimpcStatus::InvalidUrdf => {
            assert!(ctl.is_null(), "{what}: {status:?} with a handle");
            readable(omnimpc_last_global_error(), what);
            None
        }
        other => panic!("{what}: create returned {other:?}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    #[test]
    fn any_frame_stream_gives_finite_commands_and_documented_statuses(
        calls in prop::collection::vec(call(), 1..120)
    ) {
        let ctl = create(PEPPER_TOML, "data/pepper.toml").expect("data/pepper.toml is valid");
        run(ctl, &calls);
        // SAFETY: live handle, not used afterwards.
        unsafe { omnimpc_controller_free(ctl) };
    }

    #[test]
    fn mutated_configuration_text_is_refused_or_drives_safely(
        edits in prop::collection::vec((any::<usize>(), any::<u8>(), any::<bool>()), 1..4),
        calls in prop::collection::vec(call(), 1..24)
    ) {
        let mut bytes = PEPPER_TOML.as_bytes().to_vec();
        for &(at, byte, insert) in &edits {
            let at = at % bytes.len();
            if insert { bytes.insert(at, byte) } else { bytes[at] ^= 1 << (byte % 8) }
        }
        let text = String::from_utf8_lossy(&bytes);
        if let Some(ctl) = create(&text, &format!("{edits:?}")) {
            run(ctl, &calls);
            // SAFETY: live handle, not used afterwards.
            unsafe { omnimpc_controller_free(ctl) };
        }
    }
}
