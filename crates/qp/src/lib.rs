#![doc = include_str!("../README.md")]

pub mod active_set;
pub mod clarabel_backend;
pub mod export;
pub mod qp;
pub mod turn;

pub use active_set::{ActiveSetSettings, ActiveSetSolver};
pub use clarabel_backend::{ClarabelSettings, ClarabelSolver};
pub use export::QpRecord;
pub use qp::{DenseQp, QpError, QpSolveInfo, QpSolver};
pub use turn::RowTurn;
