//! Objectives and constraints of the balanced, tilt-recovery and landing modes
//! as dense QPs (MATH.md section 7), the solver interface, a real-time dense
//! dual active-set solver and a clarabel backend.

pub mod active_set;
pub mod clarabel_backend;
pub mod export;
pub mod formulation;
pub mod qp;
pub mod scenario;
pub mod settings;

pub use active_set::{ActiveSetSettings, ActiveSetSolver};
pub use clarabel_backend::{ClarabelSettings, ClarabelSolver};
pub use export::QpRecord;
pub use formulation::{
    FormulationError, MassState, MpcProblem, MpcState, Plan, PlanSample, ProblemKind,
    RecoverySearch, Reference, SlackReport, TiltState,
};
pub use qp::{DenseQp, QpError, QpSolveInfo, QpSolver};
pub use settings::{HorizonSettings, LimitSettings, MpcSettings, WeightSettings};
