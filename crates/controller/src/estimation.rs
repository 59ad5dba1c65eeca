//! The first two stages of the cycle: estimate the state (observer, CoP) and
//! choose the mode (the supervisor's machine).

use omnimpc_hw_interface::SensorFrame;
use omnimpc_model::{RobotModel, WheelId};
use omnimpc_observer::{
    AppliedCommand, EstimatedState, FrameTime, Observer, ObserverReset, ObserverSettings,
};
use omnimpc_supervisor::{MachineInput, Mode, ModeMachine, SupervisorSettings, TiltObservation};

use crate::diagnostics::CycleFault;
use crate::error::ControllerError;
use crate::masses::MassMap;
use crate::safety::FallbackState;

/// Stage 1: the observer.
pub(crate) struct Estimation {
    observer: Observer,
    /// The model's masses from the observer's two bodies.
    masses: MassMap,
}

/// What the estimation stage found this cycle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CycleEstimate {
    /// The observer's estimate.
    pub state: EstimatedState,
    /// The model's CoP at the estimated state (world), when defined.
    pub cop_m: Option<[f64; 2]>,
}

impl CycleEstimate {
    /// The estimated tilt as the mode machine and the recovery see it (the
    /// observer names the wheel by its driver index, always 0, 1 or 2).
    pub fn tilt(&self) -> Option<TiltObservation> {
        self.state.tilt.and_then(|t| {
            Some(TiltObservation {
                lifted_wheel: WheelId::from_index(t.lifted_wheel)?,
                angle_rad: t.angle_rad,
                rate_rad_s: t.rate_rad_s,
            })
        })
    }
}

impl Estimation {
    /// The observer for `model`.
    pub fn new(model: &RobotModel, settings: ObserverSettings) -> Result<Self, ControllerError> {
        Ok(Self {
            observer: Observer::new(model, settings)?,
            masses: MassMap::new(model)?,
        })
    }

    /// Update the observer with the frame and the command applied since the
    /// last one, and derive the model's masses from it ([`masses`](Self::masses));
    /// the CoP of `model` at the estimate.
    pub fn estimate(
        &mut self,
        sensors: &SensorFrame,
        applied: &AppliedCommand,
        model: &RobotModel,
    ) -> Result<CycleEstimate, CycleFault> {
        let state = self
            .observer
            .update(sensors, applied)
            .map_err(|_| CycleFault::ObserverRejected)?;
        self.masses.load(&state, sensors);
        let cop_m = self.masses.cop(model, state.slope.gravity_m_s2);
        Ok(CycleEstimate { state, cop_m })
    }

    /// The translation between the observer's bodies and the model's
    /// masses; its states are the last estimate's.
    pub fn masses(&self) -> &MassMap {
        &self.masses
    }

    /// The observer's last estimate.
    pub fn last_estimate(&self) -> &EstimatedState {
        self.observer.last_estimate()
    }

    /// How the last frame's timestamp was judged, and the frames rejected in
    /// a row up to it.
    pub fn frame_time(&self) -> (FrameTime, u32) {
        (self.observer.frame_time(), self.observer.rejected_frames())
    }

    /// Restart the observer at a known pose.
    pub fn reset(&mut self, reset: &ObserverReset) {
        self.observer.reset(reset);
    }
}

/// Stage 2: the supervisor's mode machine.
pub(crate) struct ModeStage {
    machine: ModeMachine,
    mode: Mode,
}

/// The mode chosen this cycle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ModeDecision {
    /// The mode the plan is computed in.
    pub mode: Mode,
    /// The mode differs from the previous cycle's.
    pub entered: bool,
    /// Mode transitions since start.
    pub transitions: u64,
}

impl ModeStage {
    /// The machine for `settings`, starting balanced.
    pub fn new(settings: SupervisorSettings) -> Self {
        Self {
            machine: ModeMachine::new(settings),
            mode: Mode::Balanced,
        }
    }

    /// Step the machine with the frame's time, the estimate and where the
    /// safety stage ended the previous cycle (`Stopping`: repeated faults;
    /// `Nominal`: the planning works).
    pub fn choose(
        &mut self,
        sensors: &SensorFrame,
        estimate: &CycleEstimate,
        previous_fallback: FallbackState,
    ) -> ModeDecision {
        let v = estimate.state.base.velocity_m_s;
        let previous_mode = self.mode;
        self.mode = self.machine.update(&MachineInput {
            time_s: sensors.timestamp_ns as f64 * 1e-9,
            tilt: estimate.tilt(),
            base_speed_m_s: (v[0] * v[0] + v[1] * v[1]).sqrt(),
            fault_stop: previous_fallback == FallbackState::Stopping,
            planning_ok: previous_fallback == FallbackState::Nominal,
        });
        ModeDecision {
            mode: self.mode,
            entered: previous_mode != self.mode,
            transitions: self.machine.transitions(),
        }
    }

    /// The mode of the last decision (balanced before the first).
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The machine (its transitions, dwell times).
    pub fn machine(&self) -> &ModeMachine {
        &self.machine
    }

    /// Back to balanced, the machine restarted.
    pub fn reset(&mut self) {
        self.machine.reset();
        self.mode = Mode::Balanced;
    }
}
