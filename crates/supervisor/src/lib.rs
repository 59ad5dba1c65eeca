//! The supervisor of MATH.md sections 8 and 9: the mode state machine
//! ([`ModeMachine`]: `Balanced -> Tilting(edge) -> Landing -> Balanced`, plus
//! `SafeStop`), its settings (`[supervisor]`, [`SupervisorSettings`]) and the
//! impact search over the tilt-recovery QPs ([`ImpactSearch`]: the unified
//! treatment, exhaustive on a thread pool or searched, and the thesis's
//! supervisor schedule). [`scenario`] runs scripted closed loops of the MPC
//! problems on the reduced model (the QP sequences of `cargo xtask qp-export`
//! and of the solver tests).
//!
//! ```
//! use omnimpc_model::WheelId;
//! use omnimpc_supervisor::{MachineInput, Mode, ModeMachine, SupervisorSettings, TiltObservation};
//! let mut machine = ModeMachine::new(SupervisorSettings::default());
//! let tilt = Some(TiltObservation { lifted_wheel: WheelId::Back, angle_rad: 0.03, rate_rad_s: 0.3 });
//! for k in 0..2 {
//!     machine.update(&MachineInput { time_s: k as f64 * 0.01, tilt, planning_ok: true, ..MachineInput::default() });
//! }
//! assert_eq!(machine.mode(), Mode::Tilting { lifted_wheel: WheelId::Back });
//! ```

pub mod error;
pub mod machine;
pub mod scenario;
pub mod search;
pub mod settings;

pub use error::SupervisorError;
pub use machine::{MachineInput, Mode, ModeMachine, TiltObservation, Transition};
pub use search::{CandidateOutcome, ImpactSearch, SearchResult, SendSolver};
pub use settings::{RecoveryStrategy, SupervisorSettings};
