//! V.2: no disturbance, flat ground: the registry of the V.2 experiments
//! and the closed-loop cases' common helpers; here (a)-(c), an infeasible
//! and a feasible trajectory and the weight sets. (d) is in `mass_fit.rs`,
//! (e)-(i), the feedback loop's experiments, in `feedback.rs`. The text is
//! in `templates/experiments/flat.md`.

use std::cmp::Ordering::Less;
use std::collections::BTreeMap;

use super::feedback;
use super::report::Series;
use super::run::{ClosedCase, Outcome, Trace, compare, f, grid, run_closed_case, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};

/// The text of this module's sections.
fn text() -> Template {
    Template::parse(
        "flat.md",
        include_str!("../../templates/experiments/flat.md"),
    )
}

/// A [`ClosedCase`] from its parts.
pub fn cc(
    course: &str,
    config: &str,
    sim: &str,
    trace_every: usize,
    tags: &[(&str, &str)],
    values: &[(&str, f64)],
) -> ClosedCase {
    ClosedCase {
        course: course.into(),
        config: config.into(),
        sim: sim.into(),
        trace_every,
        tags: tags
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        values: values.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
    }
}

/// The records of closed-loop cases with their outcomes, by case id.
pub fn load(records: &[Record]) -> Result<BTreeMap<String, (ClosedCase, Outcome)>, ExpError> {
    let mut out = BTreeMap::new();
    for r in records {
        out.insert(
            r.case.clone(),
            (r.params::<ClosedCase>()?, r.get::<Outcome>()?),
        );
    }
    Ok(out)
}

pub(super) fn missing(id: &str) -> Check {
    Check::new(format!("case {id} present"), false, "missing record")
}

/// The V.2 experiments in report order.
pub fn experiments() -> Vec<Experiment> {
    vec![
        Experiment {
            name: "infeasible",
            thesis: "V.2 (a)",
            title: "An infeasible trajectory: saturate, never tip",
            cases: |quick| course_cases(courses_of(quick, INFEASIBLE_COURSES)),
            run: run_closed_case,
            summarise: infeasible_summary,
        },
        Experiment {
            name: "feasible",
            thesis: "V.2 (b)",
            title: "A feasible trajectory: tracking error",
            cases: |quick| course_cases(courses_of(quick, FEASIBLE_COURSES)),
            run: run_closed_case,
            summarise: feasible_summary,
        },
        Experiment {
            name: "weights",
            thesis: "V.2 (c)",
            title: "Weight sets: tracking vs CoP margin vs jerk",
            cases: weights_cases,
            run: run_closed_case,
            summarise: weights_summary,
        },
        Experiment {
            name: "open-loop",
            thesis: "V.2 (e)",
            title: "Open-loop vs closed-loop MPC",
            cases: feedback::open_loop_cases,
            run: run_closed_case,
            summarise: feedback::open_loop_summary,
        },
        Experiment {
            name: "control-period",
            thesis: "V.2 (f)",
            title: "A control period faster than the MPC sampling",
            cases: feedback::period_cases,
            run: run_closed_case,
            summarise: feedback::period_summary,
        },
        Experiment {
            name: "delay",
            thesis: "V.2 (g)",
            title: "Sensor-delay compensation under latency",
            cases: feedback::delay_cases,
            run: run_closed_case,
            summarise: feedback::delay_summary,
        },
        Experiment {
            name: "backlash",
            thesis: "V.2 (h)",
            title: "Backlash rejection (dead band) with backlash in the leg joints",
            cases: feedback::backlash_cases,
            run: run_closed_case,
            summarise: feedback::backlash_summary,
        },
        Experiment {
            name: "feedback-alpha",
            thesis: "V.2 (i)",
            title: "Partial feedback alpha under sensor noise",
            cases: feedback::alpha_cases,
            run: run_closed_case,
            summarise: feedback::alpha_summary,
        },
    ]
}

// ---------------------------------------------------------------- (a)

/// Named courses with what they ask for; the quick grid runs the first three.
type Courses = [(&'static str, &'static str)];

/// The quick grid's courses (the first three) or all of them.
fn courses_of(quick: bool, all: &'static Courses) -> &'static Courses {
    if quick { &all[..3.min(all.len())] } else { all }
}

/// One case per course: the default configuration on flat ground, traced
/// every 5 cycles, tagged with what the course asks for.
fn course_cases(courses: &Courses) -> Vec<Case> {
    courses
        .iter()
        .map(|&(c, what)| Case::new(c, cc(c, "", "", 5, &[("what", what)], &[])))
        .collect()
}

/// The time series of case `id`, if it ran with one.
pub fn trace_of<'a>(
    data: &'a BTreeMap<String, (ClosedCase, Outcome)>,
    id: &str,
) -> Option<&'a Trace> {
    data.get(id).and_then(|(_, o)| o.trace.as_ref())
}

/// The outcomes of cases `a` and `b`, if both ran.
pub(super) fn both<'a>(
    data: &'a BTreeMap<String, (ClosedCase, Outcome)>,
    a: &str,
    b: &str,
) -> Option<(&'a Outcome, &'a Outcome)> {
    Some((&data.get(a)?.1, &data.get(b)?.1))
}

/// The outcome of case `id`, or `None` with a failed presence check pushed.
pub(super) fn outcome_or_missing<'a>(
    data: &'a BTreeMap<String, (ClosedCase, Outcome)>,
    id: &str,
    checks: &mut Vec<Check>,
) -> Option<&'a Outcome> {
    let found = data.get(id).map(|(_, o)| o);
    if found.is_none() {
        checks.push(missing(id));
    }
    found
}

const INFEASIBLE_COURSES: &Courses = &[
    ("fast1", "vx 1.0 m/s (limit 0.55)"),
    ("side1", "vy 1.0 m/s"),
    ("reverse", "vx +0.5 -> -0.5 m/s step"),
    ("diag", "(0.8, 0.8) m/s"),
    ("fast-turn", "vx 1.0 m/s, wz 2.5 rad/s"),
    ("spin3", "wz 3.0 rad/s (limit 2.0)"),
];

fn infeasible_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let (t, data) = (text(), load(records)?);
    let mut out = Section::with_intro(t.get("infeasible.intro")?);
    let mut rows = Vec::new();
    for &(id, what) in courses_of(ctx.quick, INFEASIBLE_COURSES) {
        let Some(o) = outcome_or_missing(&data, id, &mut out.checks) else {
            continue;
        };
        rows.push(infeasible_row(id, what, o));
        infeasible_checks(&mut out, id, o);
    }
    if let Some((_, o)) = data.get("fast1") {
        out.check(Check::new(
            "fast1: it does go as fast as the wheels allow (>= 0.45 m/s)",
            o.extra.max_speed_m_s >= 0.45,
            format!("max true speed {} m/s", f(o.extra.max_speed_m_s, 3)),
        ));
    }
    out.table(t.get("infeasible.table")?, &rows);
    for id in ["fast1", "reverse"] {
        if let Some(trace) = trace_of(&data, id) {
            infeasible_plots(ctx, &t, &mut out, id, trace)?;
        }
    }
    out.para(t.get("infeasible.agrees")?);
    Ok(out)
}

fn infeasible_row(id: &str, what: &str, o: &Outcome) -> Vec<String> {
    let s = &o.summary;
    let e = &o.extra;
    vec![
        id.to_string(),
        what.to_string(),
        f(e.max_speed_m_s, 3),
        e.wheel_saturated_cycles.to_string(),
        f(e.max_slack, 4),
        f(s.min_cop_margin_m, 4),
        s.wheels_lifted.to_string(),
        f(s.max_tilt_deg, 2),
        yn(s.fallen),
        s.fault_cycles.to_string(),
    ]
}

fn infeasible_checks(out: &mut Section, id: &str, o: &Outcome) {
    let s = &o.summary;
    let ok = !s.fallen && s.wheels_lifted == 0 && s.min_cop_margin_m > 0.0 && s.fault_cycles == 0;
    out.check(Check::new(
        format!("{id}: never tips (no wheel lifts, true CoP inside, no fault)"),
        ok,
        format!(
            "min CoP margin {} m, wheels lifted {}, faults {}",
            f(s.min_cop_margin_m, 4),
            s.wheels_lifted,
            s.fault_cycles
        ),
    ));
    out.check(Check::new(
        format!("{id}: speed saturates at the limit (<= 0.55 m/s + 2 cm/s)"),
        o.extra.max_speed_m_s <= 0.57,
        format!("max true speed {} m/s", f(o.extra.max_speed_m_s, 3)),
    ));
}

fn infeasible_plots(
    ctx: &Ctx,
    t: &Template,
    out: &mut Section,
    id: &str,
    trace: &Trace,
) -> Result<(), ExpError> {
    let series = vec![
        Series::line("true vx", trace.points("vx")),
        Series::line("true vy", trace.points("vy")),
        Series::reference("reference vx", trace.points("vx_ref")),
        Series::reference(
            "limit 0.55 m/s",
            trace.t.iter().map(|&x| (x, 0.55)).collect(),
        ),
    ];
    out.lines(
        ctx,
        t.labels("infeasible.figure-velocity", &[("id", id)])?,
        series,
        true,
    );
    if id == "fast1" {
        let margin = vec![Series::line(
            "true CoP margin",
            trace.points("cop_margin_m"),
        )];
        out.lines(
            ctx,
            t.labels("infeasible.figure-margin", &[])?,
            margin,
            true,
        );
    }
    Ok(())
}

// ---------------------------------------------------------------- (b)

const FEASIBLE_COURSES: &Courses = &[
    ("standard", "stand, 0.5 m/s, turn 0.3 m/s + 0.6 rad/s, stop"),
    ("step03", "0.3 m/s forward, stop"),
    ("sideways", "0.2 m/s to the left, stop"),
    ("spin", "1.0 rad/s in place"),
    ("circle", "0.3 m/s + 0.5 rad/s"),
];

fn feasible_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let (t, data) = (text(), load(records)?);
    let mut out = Section::with_intro(t.get("feasible.intro")?);
    let mut rows = Vec::new();
    for &(id, what) in courses_of(ctx.quick, FEASIBLE_COURSES) {
        let Some(o) = outcome_or_missing(&data, id, &mut out.checks) else {
            continue;
        };
        let s = &o.summary;
        rows.push(vec![
            id.into(),
            what.into(),
            f(s.tracking_rms_m_s, 4),
            f(s.tracking_max_m_s, 4),
            f(s.yaw_rate_rms_rad_s, 4),
            f(s.min_cop_margin_m, 4),
            f(o.extra.jerk_rms_m_s3, 3),
            s.wheels_lifted.to_string(),
        ]);
        out.check(Check::new(
            format!("{id}: tracking RMS < 0.04 m/s, no wheel lifts"),
            s.tracking_rms_m_s < 0.04 && s.wheels_lifted == 0 && !s.fallen,
            format!(
                "RMS {} m/s, lifted {}",
                f(s.tracking_rms_m_s, 4),
                s.wheels_lifted
            ),
        ));
    }
    out.table(t.get("feasible.table")?, &rows);
    if let Some(trace) = trace_of(&data, "standard") {
        feasible_plots(ctx, &t, &mut out, trace)?;
    }
    out.para(t.get("feasible.agrees")?);
    Ok(out)
}

fn feasible_plots(
    ctx: &Ctx,
    t: &Template,
    out: &mut Section,
    trace: &Trace,
) -> Result<(), ExpError> {
    let labels = t.labels("feasible.figure-velocity", &[])?;
    let series = vec![
        Series::line("true vx (m/s)", trace.points("vx")),
        Series::line("true wz (rad/s)", trace.points("wz")),
        Series::reference("reference vx", trace.points("vx_ref")),
        Series::reference("rate-limited vx", trace.points("vx_limited")),
        Series::reference("reference wz", trace.points("wz_ref")),
    ];
    out.lines(ctx, labels, series, true);
    let labels = t.labels("feasible.figure-margin", &[])?;
    let series = vec![
        Series::line("true CoP margin", trace.points("cop_margin_m")),
        Series::line("estimated c - b, x", trace.points("body_x_m")),
    ];
    out.lines(ctx, labels, series, true);
    Ok(())
}

// ---------------------------------------------------------------- (c)

const WEIGHT_SETS: [(&str, &str, &str); 5] = [
    ("default", "", "data/pepper.toml"),
    (
        "tracking",
        "[weights]\nvelocity_tracking = 10.0\ncop_centering = 0.01\n",
        "velocity 10, CoP centring 0.01",
    ),
    (
        "robust",
        "[weights]\ncop_centering = 2.0\n",
        "CoP centring 2.0",
    ),
    ("smooth", "[weights]\nbalanced_jerk = 0.01\n", "jerk 0.01"),
    (
        "before",
        "[weights]\nbalanced_jerk = 1e-4\n[observer]\nbase_velocity_small_feedback = 1.0\nbase_velocity_lag_band_s = 0.0\n",
        "jerk 1e-4, the odometry yaw rate as is (the defaults before issue 23)",
    ),
];

fn weight_courses(quick: bool) -> Vec<&'static str> {
    grid(
        quick,
        vec!["step05", "limits"],
        vec!["step05", "standard", "limits"],
    )
}

fn weights_cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for course in weight_courses(quick) {
        for (name, toml, what) in WEIGHT_SETS {
            v.push(Case::new(
                format!("{course}-{name}"),
                cc(course, toml, "", 0, &[("set", name), ("what", what)], &[]),
            ));
        }
    }
    v
}

fn weights_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let (t, data) = (text(), load(records)?);
    let mut out = Section::with_intro(t.get("weights.intro")?);
    let mut rows = Vec::new();
    let mut scatter = Vec::new();
    for course in weight_courses(ctx.quick) {
        for (name, _, what) in WEIGHT_SETS {
            let id = format!("{course}-{name}");
            let Some(o) = outcome_or_missing(&data, &id, &mut out.checks) else {
                continue;
            };
            let s = &o.summary;
            rows.push(vec![
                course.into(),
                name.into(),
                what.into(),
                f(s.tracking_rms_m_s, 4),
                f(s.raw_tracking_rms_m_s, 4),
                f(s.floor_rms_m_s, 4),
                f(s.floor_ratio, 3),
                f(s.max_overshoot_m_s, 4),
                f(s.min_cop_margin_m, 4),
                f(o.extra.jerk_rms_m_s3, 3),
                f(s.mean_body_offset_base_m[0], 4),
            ]);
            if course == "step05" {
                scatter.push(Series::markers(
                    name,
                    vec![(s.tracking_rms_m_s, s.min_cop_margin_m)],
                ));
            }
        }
    }
    out.table(t.get("weights.table")?, &rows);
    let get = |course: &str, set: &str| data.get(&format!("{course}-{set}")).map(|(_, o)| o);
    if let (Some(t), Some(r), Some(d), Some(s)) = (
        get("limits", "tracking"),
        get("limits", "robust"),
        get("step05", "default"),
        get("step05", "smooth"),
    ) {
        weights_checks(&mut out, [t, r, d, s]);
    }
    if !scatter.is_empty() {
        out.lines(
            ctx,
            t.labels("weights.figure-tradeoff", &[])?,
            scatter,
            false,
        );
        let cats: Vec<String> = WEIGHT_SETS.iter().map(|w| w.0.to_string()).collect();
        let jerks: Vec<f64> = WEIGHT_SETS
            .iter()
            .map(|w| get("step05", w.0).map_or(f64::NAN, |o| o.extra.jerk_rms_m_s3))
            .collect();
        out.bars(
            ctx,
            t.labels("weights.figure-jerk", &[])?,
            cats,
            vec![("jerk RMS".to_string(), jerks)],
        );
    }
    out.para(t.get("weights.agrees")?);
    Ok(out)
}

/// The checks of the weight sets: tracking and robust on the limits course
/// (the raw error: on `step05` the limits, not the weights, set it within
/// 0.1 %), default and smooth on `step05`.
fn weights_checks(out: &mut Section, [t, r, d, s]: [&Outcome; 4]) {
    out.check(Check::new(
        "limits: the robust set keeps a larger true CoP margin than the tracking set",
        r.summary.min_cop_margin_m > t.summary.min_cop_margin_m,
        format!(
            "{} m vs {} m",
            f(r.summary.min_cop_margin_m, 4),
            f(t.summary.min_cop_margin_m, 4)
        ),
    ));
    out.check(Check::new(
        "limits: ...and pays for it in raw tracking error (trade-off)",
        r.summary.raw_tracking_rms_m_s > t.summary.raw_tracking_rms_m_s,
        format!(
            "{} m/s vs {} m/s",
            f(r.summary.raw_tracking_rms_m_s, 4),
            f(t.summary.raw_tracking_rms_m_s, 4)
        ),
    ));
    out.check(compare(
        "step05: a larger jerk weight lowers the applied jerk",
        ("", s.extra.jerk_rms_m_s3),
        Less,
        ("", d.extra.jerk_rms_m_s3),
        (3, "m/s³"),
    ));
}
