#![doc = include_str!("../README.md")]

mod config;
mod description;
mod error;
mod kinematics;
mod omniwheel;
mod reach;
mod recovery_limit;
mod reduced;
mod robot;
pub mod spatial;
mod support;
mod tilt;
mod traction;
mod wheel_id;
mod wheel_priority;

pub use config::{MassGroup, MassModel, RobotSettings, SupportSettings};
pub use description::{
    BUILTIN_SOURCE, JointInfo, JointKind, LinkInfo, PEPPER_URDF, RobotDescription,
};
pub use error::ModelError;
pub use kinematics::{LegAngles, LegKinematics, LegSolution, MAX_CHAIN_JOINTS};
pub use omniwheel::{BaseTwist, OmniwheelKinematics, Wheel};
pub use reach::LegReach;
pub use recovery_limit::{
    BaseMotion, DirectionLimit, LegShift, PivotKind, RecoveryLimit, RecoveryLimitSettings, TiltRun,
    TipAxis, table_directions_deg,
};
pub use reduced::{CopCoefficients, PointMass, ReducedModel, gravity_on_slope};
pub use robot::RobotModel;
pub use support::{SupportTriangle, TriangleEdge};
pub use tilt::{TiltInertia, TiltModel};
pub use traction::{TractionModel, WheelForce};
pub use wheel_id::WheelId;
pub use wheel_priority::WheelPriority;
