//! The previewed-reference experiment: a stop at a marked point and a turn
//! announced ahead, each run with the reference given as it comes (the
//! constant reference of each cycle) and with the controller's horizon of
//! it given ahead ([`Script::previewed_course`]), judged against the
//! reference as given, its causal floor and its preview floor
//! ([`crate::meters::preview_floor`]).

use std::path::Path;

use omnimpc_controller::{Controller, Course};
use serde::Serialize;

use crate::TestbenchError;
use crate::closed_loop::{CourseRun, CourseSummary, run_script_on_plant};
use crate::courses::leg;
use crate::meters::{PreviewFloorLimits, preview_floor};
use crate::script::Script;

/// The jerk step of the preview floor's QP, s.
pub const FLOOR_STEP_S: f64 = 0.02;

/// Stand 0.5 s, 0.4 m/s forward, stop at 3.5 s (the marked point 1.2 m
/// ahead), stand to 6 s.
pub fn stop_course() -> Course {
    Course {
        legs: vec![leg(0.0, 0.0, 0.0), leg(0.5, 0.4, 0.0), leg(3.5, 0.0, 0.0)],
        duration_s: 6.0,
    }
}

/// Stand 0.5 s, 0.3 m/s forward, turn left at 0.6 rad/s from 2.5 s to
/// 4.5 s while driving, straight again to 6 s.
pub fn turn_course() -> Course {
    Course {
        legs: vec![
            leg(0.0, 0.0, 0.0),
            leg(0.5, 0.3, 0.0),
            leg(2.5, 0.3, 0.6),
            leg(4.5, 0.3, 0.0),
        ],
        duration_s: 6.0,
    }
}

/// One run of the experiment.
#[derive(Clone, Debug, Serialize)]
pub struct PreviewRun {
    /// The course's name.
    pub course: &'static str,
    /// Whether the controller was given the reference ahead.
    pub previewed: bool,
    /// The course meter's summary (raw error, causal floor, overshoot,
    /// true CoP margin).
    pub summary: CourseSummary,
    /// The stop: straight-line travel minus the reference's (the distance
    /// its velocity integrates to): past the marked point when positive, m
    /// (NaN for a course that turns).
    pub travel_past_reference_m: f64,
    /// The preview floor's linear RMS, m/s (NaN when not computed).
    pub preview_floor_rms_m_s: f64,
    /// The preview floor's yaw-rate RMS, rad/s (NaN when not computed).
    pub preview_floor_yaw_rate_rms_rad_s: f64,
}

/// The distance the linear reference of `course` integrates to, m.
fn reference_travel(course: &Course, dt_s: f64) -> f64 {
    let cycles = (course.duration_s / dt_s).round() as usize;
    (0..cycles)
        .map(|k| {
            let r = course.reference_at(k as f64 * dt_s);
            r[0].hypot(r[1]) * dt_s
        })
        .sum()
}

/// Run `run` (its course) with or without the preview, recording to
/// `record` if given; with `floor` also compute the course's preview floor
/// (one QP over the whole course: most of the case's time), else its fields
/// are NaN.
pub fn run_preview_case(
    name: &'static str,
    run: &CourseRun,
    previewed: bool,
    floor: bool,
    record: Option<&Path>,
) -> Result<PreviewRun, TestbenchError> {
    let script = if previewed {
        Script::previewed_course(&run.course)
    } else {
        Script::course(&run.course)
    };
    let summary = run_script_on_plant(
        run,
        &script,
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        record,
        |_, _, _| {},
    )?;
    let dt = run.config.mpc.horizon.control_period_s;
    let (floor_rms, floor_yaw) = if floor {
        let controller = Controller::new(run.config.clone())?;
        let f = preview_floor(
            &run.course,
            &PreviewFloorLimits::for_controller(&controller),
            FLOOR_STEP_S,
            dt,
        )?;
        (f.linear_rms_m_s, f.yaw_rate_rms_rad_s)
    } else {
        (f64::NAN, f64::NAN)
    };
    Ok(PreviewRun {
        course: name,
        previewed,
        travel_past_reference_m: if run.course.legs.iter().any(|l| l.wz_rad_s != 0.0) {
            f64::NAN
        } else {
            summary.travel_m - reference_travel(&run.course, dt)
        },
        summary,
        preview_floor_rms_m_s: floor_rms,
        preview_floor_yaw_rate_rms_rad_s: floor_yaw,
    })
}

/// The four runs: each course without and with the preview, on `base`'s
/// configuration and plant (the preview floor computed once per course and
/// given to both runs).
pub fn preview_experiment(base: &CourseRun) -> Result<Vec<PreviewRun>, TestbenchError> {
    let mut out = Vec::new();
    for (name, course) in [("stop", stop_course()), ("turn", turn_course())] {
        let run = CourseRun {
            course,
            ..base.clone()
        };
        let ahead = run_preview_case(name, &run, true, true, None)?;
        let plain = run_preview_case(name, &run, false, false, None)?;
        out.push(PreviewRun {
            preview_floor_rms_m_s: ahead.preview_floor_rms_m_s,
            preview_floor_yaw_rate_rms_rad_s: ahead.preview_floor_yaw_rate_rms_rad_s,
            ..plain
        });
        out.push(ahead);
    }
    Ok(out)
}

/// The runs as a markdown table.
pub fn preview_table(runs: &[PreviewRun]) -> String {
    let mut s = String::from(
        "| course | reference | raw RMS (m/s) | causal floor | preview floor | raw yaw-rate RMS (rad/s) | preview floor yaw | overshoot (m/s) | yaw-rate overshoot (rad/s) | travel past the reference (m) | min true CoP margin (cm) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in runs {
        let m = &r.summary;
        s.push_str(&format!(
            "| {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {} | {:.2} |\n",
            r.course,
            if r.previewed {
                "previewed"
            } else {
                "as it comes"
            },
            m.raw_tracking_rms_m_s,
            m.floor_rms_m_s,
            r.preview_floor_rms_m_s,
            m.raw_yaw_rate_rms_rad_s,
            r.preview_floor_yaw_rate_rms_rad_s,
            m.max_overshoot_m_s,
            m.max_yaw_rate_overshoot_rad_s,
            if r.travel_past_reference_m.is_nan() {
                "—".to_string()
            } else {
                format!("{:+.3}", r.travel_past_reference_m)
            },
            100.0 * m.min_cop_margin_m,
        ));
    }
    s
}
