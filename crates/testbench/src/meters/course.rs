//! The course meter: how well a run tracked its reference and how safe it
//! was, from the ground truth.

use omnimpc_controller::{Controller, CycleFault, RateLimitedReference};
use omnimpc_model::LegKinematics;

use super::{CausalFloor, true_cop_margin};
use crate::TestbenchError;
use crate::closed_loop::CourseSummary;
use crate::run_loop::{Boundary, Cycle, Meter};
use crate::stats::Rms;

/// Measures a [`CourseSummary`]: tracking of the reference rate-limited at
/// the configured accelerations and of the reference as given next to its
/// causal floor ([`CausalFloor`]), overshoot and sideways drift, the true CoP margin, lifted wheels, tilt,
/// falls, speeds, the true body offset and the faults. Cycles without a
/// ground truth (a log) are skipped.
#[derive(Clone, Debug)]
pub struct CourseMeter {
    acceleration_m_s2: f64,
    yaw_acceleration_rad_s2: f64,
    leg: LegKinematics,
    limited: RateLimitedReference,
    floor: Option<CausalFloor>,
    raw: Rms,
    floor_rms: Rms,
    raw_yaw: Rms,
    floor_yaw: Rms,
    /// Per axis: the direction of the last change of the reference and the value it went to.
    last_change: [(f64, f64); 3],
    previous_target: [f64; 3],
    summary: CourseSummary,
    lifted: [bool; 3],
    tracking: Rms,
    yaw_rate: Rms,
    offset_sum: [f64; 2],
    measured: u64,
    start: [f64; 3],
    previous_vx: f64,
}

impl CourseMeter {
    /// A meter judging tracking against a reference limited to
    /// `acceleration_m_s2` and `yaw_acceleration_rad_s2` (the controller's
    /// limits), computing the body offset through `leg`.
    pub fn new(acceleration_m_s2: f64, yaw_acceleration_rad_s2: f64, leg: LegKinematics) -> Self {
        Self {
            acceleration_m_s2,
            yaw_acceleration_rad_s2,
            leg,
            limited: RateLimitedReference::default(),
            floor: None,
            raw: Rms::default(),
            floor_rms: Rms::default(),
            raw_yaw: Rms::default(),
            floor_yaw: Rms::default(),
            last_change: [(0.0, 0.0); 3],
            previous_target: [0.0; 3],
            summary: CourseSummary {
                min_cop_margin_m: f64::INFINITY,
                ..CourseSummary::default()
            },
            lifted: [false; 3],
            tracking: Rms::default(),
            yaw_rate: Rms::default(),
            offset_sum: [0.0; 2],
            measured: 0,
            start: [0.0; 3],
            previous_vx: 0.0,
        }
    }

    /// A meter with `controller`'s limits (the rate limit and the causal
    /// floor) and leg kinematics.
    pub fn for_controller(controller: &Controller) -> Self {
        let limits = &controller.config().mpc.limits;
        Self::new(
            limits.base_acceleration_m_s2,
            limits.yaw_acceleration_rad_s2,
            controller.model().leg.clone(),
        )
        .with_floor(CausalFloor::for_controller(controller))
    }

    /// The meter judging the raw error against `floor` too (without one the
    /// floor reads 0).
    pub fn with_floor(mut self, floor: CausalFloor) -> Self {
        self.floor = Some(floor);
        self
    }

    /// The raw error, the floor, overshoot and drift of one cycle.
    fn raw_cycle(&mut self, target: [f64; 3], v: [f64; 3], dt: f64) {
        let s = &mut self.summary;
        let norm = |x: f64, y: f64| (x * x + y * y).sqrt();
        self.raw.add(norm(v[0] - target[0], v[1] - target[1]));
        self.raw_yaw.add(v[2] - target[2]);
        if let Some(floor) = self.floor.as_mut() {
            let f = floor.step(target, dt);
            self.floor_rms.add(norm(f[0] - target[0], f[1] - target[1]));
            self.floor_yaw.add(f[2] - target[2]);
        }
        for i in 0..3 {
            let change = target[i] - self.previous_target[i];
            if change.abs() > 1e-12 {
                self.last_change[i] = (change.signum(), target[i]);
            }
            let (direction, to) = self.last_change[i];
            let over = direction * (v[i] - to);
            if i < 2 {
                s.max_overshoot_m_s = s.max_overshoot_m_s.max(over);
            } else {
                s.max_yaw_rate_overshoot_rad_s = s.max_yaw_rate_overshoot_rad_s.max(over);
            }
        }
        self.previous_target = target;
        let speed = norm(target[0], target[1]);
        if speed > 1e-9 {
            let across = (target[0] * v[1] - target[1] * v[0]).abs() / speed;
            s.max_sideways_drift_m_s = s.max_sideways_drift_m_s.max(across);
        }
    }

    /// The summary (complete once the run has finished).
    pub fn summary(&self) -> &CourseSummary {
        &self.summary
    }

    /// The summary, by value.
    pub fn into_summary(self) -> CourseSummary {
        self.summary
    }
}

impl Meter for CourseMeter {
    fn start(&mut self, start: &Boundary<'_>) -> Result<(), TestbenchError> {
        if let Some(truth) = start.truth {
            self.start = truth.base_position_m;
        }
        Ok(())
    }

    fn cycle(&mut self, cycle: &Cycle<'_>) -> Result<(), TestbenchError> {
        let Some(truth) = cycle.truth else {
            return Ok(());
        };
        let dt = cycle.dt_s;
        let expected = self.limited.step(
            cycle.target,
            dt,
            self.acceleration_m_s2,
            self.yaw_acceleration_rad_s2,
        );
        let v = truth.base_twist_in_heading;
        self.raw_cycle(cycle.target, v, dt);
        let s = &mut self.summary;
        let e = [v[0] - expected[0], v[1] - expected[1]];
        let e_norm = (e[0] * e[0] + e[1] * e[1]).sqrt();
        self.tracking.add(e_norm);
        self.yaw_rate.add(v[2] - expected[2]);
        self.measured += 1;
        s.tracking_max_m_s = s.tracking_max_m_s.max(e_norm);
        s.min_cop_margin_m = s.min_cop_margin_m.min(true_cop_margin(truth));
        if truth.wheels_touching.iter().any(|&w| !w) {
            s.cycles_with_a_wheel_lifted += 1;
        }
        for w in 0..3 {
            self.lifted[w] |= !truth.wheels_touching[w];
        }
        s.max_tilt_deg = s.max_tilt_deg.max(truth.tilt_rad.to_degrees());
        s.fallen |= truth.fallen;
        s.max_forward_speed_m_s = s.max_forward_speed_m_s.max(v[0]);
        s.max_forward_acceleration_m_s2 = s
            .max_forward_acceleration_m_s2
            .max((v[0] - self.previous_vx) / dt);
        self.previous_vx = v[0];
        let (offset, _) = self.leg.body_offset(&truth.leg_joint_positions_rad);
        self.offset_sum[0] += offset[0];
        self.offset_sum[1] += offset[1];
        if cycle
            .controller
            .is_some_and(|c| c.diagnostics().fault != CycleFault::None)
        {
            s.fault_cycles += 1;
        }
        s.cycles = cycle.index + 1;
        Ok(())
    }

    fn finish(&mut self, end: &Boundary<'_>) -> Result<(), TestbenchError> {
        let s = &mut self.summary;
        let nf = self.measured.max(1) as f64;
        s.duration_s = s.cycles as f64 * end.dt_s;
        s.tracking_rms_m_s = self.tracking.value();
        s.yaw_rate_rms_rad_s = self.yaw_rate.value();
        s.raw_tracking_rms_m_s = self.raw.value();
        s.floor_rms_m_s = self.floor_rms.value();
        s.floor_ratio = if s.floor_rms_m_s > 0.0 {
            s.raw_tracking_rms_m_s / s.floor_rms_m_s
        } else {
            0.0
        };
        s.raw_yaw_rate_rms_rad_s = self.raw_yaw.value();
        s.floor_yaw_rate_rms_rad_s = self.floor_yaw.value();
        s.mean_body_offset_base_m = [self.offset_sum[0] / nf, self.offset_sum[1] / nf];
        s.wheels_lifted = self.lifted.iter().filter(|&&l| l).count();
        s.wheels_lifted_names = (0..3)
            .filter(|&w| self.lifted[w])
            .map(|w| omnimpc_hw_interface::WHEEL_NAMES[w].to_string())
            .collect();
        if let Some(truth) = end.truth {
            let (a, b) = (self.start, truth.base_position_m);
            s.travel_m = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        }
        Ok(())
    }
}
