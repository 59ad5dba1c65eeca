//! Reference profiles over time: the standard course of the demo and the tests.

/// One leg of a course: from `start_s` on, track this base velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CourseLeg {
    /// Start time, s.
    pub start_s: f64,
    /// Forward velocity, base frame, m/s.
    pub vx_m_s: f64,
    /// Leftward velocity, base frame, m/s.
    pub vy_m_s: f64,
    /// Yaw rate, rad/s.
    pub wz_rad_s: f64,
}

/// A piecewise-constant velocity reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Course {
    /// The legs, by increasing start time.
    pub legs: Vec<CourseLeg>,
    /// Total duration, s.
    pub duration_s: f64,
}

impl Default for Course {
    /// The standard course.
    fn default() -> Self {
        Self::standard()
    }
}

impl Course {
    /// The standard course (issue 6): stand, accelerate to 0.5 m/s, slow to
    /// 0.3 m/s while turning left at 0.6 rad/s, stop. 10 s.
    pub fn standard() -> Self {
        let leg = |start_s, vx_m_s, wz_rad_s| CourseLeg {
            start_s,
            vx_m_s,
            vy_m_s: 0.0,
            wz_rad_s,
        };
        Self {
            legs: vec![
                leg(0.0, 0.0, 0.0),
                leg(0.5, 0.5, 0.0),
                leg(4.0, 0.3, 0.6),
                leg(7.0, 0.0, 0.0),
            ],
            duration_s: 10.0,
        }
    }

    /// A single step from rest to `(vx, vy)` at `start_s`, held until `duration_s`.
    pub fn step(vx_m_s: f64, vy_m_s: f64, start_s: f64, duration_s: f64) -> Self {
        Self {
            legs: vec![
                CourseLeg {
                    start_s: 0.0,
                    vx_m_s: 0.0,
                    vy_m_s: 0.0,
                    wz_rad_s: 0.0,
                },
                CourseLeg {
                    start_s,
                    vx_m_s,
                    vy_m_s,
                    wz_rad_s: 0.0,
                },
            ],
            duration_s,
        }
    }

    /// The reference at time `t_s`: `(vx, vy, wz)`.
    pub fn reference_at(&self, t_s: f64) -> [f64; 3] {
        let mut out = [0.0; 3];
        for leg in &self.legs {
            if t_s >= leg.start_s {
                out = [leg.vx_m_s, leg.vy_m_s, leg.wz_rad_s];
            }
        }
        out
    }
}

/// A rate limiter: what a base limited to `acceleration_m_s2` (and
/// `yaw_acceleration_rad_s2`) could make of a stepped reference. The
/// yardstick of the tracking error: the controller is not blamed for the
/// limits it must respect.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RateLimitedReference {
    value: [f64; 3],
}

impl RateLimitedReference {
    /// Advance by `dt_s` towards `target`, returning the limited value.
    pub fn step(
        &mut self,
        target: [f64; 3],
        dt_s: f64,
        acceleration_m_s2: f64,
        yaw_acceleration_rad_s2: f64,
    ) -> [f64; 3] {
        let dv = [target[0] - self.value[0], target[1] - self.value[1]];
        let norm = (dv[0] * dv[0] + dv[1] * dv[1]).sqrt();
        let max = acceleration_m_s2 * dt_s;
        if norm > max {
            self.value[0] += dv[0] * max / norm;
            self.value[1] += dv[1] * max / norm;
        } else {
            self.value[0] = target[0];
            self.value[1] = target[1];
        }
        let dw = target[2] - self.value[2];
        let max_w = yaw_acceleration_rad_s2 * dt_s;
        self.value[2] += dw.clamp(-max_w, max_w);
        self.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_course_references() {
        let c = Course::standard();
        assert_eq!(c.reference_at(0.2), [0.0, 0.0, 0.0]);
        assert_eq!(c.reference_at(1.0), [0.5, 0.0, 0.0]);
        assert_eq!(c.reference_at(5.0), [0.3, 0.0, 0.6]);
        assert_eq!(c.reference_at(9.0), [0.0, 0.0, 0.0]);
    }

    #[test]
    fn rate_limiter_ramps_at_the_limit() {
        let mut r = RateLimitedReference::default();
        let mut v = [0.0; 3];
        for _ in 0..50 {
            v = r.step([1.0, 0.0, 0.0], 0.01, 0.5, 1.0);
        }
        assert!((v[0] - 0.25).abs() < 1e-12);
    }
}
