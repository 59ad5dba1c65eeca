//! The courses of issue 23 (tracking as fast as the limits allow), as
//! references for [`crate::Script::course`]; the standard course of the
//! demo is [`Course::standard`].

use omnimpc_controller::{Course, CourseLeg};

/// The control period the ramps are sampled at, s.
const RAMP_STEP_S: f64 = 0.01;

fn leg(start_s: f64, vx_m_s: f64, wz_rad_s: f64) -> CourseLeg {
    CourseLeg {
        start_s,
        vx_m_s,
        vy_m_s: 0.0,
        wz_rad_s,
    }
}

/// The limits course: 0.5 s still; the forward reference ramps to 0.5 m/s
/// at 1 m/s² (a new value every 10 ms); held 2 s; a yaw-rate step to
/// 0.5 rad/s for 3 s while driving; a step stop at 6 s; 8 s in all. The
/// legs start half a period early so that each cycle of 10 ms sees its value
/// whatever the rounding of its start time.
pub fn limits_course() -> Course {
    let mut legs = vec![leg(0.0, 0.0, 0.0)];
    let ramp_steps = (0.5 / RAMP_STEP_S).round() as usize;
    for i in 1..=ramp_steps {
        let t = 0.5 + i as f64 * RAMP_STEP_S - 0.5 * RAMP_STEP_S;
        legs.push(leg(t, i as f64 * RAMP_STEP_S, 0.0));
    }
    legs.push(leg(3.0 - 0.5 * RAMP_STEP_S, 0.5, 0.5));
    legs.push(leg(6.0 - 0.5 * RAMP_STEP_S, 0.0, 0.0));
    Course {
        legs,
        duration_s: 8.0,
    }
}

/// The slope course: stand 1.5 s, a step to 0.3 m/s forward (uphill when the
/// plant's slope pitches up ahead) for 4 s, a step stop; 8 s in all.
pub fn slope_course() -> Course {
    Course {
        legs: vec![
            leg(0.0, 0.0, 0.0),
            leg(1.5 - 0.5 * RAMP_STEP_S, 0.3, 0.0),
            leg(5.5 - 0.5 * RAMP_STEP_S, 0.0, 0.0),
        ],
        duration_s: 8.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limits_course_is_the_issues() {
        let c = limits_course();
        let at = |k: u32| c.reference_at(k as f64 * 0.01);
        assert_eq!(at(50), [0.0; 3]);
        assert!((at(51)[0] - 0.01).abs() < 1e-12);
        assert!((at(75)[0] - 0.25).abs() < 1e-12);
        assert!((at(100)[0] - 0.5).abs() < 1e-12);
        assert_eq!(at(299), [0.5, 0.0, 0.0]);
        assert_eq!(at(300), [0.5, 0.0, 0.5]);
        assert_eq!(at(599), [0.5, 0.0, 0.5]);
        assert_eq!(at(600), [0.0; 3]);
        assert_eq!(c.duration_s, 8.0);
        let s = slope_course();
        assert_eq!(s.reference_at(1.49), [0.0; 3]);
        assert_eq!(s.reference_at(1.5), [0.3, 0.0, 0.0]);
        assert_eq!(s.reference_at(5.5), [0.0; 3]);
    }
}
