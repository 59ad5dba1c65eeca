#![doc = include_str!("../README.md")]

pub mod formulation;
pub mod settings;

// The QP stack now lives in `omnimpc-qp`; re-exported so that the paths
// through this crate keep working.
pub use formulation::{
    FormulationError, MassState, MpcProblem, MpcState, Plan, PlanSample, ProblemKind, Reference,
    SlackReport, TiltDisturbance, TiltState,
};
pub use omnimpc_qp::{
    ActiveSetSettings, ActiveSetSolver, ClarabelSettings, ClarabelSolver, DenseQp, QpError,
    QpRecord, QpSolveInfo, QpSolver, RowTurn,
};
pub use omnimpc_qp::{active_set, clarabel_backend, export, qp};
pub use settings::{HorizonSettings, LimitSettings, MpcSettings, WeightSettings};
