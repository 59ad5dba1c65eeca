//! The push meter: what a push did to the robot, from the ground truth, and
//! how the controller's modes went.

use omnimpc_controller::CycleFault;
use omnimpc_sim::Push;

use super::TimingMeter;
use crate::TestbenchError;
use crate::push::PushSummary;
use crate::run_loop::{Boundary, Cycle, Meter};

/// Measures a [`PushSummary`] of a run with `push`; the planning time of the
/// `tilting` cycles through a [`TimingMeter`]. Cycles without a ground truth
/// are skipped.
#[derive(Clone, Debug)]
pub struct PushMeter {
    push: Push,
    direction: (f64, f64),
    summary: PushSummary,
    start_position: Option<[f64; 3]>,
    min_along: f64,
    previous_tilt: f64,
    previous_touching: [bool; 3],
    landing_seen: bool,
    transitions_at_landing: u64,
    tilting: TimingMeter,
    last_speed: f64,
}

impl PushMeter {
    /// A meter of `push` on ground of `slope_deg`, the controller running
    /// `strategy` (its name; `"none"` without a controller).
    pub fn new(push: &Push, slope_deg: f64, strategy: &str) -> Self {
        let a = push.direction_deg.to_radians();
        Self {
            summary: PushSummary {
                strategy: strategy.to_string(),
                force_n: push.force_n,
                duration_s: push.duration_s,
                direction_deg: push.direction_deg,
                slope_deg,
                impulse_n_s: push.force_n * push.duration_s,
                detection_delay_s: -1.0,
                ..PushSummary::default()
            },
            push: push.clone(),
            direction: (a.cos(), a.sin()),
            start_position: None,
            min_along: 0.0,
            previous_tilt: 0.0,
            previous_touching: [true; 3],
            landing_seen: false,
            transitions_at_landing: 0,
            tilting: TimingMeter::in_mode("tilting"),
            last_speed: 0.0,
        }
    }

    /// The summary (complete once the run has finished).
    pub fn summary(&self) -> &PushSummary {
        &self.summary
    }

    /// The summary, by value.
    pub fn into_summary(self) -> PushSummary {
        self.summary
    }

    fn controller_cycle(&mut self, cycle: &Cycle<'_>, t: f64) -> Result<(), TestbenchError> {
        let Some(c) = cycle.controller else {
            return Ok(());
        };
        let (s, d) = (&mut self.summary, c.diagnostics());
        let mode = d.mode_name();
        if !s.modes.iter().any(|m| m == mode) {
            s.modes.push(mode.to_string());
        }
        s.mode_transitions = d.mode_transitions;
        if s.final_mode != mode {
            s.final_mode = mode.to_string();
        }
        if mode == "landing" && !self.landing_seen {
            self.landing_seen = true;
            self.transitions_at_landing = d.mode_transitions;
        }
        if mode == "tilting" {
            if s.tilting_cycles == 0 {
                s.detection_delay_s = t - self.push.start_s;
                s.first_impact_step = d.impact_step;
            }
            s.tilting_cycles += 1;
        }
        s.max_qp_count = s.max_qp_count.max(d.qp_count);
        if d.fault != CycleFault::None {
            s.fault_cycles += 1;
        }
        s.leg_ik_failures += u64::from(d.leg_ik_failed);
        s.body_clamp_cycles += u64::from(d.body_clamp_m > 0.0);
        self.tilting.cycle(cycle)
    }
}

impl Meter for PushMeter {
    fn cycle(&mut self, cycle: &Cycle<'_>) -> Result<(), TestbenchError> {
        let Some(truth) = cycle.truth else {
            return Ok(());
        };
        let (t, dt, push_start) = (truth.time_s, cycle.dt_s, self.push.start_s);
        let s = &mut self.summary;
        if t >= push_start && self.start_position.is_none() {
            self.start_position = Some(truth.base_position_m);
        }
        let touching = truth.wheels_touching;
        let all_down = touching.iter().all(|&w| w);
        if !all_down {
            s.time_on_two_wheels_s += dt;
            if t >= push_start {
                s.last_lift_after_push_s = t - push_start;
            }
        }
        if all_down && self.previous_touching.iter().any(|&w| !w) {
            s.impact_velocity_rad_s = ((self.previous_tilt - truth.tilt_rad) / dt).max(0.0);
        }
        self.previous_touching = touching;
        self.previous_tilt = truth.tilt_rad;
        s.max_tilt_deg = s.max_tilt_deg.max(truth.tilt_rad.to_degrees());
        s.fallen |= truth.fallen;
        let v = truth.base_velocity_m_s;
        self.last_speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
        s.max_base_speed_m_s = s.max_base_speed_m_s.max(self.last_speed);
        if let Some(p0) = self.start_position {
            let p = truth.base_position_m;
            let (dx, dy) = self.direction;
            self.min_along = self
                .min_along
                .min((p[0] - p0[0]) * dx + (p[1] - p0[1]) * dy);
        }
        self.controller_cycle(cycle, t)
    }

    fn finish(&mut self, end: &Boundary<'_>) -> Result<(), TestbenchError> {
        let s = &mut self.summary;
        if self.landing_seen {
            s.transitions_after_landing = s.mode_transitions - self.transitions_at_landing;
        }
        let Some(end) = end.truth else {
            return Ok(());
        };
        if let Some(p0) = self.start_position {
            let p = end.base_position_m;
            s.base_travel_m = ((p[0] - p0[0]).powi(2) + (p[1] - p0[1]).powi(2)).sqrt();
        }
        s.backed_up = self.min_along < -0.02;
        s.tilting_time_median_us = self.tilting.median_us();
        s.tilting_time_p99_us = self.tilting.p99_us();
        s.recovered = !s.fallen
            && end.wheels_touching.iter().all(|&w| w)
            && self.last_speed < 0.05
            && s.last_lift_after_push_s <= 3.0;
        Ok(())
    }
}
