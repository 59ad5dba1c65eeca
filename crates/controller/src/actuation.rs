//! From the plan's first sample to actuator targets: base twist -> wheel speeds,
//! body offset `c - b` -> leg joint targets (docs/math.md §12).

use omnimpc_hw_interface::{CommandFrame, SensorFrame};
use omnimpc_model::{BaseTwist, LegAngles, LegReach, ModelError, RobotModel, WheelId};
use omnimpc_observer::AppliedCommand;

use crate::safety::MotionSample;

/// What the actuation stage had to do to the requested motion.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuationReport {
    /// Factor (<= 1) by which the wheel speeds were scaled to respect the wheel limit.
    pub wheel_scale: f64,
    /// The leg IK could not reach the target: the previous joint targets were held.
    pub leg_ik_failed: bool,
    /// How far the body offset target was moved into the reach box, m (0
    /// when the plan kept inside it).
    pub body_clamp_m: f64,
}

/// Turns planned base velocities and body offsets into wheel and joint targets.
#[derive(Clone, Debug)]
pub struct Actuation {
    model: RobotModel,
    wheel_speed_limit_rad_s: f64,
    last_leg_targets_rad: LegAngles,
    reach: Option<LegReach>,
    body_clamp_m: f64,
}

impl Actuation {
    /// For `model`, with the wheel speed limit `wheel_speed_limit_rad_s` (rad/s).
    pub fn new(model: RobotModel, wheel_speed_limit_rad_s: f64) -> Self {
        Self {
            model,
            wheel_speed_limit_rad_s,
            last_leg_targets_rad: [0.0; 3],
            reach: None,
            body_clamp_m: 0.0,
        }
    }

    /// Clamp the body offset targets to `reach` (base frame) before the leg
    /// IK: the box the MPC bounds the plan by, so the IK solves every target.
    pub fn set_reach(&mut self, reach: LegReach) {
        self.reach = Some(reach);
    }

    /// How far the last [`leg_targets`](Self::leg_targets) moved its target
    /// into the reach box, m.
    pub fn body_clamp_m(&self) -> f64 {
        self.body_clamp_m
    }

    /// The robot model used.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The twist of the ground frame's origin (base frame) for a base-mass
    /// velocity `base_velocity_m_s` (world frame), yaw `yaw_rad` and yaw rate
    /// `yaw_rate_rad_s`: `v_origin = v_b - w x r_b`, rotated into the base frame.
    pub fn base_twist(
        &self,
        base_velocity_m_s: [f64; 2],
        yaw_rad: f64,
        yaw_rate_rad_s: f64,
    ) -> BaseTwist {
        let (s, c) = yaw_rad.sin_cos();
        // Velocity of b in the base frame.
        let vb = [
            c * base_velocity_m_s[0] + s * base_velocity_m_s[1],
            -s * base_velocity_m_s[0] + c * base_velocity_m_s[1],
        ];
        let r = self.model.base_mass_position_m();
        BaseTwist {
            vx_m_s: vb[0] + yaw_rate_rad_s * r[1],
            vy_m_s: vb[1] - yaw_rate_rad_s * r[0],
            wz_rad_s: yaw_rate_rad_s,
        }
    }

    /// Wheel speed targets (rad/s, driver order) for `twist`, scaled down
    /// uniformly (direction kept) if any wheel would exceed the limit. Returns
    /// the speeds and the scale applied. Non-finite twists give zero speeds and
    /// scale 0.
    pub fn wheel_speeds(&self, twist: &BaseTwist) -> ([f64; 3], f64) {
        let w = self.model.omniwheel.wheel_speeds(twist);
        if w.iter().any(|v| !v.is_finite()) {
            return ([0.0; 3], 0.0);
        }
        let largest = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if largest > self.wheel_speed_limit_rad_s {
            let k = self.wheel_speed_limit_rad_s / largest;
            ([w[0] * k, w[1] * k, w[2] * k], k)
        } else {
            (w, 1.0)
        }
    }

    /// Wheel speed targets (rad/s, driver order) for `twist` while the robot
    /// tilts on the two wheels other than `lifted` (docs/math.md §11, "On two
    /// wheels"): the two grounded wheels realise the twist and are scaled
    /// down together (the direction of their motion kept) if one would exceed
    /// the limit; the lifted wheel is commanded for its landing, its rim speed
    /// the ground speed at its contact point under the twist (the full
    /// omniwheel map), clamped to the limit on its own, so it never scales
    /// the grounded pair. Returns the speeds and the grounded pair's scale.
    /// Non-finite twists give zero speeds and scale 0.
    pub fn wheel_speeds_on_two(&self, twist: &BaseTwist, lifted: WheelId) -> ([f64; 3], f64) {
        let mut w = self.model.omniwheel.wheel_speeds(twist);
        if w.iter().any(|v| !v.is_finite()) {
            return ([0.0; 3], 0.0);
        }
        let lifted = lifted.index();
        let limit = self.wheel_speed_limit_rad_s;
        let largest = (0..3)
            .filter(|&i| i != lifted)
            .fold(0.0f64, |m, i| m.max(w[i].abs()));
        let k = if largest > limit {
            limit / largest
        } else {
            1.0
        };
        for (i, v) in w.iter_mut().enumerate() {
            if i == lifted {
                *v = v.clamp(-limit, limit);
            } else {
                *v *= k;
            }
        }
        (w, k)
    }

    /// Leg joint targets (rad, driver order) that put the upper body at the
    /// offset `body_offset_m` = `c - b` (world frame) with the base at yaw
    /// `yaw_rad`, the offset first clamped to the reach box if one is set. On
    /// an unreachable or non-finite target the previous targets are held and
    /// the error returned alongside.
    pub fn leg_targets(
        &mut self,
        body_offset_m: [f64; 2],
        yaw_rad: f64,
    ) -> (LegAngles, Option<ModelError>) {
        let (s, c) = yaw_rad.sin_cos();
        let mut local = [
            c * body_offset_m[0] + s * body_offset_m[1],
            -s * body_offset_m[0] + c * body_offset_m[1],
        ];
        self.body_clamp_m = 0.0;
        if let Some(reach) = &self.reach
            && local.iter().all(|v| v.is_finite())
        {
            (local, self.body_clamp_m) = reach.clamp(local);
        }
        match self
            .model
            .leg
            .inverse(local, self.model.torso_pitch_rad, self.last_leg_targets_rad)
        {
            Ok(solution) => {
                self.last_leg_targets_rad = solution.angles_rad;
                (solution.angles_rad, None)
            }
            Err(e) => (self.last_leg_targets_rad, Some(e)),
        }
    }

    /// Restart the IK from the given joint angles (e.g. the measured ones at start-up).
    pub fn reset_leg(&mut self, angles_rad: LegAngles) {
        let (lower, upper) = self.model.leg.limits_rad();
        for k in 0..3 {
            let v = if angles_rad[k].is_finite() {
                angles_rad[k]
            } else {
                0.0
            };
            self.last_leg_targets_rad[k] = v.clamp(lower[k], upper[k]);
        }
    }
}

/// Stage 5 of the cycle: the motion to wheel and joint targets, and the
/// command the observer is told was applied.
pub(crate) struct Actuator {
    actuation: Actuation,
    applied: AppliedCommand,
    started: bool,
}

/// What the actuation stage commanded this cycle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Actuated {
    /// The targets sent.
    pub command: CommandFrame,
    /// The base twist commanded.
    pub twist: BaseTwist,
    /// How the wheel limit and the leg IK changed the motion.
    pub report: ActuationReport,
}

impl Actuator {
    /// For `model`, with the wheel speed limit `wheel_speed_limit_rad_s` (rad/s).
    pub fn new(model: RobotModel, wheel_speed_limit_rad_s: f64) -> Self {
        Self {
            actuation: Actuation::new(model, wheel_speed_limit_rad_s),
            applied: AppliedCommand::default(),
            started: false,
        }
    }

    /// The robot model used.
    pub fn model(&self) -> &RobotModel {
        self.actuation.model()
    }

    /// Clamp the body offset targets to `reach` ([`Actuation::set_reach`]).
    pub fn set_reach(&mut self, reach: LegReach) {
        self.actuation.set_reach(reach);
    }

    /// The command applied since the last frame (the observer's input).
    pub fn applied(&self) -> &AppliedCommand {
        &self.applied
    }

    /// On the first frame (after a reset): the leg IK starts from the measured joints.
    pub fn begin(&mut self, sensors: &SensorFrame) {
        if !self.started {
            self.actuation.reset_leg(sensors.leg_joint_positions_rad);
            self.started = true;
        }
    }

    /// Command `motion`; `jerks` are the fresh plan's first jerks (base,
    /// upper body), `None` in the fallback (the observer is then told zero
    /// jerk); `lifted` the wheel in the air while the mode is tilting (the
    /// wheels are then commanded on two, [`Actuation::wheel_speeds_on_two`]).
    pub fn actuate(
        &mut self,
        timestamp_ns: u64,
        motion: &MotionSample,
        jerks: Option<[[f64; 2]; 2]>,
        lifted: Option<WheelId>,
    ) -> Actuated {
        let twist = self.actuation.base_twist(
            motion.base_velocity_m_s,
            motion.yaw_rad,
            motion.yaw_rate_rad_s,
        );
        let (wheels, wheel_scale) = match lifted {
            Some(wheel) => self.actuation.wheel_speeds_on_two(&twist, wheel),
            None => self.actuation.wheel_speeds(&twist),
        };
        let (legs, ik_error) = self
            .actuation
            .leg_targets(motion.body_offset_m, motion.yaw_rad);
        let [base_jerk, upper_body_jerk] = jerks.unwrap_or([[0.0; 2]; 2]);
        self.applied = AppliedCommand {
            base_jerk_m_s3: base_jerk,
            upper_body_jerk_m_s3: upper_body_jerk,
            base_twist: twist,
        };
        Actuated {
            command: CommandFrame {
                timestamp_ns,
                wheel_speed_targets_rad_s: wheels,
                leg_joint_targets_rad: legs,
            },
            twist,
            report: ActuationReport {
                wheel_scale,
                leg_ik_failed: ik_error.is_some(),
                body_clamp_m: self.actuation.body_clamp_m(),
            },
        }
    }

    /// Forget the applied command; the next frame restarts the leg IK.
    pub fn reset(&mut self) {
        self.applied = AppliedCommand::default();
        self.started = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn actuation() -> Actuation {
        Actuation::new(RobotModel::pepper().expect("model"), 6.28319)
    }

    #[test]
    fn forward_half_metre_per_second_is_at_the_wheel_limit_and_faster_is_scaled() {
        let a = actuation();
        let twist = a.base_twist([0.5, 0.0], 0.0, 0.0);
        let (w, k) = a.wheel_speeds(&twist);
        // 0.5 m/s needs 6.28335 rad/s on the front wheels, a hair above the
        // 6.28319 rad/s limit: scaled by less than 3e-5.
        assert!(
            (w[0] - 6.283).abs() < 2e-3 && k < 1.0 && k > 1.0 - 3e-5,
            "{w:?} {k}"
        );
        let (_, k) = a.wheel_speeds(&a.base_twist([0.4, 0.0], 0.0, 0.0));
        assert_eq!(k, 1.0);
        let (w, k) = a.wheel_speeds(&a.base_twist([1.0, 0.0], 0.0, 0.0));
        assert!(k < 0.51 && w.iter().all(|v| v.abs() <= 6.28319 + 1e-12));
        // Direction is kept: the back wheel stays at zero and FL = -FR.
        assert!(w[2].abs() < 1e-9 && (w[0] + w[1]).abs() < 1e-9);
    }

    #[test]
    fn a_saturated_lifted_wheel_does_not_scale_the_two_grounded_wheels() {
        let a = actuation();
        let limit = 6.28319;
        // Along the edge of FR lifted (from B to FL) at 0.6 m/s: the full
        // map asks FR for more than the limit, FL and B for less.
        let model = a.model();
        let edge = *model.support_triangle().edge_lifting(1).expect("edge");
        let d = [
            edge.end_m[0] - edge.start_m[0],
            edge.end_m[1] - edge.start_m[1],
        ];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let twist = BaseTwist {
            vx_m_s: 0.6 * d[0] / l,
            vy_m_s: 0.6 * d[1] / l,
            wz_rad_s: 0.0,
        };
        let full = model.omniwheel.wheel_speeds(&twist);
        assert!(full[1].abs() > limit, "{full:?}");
        assert!(full[0].abs() < limit && full[2].abs() < limit, "{full:?}");
        // Uniform scaling (three wheels) would shrink the grounded ones.
        let (uniform, k) = a.wheel_speeds(&twist);
        assert!(k < 0.95 && (uniform[0] - full[0]).abs() > 0.05);
        let (w, k) = a.wheel_speeds_on_two(&twist, WheelId::from_index(1).expect("FR"));
        assert_eq!(k, 1.0);
        assert_eq!((w[0], w[2]), (full[0], full[2]));
        assert_eq!(w[1], limit * full[1].signum());
        // Grounded wheels over the limit are scaled together, the lifted
        // one clamped alone.
        let fast = BaseTwist {
            vx_m_s: 3.0 * twist.vx_m_s,
            vy_m_s: 3.0 * twist.vy_m_s,
            wz_rad_s: 0.0,
        };
        let full = model.omniwheel.wheel_speeds(&fast);
        let (w, k) = a.wheel_speeds_on_two(&fast, WheelId::from_index(1).expect("FR"));
        let expected_k = limit / full[0].abs().max(full[2].abs());
        assert!((k - expected_k).abs() < 1e-12 && k < 1.0);
        assert!((w[0] - k * full[0]).abs() < 1e-12 && (w[2] - k * full[2]).abs() < 1e-12);
        assert_eq!(w[1].abs(), limit);
    }

    #[test]
    fn world_velocity_is_rotated_into_the_base_frame() {
        let a = actuation();
        let twist = a.base_twist([0.0, 0.3], std::f64::consts::FRAC_PI_2, 0.0);
        assert!((twist.vx_m_s - 0.3).abs() < 1e-12 && twist.vy_m_s.abs() < 1e-12);
    }

    #[test]
    fn leg_targets_reproduce_the_offset_and_hold_on_failure() {
        let mut a = actuation();
        let (q, e) = a.leg_targets([0.03, -0.01], 0.0);
        assert!(e.is_none());
        let (offset, _) = a.model().leg.body_offset(&q);
        assert!((offset[0] - 0.03).abs() < 1e-10 && (offset[1] + 0.01).abs() < 1e-10);
        let (held, e) = a.leg_targets([f64::NAN, 0.0], 0.0);
        assert!(e.is_some() && held == q);
    }

    #[test]
    fn targets_outside_the_reach_box_are_clamped_onto_it_and_solved() {
        let mut a = actuation();
        // 0.1 m to the side is beyond HipRoll's limit without the box.
        assert!(a.leg_targets([0.0, 0.1], 0.0).1.is_some());
        let reach = a.model().leg_reach([0.08, 0.04]).expect("reach");
        a.set_reach(reach);
        let (q, e) = a.leg_targets([0.0, 0.1], 0.0);
        assert!(e.is_none());
        let (offset, _) = a.model().leg.body_offset(&q);
        let c = reach.centre_m();
        assert!((offset[1] - 0.04).abs() < 1e-10 && (offset[0] - 0.0).abs() < 1e-10);
        assert!((a.body_clamp_m() - 0.06).abs() < 1e-12 && c[1] == 0.0);
        // Rotated: a world offset of +0.2 m in y at yaw 90° is +0.2 m forward.
        let (q, e) = a.leg_targets([0.0, 0.2], std::f64::consts::FRAC_PI_2);
        let (offset, _) = a.model().leg.body_offset(&q);
        assert!(e.is_none() && (offset[0] - (c[0] + 0.08)).abs() < 1e-9);
        // Inside the box nothing moves.
        let _ = a.leg_targets([0.03, -0.01], 0.0);
        assert_eq!(a.body_clamp_m(), 0.0);
    }
}
