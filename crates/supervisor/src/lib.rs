#![doc = include_str!("../README.md")]

pub mod clock;
pub mod error;
pub mod machine;
pub mod scenario;
pub mod search;
pub mod settings;

pub use clock::{Deadline, FakeClock, MonotonicClock};
pub use error::SupervisorError;
pub use machine::{MachineInput, Mode, ModeMachine, TiltObservation, Transition};
pub use search::{CandidateOutcome, ImpactSearch, SearchResult, SendSolver};
pub use settings::{RecoveryStrategy, SupervisorSettings};
