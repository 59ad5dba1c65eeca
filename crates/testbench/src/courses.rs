//! The courses of issue 23 (tracking as fast as the limits allow), as
//! references for [`crate::Script::course`]; the standard course of the
//! demo is [`Course::standard`].

use omnimpc_controller::{Config, Course, CourseLeg};
use omnimpc_sim::SimSettings;

use crate::TestbenchError;
use crate::closed_loop::{CourseRun, CourseSummary, run_course_on_plant};
use crate::plant_variant::NamedVariant;

/// The control period the ramps are sampled at, s.
const RAMP_STEP_S: f64 = 0.01;

/// A leg of forward velocity and yaw rate from `start_s`.
pub(crate) fn leg(start_s: f64, vx_m_s: f64, wz_rad_s: f64) -> CourseLeg {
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

/// `config` with the looser limits of issue 23: 0.8 m/s, 1.5 m/s², 20 m/s³,
/// wheels 12 rad/s ([`loose_plant`] gives the plant the same wheels).
pub fn loose_limits(config: &Config) -> Config {
    let mut config = config.clone();
    let l = &mut config.mpc.limits;
    l.base_velocity_m_s = 0.8;
    l.base_acceleration_m_s2 = 1.5;
    l.base_jerk_m_s3 = 20.0;
    l.wheel_speed_rad_s = LOOSE_WHEEL_SPEED_RAD_S;
    config
}

/// [`loose_limits`] with the horizon and margins that go with them: jerk
/// samples of 0.05 s over the same 1.6 s (`horizon.sampling_period_s` 0.05,
/// `horizon.steps` 32) and 4 cm support margins (`support.edge_margins_m`).
///
/// At 20 m/s³ a jerk held for the default 0.1 s sample moves the
/// acceleration by 2 m/s², more than the whole 1.5 m/s² limit, so the plan
/// can only approach a new reference as a smooth first-order lag (1.22x the
/// floor on [`limits_course`]); 0.05 s samples let it use the jerk limit
/// (1.10x). Braking at 1.5 m/s² puts the true CoP about 2 cm beyond the
/// planned one (the servos' lag), hence the 4 cm margins for 2 cm of true
/// margin.
pub fn loose_configuration(config: &Config) -> Config {
    let mut config = loose_limits(config);
    config.mpc.horizon.sampling_period_s = 0.05;
    config.mpc.horizon.steps = 32;
    config.support.edge_margins_m = [0.04; 3];
    config
}

/// The wheel-speed limit of the looser limits, rad/s.
pub const LOOSE_WHEEL_SPEED_RAD_S: f64 = 12.0;

/// `sim` with wheels that turn up to [`LOOSE_WHEEL_SPEED_RAD_S`].
pub fn loose_plant(sim: &SimSettings) -> SimSettings {
    SimSettings {
        wheel_speed_limit_rad_s: LOOSE_WHEEL_SPEED_RAD_S,
        ..sim.clone()
    }
}

/// A course run on a plant variant and the slope estimate's largest error.
#[derive(Clone, Debug)]
pub struct VariantRun {
    /// What the course meter measured.
    pub summary: CourseSummary,
    /// Largest |estimated slope - the plant's slope| from 0.5 s on, rad
    /// (the controller's `slope_rad` against the slope of `sim`'s pitch and roll).
    pub max_slope_error_rad: f64,
}

/// The start of the slope estimate's judgement, s.
pub const SLOPE_SETTLE_S: f64 = 0.5;

/// Run `config` over `course` on `variant`'s robot with the plant settings
/// `sim` (the variant's own, or changed from them).
pub fn run_on_variant(
    variant: &NamedVariant,
    config: &Config,
    sim: &SimSettings,
    course: &Course,
) -> Result<VariantRun, TestbenchError> {
    let urdf = variant.plant.urdf()?;
    let (p, r) = (
        sim.slope_pitch_deg.to_radians(),
        sim.slope_roll_deg.to_radians(),
    );
    let slope = (p.cos() * r.cos()).clamp(-1.0, 1.0).acos();
    let mut max_slope_error_rad: f64 = 0.0;
    let run = CourseRun {
        config: config.clone(),
        sim: sim.clone(),
        course: course.clone(),
    };
    let summary = run_course_on_plant(&run, &urdf, variant.name, None, |t, c, _| {
        if t >= SLOPE_SETTLE_S {
            let e = (c.diagnostics().slope_rad - slope).abs();
            max_slope_error_rad = max_slope_error_rad.max(e);
        }
    })?;
    Ok(VariantRun {
        summary,
        max_slope_error_rad,
    })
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
