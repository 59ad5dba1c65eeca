//! C ABI over the omnimpc controller for a robot firmware image (Pepper's
//! NAOqi DCM pre-process hook is C++).
//!
//! The library is built as `libomnimpc.so` / `libomnimpc.a`; its header is
//! `include/omnimpc.h`, generated from this crate by cbindgen (checked by
//! `cargo test -p omnimpc-capi --test header`). `docs/capi.md` gives the
//! build, link, threading and real-time contracts.
//!
//! - an opaque `OmnimpcController *` ([`OmnimpcController`]) made by
//!   [`omnimpc_controller_new`] from configuration and URDF text;
//! - [`omnimpc_controller_step`]: [`OmnimpcSensors`] in, [`OmnimpcCommands`]
//!   out, an [`OmnimpcStatus`] back;
//! - [`omnimpc_controller_diagnostics`], [`omnimpc_last_error`];
//! - [`omnimpc_controller_reset`];
//! - the header check: [`omnimpc_abi_compatible`], [`omnimpc_abi_version`],
//!   [`omnimpc_version`], `omnimpc_sizeof_*`.
//!
//! No export lets a panic cross the ABI: each body runs in [`catch_panic`].
//! This needs the default `panic = "unwind"`; with `panic = "abort"` a bug
//! aborts the process instead.

mod error;
mod ffi;
mod handle;
mod text;
mod types;

pub use error::{CapiError, LastTimestamp, PanicPayload, SensorGroups, TextArgument};
pub use ffi::{
    omnimpc_abi_compatible, omnimpc_abi_version, omnimpc_controller_create,
    omnimpc_controller_diagnostics, omnimpc_controller_free, omnimpc_controller_new,
    omnimpc_controller_reset, omnimpc_controller_set_velocity, omnimpc_controller_step,
    omnimpc_last_error, omnimpc_last_global_error, omnimpc_sizeof_commands,
    omnimpc_sizeof_diagnostics, omnimpc_sizeof_sensors, omnimpc_status_name, omnimpc_version,
};
pub use handle::{OmnimpcController, catch_panic};
pub use text::OMNIMPC_ERROR_TEXT_CAPACITY;
pub use types::{
    OMNIMPC_ABI_VERSION, OMNIMPC_HIP_PITCH, OMNIMPC_HIP_ROLL, OMNIMPC_KNEE_PITCH, OMNIMPC_WHEEL_B,
    OMNIMPC_WHEEL_FL, OMNIMPC_WHEEL_FR, OmnimpcCommands, OmnimpcDiagnostics, OmnimpcFallback,
    OmnimpcFault, OmnimpcFrameTime, OmnimpcMode, OmnimpcSensors, OmnimpcStatus,
};
