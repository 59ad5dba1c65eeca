//! Arms (II.1.2, V.3.2 "utilisation des bras"): the robot gestures while it
//! drives, the controller told of the gesture ahead (the arm-offset input)
//! or not: the runs of [`crate::arms`] as an experiment. The text is in
//! `templates/experiments/arms.md`.

use std::cmp::Ordering::{Greater, Less};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::run::{compare, f, sanitize, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};
use crate::arms::{forward_gesture_cop_shift, run_arms_case};
use crate::closed_loop::{CourseRun, CourseSummary};

fn text() -> Template {
    Template::parse(
        "arms.md",
        include_str!("../../templates/experiments/arms.md"),
    )
}

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "arms",
        thesis: "V.3.2 (arms)",
        title: "Gestures while driving, with and without the arm-offset input",
        cases,
        run,
        summarise,
    }
}

/// The cases: `(id, gesture on the plant, told the controller)`.
const CASES: [(&str, bool, bool); 3] = [
    ("none", false, false),
    ("unknown", true, false),
    ("told", true, true),
];

#[derive(Clone, Debug, Serialize, Deserialize)]
struct ArmsCase {
    gesture: bool,
    told: bool,
}

/// The same three cases in the quick and the full grid (10 s each).
fn cases(_quick: bool) -> Vec<Case> {
    CASES
        .iter()
        .map(|&(id, gesture, told)| Case::new(id, ArmsCase { gesture, told }))
        .collect()
}

/// What one case records ([`crate::arms::ArmsRun`], sanitised).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct ArmsRecord {
    case: String,
    summary: CourseSummary,
    cop_margin_rms_m: f64,
    cop_margin_mean_m: f64,
    max_told_offset_m: f64,
    min_margin_time_s: f64,
}

fn run(params: &Value) -> Result<Value, ExpError> {
    let case: ArmsCase = serde_json::from_value(params.clone())?;
    let r = run_arms_case(&CourseRun::default(), case.gesture, case.told, None)?;
    let mut summary = r.summary;
    sanitize(&mut summary);
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    Ok(serde_json::to_value(ArmsRecord {
        case: r.case.into(),
        summary,
        cop_margin_rms_m: finite(r.cop_margin_rms_m),
        cop_margin_mean_m: finite(r.cop_margin_mean_m),
        max_told_offset_m: r.max_told_offset_m,
        min_margin_time_s: r.min_margin_time_s,
    })?)
}

fn summarise(_ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let mut runs: Vec<ArmsRecord> = records
        .iter()
        .map(|r| r.get::<ArmsRecord>())
        .collect::<Result<_, _>>()?;
    runs.sort_by_key(|r| CASES.iter().position(|c| c.0 == r.case));
    let (shift, offset) = forward_gesture_cop_shift(&CourseRun::default())?;
    let mut out = Section::with_intro(t.get("intro")?);
    out.table(t.get("table")?, &rows(&runs));
    out.para(&t.fill(
        "agrees",
        &[
            ("shift", &f(100.0 * shift, 1)),
            ("offset", &f(100.0 * offset, 1)),
        ],
    )?);
    let find = |id: &str| runs.iter().find(|r| r.case == id).map(|r| &r.summary);
    let (Some(none), Some(unknown), Some(told)) = (find("none"), find("unknown"), find("told"))
    else {
        return Ok(out);
    };
    out.check(compare(
        "the gesture unknown takes at least half its closed-form CoP shift from the margin",
        (
            "lost ",
            100.0 * (none.min_cop_margin_m - unknown.min_cop_margin_m),
        ),
        Greater,
        ("half the shift ", 50.0 * shift),
        (2, "cm"),
    ));
    out.check(compare(
        "told the gesture ahead, the true CoP margin is larger than without the input",
        ("told ", 100.0 * told.min_cop_margin_m),
        Greater,
        ("not told ", 100.0 * unknown.min_cop_margin_m),
        (2, "cm"),
    ));
    out.check(Check::new(
        "told, every wheel stays down (not told, a wheel lifts); neither falls",
        told.cycles_with_a_wheel_lifted == 0
            && unknown.cycles_with_a_wheel_lifted > 0
            && !told.fallen
            && !unknown.fallen,
        format!(
            "cycles with a wheel lifted: told {}, not told {}; fallen {} / {}",
            told.cycles_with_a_wheel_lifted,
            unknown.cycles_with_a_wheel_lifted,
            yn(told.fallen),
            yn(unknown.fallen)
        ),
    ));
    out.check(compare(
        "told, the course is tracked within 20 % of the not-told error",
        ("told ", told.tracking_rms_m_s),
        Less,
        ("1.2 x not told ", 1.2 * unknown.tracking_rms_m_s),
        (4, "m/s"),
    ));
    Ok(out)
}

fn rows(runs: &[ArmsRecord]) -> Vec<Vec<String>> {
    runs.iter()
        .map(|r| {
            let m = &r.summary;
            vec![
                match r.case.as_str() {
                    "none" => "none",
                    "unknown" => "gesture, not told",
                    _ => "gesture, told ahead",
                }
                .into(),
                f(100.0 * m.min_cop_margin_m, 2),
                f(100.0 * r.cop_margin_mean_m, 2),
                f(m.tracking_rms_m_s, 4),
                f(m.raw_tracking_rms_m_s, 4),
                m.cycles_with_a_wheel_lifted.to_string(),
                f(m.max_tilt_deg, 2),
                f(100.0 * r.max_told_offset_m, 1),
                f(r.min_margin_time_s, 2),
                yn(m.fallen),
            ]
        })
        .collect()
}
