//! The C ABI driven the way a C caller does, with arbitrary bytes: create
//! (from the defaults, data/pepper.toml or configuration text taken from the
//! input), then a sequence of sensor frames and velocity references decoded
//! from the input, stepping each frame. Every status must be one the function
//! documents and every command written must be finite.
#![no_main]

use std::ffi::{CStr, CString};
use std::ptr;

use libfuzzer_sys::fuzz_target;
use omnimpc::{
    OmnimpcCommands, OmnimpcController, OmnimpcSensors, OmnimpcStatus, omnimpc_controller_create,
    omnimpc_controller_free, omnimpc_controller_set_trajectory, omnimpc_controller_set_velocity,
    omnimpc_controller_step, omnimpc_last_error, omnimpc_last_global_error,
};

const PEPPER_TOML: &str = include_str!("../../data/pepper.toml");
const PERIOD_NS: u64 = 10_000_000;
/// Cycles per input at most, so that one input stays fast.
const MAX_CYCLES: usize = 48;

/// A cursor over the fuzzer's bytes; reads past the end give zeros.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        let n = N.min(self.0.len());
        out[..n].copy_from_slice(&self.0[..n]);
        self.0 = &self.0[n..];
        out
    }

    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }

    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }

    /// A raw double (any bit pattern: NaN, ±inf, subnormals) if `raw`, else a
    /// plausible value `offset + i16 / 1000`.
    fn f64(&mut self, raw: bool, offset: f64) -> f64 {
        if raw {
            f64::from_le_bytes(self.take())
        } else {
            offset + f64::from(i16::from_le_bytes(self.take())) / 1000.0
        }
    }

    fn vec3(&mut self, raw: bool, offset: [f64; 3]) -> [f64; 3] {
        offset.map(|o| self.f64(raw, o))
    }
}

fn error_text(p: *const std::ffi::c_char, what: &str) -> String {
    assert!(!p.is_null(), "{what}: NULL error text");
    // SAFETY: the library returns NUL-terminated strings.
    let text = unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    assert!(!text.contains('\x1b'), "{what}: ANSI escape in {text:?}");
    text
}

/// Configuration text chosen by the first byte: NULL (defaults), the
/// repository's data/pepper.toml, or the next `len` bytes of the input.
fn config(bytes: &mut Bytes) -> Option<CString> {
    match bytes.u8() % 4 {
        0 => None,
        1 | 2 => Some(CString::new(PEPPER_TOML).expect("no NUL in pepper.toml")),
        _ => {
            let len = usize::from(u16::from_le_bytes(bytes.take())).min(bytes.0.len());
            let (text, rest) = bytes.0.split_at(len);
            bytes.0 = rest;
            let text: Vec<u8> = text.iter().copied().filter(|&b| b != 0).collect();
            Some(CString::new(text).expect("NULs removed"))
        }
    }
}

fn create(config: Option<&CString>) -> Option<*mut OmnimpcController> {
    let text = config.map_or(ptr::null(), |c| c.as_ptr());
    let mut ctl: *mut OmnimpcController = ptr::null_mut();
    // SAFETY: NULL or NUL-terminated text; `ctl` is a valid out-pointer.
    let status = unsafe { omnimpc_controller_create(text, ptr::null(), &mut ctl) };
    match status {
        OmnimpcStatus::Ok => {
            assert!(!ctl.is_null(), "create: OK with a NULL handle");
            Some(ctl)
        }
        OmnimpcStatus::InvalidConfig | OmnimpcStatus::InvalidUrdf => {
            assert!(ctl.is_null(), "create: {status:?} with a handle");
            let text = error_text(omnimpc_last_global_error(), "create");
            assert!(!text.is_empty(), "create: {status:?} without an error text");
            None
        }
        other => panic!("create: undocumented status {other:?}"),
    }
}

/// One frame decoded from the input. The timestamp is the previous one plus
/// one period and a jitter, or raw bytes (glitches, repeats, jumps back).
fn sensors(bytes: &mut Bytes, tag: u8, last_ns: u64) -> OmnimpcSensors {
    let raw_values = tag & 0b10 != 0;
    let timestamp_ns = if tag & 0b100 != 0 {
        bytes.u64()
    } else {
        let jitter = u64::from(u16::from_le_bytes(bytes.take())) * 1_000;
        last_ns.saturating_add(PERIOD_NS).saturating_add(jitter)
    };
    OmnimpcSensors {
        timestamp_ns,
        wheel_speeds_rad_s: bytes.vec3(raw_values, [0.0; 3]),
        leg_joint_positions_rad: bytes.vec3(raw_values, [0.0; 3]),
        imu_accelerometer_m_s2: bytes.vec3(raw_values, [0.0, 0.0, 9.81]),
        imu_gyroscope_rad_s: bytes.vec3(raw_values, [0.0; 3]),
    }
}

fn set_velocity(ctl: *mut OmnimpcController, bytes: &mut Bytes, raw: bool) {
    let [vx, vy, wz] = bytes.vec3(raw, [0.0; 3]);
    // SAFETY: a live handle used by this thread only.
    let status = unsafe { omnimpc_controller_set_velocity(ctl, vx, vy, wz) };
    let finite = [vx, vy, wz].iter().all(|v| v.is_finite());
    match status {
        OmnimpcStatus::Ok => assert!(finite, "set_velocity: OK for ({vx}, {vy}, {wz})"),
        OmnimpcStatus::InvalidArgument => {
            // SAFETY: a live handle.
            let text = error_text(unsafe { omnimpc_last_error(ctl) }, "set_velocity");
            assert!(!text.is_empty(), "set_velocity: no error text");
        }
        other => panic!("set_velocity: undocumented status {other:?}"),
    }
}

/// A trajectory of 0 to 31 samples (beyond the configured horizon, 16 by
/// default, it is refused), with position targets when asked.
fn set_trajectory(ctl: *mut OmnimpcController, bytes: &mut Bytes, raw: bool, positions: bool) {
    let len = usize::from(bytes.u8() % 32);
    let mut v = [[0.0; 31]; 5];
    for k in 0..len {
        let [vx, vy, wz] = bytes.vec3(raw, [0.0; 3]);
        let [x, y, _] = bytes.vec3(raw, [0.0; 3]);
        for (array, value) in v.iter_mut().zip([vx, vy, wz, x, y]) {
            array[k] = value;
        }
    }
    let (x, y) = if positions {
        (v[3].as_ptr(), v[4].as_ptr())
    } else {
        (std::ptr::null(), std::ptr::null())
    };
    // SAFETY: a live handle used by this thread only; arrays of 31 >= len doubles.
    let status = unsafe {
        omnimpc_controller_set_trajectory(
            ctl,
            v[0].as_ptr(),
            v[1].as_ptr(),
            v[2].as_ptr(),
            x,
            y,
            len,
        )
    };
    let used = if positions { 5 } else { 3 };
    let finite = v[..used]
        .iter()
        .all(|a| a[..len].iter().all(|x| x.is_finite()));
    match status {
        OmnimpcStatus::Ok => assert!(finite && len >= 1, "set_trajectory: OK for {len} samples"),
        OmnimpcStatus::InvalidArgument => {
            // SAFETY: a live handle.
            let text = error_text(unsafe { omnimpc_last_error(ctl) }, "set_trajectory");
            assert!(!text.is_empty(), "set_trajectory: no error text");
        }
        other => panic!("set_trajectory: undocumented status {other:?}"),
    }
}

fn step(ctl: *mut OmnimpcController, frame: &OmnimpcSensors) {
    let mut out = OmnimpcCommands {
        wheel_speed_targets_rad_s: [f64::NAN; 3],
        leg_joint_targets_rad: [f64::NAN; 3],
        ..OmnimpcCommands::default()
    };
    // SAFETY: a live handle, a valid frame and output.
    let status = unsafe { omnimpc_controller_step(ctl, frame, &mut out) };
    assert!(
        matches!(
            status,
            OmnimpcStatus::Ok | OmnimpcStatus::SensorRejected | OmnimpcStatus::FrameRejected
        ),
        "step: status {status:?} for {frame:?}"
    );
    assert!(
        out.is_finite(),
        "step: non-finite commands {out:?} for {frame:?}"
    );
    if status != OmnimpcStatus::Ok {
        // SAFETY: a live handle.
        let text = error_text(unsafe { omnimpc_last_error(ctl) }, "step");
        assert!(!text.is_empty(), "step: {status:?} without an error text");
    }
}

fuzz_target!(|data: &[u8]| {
    let mut bytes = Bytes(data);
    let config = config(&mut bytes);
    let Some(ctl) = create(config.as_ref()) else {
        return;
    };
    let mut last_ns = 0u64;
    for _ in 0..MAX_CYCLES {
        if bytes.0.is_empty() {
            break;
        }
        let tag = bytes.u8();
        if tag & 0b1 != 0 && tag & 0b1000 != 0 {
            set_velocity(ctl, &mut bytes, tag & 0b10 != 0);
        } else if tag & 0b1 != 0 && tag & 0b1_0000 != 0 {
            set_trajectory(ctl, &mut bytes, tag & 0b10 != 0, tag & 0b10_0000 != 0);
        } else {
            let frame = sensors(&mut bytes, tag, last_ns);
            step(ctl, &frame);
            last_ns = frame.timestamp_ns;
        }
    }
    // SAFETY: a live handle, not used afterwards.
    unsafe { omnimpc_controller_free(ctl) };
});
