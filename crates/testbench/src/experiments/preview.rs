//! The previewed reference (a stop at a marked point, a turn announced
//! ahead), with and without the preview: the runs of [`crate::preview`] as an
//! experiment. The text is in `templates/experiments/preview.md`.

use std::cmp::Ordering::Less;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::run::{compare, f, sanitize, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};
use crate::closed_loop::{CourseRun, CourseSummary};
use crate::preview::{run_preview_case, stop_course, turn_course};

fn text() -> Template {
    Template::parse(
        "preview.md",
        include_str!("../../templates/experiments/preview.md"),
    )
}

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "preview",
        thesis: "III.1",
        title: "A previewed reference: a stop at a marked point, a turn announced ahead",
        cases,
        run,
        summarise,
    }
}

/// The courses of the experiment, by name.
const COURSES: [&str; 2] = ["stop", "turn"];

/// One case: a course, with or without the preview.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct PreviewCase {
    /// `stop` or `turn`.
    course: String,
    /// Whether the controller gets the reference over its horizon.
    previewed: bool,
}

/// What one case records.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct PreviewRecord {
    course: String,
    previewed: bool,
    summary: CourseSummary,
    /// The stop's travel past the marked point, m (none for the turn).
    travel_past_reference_m: Option<f64>,
    /// The course's preview floor (linear, yaw rate), computed by the
    /// previewed case only.
    preview_floor: Option<[f64; 2]>,
}

/// The same four cases in the quick and the full grid (6 s each).
fn cases(_quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for course in COURSES {
        for previewed in [false, true] {
            let id = format!(
                "{course}-{}",
                if previewed {
                    "previewed"
                } else {
                    "as-it-comes"
                }
            );
            v.push(Case::new(
                id,
                PreviewCase {
                    course: course.into(),
                    previewed,
                },
            ));
        }
    }
    v
}

fn run(params: &Value) -> Result<Value, ExpError> {
    let case: PreviewCase = serde_json::from_value(params.clone())?;
    let (name, course) = match case.course.as_str() {
        "stop" => ("stop", stop_course()),
        "turn" => ("turn", turn_course()),
        other => return Err(format!("preview: unknown course {other:?} (stop, turn)").into()),
    };
    let base = CourseRun {
        course,
        ..CourseRun::default()
    };
    // The floor depends on the course only: the previewed case computes it.
    let r = run_preview_case(name, &base, case.previewed, case.previewed, None)?;
    let mut summary = r.summary;
    sanitize(&mut summary);
    Ok(serde_json::to_value(PreviewRecord {
        course: name.into(),
        previewed: r.previewed,
        summary,
        travel_past_reference_m: r
            .travel_past_reference_m
            .is_finite()
            .then_some(r.travel_past_reference_m),
        preview_floor: r
            .previewed
            .then_some([r.preview_floor_rms_m_s, r.preview_floor_yaw_rate_rms_rad_s]),
    })?)
}

fn summarise(_ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let mut runs: Vec<PreviewRecord> = records
        .iter()
        .map(|r| r.get::<PreviewRecord>())
        .collect::<Result<_, _>>()?;
    runs.sort_by_key(|r| (COURSES.iter().position(|c| *c == r.course), r.previewed));
    let mut out = Section::with_intro(t.get("intro")?);
    out.table(t.get("table")?, &rows(&runs));
    out.para(t.get("agrees")?);
    for course in COURSES {
        let find = |previewed: bool| {
            runs.iter()
                .find(|r| r.course == course && r.previewed == previewed)
        };
        if let (Some(plain), Some(ahead)) = (find(false), find(true)) {
            checks(&mut out, course, plain, ahead);
        }
    }
    Ok(out)
}

fn checks(out: &mut Section, course: &str, plain: &PreviewRecord, ahead: &PreviewRecord) {
    out.check(compare(
        format!("{course}: the preview lowers the raw tracking error"),
        ("previewed ", ahead.summary.raw_tracking_rms_m_s),
        Less,
        ("as it comes ", plain.summary.raw_tracking_rms_m_s),
        (4, "m/s"),
    ));
    out.check(compare(
        format!(
            "{course}: with the preview the error is below the causal floor (what no controller learning the reference as it comes can reach)"
        ),
        ("previewed ", ahead.summary.raw_tracking_rms_m_s),
        Less,
        ("causal floor ", ahead.summary.floor_rms_m_s),
        (4, "m/s"),
    ));
    if let Some([floor, _]) = ahead.preview_floor {
        out.check(compare(
            format!("{course}: with the preview the error is within 30 % of the preview floor"),
            ("previewed ", ahead.summary.raw_tracking_rms_m_s),
            Less,
            ("1.3 x preview floor ", 1.3 * floor),
            (4, "m/s"),
        ));
    }
    let lost_cm = 100.0 * (plain.summary.min_cop_margin_m - ahead.summary.min_cop_margin_m);
    out.check(Check::new(
        format!("{course}: the preview costs at most 0.5 cm of true CoP margin, no wheel lifted"),
        lost_cm <= 0.5 && ahead.summary.wheels_lifted == 0 && !ahead.summary.fallen,
        format!(
            "min margin {} cm previewed vs {} cm as it comes; lifted {}, fallen {}",
            f(100.0 * ahead.summary.min_cop_margin_m, 2),
            f(100.0 * plain.summary.min_cop_margin_m, 2),
            ahead.summary.wheels_lifted,
            yn(ahead.summary.fallen)
        ),
    ));
}

fn rows(runs: &[PreviewRecord]) -> Vec<Vec<String>> {
    runs.iter()
        .map(|r| {
            let m = &r.summary;
            let floor = runs
                .iter()
                .find_map(|o| o.preview_floor.filter(|_| o.course == r.course))
                .unwrap_or([f64::NAN; 2]);
            vec![
                r.course.clone(),
                if r.previewed {
                    "previewed"
                } else {
                    "as it comes"
                }
                .into(),
                f(m.raw_tracking_rms_m_s, 4),
                f(m.floor_rms_m_s, 4),
                f(floor[0], 4),
                f(m.raw_yaw_rate_rms_rad_s, 4),
                f(floor[1], 4),
                f(m.max_overshoot_m_s, 4),
                r.travel_past_reference_m
                    .map_or("—".into(), |v| format!("{v:+.3}")),
                f(100.0 * m.min_cop_margin_m, 2),
                m.wheels_lifted.to_string(),
            ]
        })
        .collect()
}
