//! The exported `extern "C"` functions. Each one runs its whole body inside
//! [`catch_panic`], checks every pointer for NULL and returns a status (or, for
//! `omnimpc_controller_new`, NULL on failure).

use std::cell::RefCell;
use std::ffi::{CStr, c_char};
use std::fmt::Display;

use crate::error::{CapiError, TextArgument};
use crate::handle::{OmnimpcController, catch_panic};
use crate::text::ErrorText;
use crate::types::{OmnimpcCommands, OmnimpcDiagnostics, OmnimpcSensors, OmnimpcStatus};

thread_local! {
    /// The calling thread's last error without a (usable) handle.
    static GLOBAL_ERROR: RefCell<ErrorText> = const { RefCell::new(ErrorText::new()) };
}

/// Record `message` as the calling thread's last global error.
fn set_global_error(message: &dyn Display) {
    let _ = GLOBAL_ERROR.try_with(|t| {
        if let Ok(mut t) = t.try_borrow_mut() {
            t.set(message);
        }
    });
}

fn clear_global_error() {
    let _ = GLOBAL_ERROR.try_with(|t| {
        if let Ok(mut t) = t.try_borrow_mut() {
            t.clear();
        }
    });
}

/// The status of `result`, recording its error on `handle` (if given and the
/// error is not a panic outside the handle's own guard) or globally.
/// `Err(NullPointer)` naming `function`'s `argument` if `pointer` is NULL.
fn non_null<T>(
    pointer: *const T,
    function: &'static str,
    argument: &'static str,
) -> Result<(), CapiError> {
    if pointer.is_null() {
        Err(CapiError::NullPointer { function, argument })
    } else {
        Ok(())
    }
}

fn finish(result: Result<(), CapiError>, handle: Option<&mut OmnimpcController>) -> OmnimpcStatus {
    match result {
        Ok(()) => OmnimpcStatus::Ok,
        Err(e) => {
            let status = e.status();
            match handle {
                Some(h) => {
                    if status == OmnimpcStatus::Panic {
                        h.poison();
                    }
                    h.error.set(&e);
                }
                None => set_global_error(&e),
            }
            status
        }
    }
}

/// Borrow an optional C string argument (NULL = `None`).
///
/// # Safety
/// `ptr` is NULL or points to a NUL-terminated string that stays valid and
/// unmodified during the call.
unsafe fn optional_text<'a>(
    ptr: *const c_char,
    argument: TextArgument,
) -> Result<Option<&'a str>, CapiError> {
    if ptr.is_null() {
        return Ok(None);
    }
    // SAFETY: non-NULL and NUL-terminated by the caller's contract.
    let text = unsafe { CStr::from_ptr(ptr) };
    text.to_str()
        .map(Some)
        .map_err(|source| CapiError::NotUtf8 { argument, source })
}

/// Create a controller, reporting the status.
///
/// `config_toml`: the whole configuration as TOML text (the format of
/// `data/pepper.toml`), or NULL for the defaults (Pepper). `urdf`: the robot
/// description as URDF XML text, or NULL for the built-in Pepper (or the file
/// named by `robot.urdf` in the configuration). On success `*out` is the new
/// handle; on failure `*out` is NULL and `omnimpc_last_global_error()` names
/// the problem. Allocates: call it outside the real-time loop.
///
/// # Safety
/// `config_toml` and `urdf` are NULL or NUL-terminated strings; `out` is NULL
/// or points to writable storage for one pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn omnimpc_controller_create(
    config_toml: *const c_char,
    urdf: *const c_char,
    out: *mut *mut OmnimpcController,
) -> OmnimpcStatus {
    clear_global_error();
    let result = catch_panic("omnimpc_controller_create", || {
        non_null(out, "omnimpc_controller_create", "out")?;
        // SAFETY: `out` is non-NULL and writable by the contract.
        unsafe { out.write_unaligned(std::ptr::null_mut()) };
        // SAFETY: the text arguments are NULL or NUL-terminated by the contract.
        let config = unsafe { optional_text(config_toml, TextArgument::Config) }?;
        // SAFETY: as above.
        let urdf = unsafe { optional_text(urdf, TextArgument::Urdf) }?;
        let handle = Box::new(OmnimpcController::from_text(config, urdf)?);
        // SAFETY: as above.
        unsafe { out.write_unaligned(Box::into_raw(handle)) };
        Ok(())
    });
    finish(result, None)
}

/// Create a controller from configuration text (NULL = defaults) and URDF
/// text (NULL = the built-in Pepper).
///
/// Returns the handle, or NULL on failure: `omnimpc_last_global_error()` (or
/// `omnimpc_last_error(NULL)`) then gives the text naming the problem, on the
/// calling thread. `omnimpc_controller_create` does the same and also returns
/// the status (`OMNIMPC_STATUS_INVALID_CONFIG`, `OMNIMPC_STATUS_INVALID_URDF`).
/// Allocates: call it outside the real-time loop.
///
/// # Safety
/// `config_toml` and `urdf` are NULL or NUL-terminated strings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn omnimpc_controller_new(
    config_toml: *const c_char,
    urdf: *const c_char,
) -> *mut OmnimpcController {
    let mut handle: *mut OmnimpcController = std::ptr::null_mut();
    // SAFETY: forwarded contract; `handle` is a valid out-pointer.
    let _status = unsafe { omnimpc_controller_create(config_toml, urdf, &mut handle) };
    handle
}

/// Release a controller. NULL is accepted and does nothing.
///
/// # Safety
/// `ctl` is NULL or a handle from `omnimpc_controller_new` /
/// `omnimpc_controller_create` not yet freed; it must not be used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn omnimpc_controller_free(ctl: *mut OmnimpcController) {
    if ctl.is_null() {
        return;
    }
    let result = catch_panic("omnimpc_controller_free", || {
        // SAFETY: a live handle created by `Box::into_raw` (contract).
        drop(unsafe { Box::from_raw(ctl) });
        Ok(())
    });
    let _ = finish(result, None);
}

/// Set the velocity reference: `vx_m_s`, `vy_m_s` in the base frame (x
/// forward, y left), m/s; `wz_rad_s` yaw rate, rad/s. A NaN or infinite
/// component gives `OMNIMPC_STATUS_INVALID_ARGUMENT` and the reference is kept.
/// Does not allocate.
///
/// # Safety
/// `ctl` is NULL or a live handle, not used concurrently by another thread.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn omnimpc_controller_set_velocity(
    ctl: *mut OmnimpcController,
    vx_m_s: f64,
    vy_m_s: f64,
    wz_rad_s: f64,
) -> OmnimpcStatus {
    if let Err(e) = non_null(ctl, "omnimpc_controller_set_velocity", "ctl") {
        return finish(Err(e), None);
    }
    // SAFETY: a live handle used by this thread only (contract).
    let handle = unsafe { &mut *ctl };
    handle.error.clear();
    let result = catch_panic("omnimpc_controller_set_velocity", || {
        handle.set_velocity(vx_m_s, vy_m_s, wz_rad_s)
    });
    // SAFETY: as above; the closure's borrow has ended.
    finish(result, Some(unsafe { &mut *ctl }))
}

/// Set a previewed reference over the horizon: sample `k` (of `len`) is the
/// reference at `(k + 1) T` after the next cycle (`T` = `horizon.sampling_period_s`),
/// `vx_m_s[k]`, `vy_m_s[k]` in the base frame at that sample, m/s,
/// `wz_rad_s[k]` the yaw rate, rad/s; `x_m`, `y_m` (both NULL, or both
/// arrays of `len`) the world-frame position targets of the base (with
/// `weights.position_tracking > 0`), m. A shorter trajectory holds its last
/// sample. It stays in effect until the next `omnimpc_controller_set_trajectory`
/// or `omnimpc_controller_set_velocity` (a caller that follows a path sets it
/// every cycle). `len` must be 1 to `horizon.steps` and every value finite,
/// else `OMNIMPC_STATUS_INVALID_ARGUMENT` and the reference is kept (a NULL
/// array: `OMNIMPC_STATUS_NULL_POINTER`). Copies the arrays into storage
/// allocated with the handle: does not allocate.
///
/// # Safety
/// `ctl` is NULL or a live handle, not used concurrently by another thread;
/// each non-NULL array points to `len` readable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn omnimpc_controller_set_trajectory(
    ctl: *mut OmnimpcController,
    vx_m_s: *const f64,
    vy_m_s: *const f64,
    wz_rad_s: *const f64,
    x_m: *const f64,
    y_m: *const f64,
    len: usize,
) -> OmnimpcStatus {
    const NAME: &str = "omnimpc_controller_set_trajectory";
    if let Err(e) = non_null(ctl, NAME, "ctl") {
        return finish(Err(e), None);
    }
    // SAFETY: a live handle used by this thread only (contract).
    let handle = unsafe { &mut *ctl };
    handle.error.clear();
    let result = catch_panic(NAME, || {
        non_null(vx_m_s, NAME, "vx_m_s")?;
        non_null(vy_m_s, NAME, "vy_m_s")?;
        non_null(wz_rad_s, NAME, "wz_rad_s")?;
        if x_m.is_null() != y_m.is_null() {
            non_null(x_m, NAME, "x_m")?;
            non_null(y_m, NAME, "y_m")?;
        }
        // a length outside the horizon is refused before reading the arrays
        let steps = handle.controller().config().mpc.horizon.steps;
        if len == 0 || len > steps {
            return Err(CapiError::TrajectoryLength { len, steps });
        }
        // SAFETY: non-NULL arrays of `len` doubles (contract).
        let slice = |p: *const f64| unsafe { std::slice::from_raw_parts(p, len) };
        let position = (!x_m.is_null()).then(|| (slice(x_m), slice(y_m)));
        handle.set_trajectory(slice(vx_m_s), slice(vy_m_s), slice(wz_rad_s), position)
    });
    // SAFETY: as above; the closure's borrow has ended.
    finish(result, Some(unsafe { &mut *ctl }))
}

/// Tell the controller how the arms will move the upper body's centre of
/// mass: sample `k` (of `len`) is the planned offset at `(k + 1) T` after the
/// next cycle (`T` = `horizon.sampling_period_s`), `x_m[k]`, `y_m[k]` in the
/// base frame at that sample, m, of the upper body's CoM from its position
/// with the arms at rest. A shorter list holds its last sample; `len` = 0
/// (the arrays may then be NULL) is no offset, the default. The MPC's CoP
/// prediction and rows take it into account; it stays in effect until the
/// next call (a caller whose gesture moves sets it every cycle). `len` must
/// be 0 to `horizon.steps` and every value finite, else
/// `OMNIMPC_STATUS_INVALID_ARGUMENT` and the offsets are kept (a NULL array
/// with `len` > 0: `OMNIMPC_STATUS_NULL_POINTER`). Copies the arrays into
/// storage allocated with the handle: does not allocate.
///
/// # Safety
/// `ctl` is NULL or a live handle, not used concurrently by another thread;
/// with `len` > 0 each array points to `len` readable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn omnimpc_controller_set_arm_offsets(
    ctl: *mut OmnimpcController,
    x_m: *const f64,
    y_m: *const f64,
    len: usize,
) -> OmnimpcStatus {
    const NAME: &str = "omnimpc_controller_set_arm_offsets";
    if let Err(e) = non_null(ctl, NAME, "ctl") {
        return finish(Err(e), None);
    }
    // SAFETY: a live handle used by this thread only (contract).
    let handle = unsafe { &mut *ctl };
    handle.error.clear();
    let result = catch_panic(NAME, || {
        if len == 0 {
            return handle.set_arm_offsets(&[], &[]);
        }
        non_null(x_m, NAME, "x_m")?;
        non_null(y_m, NAME, "y_m")?;
        // a length outside the horizon is refused before reading the arrays
        let steps = handle.controller().config().mpc.horizon.steps;
        if len > steps {
            return Err(CapiError::ArmOffsetLength { len, steps });
        }
        // SAFETY: non-NULL arrays of `len` doubles (contract).
        let slice = |p: *const f64| unsafe { std::slice::from_raw_parts(p, len) };
        handle.set_arm_offsets(slice(x_m), slice(y_m))
    });
    // SAFETY: as above; the closure's borrow has ended.
    finish(result, Some(unsafe { &mut *ctl }))
}

/// Run one control cycle: read `*in`, write `*out`.
///
/// Returns `OMNIMPC_STATUS_OK`, or:
/// - `OMNIMPC_STATUS_NULL_POINTER`: nothing read, nothing written, no cycle run;
/// - `OMNIMPC_STATUS_SENSOR_REJECTED`: some values were NaN, infinite or out of
///   range; the cycle ran with those sensor groups held at the observer's
///   prediction and `*out` holds its finite commands (send them);
/// - `OMNIMPC_STATUS_FRAME_REJECTED`: the timestamp is implausible (backwards,
///   repeated, too soon, or further ahead than `observer.max_time_jump_s`);
///   `*out` holds the controller's fallback commands (send them). The frame is
///   not the reference of the next one, and the controller resynchronises by
///   itself (docs/observer.md, "Time faults");
/// - `OMNIMPC_STATUS_PANIC`, `OMNIMPC_STATUS_POISONED`, `OMNIMPC_STATUS_INTERNAL`:
///   `*out` holds the emergency commands (zero wheel speeds, last leg targets).
///
/// Whenever `in`, `out` and `ctl` are non-NULL, `*out` is written with finite
/// values. Does not allocate (except when a panic is caught).
///
/// # Safety
/// `ctl` is NULL or a live handle, not used concurrently by another thread;
/// `in` is NULL or points to a readable `OmnimpcSensors`; `out` is NULL or
/// points to a writable `OmnimpcCommands`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn omnimpc_controller_step(
    ctl: *mut OmnimpcController,
    r#in: *const OmnimpcSensors,
    out: *mut OmnimpcCommands,
) -> OmnimpcStatus {
    const F: &str = "omnimpc_controller_step";
    if let Err(e) = non_null(ctl, F, "ctl") {
        return finish(Err(e), None);
    }
    // SAFETY: a live handle used by this thread only (contract).
    let handle = unsafe { &mut *ctl };
    handle.error.clear();
    let result = catch_panic(F, || {
        non_null(r#in, F, "in")?;
        non_null(out, F, "out")?;
        // SAFETY: non-NULL and readable by the contract; any bit pattern is a
        // valid `OmnimpcSensors` (integers and doubles only).
        let sensors = unsafe { r#in.read_unaligned() };
        // A panic outside the controller's own guard (inside `handle.step`)
        // still leaves finite commands behind.
        let stepped = catch_panic(F, || {
            let (commands, result) = handle.step(&sensors);
            Ok((commands, result))
        });
        let (commands, result) = match stepped {
            Ok(pair) => pair,
            Err(e) => {
                handle.poison();
                let emergency = catch_panic(F, || Ok(handle.emergency_commands(&sensors)))
                    .unwrap_or(OmnimpcCommands {
                        timestamp_ns: sensors.timestamp_ns,
                        ..OmnimpcCommands::default()
                    });
                (emergency, Err(e))
            }
        };
        // SAFETY: non-NULL and writable by the contract.
        unsafe { out.write_unaligned(commands) };
        result
    });
    // SAFETY: as above; the closure's borrow has ended.
    finish(result, Some(unsafe { &mut *ctl }))
}

/// Write the diagnostics of the last cycle into `*out`. Does not allocate.
///
/// # Safety
/// `ctl` is NULL or a live handle, not used concurrently by another thread;
/// `out` is NULL or points to a writable `OmnimpcDiagnostics`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn omnimpc_controller_diagnostics(
    ctl: *mut OmnimpcController,
    out: *mut OmnimpcDiagnostics,
) -> OmnimpcStatus {
    const F: &str = "omnimpc_controller_diagnostics";
    if let Err(e) = non_null(ctl, F, "ctl") {
        return finish(Err(e), None);
    }
    // SAFETY: a live handle used by this thread only (contract).
    let handle = unsafe { &mut *ctl };
    handle.error.clear();
    let result = catch_panic(F, || {
        non_null(out, F, "out")?;
        let diagnostics = handle.diagnostics();
        // SAFETY: non-NULL and writable by the contract.
        unsafe { out.write_unaligned(diagnostics) };
        Ok(())
    });
    // SAFETY: as above; the closure's borrow has ended.
    finish(result, Some(unsafe { &mut *ctl }))
}

/// The text of the last error of the last call on `ctl` (the empty string if
/// that call succeeded). The string is owned by the handle and valid until the
/// next call on it (or its free).
///
/// With `ctl` NULL: the same as `omnimpc_last_global_error()`. Never returns NULL.
///
/// # Safety
/// `ctl` is NULL or a live handle, not used concurrently by another thread.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn omnimpc_last_error(ctl: *const OmnimpcController) -> *const c_char {
    if ctl.is_null() {
        return omnimpc_last_global_error();
    }
    let text = catch_panic("omnimpc_last_error", || {
        // SAFETY: a live handle (contract).
        Ok(unsafe { &*ctl }.error.as_ptr())
    });
    text.unwrap_or(c"".as_ptr())
}

/// The text of the calling thread's last error that had no usable handle:
/// a failed `omnimpc_controller_new` / `omnimpc_controller_create` (cleared
/// when either is called), a call with a NULL handle, a panic in
/// `omnimpc_controller_free`. Thread-local, valid until the next such error on
/// this thread. The empty string if none. Never returns NULL.
#[unsafe(no_mangle)]
pub extern "C" fn omnimpc_last_global_error() -> *const c_char {
    let text = catch_panic("omnimpc_last_global_error", || {
        Ok(GLOBAL_ERROR
            .try_with(|t| t.try_borrow().map(|t| t.as_ptr()).unwrap_or(c"".as_ptr()))
            .unwrap_or(c"".as_ptr()))
    });
    text.unwrap_or(c"".as_ptr())
}

/// The C name of a status code (e.g. `"OMNIMPC_STATUS_SENSOR_REJECTED"`), or
/// `"OMNIMPC_STATUS_UNKNOWN"` for a value that is not a status. A static string.
#[unsafe(no_mangle)]
pub extern "C" fn omnimpc_status_name(status: i32) -> *const c_char {
    let name = catch_panic("omnimpc_status_name", || {
        Ok(match OmnimpcStatus::from_code(status) {
            Some(OmnimpcStatus::Ok) => c"OMNIMPC_STATUS_OK",
            Some(OmnimpcStatus::NullPointer) => c"OMNIMPC_STATUS_NULL_POINTER",
            Some(OmnimpcStatus::InvalidArgument) => c"OMNIMPC_STATUS_INVALID_ARGUMENT",
            Some(OmnimpcStatus::InvalidConfig) => c"OMNIMPC_STATUS_INVALID_CONFIG",
            Some(OmnimpcStatus::InvalidUrdf) => c"OMNIMPC_STATUS_INVALID_URDF",
            Some(OmnimpcStatus::SensorRejected) => c"OMNIMPC_STATUS_SENSOR_REJECTED",
            Some(OmnimpcStatus::FrameRejected) => c"OMNIMPC_STATUS_FRAME_REJECTED",
            Some(OmnimpcStatus::Panic) => c"OMNIMPC_STATUS_PANIC",
            Some(OmnimpcStatus::Poisoned) => c"OMNIMPC_STATUS_POISONED",
            Some(OmnimpcStatus::Internal) => c"OMNIMPC_STATUS_INTERNAL",
            None => c"OMNIMPC_STATUS_UNKNOWN",
        })
    });
    text_or_unknown(name)
}

fn text_or_unknown(name: Result<&'static CStr, CapiError>) -> *const c_char {
    name.unwrap_or(c"OMNIMPC_STATUS_UNKNOWN").as_ptr()
}

/// The ABI version of the library (`OMNIMPC_ABI_VERSION` of the header it was built with).
#[unsafe(no_mangle)]
pub extern "C" fn omnimpc_abi_version() -> u32 {
    crate::types::OMNIMPC_ABI_VERSION
}

/// The library's version (the omnimpc release, e.g. `"0.1.0"`). A static string.
#[unsafe(no_mangle)]
pub extern "C" fn omnimpc_version() -> *const c_char {
    VERSION.as_ptr()
}

const VERSION: &CStr =
    match CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
        Ok(v) => v,
        Err(_) => c"unknown",
    };

/// `sizeof(OmnimpcSensors)` as the library was built.
#[unsafe(no_mangle)]
pub extern "C" fn omnimpc_sizeof_sensors() -> usize {
    size_of::<OmnimpcSensors>()
}

/// `sizeof(OmnimpcCommands)` as the library was built.
#[unsafe(no_mangle)]
pub extern "C" fn omnimpc_sizeof_commands() -> usize {
    size_of::<OmnimpcCommands>()
}

/// `sizeof(OmnimpcDiagnostics)` as the library was built.
#[unsafe(no_mangle)]
pub extern "C" fn omnimpc_sizeof_diagnostics() -> usize {
    size_of::<OmnimpcDiagnostics>()
}

/// Whether the caller's header matches the library: call it with
/// `OMNIMPC_ABI_VERSION, sizeof(OmnimpcSensors), sizeof(OmnimpcCommands),
/// sizeof(OmnimpcDiagnostics)` as the caller compiled them. On a mismatch
/// returns false and `omnimpc_last_global_error()` names the first
/// difference; on a match clears it. Does not allocate on a match.
#[unsafe(no_mangle)]
pub extern "C" fn omnimpc_abi_compatible(
    abi_version: u32,
    sizeof_sensors: usize,
    sizeof_commands: usize,
    sizeof_diagnostics: usize,
) -> bool {
    let checks = [
        (
            "OMNIMPC_ABI_VERSION",
            abi_version as usize,
            crate::types::OMNIMPC_ABI_VERSION as usize,
        ),
        (
            "sizeof(OmnimpcSensors)",
            sizeof_sensors,
            omnimpc_sizeof_sensors(),
        ),
        (
            "sizeof(OmnimpcCommands)",
            sizeof_commands,
            omnimpc_sizeof_commands(),
        ),
        (
            "sizeof(OmnimpcDiagnostics)",
            sizeof_diagnostics,
            omnimpc_sizeof_diagnostics(),
        ),
    ];
    match checks.iter().find(|(_, caller, library)| caller != library) {
        None => {
            clear_global_error();
            true
        }
        Some((what, caller, library)) => {
            set_global_error(&CapiError::AbiMismatch {
                what,
                caller: *caller,
                library: *library,
            });
            false
        }
    }
}

/// Re-initialise the controller: the observer (the next frame is a first
/// frame, whatever its timestamp; pose back to the origin), the mode machine,
/// the plan and the safe fallback. The configuration and the velocity
/// reference are kept. Use it after the caller's own restart (a driver
/// restart, the robot put down elsewhere). Does not allocate.
///
/// Returns `OMNIMPC_STATUS_OK`, `OMNIMPC_STATUS_NULL_POINTER` or
/// `OMNIMPC_STATUS_POISONED` (a handle poisoned by a panic stays poisoned).
///
/// # Safety
/// `ctl` is NULL or a live handle, not used concurrently by another thread.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn omnimpc_controller_reset(ctl: *mut OmnimpcController) -> OmnimpcStatus {
    if let Err(e) = non_null(ctl, "omnimpc_controller_reset", "ctl") {
        return finish(Err(e), None);
    }
    // SAFETY: a live handle used by this thread only (contract).
    let handle = unsafe { &mut *ctl };
    handle.error.clear();
    let result = catch_panic("omnimpc_controller_reset", || handle.reset());
    // SAFETY: as above; the closure's borrow has ended.
    finish(result, Some(unsafe { &mut *ctl }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_names_match_the_rust_names() {
        for s in OmnimpcStatus::ALL {
            // SAFETY: static NUL-terminated strings.
            let c = unsafe { CStr::from_ptr(omnimpc_status_name(s as i32)) };
            assert_eq!(c.to_str().unwrap(), s.name());
        }
        // SAFETY: as above.
        let unknown = unsafe { CStr::from_ptr(omnimpc_status_name(1234)) };
        assert_eq!(unknown.to_str().unwrap(), "OMNIMPC_STATUS_UNKNOWN");
    }

    #[test]
    fn global_error_is_per_thread() {
        set_global_error(&"on the main test thread");
        let other = std::thread::spawn(|| {
            // SAFETY: a NUL-terminated thread-local string.
            unsafe { CStr::from_ptr(omnimpc_last_global_error()) }
                .to_str()
                .unwrap()
                .to_owned()
        })
        .join()
        .unwrap();
        assert_eq!(other, "");
        // SAFETY: as above.
        let here = unsafe { CStr::from_ptr(omnimpc_last_global_error()) };
        assert_eq!(here.to_str().unwrap(), "on the main test thread");
    }
}
