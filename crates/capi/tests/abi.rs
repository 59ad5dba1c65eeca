//! The controller driven through the exported `extern "C"` functions, the way
//! a C caller uses them: a healthy closed loop, NULL pointers, garbage
//! sensors, bad timestamps, bad configuration and URDF text.

use std::ffi::{CStr, CString, c_char};
use std::ptr;

use omnimpc::*;

const PERIOD_NS: u64 = 10_000_000;

fn text(p: *const c_char) -> String {
    assert!(!p.is_null(), "an error text pointer is NULL");
    // SAFETY: the library returns NUL-terminated strings.
    unsafe { CStr::from_ptr(p) }.to_str().unwrap().to_owned()
}

fn last_error(ctl: *const OmnimpcController) -> String {
    // SAFETY: `ctl` is NULL or live.
    text(unsafe { omnimpc_last_error(ctl) })
}

fn global_error() -> String {
    text(omnimpc_last_global_error())
}

fn at_rest(cycle: u64) -> OmnimpcSensors {
    OmnimpcSensors {
        timestamp_ns: cycle * PERIOD_NS,
        imu_accelerometer_m_s2: [0.0, 0.0, 9.81],
        ..OmnimpcSensors::default()
    }
}

/// A handle and the crude closed loop of the C example: the commanded wheel
/// speeds and joint targets come back as the measurements.
struct Loop {
    ctl: *mut OmnimpcController,
    sensors: OmnimpcSensors,
    cycle: u64,
}

impl Loop {
    fn new() -> Self {
        // SAFETY: NULL texts are the documented defaults.
        let ctl = unsafe { omnimpc_controller_new(ptr::null(), ptr::null()) };
        assert!(!ctl.is_null(), "new(NULL, NULL) failed: {}", global_error());
        Self {
            ctl,
            sensors: at_rest(0),
            cycle: 0,
        }
    }

    /// One cycle with `tamper` applied to the fed-back frame (only this cycle).
    fn step_with(
        &mut self,
        tamper: impl FnOnce(&mut OmnimpcSensors),
    ) -> (OmnimpcStatus, OmnimpcCommands) {
        self.cycle += 1;
        self.sensors.timestamp_ns = self.cycle * PERIOD_NS;
        let mut frame = self.sensors;
        tamper(&mut frame);
        let mut out = OmnimpcCommands::default();
        // SAFETY: live handle, valid frame and output.
        let status = unsafe { omnimpc_controller_step(self.ctl, &frame, &mut out) };
        self.sensors.wheel_speeds_rad_s = out.wheel_speed_targets_rad_s;
        self.sensors.leg_joint_positions_rad = out.leg_joint_targets_rad;
        (status, out)
    }

    fn step(&mut self) -> (OmnimpcStatus, OmnimpcCommands) {
        self.step_with(|_| {})
    }

    fn diagnostics(&self) -> OmnimpcDiagnostics {
        // SAFETY: zeroed bytes are a valid `OmnimpcDiagnostics` (integers,
        // doubles, bools and enums whose 0 is a variant); it is overwritten.
        let mut d: OmnimpcDiagnostics = unsafe { std::mem::zeroed() };
        // SAFETY: live handle, valid output.
        assert_eq!(
            unsafe { omnimpc_controller_diagnostics(self.ctl, &mut d) },
            OmnimpcStatus::Ok
        );
        d
    }
}

impl Drop for Loop {
    fn drop(&mut self) {
        // SAFETY: live handle, not used afterwards.
        unsafe { omnimpc_controller_free(self.ctl) };
    }
}

fn assert_finite(c: &OmnimpcCommands, what: &str) {
    assert!(
        c.wheel_speed_targets_rad_s
            .iter()
            .chain(&c.leg_joint_targets_rad)
            .all(|v| v.is_finite()),
        "{what}: non-finite command {c:?}"
    );
}

#[test]
fn a_thousand_cycles_track_the_reference_without_an_error() {
    let mut l = Loop::new();
    let before = l.diagnostics();
    assert_eq!(before.mode, OmnimpcMode::None);
    // SAFETY: live handle.
    assert_eq!(
        unsafe { omnimpc_controller_set_velocity(l.ctl, 0.2, 0.0, 0.0) },
        OmnimpcStatus::Ok
    );
    let mut max_iterations = 0;
    for k in 1..=1000 {
        let (status, out) = l.step();
        max_iterations = max_iterations.max(l.diagnostics().qp_iterations);
        assert_eq!(
            status,
            OmnimpcStatus::Ok,
            "cycle {k}: {}",
            last_error(l.ctl)
        );
        assert_finite(&out, &format!("cycle {k}"));
        assert_eq!(out.timestamp_ns, k * PERIOD_NS);
        assert_eq!(last_error(l.ctl), "");
    }
    let d = l.diagnostics();
    assert_eq!(d.timestamp_ns, 1000 * PERIOD_NS);
    assert_eq!(d.mode, OmnimpcMode::Balanced);
    assert_eq!(d.fault, OmnimpcFault::None);
    assert_eq!(d.fallback, OmnimpcFallback::Nominal);
    assert!(!d.sensor_rejected);
    assert_eq!(d.tilt_lifted_wheel, -1);
    // The warm-started solver may need no iteration at steady state, but the
    // start from rest does.
    assert!(max_iterations > 0);
    assert!(
        d.qp_time_us > 0.0,
        "the ABI injects a monotonic clock: {}",
        d.qp_time_us
    );
    // After 10 s the base tracks the 0.2 m/s forward reference.
    assert!(
        (d.commanded_vx_m_s - 0.2).abs() < 0.02,
        "commanded vx {}",
        d.commanded_vx_m_s
    );
    assert!(
        d.commanded_vy_m_s.abs() < 0.02,
        "commanded vy {}",
        d.commanded_vy_m_s
    );
    assert!(
        d.commanded_wz_rad_s.abs() < 0.02,
        "commanded wz {}",
        d.commanded_wz_rad_s
    );
}

#[test]
fn null_pointers_give_the_null_pointer_status_and_touch_nothing() {
    let mut l = Loop::new();
    for _ in 0..5 {
        assert_eq!(l.step().0, OmnimpcStatus::Ok);
    }
    let frame = at_rest(100);
    let sentinel = OmnimpcCommands {
        timestamp_ns: 77,
        wheel_speed_targets_rad_s: [123.0; 3],
        leg_joint_targets_rad: [456.0; 3],
    };

    // create: `out` NULL.
    // SAFETY: NULL texts are the defaults; NULL `out` is checked.
    let s = unsafe { omnimpc_controller_create(ptr::null(), ptr::null(), ptr::null_mut()) };
    assert_eq!(s, OmnimpcStatus::NullPointer);
    assert!(global_error().contains("`out`"), "{}", global_error());

    // set_velocity: `ctl` NULL.
    // SAFETY: NULL is checked.
    let s = unsafe { omnimpc_controller_set_velocity(ptr::null_mut(), 0.1, 0.0, 0.0) };
    assert_eq!(s, OmnimpcStatus::NullPointer);
    assert!(
        global_error().contains("omnimpc_controller_set_velocity: argument `ctl`"),
        "{}",
        global_error()
    );
    assert_eq!(last_error(ptr::null()), global_error());

    // step: each of `ctl`, `in`, `out` NULL.
    let mut out = sentinel;
    // SAFETY: NULL is checked.
    let s = unsafe { omnimpc_controller_step(ptr::null_mut(), &frame, &mut out) };
    assert_eq!(s, OmnimpcStatus::NullPointer);
    assert_eq!(out, sentinel);
    assert!(global_error().contains("omnimpc_controller_step: argument `ctl`"));
    // SAFETY: NULL is checked.
    let s = unsafe { omnimpc_controller_step(l.ctl, ptr::null(), &mut out) };
    assert_eq!(s, OmnimpcStatus::NullPointer);
    assert_eq!(out, sentinel);
    assert!(
        last_error(l.ctl).contains("argument `in`"),
        "{}",
        last_error(l.ctl)
    );
    // SAFETY: NULL is checked.
    let s = unsafe { omnimpc_controller_step(l.ctl, &frame, ptr::null_mut()) };
    assert_eq!(s, OmnimpcStatus::NullPointer);
    assert!(
        last_error(l.ctl).contains("argument `out`"),
        "{}",
        last_error(l.ctl)
    );

    // diagnostics: each of `ctl`, `out` NULL.
    // SAFETY: zeroed bytes are a valid `OmnimpcDiagnostics`.
    let mut d: OmnimpcDiagnostics = unsafe { std::mem::zeroed() };
    // SAFETY: NULL is checked.
    let s = unsafe { omnimpc_controller_diagnostics(ptr::null_mut(), &mut d) };
    assert_eq!(s, OmnimpcStatus::NullPointer);
    assert_eq!(d.timestamp_ns, 0);
    // SAFETY: NULL is checked.
    let s = unsafe { omnimpc_controller_diagnostics(l.ctl, ptr::null_mut()) };
    assert_eq!(s, OmnimpcStatus::NullPointer);
    assert!(last_error(l.ctl).contains("omnimpc_controller_diagnostics: argument `out`"));

    // free(NULL) is a no-op.
    // SAFETY: NULL is accepted.
    unsafe { omnimpc_controller_free(ptr::null_mut()) };

    // None of this disturbed the handle: the next cycle is fine and the
    // error text is cleared by it.
    let (s, out) = l.step();
    assert_eq!(s, OmnimpcStatus::Ok, "{}", last_error(l.ctl));
    assert_finite(&out, "after the NULL calls");
    assert_eq!(last_error(l.ctl), "");
}

/// Selects one array of a sensor frame.
type SensorGroup = fn(&mut OmnimpcSensors) -> &mut [f64; 3];

#[test]
fn garbage_sensor_values_are_reported_and_the_commands_stay_finite_and_calm() {
    let mut l = Loop::new();
    for _ in 0..50 {
        assert_eq!(l.step().0, OmnimpcStatus::Ok);
    }
    let groups: [(&str, [&str; 3], SensorGroup); 4] = [
        (
            "wheel_speeds_rad_s",
            ["WheelFL", "WheelFR", "WheelB"],
            |s| &mut s.wheel_speeds_rad_s,
        ),
        (
            "leg_joint_positions_rad",
            ["KneePitch", "HipPitch", "HipRoll"],
            |s| &mut s.leg_joint_positions_rad,
        ),
        (
            "imu_accelerometer_m_s2",
            ["AccelerometerX", "AccelerometerY", "AccelerometerZ"],
            |s| &mut s.imu_accelerometer_m_s2,
        ),
        (
            "imu_gyroscope_rad_s",
            ["GyroscopeX", "GyroscopeY", "GyroscopeZ"],
            |s| &mut s.imu_gyroscope_rad_s,
        ),
    ];
    for (field, devices, group) in groups {
        for (index, device) in devices.iter().enumerate() {
            for garbage in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300] {
                let (status, out) = l.step_with(|s| group(s)[index] = garbage);
                let what = format!("{field}[{index}] = {garbage}");
                assert_eq!(status, OmnimpcStatus::SensorRejected, "{what}");
                assert_finite(&out, &what);
                let e = last_error(l.ctl);
                assert!(
                    e.contains(&format!("{field}[{index}] ({device})")),
                    "{what}: {e}"
                );
                assert!(l.diagnostics().sensor_rejected, "{what}");
                // At rest with a zero reference, one bad frame must not kick the base.
                let max_wheel = out
                    .wheel_speed_targets_rad_s
                    .iter()
                    .fold(0.0_f64, |m, w| m.max(w.abs()));
                assert!(
                    max_wheel < 0.05,
                    "{what}: wheel targets {:?}",
                    out.wheel_speed_targets_rad_s
                );
                // The next good frame is accepted again.
                let (status, out) = l.step();
                assert_eq!(
                    status,
                    OmnimpcStatus::Ok,
                    "after {what}: {}",
                    last_error(l.ctl)
                );
                assert_finite(&out, &what);
            }
        }
    }
    // Everything garbage at once.
    let (status, out) = l.step_with(|s| {
        s.wheel_speeds_rad_s = [f64::NAN; 3];
        s.leg_joint_positions_rad = [f64::INFINITY; 3];
        s.imu_accelerometer_m_s2 = [1e300; 3];
        s.imu_gyroscope_rad_s = [-f64::INFINITY; 3];
    });
    assert_eq!(status, OmnimpcStatus::SensorRejected);
    assert_finite(&out, "all garbage");
    let e = last_error(l.ctl);
    for field in [
        "wheel_speeds_rad_s",
        "leg_joint_positions_rad",
        "imu_accelerometer_m_s2",
        "imu_gyroscope_rad_s",
    ] {
        assert!(e.contains(field), "{e}");
    }
}

#[test]
fn a_repeated_timestamp_is_a_rejected_frame_with_fallback_commands() {
    let mut l = Loop::new();
    for _ in 0..20 {
        assert_eq!(l.step().0, OmnimpcStatus::Ok);
    }
    let mut frame = l.sensors; // timestamp of cycle 20 again
    let mut out = OmnimpcCommands::default();
    // SAFETY: live handle, valid frame and output.
    let status = unsafe { omnimpc_controller_step(l.ctl, &frame, &mut out) };
    assert_eq!(status, OmnimpcStatus::FrameRejected);
    assert_finite(&out, "repeated timestamp");
    let e = last_error(l.ctl);
    assert!(e.contains(&format!("{} ns", 20 * PERIOD_NS)), "{e}");
    assert_eq!(l.diagnostics().fault, OmnimpcFault::ObserverRejected);
    assert_eq!(l.diagnostics().fallback, OmnimpcFallback::Holding);
    // A frame from the past too.
    frame.timestamp_ns = 5 * PERIOD_NS;
    // SAFETY: as above.
    let status = unsafe { omnimpc_controller_step(l.ctl, &frame, &mut out) };
    assert_eq!(status, OmnimpcStatus::FrameRejected);
    assert_finite(&out, "past timestamp");
    // Time moving on again is accepted.
    assert_eq!(l.step().0, OmnimpcStatus::Ok, "{}", last_error(l.ctl));
}

#[test]
fn a_non_finite_velocity_is_an_invalid_argument_and_keeps_the_reference() {
    let l = Loop::new();
    // SAFETY: live handle.
    assert_eq!(
        unsafe { omnimpc_controller_set_velocity(l.ctl, 0.3, -0.1, 0.2) },
        OmnimpcStatus::Ok
    );
    for (vx, vy, wz, name) in [
        (f64::NAN, 0.0, 0.0, "vx_m_s"),
        (0.0, f64::INFINITY, 0.0, "vy_m_s"),
        (0.0, 0.0, f64::NEG_INFINITY, "wz_rad_s"),
    ] {
        // SAFETY: live handle.
        let s = unsafe { omnimpc_controller_set_velocity(l.ctl, vx, vy, wz) };
        assert_eq!(s, OmnimpcStatus::InvalidArgument);
        assert!(last_error(l.ctl).contains(name), "{}", last_error(l.ctl));
        // SAFETY: a live handle created by this crate.
        let handle = unsafe { &*l.ctl };
        assert_eq!(handle.controller().reference().velocity_m_s, [0.3, -0.1]);
        assert_eq!(handle.controller().reference().yaw_rate_rad_s, 0.2);
    }
}

fn create(config: Option<&[u8]>, urdf: Option<&[u8]>) -> (OmnimpcStatus, *mut OmnimpcController) {
    let config = config.map(|c| CString::new(c).unwrap());
    let urdf = urdf.map(|u| CString::new(u).unwrap());
    let mut handle = ptr::dangling_mut();
    // SAFETY: NUL-terminated texts or NULL; `handle` is writable.
    let status = unsafe {
        omnimpc_controller_create(
            config.as_ref().map_or(ptr::null(), |c| c.as_ptr()),
            urdf.as_ref().map_or(ptr::null(), |u| u.as_ptr()),
            &mut handle,
        )
    };
    (status, handle)
}

#[test]
fn an_unknown_config_key_is_refused_with_its_name() {
    let bad = b"[horizon]\nsteps_typo = 16\n";
    let (status, handle) = create(Some(bad), None);
    assert_eq!(status, OmnimpcStatus::InvalidConfig);
    assert!(handle.is_null());
    let e = global_error();
    assert!(e.starts_with("invalid configuration:"), "{e}");
    assert!(e.contains("steps_typo"), "{e}");
    // `new` gives NULL and the same text.
    let c = CString::new(&bad[..]).unwrap();
    // SAFETY: NUL-terminated text.
    assert!(unsafe { omnimpc_controller_new(c.as_ptr(), ptr::null()) }.is_null());
    assert_eq!(global_error(), e);
    assert_eq!(last_error(ptr::null()), e);
    // A later successful creation clears the global error.
    let (status, handle) = create(None, None);
    assert_eq!(status, OmnimpcStatus::Ok);
    assert!(!handle.is_null());
    assert_eq!(global_error(), "");
    // SAFETY: live handle.
    unsafe { omnimpc_controller_free(handle) };
}

#[test]
fn config_text_that_is_not_toml_or_not_utf8_is_refused() {
    let (status, handle) = create(Some(b"this is = = not toml"), None);
    assert_eq!(status, OmnimpcStatus::InvalidConfig);
    assert!(handle.is_null());
    assert!(
        global_error().starts_with("invalid configuration:"),
        "{}",
        global_error()
    );
    let (status, handle) = create(Some(b"[horizon]\n\xff\xfe = 1\n"), None);
    assert_eq!(status, OmnimpcStatus::InvalidConfig);
    assert!(handle.is_null());
    assert!(
        global_error().contains("config_toml is not valid UTF-8"),
        "{}",
        global_error()
    );
}

#[test]
fn a_urdf_that_is_not_xml_is_refused_with_the_reason() {
    let (status, handle) = create(None, Some(b"this is not XML at all"));
    assert_eq!(status, OmnimpcStatus::InvalidUrdf);
    assert!(handle.is_null());
    let e = global_error();
    assert!(e.starts_with("invalid URDF:"), "{e}");
    assert!(e.contains("not a valid URDF document"), "{e}");
    let (status, _) = create(
        None,
        Some(b"<robot name=\"r\"><link name=\"only\"/></robot>"),
    );
    assert_eq!(status, OmnimpcStatus::InvalidUrdf, "{}", global_error());
    // SAFETY: NUL-terminated text.
    let h = unsafe { omnimpc_controller_new(ptr::null(), c"not xml".as_ptr()) };
    assert!(h.is_null());
    assert!(global_error().contains("<urdf text>"), "{}", global_error());
}

#[test]
fn the_built_in_urdf_given_as_text_works_like_null() {
    let urdf = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/pepper.urdf"
    ));
    let Ok(urdf) = urdf else {
        panic!("data/pepper.urdf is the project's robot description and should exist");
    };
    let (status, handle) = create(None, Some(&urdf));
    assert_eq!(status, OmnimpcStatus::Ok, "{}", global_error());
    let mut out = OmnimpcCommands::default();
    // SAFETY: live handle, valid frame and output.
    let s = unsafe { omnimpc_controller_step(handle, &at_rest(1), &mut out) };
    assert_eq!(s, OmnimpcStatus::Ok);
    assert_finite(&out, "URDF text");
    // SAFETY: live handle.
    unsafe { omnimpc_controller_free(handle) };
}

#[test]
fn handles_are_independent() {
    let mut a = Loop::new();
    let mut b = Loop::new();
    // SAFETY: live handle.
    assert_eq!(
        unsafe { omnimpc_controller_set_velocity(a.ctl, 0.0, 0.0, f64::NAN) },
        OmnimpcStatus::InvalidArgument
    );
    assert_ne!(last_error(a.ctl), "");
    assert_eq!(last_error(b.ctl), "");
    assert_eq!(a.step().0, OmnimpcStatus::Ok);
    assert_eq!(b.step().0, OmnimpcStatus::Ok);
}

#[test]
fn a_panic_inside_the_controller_is_caught_and_poisons_the_handle() {
    let mut l = Loop::new();
    let mut last = OmnimpcCommands::default();
    for _ in 0..30 {
        let (s, out) = l.step();
        assert_eq!(s, OmnimpcStatus::Ok);
        last = out;
    }
    // A legitimate way to make the controller panic: an injected clock that
    // panics (the controller calls it around the QP solve).
    // SAFETY: a live handle created by this crate, used by this thread only.
    let handle = unsafe { &mut *l.ctl };
    struct PanickingClock;
    impl omnimpc_controller::MonotonicClock for PanickingClock {
        fn now_ns(&self) -> u64 {
            panic!("deliberate panic from the test clock")
        }
    }
    handle
        .controller_mut()
        .set_clock(std::sync::Arc::new(PanickingClock));
    let (s, out) = l.step();
    assert_eq!(s, OmnimpcStatus::Panic);
    let e = last_error(l.ctl);
    assert!(
        e.contains("panic caught in omnimpc_controller_step: deliberate panic from the test clock"),
        "{e}"
    );
    // The emergency commands: wheels stopped, legs held at the last targets.
    assert_eq!(out.wheel_speed_targets_rad_s, [0.0; 3]);
    assert_eq!(out.leg_joint_targets_rad, last.leg_joint_targets_rad);
    assert_eq!(out.timestamp_ns, 31 * PERIOD_NS);
    // Poisoned from now on, even with a good clock again.
    // SAFETY: as above.
    let handle = unsafe { &mut *l.ctl };
    handle
        .controller_mut()
        .set_clock(std::sync::Arc::new(omnimpc_controller::FakeClock::new(
            0, 0,
        )));
    assert!(handle.is_poisoned());
    let (s, out) = l.step();
    assert_eq!(s, OmnimpcStatus::Poisoned);
    assert_eq!(out.wheel_speed_targets_rad_s, [0.0; 3]);
    assert!(last_error(l.ctl).contains("poisoned"));
    // SAFETY: live handle.
    assert_eq!(
        unsafe { omnimpc_controller_set_velocity(l.ctl, 0.1, 0.0, 0.0) },
        OmnimpcStatus::Poisoned
    );
    // Diagnostics stay readable, and `free` (in `Drop`) works.
    let _ = l.diagnostics();
}

/// The one- and three-mass models (issue 22) are reachable from the C ABI
/// through the configuration text, and step like the default.
#[test]
fn one_and_three_mass_models_from_the_configuration_text() {
    let one = b"[robot]\nmass_model = \"one\"\n".to_vec();
    let three = b"[robot]\nmass_model = \"custom\"\n[[robot.mass_groups]]\nname = \"torso\"\nlinks = [\"torso\", \"Head\", \"LArm\", \"RArm\"]\n".to_vec();
    for config in [one, three] {
        let (status, ctl) = create(Some(&config), None);
        assert_eq!(status, OmnimpcStatus::Ok, "{}", global_error());
        // SAFETY: live handle.
        assert_eq!(
            unsafe { omnimpc_controller_set_velocity(ctl, 0.2, 0.0, 0.0) },
            OmnimpcStatus::Ok
        );
        let mut sensors = at_rest(0);
        for k in 1..=100 {
            sensors.timestamp_ns = k * PERIOD_NS;
            let mut out = OmnimpcCommands::default();
            // SAFETY: live handle, valid frame and output.
            let status = unsafe { omnimpc_controller_step(ctl, &sensors, &mut out) };
            assert_eq!(status, OmnimpcStatus::Ok, "cycle {k}: {}", last_error(ctl));
            assert_finite(&out, "one/three masses");
            sensors.wheel_speeds_rad_s = out.wheel_speed_targets_rad_s;
            sensors.leg_joint_positions_rad = out.leg_joint_targets_rad;
        }
        // SAFETY: live handle, not used afterwards.
        unsafe { omnimpc_controller_free(ctl) };
    }
}
