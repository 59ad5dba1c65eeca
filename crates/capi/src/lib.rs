#![doc = include_str!("../README.md")]

mod error;
mod ffi;
mod handle;
mod text;
mod types;

pub use error::{CapiError, LastTimestamp, PanicPayload, SensorGroups, TextArgument};
pub use ffi::{
    omnimpc_abi_compatible, omnimpc_abi_version, omnimpc_controller_create,
    omnimpc_controller_diagnostics, omnimpc_controller_free, omnimpc_controller_new,
    omnimpc_controller_reset, omnimpc_controller_set_arm_offsets,
    omnimpc_controller_set_trajectory, omnimpc_controller_set_velocity, omnimpc_controller_step,
    omnimpc_last_error, omnimpc_last_global_error, omnimpc_sizeof_commands,
    omnimpc_sizeof_diagnostics, omnimpc_sizeof_sensors, omnimpc_status_name, omnimpc_version,
};
pub use handle::{OmnimpcController, catch_panic};
pub use text::OMNIMPC_ERROR_TEXT_CAPACITY;
pub use types::{
    OMNIMPC_ABI_VERSION, OMNIMPC_HIP_PITCH, OMNIMPC_HIP_ROLL, OMNIMPC_KNEE_PITCH, OMNIMPC_WHEEL_B,
    OMNIMPC_WHEEL_FL, OMNIMPC_WHEEL_FR, OmnimpcCommands, OmnimpcDiagnostics, OmnimpcFallback,
    OmnimpcFault, OmnimpcFrameTime, OmnimpcMode, OmnimpcRecoveryDecision, OmnimpcSensors,
    OmnimpcStatus,
};
