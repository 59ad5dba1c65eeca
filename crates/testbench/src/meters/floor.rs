//! The limit-respecting causal floor of a velocity reference: the fastest a
//! base that respects the configured limits could follow a reference it
//! learns only as it comes. Computed from the limits alone, independently
//! of the MPC; the course meter judges the controller against it.
//!
//! Each axis (forward, leftward, yaw) approaches the reference value in
//! effect by the time-optimal profile from its current velocity and
//! acceleration: the jerk at its limit until the acceleration reaches its
//! limit, the acceleration held, then the jerk at its limit the other way
//! so that velocity and acceleration arrive together (fewer phases when the
//! change is small). A new reference value starts a new approach from the
//! state reached. The value approached is the reference made feasible: the
//! yaw rate clamped to its limit, the linear speed to its limit (the
//! direction kept), then the twist made feasible for the wheel-speed limit
//! through the omniwheel map under the configured
//! [`WheelPriority`](omnimpc_model::WheelPriority). The axes are coupled
//! only through that target: during a transition the combination of the
//! axes may briefly ask more of a wheel than it has, so the floor can be
//! a little lower than what a limit-respecting base reaches (never higher).

use omnimpc_controller::Controller;
use omnimpc_model::{BaseTwist, OmniwheelKinematics, WheelPriority};

/// The limits of one axis; `jerk` may be infinite (the yaw: no jerk limit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisLimits {
    /// Largest |velocity|, > 0.
    pub velocity: f64,
    /// Largest |acceleration|, > 0.
    pub acceleration: f64,
    /// Largest |jerk|, > 0 (infinite: the acceleration steps).
    pub jerk: f64,
}

/// One axis of the floor: its velocity and acceleration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JerkLimitedAxis {
    velocity: f64,
    acceleration: f64,
}

/// Below this a velocity or acceleration difference is taken as reached.
const REACHED: f64 = 1e-12;

impl JerkLimitedAxis {
    /// The velocity now.
    pub fn velocity(&self) -> f64 {
        self.velocity
    }

    /// The acceleration now.
    pub fn acceleration(&self) -> f64 {
        self.acceleration
    }

    /// Follow the time-optimal approach to `target` (clamped to the velocity
    /// limit) for `dt_s`; returns the velocity reached.
    pub fn advance(&mut self, target: f64, dt_s: f64, limits: &AxisLimits) -> f64 {
        let target = target.clamp(-limits.velocity, limits.velocity);
        let mut left = dt_s;
        // at most three phases, and the rest after them
        for _ in 0..4 {
            if left <= 0.0 {
                break;
            }
            let (jerk, duration) = self.phase(target, limits);
            let t = duration.min(left);
            if jerk.is_infinite() || (duration.is_infinite() && jerk == 0.0) {
                // first order (no jerk limit), or at rest on the target
                self.step_first_order(target, t, limits);
            } else {
                self.velocity += self.acceleration * t + 0.5 * jerk * t * t;
                self.acceleration += jerk * t;
            }
            left -= t;
            if t == duration && jerk != 0.0 && self.is_final_phase(target, jerk) {
                self.velocity = target;
                self.acceleration = 0.0;
            }
        }
        self.velocity
    }

    /// Whether a phase of `jerk` that just ended was the last one (it
    /// brought the acceleration to zero at the target).
    fn is_final_phase(&self, target: f64, jerk: f64) -> bool {
        jerk.is_finite()
            && self.acceleration.abs() <= 1e-9 * jerk.abs().max(1.0)
            && (self.velocity - target).abs() <= 1e-9
    }

    fn step_first_order(&mut self, target: f64, t: f64, limits: &AxisLimits) {
        let d = target - self.velocity;
        let reach = limits.acceleration * t;
        if d.abs() <= reach {
            self.velocity = target;
            self.acceleration = 0.0;
        } else {
            self.velocity += reach.copysign(d);
            self.acceleration = limits.acceleration.copysign(d);
        }
    }

    /// The jerk of the phase to apply now towards `target` and how long it
    /// lasts (infinite: at rest on the target).
    fn phase(&self, target: f64, limits: &AxisLimits) -> (f64, f64) {
        let (j_max, a_max) = (limits.jerk, limits.acceleration);
        let d = target - self.velocity;
        if j_max.is_infinite() {
            return if d.abs() <= REACHED {
                (0.0, f64::INFINITY)
            } else {
                (f64::INFINITY, d.abs() / a_max)
            };
        }
        let a = self.acceleration;
        if d.abs() <= REACHED && a.abs() <= REACHED {
            return (0.0, f64::INFINITY);
        }
        // the velocity change of bringing the acceleration to zero now
        let braking = a * a.abs() / (2.0 * j_max);
        let gap = d - braking;
        if gap.abs() <= 1e-12 + 1e-9 * d.abs() {
            return (-j_max.copysign(a), a.abs() / j_max);
        }
        let s = gap.signum();
        let (a_s, d_s) = (s * a, s * d);
        let peak = ((2.0 * j_max * d_s + a_s * a_s) / 2.0).sqrt().min(a_max);
        if a_s < peak - 1e-12 {
            return (s * j_max, (peak - a_s) / j_max);
        }
        // at the acceleration limit: hold it until the ramp down lands on target
        let cruise = (d_s - a_s * a_s / (2.0 * j_max)) / a_s.max(REACHED);
        if cruise > 1e-12 {
            (0.0, cruise)
        } else {
            (-s * j_max, a_s.abs() / j_max)
        }
    }
}

/// The floor of the three axes `[vx, vy, wz]` (heading frame).
#[derive(Clone, Debug)]
pub struct CausalFloor {
    axes: [JerkLimitedAxis; 3],
    linear: AxisLimits,
    yaw: AxisLimits,
    omniwheel: OmniwheelKinematics,
    wheel_speed_rad_s: f64,
    priority: WheelPriority,
}

impl CausalFloor {
    /// The floor of a base with `linear` and `yaw` limits whose wheels
    /// (`omniwheel`) turn at most at `wheel_speed_rad_s`, saturated under
    /// `priority`.
    pub fn new(
        linear: AxisLimits,
        yaw: AxisLimits,
        omniwheel: OmniwheelKinematics,
        wheel_speed_rad_s: f64,
        priority: WheelPriority,
    ) -> Self {
        Self {
            axes: [JerkLimitedAxis::default(); 3],
            linear,
            yaw,
            omniwheel,
            wheel_speed_rad_s,
            priority,
        }
    }

    /// The floor of `controller`'s configured limits and wheel map (the yaw
    /// has no jerk limit in the configuration).
    pub fn for_controller(controller: &Controller) -> Self {
        let l = &controller.config().mpc.limits;
        Self::new(
            AxisLimits {
                velocity: l.base_velocity_m_s,
                acceleration: l.base_acceleration_m_s2,
                jerk: l.base_jerk_m_s3,
            },
            AxisLimits {
                velocity: l.yaw_rate_rad_s,
                acceleration: l.yaw_acceleration_rad_s2,
                jerk: f64::INFINITY,
            },
            controller.model().omniwheel.clone(),
            l.wheel_speed_rad_s,
            l.wheel_priority,
        )
    }

    /// The value the floor approaches for `reference`: clamped to the speed
    /// and yaw-rate limits, then feasible for the wheels.
    pub fn target(&self, reference: [f64; 3]) -> [f64; 3] {
        let [vx, vy, wz] = reference;
        let speed = (vx * vx + vy * vy).sqrt();
        let k = if speed > self.linear.velocity {
            self.linear.velocity / speed
        } else {
            1.0
        };
        let twist = BaseTwist {
            vx_m_s: k * vx,
            vy_m_s: k * vy,
            wz_rad_s: wz.clamp(-self.yaw.velocity, self.yaw.velocity),
        };
        let t = self
            .omniwheel
            .feasible_twist(&twist, self.wheel_speed_rad_s, self.priority);
        [t.vx_m_s, t.vy_m_s, t.wz_rad_s]
    }

    /// Advance by `dt_s` with `reference` in effect; the floor's twist.
    pub fn step(&mut self, reference: [f64; 3], dt_s: f64) -> [f64; 3] {
        let target = self.target(reference);
        let limits = [self.linear, self.linear, self.yaw];
        [0, 1, 2].map(|i| self.axes[i].advance(target[i], dt_s, &limits[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PEPPER: AxisLimits = AxisLimits {
        velocity: 0.55,
        acceleration: 0.55,
        jerk: 5.0,
    };

    /// From rest to 0.5 m/s at 0.55 m/s² and 5 m/s³, by hand: the jerk phase
    /// lasts 0.55 / 5 = 0.11 s and gains 5 * 0.11² / 2 = 0.03025 m/s; the
    /// ramp down gains as much; the acceleration is held for
    /// (0.5 - 0.0605) / 0.55 = 0.799091 s. Arrival at 1.019091 s.
    #[test]
    fn a_step_from_rest_follows_the_hand_computed_profile() {
        let mut axis = JerkLimitedAxis::default();
        let dt = 0.01;
        let mut samples = Vec::new();
        for k in 1..=150 {
            samples.push((k as f64 * dt, axis.advance(0.5, dt, &PEPPER)));
        }
        let at = |t: f64| samples[(t / dt).round() as usize - 1].1;
        assert!((at(0.05) - 2.5 * 0.05f64.powi(2)).abs() < 1e-12);
        assert!((at(0.11) - 0.03025).abs() < 1e-12, "{}", at(0.11));
        assert!((at(0.5) - (0.03025 + 0.55 * 0.39)).abs() < 1e-12);
        let t3: f64 = 0.11 + 0.4395 / 0.55;
        let tau = 1.0 - t3;
        let expected = 0.5 - 2.5 * (0.11f64 - tau).powi(2);
        assert!(
            (at(1.0) - expected).abs() < 1e-12,
            "{} vs {expected}",
            at(1.0)
        );
        assert!(at(1.01) < 0.5);
        assert_eq!(at(1.02), 0.5);
        assert_eq!(axis.acceleration(), 0.0);
        assert!(samples.windows(2).all(|w| w[1].1 >= w[0].1));
    }

    /// A small step never reaches the acceleration limit: two jerk phases of
    /// sqrt(0.01 / 5) = 0.044721 s each.
    #[test]
    fn a_small_step_is_two_jerk_phases() {
        let mut axis = JerkLimitedAxis::default();
        let t = (0.01f64 / 5.0).sqrt();
        axis.advance(0.01, t, &PEPPER);
        assert!((axis.velocity() - 0.005).abs() < 1e-12);
        assert!((axis.acceleration() - 5.0 * t).abs() < 1e-12);
        axis.advance(0.01, t, &PEPPER);
        assert_eq!((axis.velocity(), axis.acceleration()), (0.01, 0.0));
    }

    /// A new value while accelerating: the approach reverses from the state
    /// reached, never beyond the limits, and lands on the new value.
    #[test]
    fn a_reversal_respects_the_limits_and_lands() {
        let mut axis = JerkLimitedAxis::default();
        let dt = 0.001;
        for _ in 0..300 {
            axis.advance(0.5, dt, &PEPPER);
        }
        let mut previous = axis;
        for _ in 0..3000 {
            axis.advance(0.0, dt, &PEPPER);
            assert!(axis.acceleration().abs() <= 0.55 + 1e-12);
            let jerk = (axis.acceleration() - previous.acceleration()) / dt;
            assert!(jerk.abs() <= 5.0 + 1e-6, "{jerk}");
            assert!(axis.velocity() >= -1e-12, "undershoot {}", axis.velocity());
            previous = axis;
        }
        assert_eq!(axis.velocity(), 0.0);
    }

    /// Without a jerk limit (the yaw) the rate ramps at the acceleration limit.
    #[test]
    fn no_jerk_limit_is_a_ramp() {
        let limits = AxisLimits {
            velocity: 2.0,
            acceleration: 3.0,
            jerk: f64::INFINITY,
        };
        let mut axis = JerkLimitedAxis::default();
        assert!((axis.advance(0.5, 0.1, &limits) - 0.3).abs() < 1e-12);
        assert_eq!(axis.advance(0.5, 0.1, &limits), 0.5);
        assert_eq!(axis.advance(5.0, 10.0, &limits), 2.0);
    }
}
