//! The limit-respecting preview floor of a velocity reference: the best a
//! base that respects the configured limits could do knowing the whole
//! reference ahead. Computed from the limits alone, independently of the
//! MPC, as one small QP over the course.
//!
//! The base starts at rest; each axis (forward, leftward, yaw) is a double
//! integrator of a jerk held over steps of `step_s`: acceleration
//! `a_(k+1) = a_k + h j_k`, velocity `v_(k+1) = v_k + h a_k + h²/2 j_k`.
//! The QP minimises `sum_k |v_lin,k - r_lin,k|² + (w_k - r_wz,k)²` (m/s and
//! rad/s taken alike) over the samples `k h`, `k = 1..M`, the reference
//! taken at `k h - lag` (the course meter compares the velocity at the end
//! of a control cycle with the reference at its start: `lag` = the control
//! period), subject to
//! `|j| <= jerk limit` (the linear axes; the yaw has none), `|v|` and `|a|`
//! within their limits per axis (a box: the linear speed and acceleration
//! limits are applied per axis, not to the norm, which can only lower the
//! floor) and every wheel's speed within its limit (the omniwheel map of
//! the twist, rows coupling the axes). Solved by clarabel.

use omnimpc_controller::{Controller, Course};
use omnimpc_model::{BaseTwist, OmniwheelKinematics};
use omnimpc_qp_formulation::{ClarabelSettings, ClarabelSolver, DenseQp, QpError, QpSolver};

use super::AxisLimits;

/// The preview floor of one course.
#[derive(Clone, Debug, PartialEq)]
pub struct PreviewFloor {
    /// RMS over the samples of the floor's linear velocity minus the
    /// reference, m/s.
    pub linear_rms_m_s: f64,
    /// The same of the yaw rate, rad/s.
    pub yaw_rate_rms_rad_s: f64,
    /// The floor's twist `[vx, vy, wz]` at the samples `k h`, `k = 1..M`.
    pub twists: Vec<[f64; 3]>,
}

/// Limits of the preview floor.
#[derive(Clone, Debug)]
pub struct PreviewFloorLimits {
    /// Each linear axis.
    pub linear: AxisLimits,
    /// The yaw (its jerk may be infinite: no limit).
    pub yaw: AxisLimits,
    /// The wheel map.
    pub omniwheel: OmniwheelKinematics,
    /// Largest |wheel speed|, rad/s.
    pub wheel_speed_rad_s: f64,
}

impl PreviewFloorLimits {
    /// `controller`'s configured limits and wheel map (no yaw jerk limit).
    pub fn for_controller(controller: &Controller) -> Self {
        let l = &controller.config().mpc.limits;
        Self {
            linear: AxisLimits {
                velocity: l.base_velocity_m_s,
                acceleration: l.base_acceleration_m_s2,
                jerk: l.base_jerk_m_s3,
            },
            yaw: AxisLimits {
                velocity: l.yaw_rate_rad_s,
                acceleration: l.yaw_acceleration_rad_s2,
                jerk: f64::INFINITY,
            },
            omniwheel: controller.model().omniwheel.clone(),
            wheel_speed_rad_s: l.wheel_speed_rad_s,
        }
    }
}

/// Rows of the QP per sample: velocity and acceleration of each axis, the
/// three wheels.
const ROWS: usize = 9;

/// The preview floor of `course` under `limits`, jerk held over `step_s`
/// (the course's duration in whole steps), the reference `lag_s` behind.
pub fn preview_floor(
    course: &Course,
    limits: &PreviewFloorLimits,
    step_s: f64,
    lag_s: f64,
) -> Result<PreviewFloor, QpError> {
    let h = step_s;
    let m = (course.duration_s / h).round() as usize;
    let n = 3 * m;
    let mut qp = DenseQp::zeros(n, ROWS * m);
    // v_k (k = 1..M) of axis i = sum_{t<k} h² (k - t - 1/2) j_t; a_k = sum h j_t
    let velocity = |k: usize, t: usize| h * h * (k as f64 - t as f64 - 0.5);
    // the wheel map as a matrix: wheel speeds of unit twists
    let unit = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]].map(|u| {
        limits.omniwheel.wheel_speeds(&BaseTwist {
            vx_m_s: u[0],
            vy_m_s: u[1],
            wz_rad_s: u[2],
        })
    });
    let axis_limits = [limits.linear, limits.linear, limits.yaw];
    for k in 1..=m {
        let r = course.reference_at(k as f64 * h - lag_s);
        let row = ROWS * (k - 1);
        for i in 0..3 {
            for t in 0..k {
                let (c, vi) = (velocity(k, t), i * m + t);
                qp.constraints[(row + i, vi)] = c;
                qp.constraints[(row + 3 + i, vi)] = h;
                for w in 0..3 {
                    qp.constraints[(row + 6 + w, vi)] += unit[i][w] * c;
                }
                // objective: (v_k - r_k)² = (c . j - r)²
                qp.gradient[vi] -= c * r[i];
                for u in 0..k {
                    qp.hessian[(vi, i * m + u)] += c * velocity(k, u);
                }
            }
            let l = axis_limits[i];
            (qp.lower[row + i], qp.upper[row + i]) = (-l.velocity, l.velocity);
            (qp.lower[row + 3 + i], qp.upper[row + 3 + i]) = (-l.acceleration, l.acceleration);
        }
        for w in 0..3 {
            let s = limits.wheel_speed_rad_s;
            (qp.lower[row + 6 + w], qp.upper[row + 6 + w]) = (-s, s);
        }
    }
    for i in 0..3 {
        let j = axis_limits[i].jerk;
        for t in 0..m {
            let vi = i * m + t;
            // a jerk that no sample sees (the last) is kept at zero by a
            // tiny regularisation
            qp.hessian[(vi, vi)] += 1e-9;
            if j.is_finite() {
                (qp.bounds_lower[vi], qp.bounds_upper[vi]) = (-j, j);
            }
        }
    }
    let mut solver = ClarabelSolver::new(ClarabelSettings::default())?;
    solver.prepare(&qp)?;
    solver.solve(&qp)?;
    let x = solver.solution();
    let mut twists = Vec::with_capacity(m);
    let (mut lin, mut yaw) = (0.0, 0.0);
    for k in 1..=m {
        let r = course.reference_at(k as f64 * h - lag_s);
        let v: [f64; 3] =
            [0, 1, 2].map(|i| (0..k).map(|t| velocity(k, t) * x[i * m + t]).sum::<f64>());
        lin += (v[0] - r[0]).powi(2) + (v[1] - r[1]).powi(2);
        yaw += (v[2] - r[2]).powi(2);
        twists.push(v);
    }
    let mf = m.max(1) as f64;
    Ok(PreviewFloor {
        linear_rms_m_s: (lin / mf).sqrt(),
        yaw_rate_rms_rad_s: (yaw / mf).sqrt(),
        twists,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meters::CausalFloor;

    fn limits() -> PreviewFloorLimits {
        let c = Controller::new(omnimpc_controller::Config::default()).unwrap();
        PreviewFloorLimits::for_controller(&c)
    }

    /// A step from rest to 0.5 m/s at 1 s, held to 4 s: knowing it ahead,
    /// the base starts before the step and is, on average, closer than the
    /// causal floor (which starts at the step); it respects the limits.
    #[test]
    fn knowing_a_step_ahead_beats_the_causal_floor_within_the_limits() {
        let course = Course::step(0.5, 0.0, 1.0, 4.0);
        let l = limits();
        let h = 0.02;
        let floor = preview_floor(&course, &l, h, 0.0).unwrap();
        let c = Controller::new(omnimpc_controller::Config::default()).unwrap();
        let mut causal = CausalFloor::for_controller(&c);
        let mut sum = 0.0;
        let k = floor.twists.len();
        for i in 1..=k {
            let r = course.reference_at(i as f64 * h);
            let v = causal.step(course.reference_at((i - 1) as f64 * h), h);
            sum += (v[0] - r[0]).powi(2);
        }
        let causal_rms = (sum / k as f64).sqrt();
        assert!(
            floor.linear_rms_m_s < 0.8 * causal_rms,
            "{floor:?} {causal_rms}"
        );
        // it moves before the step and never beyond the limits
        assert!(floor.twists[(0.9 / h) as usize][0] > 0.01);
        let mut previous = [0.0; 3];
        for v in &floor.twists {
            assert!(v[0] <= l.linear.velocity + 1e-6);
            assert!((v[0] - previous[0]).abs() / h <= l.linear.acceleration + 1e-3);
            previous = *v;
        }
        assert!((floor.twists[k - 1][0] - 0.5).abs() < 1e-3);
    }
}
