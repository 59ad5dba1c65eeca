//! The data one control cycle passes from stage to stage, and the
//! diagnostics assembled from it once at the end.

use omnimpc_model::WheelId;
use omnimpc_observer::FrameTime;
use omnimpc_supervisor::{Mode, RecoveryStrategy};

use crate::actuation::Actuated;
use crate::config::SolverBackend;
use crate::diagnostics::{CycleFault, Diagnostics};
use crate::estimation::{CycleEstimate, ModeDecision};
use crate::planner::PlanReport;
use crate::safety::FallbackState;

/// What the stages of one cycle found, in the order they run; a stage that
/// did not run (the observer rejected the frame, so no mode was chosen and
/// nothing planned) leaves its part empty.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Cycle {
    /// Stage 1: the estimate.
    pub estimate: Option<CycleEstimate>,
    /// Stage 2: the mode.
    pub decision: Option<ModeDecision>,
    /// Stage 3: what the planner did.
    pub plan: PlanReport,
    /// Stage 4: why the fresh plan was not used, if it was not.
    pub fault: CycleFault,
    /// Stage 1: how the frame's timestamp was judged.
    pub frame_time: FrameTime,
    /// Stage 1: frames rejected in a row for their timestamps, up to this one.
    pub rejected_frames: u32,
}

/// The controller's state after the cycle, which the diagnostics report too.
pub(crate) struct After {
    /// The mode the plan was computed in (the previous one without a decision).
    pub mode: Mode,
    /// `[supervisor] strategy`.
    pub strategy: RecoveryStrategy,
    /// The primary solver's backend.
    pub backend: SolverBackend,
    /// Where the fallback is.
    pub fallback: FallbackState,
    /// Cycles since the last fresh plan.
    pub fallback_cycles: u32,
}

impl Cycle {
    /// The diagnostics of the cycle, stage 5's result `actuated` and the state `after` it.
    pub fn diagnostics(
        &self,
        timestamp_ns: u64,
        after: &After,
        actuated: &Actuated,
    ) -> Diagnostics {
        let plan = &self.plan;
        let mut d = Diagnostics {
            timestamp_ns,
            mode: Some(after.mode),
            strategy: Some(after.strategy),
            mode_lifted_wheel: self.decision.and_then(|m| m.mode.lifted_wheel()),
            impact_step: plan.impact_step,
            impact_time_s: plan.impact_time_s,
            impact_rate_rad_s: plan.impact_rate_rad_s,
            recovery_feasible: plan.recovery_feasible,
            recovery_decision: plan.recovery_decision,
            qp_count: plan.qp_count,
            mode_transitions: self.decision.map_or(0, |m| m.transitions),
            fault: self.fault,
            frame_time: self.frame_time,
            rejected_frames: self.rejected_frames,
            fallback: Some(after.fallback),
            fallback_cycles: after.fallback_cycles,
            min_planned_cop_margin_m: plan.min_planned_cop_margin_m,
            max_slack: plan.max_slack,
            solver: Some(if plan.used_fallback_solver {
                SolverBackend::Clarabel
            } else {
                after.backend
            }),
            qp_iterations: plan.qp_iterations,
            qp_time_us: plan.qp_time_us,
            commanded_twist: [
                actuated.twist.vx_m_s,
                actuated.twist.vy_m_s,
                actuated.twist.wz_rad_s,
            ],
            wheel_scale: actuated.report.wheel_scale,
            leg_ik_failed: actuated.report.leg_ik_failed,
            body_clamp_m: actuated.report.body_clamp_m,
            search_budget_spent: plan.budget_spent,
            landing_handover: plan.landing_handover,
            tilt_disturbance_rad_s2: plan.tilt_disturbance_rad_s2,
            ..Diagnostics::default()
        };
        if let Some(estimate) = &self.estimate {
            let e = &estimate.state;
            let flags = e.flags;
            d.sensor_rejected = flags.wheel_speeds_rejected
                || flags.leg_joints_rejected
                || flags.accelerometer_rejected
                || flags.gyroscope_rejected;
            d.base_position_m = e.base.position_m;
            d.base_velocity_m_s = e.base.velocity_m_s;
            d.body_offset_m = e.body_offset_m;
            d.yaw_rad = e.yaw_rad;
            d.slope_rad = e.slope.inclination_rad;
            d.slope_heading_rad = e.slope.downhill_heading_rad;
            d.wheel_slip = flags.wheel_slip;
            d.slip_score = e.diagnostics.slip_score;
            if let Some(t) = e.tilt {
                d.tilt_angle_rad = t.angle_rad;
                d.tilt_lifted_wheel = WheelId::from_index(t.lifted_wheel);
            }
            if let Some(cop) = estimate.cop_m {
                d.cop_m = cop;
            }
        }
        d
    }
}
