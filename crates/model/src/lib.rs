//! Pepper's model for the omnimpc controller.
//!
//! - [`RobotDescription`]: the URDF as a validated tree (urdf-rs);
//! - [`RobotModel`]: what the controller derives from it: the reduced n-mass model
//!   ([`ReducedModel`]), the leg kinematics ([`LegKinematics`]), the wheels and their
//!   omniwheel map ([`OmniwheelKinematics`]), the support triangle ([`SupportTriangle`]);
//! - the centre of pressure with a general gravity vector ([`ReducedModel::cop`]),
//!   the tilt dynamics about an edge ([`TiltModel`]);
//! - the `[robot]` and `[support]` settings ([`RobotSettings`], [`SupportSettings`]).
//!
//! Frames and signs are those of `docs/model.md` (MATH.md section 1): ground frame
//! `x` forward, `y` left, `z` up; joint signs of the URDF.
//!
//! ```
//! use omnimpc_model::RobotModel;
//! let pepper = RobotModel::pepper()?;
//! assert_eq!(pepper.reduced.len(), 2);
//! let omega = pepper.tilt_model(2, pepper.flat_gravity()).map(|t| t.omega_rad_s());
//! assert!(omega.is_some_and(|w| w > 3.0 && w < 4.5));
//! # Ok::<(), omnimpc_model::ModelError>(())
//! ```

mod config;
mod description;
mod error;
mod kinematics;
mod omniwheel;
mod recovery_limit;
mod reduced;
mod robot;
pub mod spatial;
mod support;
mod tilt;
mod wheel_id;

pub use config::{MassGroup, MassModel, RobotSettings, SupportSettings};
pub use description::{
    BUILTIN_SOURCE, JointInfo, JointKind, LinkInfo, PEPPER_URDF, RobotDescription,
};
pub use error::ModelError;
pub use kinematics::{LegAngles, LegKinematics, LegSolution, MAX_CHAIN_JOINTS};
pub use omniwheel::{BaseTwist, OmniwheelKinematics, Wheel};
pub use recovery_limit::{
    BaseMotion, DirectionLimit, LegShift, PivotKind, RecoveryLimit, RecoveryLimitSettings, TiltRun,
    TipAxis, table_directions_deg,
};
pub use reduced::{CopCoefficients, PointMass, ReducedModel, gravity_on_slope};
pub use robot::RobotModel;
pub use support::{SupportTriangle, TriangleEdge};
pub use tilt::{TiltInertia, TiltModel};
pub use wheel_id::WheelId;
