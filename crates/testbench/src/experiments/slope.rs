//! V.4: slopes. Standing and driving on slopes uphill, downhill and
//! sideways; changing direction on a slope; pushes on a slope; the slow push
//! that the observer takes for a slope is in `slow_push.rs`. The text is in
//! `templates/experiments/slope.md`.

use omnimpc_controller::Config;
use omnimpc_sim::SimSettings;

use super::flat::{cc, load, trace_of};
use super::push::{PushCase, PushOut, Strategy, run_push};
use super::report::Series;
use super::run::{ClosedCase, Outcome, Trace, f, grid, run_closed_case, yn};
use super::slow_push;
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};

/// The text of this module's sections.
fn text() -> Template {
    Template::parse(
        "slope.md",
        include_str!("../../templates/experiments/slope.md"),
    )
}

/// Scale the `y` of every point by `k`.
fn scaled(points: Vec<(f64, f64)>, k: f64) -> Vec<(f64, f64)> {
    points.into_iter().map(|(a, b)| (a, k * b)).collect()
}

/// The V.4 experiments in report order.
pub fn experiments() -> Vec<Experiment> {
    vec![
        Experiment {
            name: "slope-drive",
            thesis: "V.4 (a)",
            title: "Standing and driving on slopes up to 8°: uphill, downhill, sideways",
            cases: drive_cases,
            run: run_closed_case,
            summarise: drive_summary,
        },
        Experiment {
            name: "slope-course",
            thesis: "V.4 (b)",
            title: "Changing direction on a slope; the slope changing along the path",
            cases: course_cases,
            run: run_closed_case,
            summarise: course_summary,
        },
        Experiment {
            name: "slope-push",
            thesis: "V.4 (c)",
            title: "A push while driving up a slope",
            cases: push_cases,
            run: run_push,
            summarise: push_summary,
        },
        slow_push::experiment(),
    ]
}

// ---------------------------------------------------------------- (a)

fn slopes(quick: bool) -> Vec<f64> {
    grid(
        quick,
        vec![0.0, 5.0, 8.0],
        vec![0.0, 2.0, 4.0, 5.0, 6.0, 8.0],
    )
}

const ORIENTATIONS: [(&str, &str); 3] = [
    ("uphill", "slope_pitch_deg"),
    ("downhill", "slope_pitch_deg"),
    ("sideways", "slope_roll_deg"),
];

fn drive_cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for s in slopes(quick) {
        for (orientation, key) in ORIENTATIONS {
            if s == 0.0 && orientation != "uphill" {
                continue;
            }
            let value = if orientation == "downhill" { -s } else { s };
            let orient = if s == 0.0 { "flat" } else { orientation };
            for (activity, course) in [("stand", "stand"), ("drive", "drive-up")] {
                v.push(Case::new(
                    format!("{orient}-{s:.0}deg-{activity}"),
                    cc(
                        course,
                        "",
                        &format!("{key} = {value}\n"),
                        if s == 5.0 || s == 0.0 { 5 } else { 0 },
                        &[("orientation", orient), ("activity", activity)],
                        &[("slope_deg", s), ("mu", 0.8)],
                    ),
                ));
            }
        }
    }
    if !quick {
        for s in [2.0, 5.0, 8.0] {
            v.push(Case::new(
                format!("uphill-{s:.0}deg-drive-mu0.3"),
                cc(
                    "drive-up",
                    "",
                    &format!("slope_pitch_deg = {s}\nwheel_friction_mu = 0.3\n"),
                    0,
                    &[("orientation", "uphill"), ("activity", "drive")],
                    &[("slope_deg", s), ("mu", 0.3)],
                ),
            ));
        }
    }
    v
}

/// Table rows sort by (activity, orientation, slope x 10, mu x 10).
type RowKey = (String, String, i64, i64);

fn drive_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let (t, data) = (text(), load(records)?);
    let mut out = Section::with_intro(t.get("slope-drive.intro")?);
    let mut rows: Vec<(RowKey, Vec<String>)> = Vec::new();
    let mut margin_series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (case, o) in data.values() {
        let s = &o.summary;
        let slope = case.value("slope_deg");
        rows.push(drive_row(case, o));
        if case.value("mu") == 0.8 {
            let name = format!("{} {}", case.tag("orientation"), case.tag("activity"));
            match margin_series.iter_mut().find(|(n, _)| *n == name) {
                Some((_, pts)) => pts.push((slope, s.min_cop_margin_m)),
                None => margin_series.push((name, vec![(slope, s.min_cop_margin_m)])),
            }
        }
        if slope <= 5.0 && case.value("mu") == 0.8 {
            drive_checks(&mut out, case, o);
        }
    }
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    let rows: Vec<Vec<String>> = rows.into_iter().map(|r| r.1).collect();
    out.table(t.get("slope-drive.table")?, &rows);
    for (_, pts) in margin_series.iter_mut() {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    // Flat belongs to every orientation.
    let flat: Vec<(String, f64)> = data
        .values()
        .filter(|(c, _)| c.tag("orientation") == "flat")
        .map(|(c, o)| (c.tag("activity").to_string(), o.summary.min_cop_margin_m))
        .collect();
    let series: Vec<Series> = margin_series
        .iter()
        .filter(|(n, _)| !n.starts_with("flat"))
        .map(|(n, pts)| {
            let mut pts = pts.clone();
            if let Some((_, m)) = flat.iter().find(|(a, _)| n.ends_with(a.as_str())) {
                pts.insert(0, (0.0, *m));
            }
            Series::markers(n.clone(), pts)
        })
        .collect();
    out.lines(
        ctx,
        t.labels("slope-drive.figure-margin", &[])?,
        series,
        true,
    );
    if let Some(trace) = trace_of(&data, "uphill-5deg-drive") {
        uphill_plot(ctx, &t, &mut out, trace)?;
    }
    out.para(t.get("slope-drive.agrees")?);
    Ok(out)
}

fn drive_row(case: &ClosedCase, o: &Outcome) -> (RowKey, Vec<String>) {
    let s = &o.summary;
    let slope = case.value("slope_deg");
    let est = o.extra.final_slope_estimate_rad.to_degrees();
    (
        (
            case.tag("activity").to_string(),
            case.tag("orientation").to_string(),
            (slope * 10.0) as i64,
            (case.value("mu") * 10.0) as i64,
        ),
        vec![
            case.tag("activity").into(),
            case.tag("orientation").into(),
            f(slope, 0),
            f(case.value("mu"), 1),
            f(est, 2),
            f(s.travel_m, 3),
            f(s.tracking_rms_m_s, 4),
            f(s.min_cop_margin_m, 4),
            f(s.mean_body_offset_base_m[0], 4),
            f(s.mean_body_offset_base_m[1], 4),
            s.wheels_lifted.to_string(),
            o.extra.friction_limited_cycles.to_string(),
            yn(s.fallen),
        ],
    )
}

/// Compensated up to 5° (mu 0.8); standing, the slope is learnt.
fn drive_checks(out: &mut Section, case: &ClosedCase, o: &Outcome) {
    let s = &o.summary;
    let slope = case.value("slope_deg");
    let est = o.extra.final_slope_estimate_rad.to_degrees();
    let ok = !s.fallen && s.wheels_lifted == 0;
    let label = format!(
        "{} {} {:.0}°",
        case.tag("orientation"),
        case.tag("activity"),
        slope
    );
    out.check(Check::new(
        format!("{label}: compensated (three wheels, no fall)"),
        ok,
        format!("min CoP margin {} m", f(s.min_cop_margin_m, 4)),
    ));
    if case.tag("activity") == "stand" {
        out.check(Check::new(
            format!("{label}: slope learnt within 0.5° and drift < 5 cm"),
            (est - slope).abs() < 0.5 && s.travel_m < 0.05,
            format!("estimate {} °, drift {} m", f(est, 2), f(s.travel_m, 3)),
        ));
    }
}

fn uphill_plot(ctx: &Ctx, t: &Template, out: &mut Section, trace: &Trace) -> Result<(), ExpError> {
    let labels = t.labels("slope-drive.figure-drive", &[])?;
    let series = vec![
        Series::line("slope estimate (°)", trace.points("slope_est_deg")),
        Series::line("c - b x (cm)", scaled(trace.points("body_x_m"), 100.0)),
        Series::line("true vx (m/s x 10)", scaled(trace.points("vx"), 10.0)),
        Series::reference("true slope 5°", trace.t.iter().map(|&x| (x, 5.0)).collect()),
    ];
    out.lines(ctx, labels, series, true);
    Ok(())
}

// ---------------------------------------------------------------- (b)

fn course_slopes(quick: bool) -> Vec<f64> {
    grid(quick, vec![5.0], vec![3.0, 5.0, 8.0])
}

const SLOPE_COURSES: [(&str, &str); 3] = [
    ("standard", "the standard course (turns 0.6 rad/s)"),
    ("up-down", "0.3 m/s uphill, reverse to -0.3 m/s, stop"),
    ("circle-slow", "a circle at 0.2 m/s, 0.3 rad/s (one turn)"),
];

/// The ramp of the slope changing along the path: from flat ground onto the
/// slope over 1.5 m, starting 0.8 m ahead (`SimSettings::slope_ramps`).
fn ramp_sim(s: f64) -> String {
    format!("[[slope_ramps]]\nstart_x_m = 0.8\nlength_m = 1.5\npitch_change_deg = {s}\n")
}

fn course_cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for s in course_slopes(quick) {
        v.push(Case::new(
            format!("ramp-{s:.0}deg"),
            cc(
                "ramp-drive",
                "",
                &ramp_sim(s),
                5,
                &[(
                    "what",
                    "0.3 m/s from flat ground onto the slope (a 1.5 m ramp)",
                )],
                &[("slope_deg", s)],
            ),
        ));
    }
    for s in course_slopes(quick) {
        for (c, what) in SLOPE_COURSES {
            v.push(Case::new(
                format!("{c}-{s:.0}deg"),
                cc(
                    c,
                    "",
                    &format!("slope_pitch_deg = {s}\n"),
                    5,
                    &[("what", what)],
                    &[("slope_deg", s)],
                ),
            ));
        }
    }
    v
}

/// The true slope under the base, the designed estimate (the true slope
/// through a first-order low-pass of `tau_s`, stepped over the trace's own
/// sample times) and the observer's estimate, degrees over time.
#[allow(clippy::type_complexity)]
fn ramp_series(
    o: &Outcome,
    sim: &SimSettings,
    tau_s: f64,
) -> (Vec<(f64, f64)>, Vec<(f64, f64)>, Vec<(f64, f64)>) {
    let Some(trace) = o.trace.as_ref() else {
        return (Vec::new(), Vec::new(), Vec::new());
    };
    let truth: Vec<(f64, f64)> = trace
        .points("x_m")
        .into_iter()
        .map(|(t, x)| (t, sim.slope_at_deg(x).0))
        .collect();
    let mut lag = Vec::with_capacity(truth.len());
    let (mut value, mut previous_t) = (0.0, 0.0);
    for &(t, true_deg) in &truth {
        let k = 1.0 - (-(t - previous_t).max(0.0) / tau_s).exp();
        value += k * (true_deg - value);
        previous_t = t;
        lag.push((t, value));
    }
    (truth, lag, trace.points("slope_est_deg"))
}

fn course_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let (t, data) = (text(), load(records)?);
    let mut out = Section::with_intro(t.get("slope-course.intro")?);
    let mut rows = Vec::new();
    for s in course_slopes(ctx.quick) {
        for (c, what) in SLOPE_COURSES {
            let id = format!("{c}-{s:.0}deg");
            let Some((_, o)) = data.get(&id) else {
                out.check(Check::new(format!("{id} present"), false, "missing"));
                continue;
            };
            rows.push(slope_course(&mut out, (c, what, s), o));
        }
    }
    out.table(t.get("slope-course.table")?, &rows);
    // The slope changing along the path: the estimate must be learnt within
    // 2 s of reaching the slope and never be further from the truth than the
    // slow (3 s) slope low-pass alone (the gyroscope carries the rotation onto
    // the ramp; the fast filter shortens the lag once the base stands quietly).
    out.para(t.get("slope-course.ramp-intro")?);
    let tau_s = Config::default().observer.slope_time_constant_s;
    let mut ramp_rows = Vec::new();
    for s in course_slopes(ctx.quick) {
        let id = format!("ramp-{s:.0}deg");
        let Some((case, o)) = data.get(&id) else {
            out.check(Check::new(format!("{id} present"), false, "missing"));
            continue;
        };
        ramp_rows.push(ramp_case(ctx, &t, &mut out, (case, o), s, tau_s)?);
    }
    out.table(t.get("slope-course.ramp-table")?, &ramp_rows);
    if let Some(trace) = trace_of(&data, "circle-slow-5deg") {
        circle_plot(ctx, &t, &mut out, trace)?;
    }
    out.para(t.get("slope-course.agrees")?);
    Ok(out)
}

/// The row and check of course `c` (asking for `what`) on slope `s`.
fn slope_course(out: &mut Section, (c, what, s): (&str, &str, f64), o: &Outcome) -> Vec<String> {
    let sm = &o.summary;
    // Slope estimate error after 5 s (learnt), from the trace.
    let err = o.trace.as_ref().map_or(f64::NAN, |t| {
        t.points("slope_est_deg")
            .into_iter()
            .filter(|p| p.0 > 5.0)
            .map(|p| (p.1 - s).abs())
            .fold(0.0, f64::max)
    });
    if s <= 5.0 {
        out.check(Check::new(
            format!("{c} on {s:.0}°: three wheels throughout, slope held within 1° after 5 s"),
            sm.wheels_lifted == 0 && !sm.fallen && err < 1.0,
            format!(
                "slope error {} °, min CoP margin {} m",
                f(err, 2),
                f(sm.min_cop_margin_m, 4)
            ),
        ));
    }
    vec![
        c.into(),
        what.into(),
        f(s, 0),
        f(sm.tracking_rms_m_s, 4),
        f(sm.min_cop_margin_m, 4),
        f(err, 2),
        sm.wheels_lifted.to_string(),
        yn(sm.fallen),
    ]
}

/// The row, check (and for 5° the plot) of the ramp onto slope `s`.
fn ramp_case(
    ctx: &Ctx,
    t: &Template,
    out: &mut Section,
    (case, o): (&ClosedCase, &Outcome),
    s: f64,
    tau_s: f64,
) -> Result<Vec<String>, ExpError> {
    let sim = SimSettings::from_toml_str(&case.sim)?;
    let (truth, lag, estimate) = ramp_series(o, &sim, tau_s);
    // Excess of the estimate's error over the slow lag's, and the error
    // from 2 s after the base reached the full slope on.
    let excess = estimate
        .iter()
        .zip(&lag)
        .zip(&truth)
        .map(|((e, l), t)| (e.1 - t.1).abs() - (l.1 - t.1).abs())
        .fold(0.0, f64::max);
    let reached = truth
        .iter()
        .find(|p| (p.1 - s).abs() < 1e-9)
        .map_or(f64::INFINITY, |p| p.0);
    let settled_error = estimate
        .iter()
        .filter(|p| p.0 >= reached + 2.0)
        .map(|p| (p.1 - s).abs())
        .fold(f64::NAN, f64::max);
    let sm = &o.summary;
    let row = vec![
        f(s, 0),
        f(sm.tracking_rms_m_s, 4),
        f(sm.min_cop_margin_m, 4),
        f(reached, 2),
        f(settled_error, 3),
        f(excess, 3),
        sm.wheels_lifted.to_string(),
        yn(sm.fallen),
    ];
    if s <= 5.0 {
        out.check(Check::new(
            format!(
                "ramp onto {s:.0}°: three wheels throughout, the slope estimate within \
                 0.3° from 2 s after the ramp, never worse than the 3 s low-pass"
            ),
            sm.wheels_lifted == 0 && !sm.fallen && settled_error < 0.3 && excess < 0.1,
            format!(
                "error {} ° from 2 s after the ramp, {} ° beyond the 3 s low-pass's, \
                 min CoP margin {} m",
                f(settled_error, 3),
                f(excess, 3),
                f(sm.min_cop_margin_m, 4)
            ),
        ));
    }
    if (s - 5.0).abs() < 1e-9 {
        let series = [
            ("true slope under the base (°)", truth),
            ("slope estimate (°)", estimate),
            ("3 s low-pass (°)", lag),
        ]
        .into_iter()
        .map(|(name, points)| Series::line(name, points));
        let labels = t.labels("slope-course.figure-ramp", &[])?;
        out.lines(ctx, labels, series.collect(), true);
    }
    Ok(row)
}

fn circle_plot(ctx: &Ctx, t: &Template, out: &mut Section, trace: &Trace) -> Result<(), ExpError> {
    let labels = t.labels("slope-course.figure-circle", &[])?;
    let series = vec![
        Series::line("slope estimate (°)", trace.points("slope_est_deg")),
        Series::line(
            "c - b, world x (cm)",
            scaled(trace.points("body_x_m"), 100.0),
        ),
        Series::line(
            "c - b, world y (cm)",
            scaled(trace.points("body_y_m"), 100.0),
        ),
        Series::line(
            "true CoP margin (cm)",
            scaled(trace.points("cop_margin_m"), 100.0),
        ),
    ];
    out.lines(ctx, labels, series, true);
    Ok(())
}

// ---------------------------------------------------------------- (c)

fn push_forces(quick: bool) -> Vec<f64> {
    grid(quick, vec![40.0, 60.0], vec![30.0, 45.0, 60.0, 75.0])
}

fn push_cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    let strategies: &[Strategy] = if quick {
        &[Strategy::BalancedOnly]
    } else {
        // `unified` left out for its cost (see push-recovery).
        &[
            Strategy::NoController,
            Strategy::BalancedOnly,
            Strategy::Supervisor,
        ]
    };
    for &strategy in strategies {
        for slope in [0.0, 5.0] {
            for dir in [0.0, 180.0] {
                for force in push_forces(quick) {
                    let mut c = PushCase::standing(strategy, dir, force);
                    c.slope_deg = slope;
                    c.start_s = 3.0;
                    c.run_s = 6.0;
                    c.drive_m_s = if strategy == Strategy::NoController {
                        0.0
                    } else {
                        0.2
                    };
                    c.trace_every = if force == 60.0 { 2 } else { 0 };
                    v.push(Case::new(
                        format!(
                            "{}-{slope:.0}deg-dir{dir:03.0}-{force:.0}N",
                            strategy.name()
                        ),
                        c,
                    ));
                }
            }
        }
    }
    v
}

fn push_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let data: Vec<(PushCase, PushOut)> = super::push::load(records)?;
    let mut out = Section::default();
    out.para(t.get("slope-push.intro")?);
    let mut sorted: Vec<&(PushCase, PushOut)> = data.iter().collect();
    let key = |c: &PushCase| {
        (
            c.strategy.name(),
            c.slope_deg as i64,
            c.direction_deg as i64,
            c.force_n as i64,
        )
    };
    sorted.sort_by(|a, b| key(&a.0).cmp(&key(&b.0)));
    let rows: Vec<Vec<String>> = sorted
        .iter()
        .map(|(c, o)| {
            let s = &o.outcome.summary;
            vec![
                c.strategy.name().into(),
                f(c.slope_deg, 0),
                f(c.direction_deg, 0),
                f(c.impulse(), 2),
                f(s.max_tilt_deg, 2),
                f(o.outcome.extra.two_wheel_time_s, 2),
                f(o.outcome.extra.impact_velocity_rad_s, 3),
                f(s.min_cop_margin_m, 4),
                yn(s.fallen),
            ]
        })
        .collect();
    out.table(t.get("slope-push.table")?, &rows);
    let find = |strategy: Strategy, slope: f64, dir: f64, force: f64| {
        data.iter().find(|(c, _)| {
            c.strategy == strategy
                && c.slope_deg == slope
                && c.direction_deg == dir
                && c.force_n == force
        })
    };
    let mut series = Vec::new();
    for (strategy, slope, dir) in [
        (Strategy::BalancedOnly, 0.0, 0.0),
        (Strategy::BalancedOnly, 5.0, 0.0),
        (Strategy::BalancedOnly, 0.0, 180.0),
        (Strategy::BalancedOnly, 5.0, 180.0),
        (Strategy::Supervisor, 5.0, 0.0),
        (Strategy::Supervisor, 5.0, 180.0),
    ] {
        let pts: Vec<(f64, f64)> = push_forces(ctx.quick)
            .into_iter()
            .filter_map(|force| {
                find(strategy, slope, dir, force)
                    .map(|(c, o)| (c.impulse(), o.outcome.summary.max_tilt_deg.min(30.0)))
            })
            .collect();
        series.push(Series::markers(
            format!("{} {slope:.0}°, push {dir:.0}°", strategy.name()),
            pts,
        ));
    }
    out.lines(ctx, t.labels("slope-push.figure-tilt", &[])?, series, true);
    let f0 = push_forces(ctx.quick)[0];
    for dir in [0.0, 180.0] {
        if let Some((_, o)) = find(Strategy::BalancedOnly, 5.0, dir, f0) {
            out.check(Check::new(
                format!(
                    "5° uphill, {:.1} N s push at {dir:.0}°: the balanced controller does not fall",
                    f0 * 0.15
                ),
                !o.outcome.summary.fallen,
                format!("max tilt {} °", f(o.outcome.summary.max_tilt_deg, 2)),
            ));
        }
    }
    out.para(t.get("slope-push.agrees")?);
    Ok(out)
}
