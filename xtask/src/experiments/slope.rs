//! V.4: slopes. Standing and driving on slopes uphill, downhill and
//! sideways; changing direction on a slope; pushes on a slope; the slow push
//! that the observer takes for a slope.

use omnimpc_controller::{Config, Controller};
use omnimpc_sim::SimSettings;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::flat::{cc, load, trace_of};
use super::plot::{self, Labels, Series};
use super::push::{PushCase, PushOut, Strategy, run_push};
use super::run::{Outcome, closed_loop_custom, course, f, grid, run_closed_case, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section};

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
        Experiment {
            name: "slow-push",
            thesis: "V.4 (d)",
            title: "The slow push mistaken for a slope (the observer's failure mode)",
            cases: slow_cases,
            run: run_slow,
            summarise: slow_summary,
        },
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

fn drive_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let data = load(records)?;
    let mut md = String::from(
        "**Thesis (V.4):** protocol \"faire rouler le robot préalablement sur une pente; \
         faire monter / descendre une pente; modifier la nature du sol\"; analysis \
         \"compensation jusqu'à 5 degrés\", \"problèmes de glissement au delà\", \
         \"vitesse limitée car roues qui décollent\".\n\n**Setup:** the plant's slope tilts \
         gravity (`slope_pitch_deg`: + = uphill ahead; downhill = facing down; sideways \
         = `slope_roll_deg`, ground rising to the left). `stand`: 6 s at rest; `drive`: \
         0.3 m/s forward from 2 s to 6 s, then stop (9 s). The controller starts \
         believing the ground is flat and learns the slope (observer, 3 s time constant). \
         Friction mu = 0.8 unless said; the full grid adds mu = 0.3 uphill (\"modifier la \
         nature du sol\").\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    let mut margin_series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (case, o) in data.values() {
        let s = &o.summary;
        let slope = case.value("slope_deg");
        let est = o.extra.final_slope_estimate_rad.to_degrees();
        rows.push((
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
        ));
        if case.value("mu") == 0.8 {
            let name = format!("{} {}", case.tag("orientation"), case.tag("activity"));
            match margin_series.iter_mut().find(|(n, _)| *n == name) {
                Some((_, pts)) => pts.push((slope, s.min_cop_margin_m)),
                None => margin_series.push((name, vec![(slope, s.min_cop_margin_m)])),
            }
        }
        if slope <= 5.0 && case.value("mu") == 0.8 {
            let ok = !s.fallen && s.wheels_lifted == 0;
            let label = format!(
                "{} {} {:.0}°",
                case.tag("orientation"),
                case.tag("activity"),
                slope
            );
            checks.push(Check::new(
                format!("{label}: compensated (three wheels, no fall)"),
                ok,
                format!("min CoP margin {} m", f(s.min_cop_margin_m, 4)),
            ));
            if case.tag("activity") == "stand" {
                checks.push(Check::new(
                    format!("{label}: slope learnt within 0.5° and drift < 5 cm"),
                    (est - slope).abs() < 0.5 && s.travel_m < 0.05,
                    format!("estimate {} °, drift {} m", f(est, 2), f(s.travel_m, 3)),
                ));
            }
        }
    }
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    md.push_str(&plot::table(
        &[
            "activity",
            "orientation",
            "slope °",
            "mu",
            "slope estimate at the end °",
            "travel m",
            "tracking RMS m/s",
            "min CoP margin m",
            "mean c - b x m",
            "mean c - b y m",
            "wheels lifted",
            "friction-limited cycles",
            "fallen",
        ],
        &rows.into_iter().map(|r| r.1).collect::<Vec<_>>(),
    ));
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
    md.push_str(&plot::lines(
        ctx,
        &Labels {
            file: "slope-margin",
            title: "Slopes: smallest true CoP margin against slope",
            x: "slope (°)",
            y: "min true CoP margin (m)",
            caption: "Thesis V.4.2, \"compensation jusqu'à 5 degrés\": the CoP margin \
                      left while standing and driving on the slope.",
        },
        &series,
        true,
    )?);
    if let Some(t) = trace_of(&data, "uphill-5deg-drive") {
        md.push_str(&plot::lines(
            ctx,
            &Labels {
                file: "slope-uphill5-drive",
                title: "Driving up 5°: slope estimate, body lean, velocity",
                x: "time (s)",
                y: "° / cm / (m/s x 10)",
                caption: "Thesis V.4.1, \"faire monter une pente\": the observer learns the \
                          slope and the MPC leans the body uphill (c - b, cm) while driving.",
            },
            &[
                Series::line("slope estimate (°)", t.points("slope_est_deg")),
                Series::line(
                    "c - b x (cm)",
                    t.points("body_x_m")
                        .into_iter()
                        .map(|(a, b)| (a, 100.0 * b))
                        .collect(),
                ),
                Series::line(
                    "true vx (m/s x 10)",
                    t.points("vx")
                        .into_iter()
                        .map(|(a, b)| (a, 10.0 * b))
                        .collect(),
                ),
                Series::reference("true slope 5°", t.t.iter().map(|&x| (x, 5.0)).collect()),
            ],
            true,
        )?);
    }
    md.push_str(
        "**Agrees / differs:** the thesis reports compensation up to 5° on the robot \
         (Aldebaran's own reflex also stops at 5°), with slip beyond. See the table for \
         where this plant and controller stop: with mu = 0.8 the wheels do not slip at \
         8° (the traction needed, M g sin 8° = 39 N over three wheels, stays below both \
         the friction and the 46 N torque caps), so what limits the slope here is the CoP \
         margin the body lean can buy back (leg reach `limits.body_offset_x_m` 0.08 m); \
         with mu = 0.3 the friction-limited cycles show the slip the thesis met.\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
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
    let data = load(records)?;
    let mut md = String::from(
        "**Thesis (V.4.1):** \"modifier la direction de déplacement\", \"pente \
         variable\".\n\n**Setup:** slopes uphill ahead at the start. Turning on a slope \
         changes the slope in the robot's frame: the observer must keep the slope fixed \
         in the world while the base turns. Along the circle the slope in the robot's own \
         frame turns continuously from uphill through sideways to downhill and back.\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    for s in course_slopes(ctx.quick) {
        for (c, what) in SLOPE_COURSES {
            let id = format!("{c}-{s:.0}deg");
            let Some((_, o)) = data.get(&id) else {
                checks.push(Check::new(format!("{id} present"), false, "missing"));
                continue;
            };
            let sm = &o.summary;
            // Slope estimate error after 5 s (learnt), from the trace.
            let err = o.trace.as_ref().map_or(f64::NAN, |t| {
                t.points("slope_est_deg")
                    .into_iter()
                    .filter(|p| p.0 > 5.0)
                    .map(|p| (p.1 - s).abs())
                    .fold(0.0, f64::max)
            });
            rows.push(vec![
                c.into(),
                what.into(),
                f(s, 0),
                f(sm.tracking_rms_m_s, 4),
                f(sm.min_cop_margin_m, 4),
                f(err, 2),
                sm.wheels_lifted.to_string(),
                yn(sm.fallen),
            ]);
            if s <= 5.0 {
                checks.push(Check::new(
                    format!(
                        "{c} on {s:.0}°: three wheels throughout, slope held within 1° after 5 s"
                    ),
                    sm.wheels_lifted == 0 && !sm.fallen && err < 1.0,
                    format!(
                        "slope error {} °, min CoP margin {} m",
                        f(err, 2),
                        f(sm.min_cop_margin_m, 4)
                    ),
                ));
            }
        }
    }
    md.push_str(&plot::table(
        &[
            "course",
            "what",
            "slope °",
            "tracking RMS m/s",
            "min CoP margin m",
            "max slope estimate error after 5 s °",
            "wheels lifted",
            "fallen",
        ],
        &rows,
    ));
    // The slope changing along the path: the estimate must be learnt within
    // 2 s of reaching the slope and never be further from the truth than the
    // slow (3 s) slope low-pass alone (the gyroscope carries the rotation onto
    // the ramp; the fast filter shortens the lag once the base stands quietly).
    md.push_str(
        "\n**The slope changing along the path** (`[[slope_ramps]]`: gravity turned \
         where the base is, the gyroscope reading the ground's rotation; \
         `docs/sim.md`): the robot drives at 0.3 m/s from flat ground onto the slope \
         over a 1.5 m ramp. \"3 s low-pass\" is the true slope under the base through \
         the slow slope filter alone (`slope_time_constant_s`): the estimate must never \
         be further from the truth than that (+0.1°), and within 0.3° of the truth from \
         2 s after the base reached the full slope (issue 6).\n\n",
    );
    let tau_s = Config::default().observer.slope_time_constant_s;
    let mut ramp_rows = Vec::new();
    for s in course_slopes(ctx.quick) {
        let id = format!("ramp-{s:.0}deg");
        let Some((case, o)) = data.get(&id) else {
            checks.push(Check::new(format!("{id} present"), false, "missing"));
            continue;
        };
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
        ramp_rows.push(vec![
            f(s, 0),
            f(sm.tracking_rms_m_s, 4),
            f(sm.min_cop_margin_m, 4),
            f(reached, 2),
            f(settled_error, 3),
            f(excess, 3),
            sm.wheels_lifted.to_string(),
            yn(sm.fallen),
        ]);
        if s <= 5.0 {
            checks.push(Check::new(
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
            md.push_str(&plot::lines(
                ctx,
                &Labels {
                    file: "slope-ramp",
                    title: "Driving onto a 5° slope over a 1.5 m ramp",
                    x: "time (s)",
                    y: "slope (°)",
                    caption: "Thesis V.4.1, \"pente variable\": the true slope under the \
                              base, the observer's estimate, and the slow slope filter \
                              alone (the 3 s low-pass of the true slope), which the \
                              estimate must never be further from the truth than.",
                },
                &[
                    Series::line("true slope under the base (°)", truth),
                    Series::line("slope estimate (°)", estimate),
                    Series::line("3 s low-pass (°)", lag),
                ],
                true,
            )?);
        }
    }
    md.push_str(&plot::table(
        &[
            "ramp to °",
            "tracking RMS m/s",
            "min CoP margin m",
            "full slope reached at s",
            "max error from 2 s later °",
            "max error beyond the 3 s low-pass's °",
            "wheels lifted",
            "fallen",
        ],
        &ramp_rows,
    ));
    if let Some(t) = trace_of(&data, "circle-slow-5deg") {
        md.push_str(&plot::lines(
            ctx,
            &Labels {
                file: "slope-circle",
                title: "A circle on 5°: slope estimate and the body lean in the world",
                x: "time (s)",
                y: "° / cm",
                caption: "Thesis V.4.1, \"modifier la direction de déplacement\" / \"pente \
                          variable\": the lean c - b (world frame) stays uphill (-x... +x) \
                          while the robot turns; the slope estimate stays put.",
            },
            &[
                Series::line("slope estimate (°)", t.points("slope_est_deg")),
                Series::line(
                    "c - b, world x (cm)",
                    t.points("body_x_m")
                        .into_iter()
                        .map(|(a, b)| (a, 100.0 * b))
                        .collect(),
                ),
                Series::line(
                    "c - b, world y (cm)",
                    t.points("body_y_m")
                        .into_iter()
                        .map(|(a, b)| (a, 100.0 * b))
                        .collect(),
                ),
                Series::line(
                    "true CoP margin (cm)",
                    t.points("cop_margin_m")
                        .into_iter()
                        .map(|(a, b)| (a, 100.0 * b))
                        .collect(),
                ),
            ],
            true,
        )?);
    }
    md.push_str(
        "**Agrees / differs:** turning and reversing on the slope are handled: the \
         slope is estimated in the world frame, so the lean stays uphill as the base \
         turns. On the thesis's variable slope (the ramp) the robot stays on three \
         wheels and the slope estimate is the designed one: the gyroscope carries the \
         base's rotation onto the ramp and the slope follows with the 3 s time \
         constant, so it lags a ramp taken at walking speed (0.75° left at 12 s, 3.5 s after \
         reaching 5°); a ramp taken faster than the freeze rate (2.9°/s) is first seen \
         as a tilt (`docs/observer.md`).\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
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
    let data: Vec<(PushCase, PushOut)> = super::push::load(records)?;
    let mut md = String::from(
        "**Thesis (V.4.1, V.4.2):** \"push sur pente\", \"cas limite de push pendant \
         une montée de pente\".\n\n**Setup:** the balanced controller drives forward at \
         0.2 m/s (uphill on the 5° slope) and is pushed at 3 s for 0.15 s at 0.9 m, \
         forward (0°, with the motion) or backward (180°, downhill on the slope), with \
         the `[supervisor]` strategy `balanced-only` (the full grid adds `supervisor` and \
         the plant without a controller, standing; `unified` is left out for its cost, \
         see V.3). 6 s runs.\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    let mut sorted: Vec<&(PushCase, PushOut)> = data.iter().collect();
    sorted.sort_by(|a, b| {
        (
            a.0.strategy.name(),
            a.0.slope_deg as i64,
            a.0.direction_deg as i64,
            a.0.force_n as i64,
        )
            .cmp(&(
                b.0.strategy.name(),
                b.0.slope_deg as i64,
                b.0.direction_deg as i64,
                b.0.force_n as i64,
            ))
    });
    for (c, o) in &sorted {
        let s = &o.outcome.summary;
        rows.push(vec![
            c.strategy.name().into(),
            f(c.slope_deg, 0),
            f(c.direction_deg, 0),
            f(c.impulse(), 2),
            f(s.max_tilt_deg, 2),
            f(o.outcome.extra.two_wheel_time_s, 2),
            f(o.outcome.extra.impact_velocity_rad_s, 3),
            f(s.min_cop_margin_m, 4),
            yn(s.fallen),
        ]);
    }
    md.push_str(&plot::table(
        &[
            "strategy",
            "slope °",
            "push direction °",
            "impulse N s",
            "max tilt °",
            "time on two wheels s",
            "impact velocity rad/s",
            "min CoP margin m",
            "fallen",
        ],
        &rows,
    ));
    let find_s = |strategy: Strategy, slope: f64, dir: f64, force: f64| {
        data.iter().find(|(c, _)| {
            c.strategy == strategy
                && c.slope_deg == slope
                && c.direction_deg == dir
                && c.force_n == force
        })
    };
    let find = |slope: f64, dir: f64, force: f64| find_s(Strategy::BalancedOnly, slope, dir, force);
    let mut series = Vec::new();
    for (strategy, slope, dir) in [
        (Strategy::BalancedOnly, 0.0, 0.0),
        (Strategy::BalancedOnly, 5.0, 0.0),
        (Strategy::BalancedOnly, 0.0, 180.0),
        (Strategy::BalancedOnly, 5.0, 180.0),
        (Strategy::Supervisor, 5.0, 0.0),
        (Strategy::Supervisor, 5.0, 180.0),
    ] {
        {
            let pts: Vec<(f64, f64)> = push_forces(ctx.quick)
                .into_iter()
                .filter_map(|force| {
                    find_s(strategy, slope, dir, force)
                        .map(|(c, o)| (c.impulse(), o.outcome.summary.max_tilt_deg.min(30.0)))
                })
                .collect();
            series.push(Series::markers(
                format!("{} {slope:.0}°, push {dir:.0}°", strategy.name()),
                pts,
            ));
        }
    }
    md.push_str(&plot::lines(
        ctx,
        &Labels {
            file: "slope-push-tilt",
            title: "Push while driving, flat vs 5° uphill",
            x: "impulse (N s)",
            y: "max base tilt (°, capped at 30)",
            caption: "Thesis V.4.2, \"cas limite de push pendant une montée de pente\".",
        },
        &series,
        true,
    )?);
    let f0 = push_forces(ctx.quick)[0];
    for dir in [0.0, 180.0] {
        if let Some((_, o)) = find(5.0, dir, f0) {
            checks.push(Check::new(
                format!(
                    "5° uphill, {:.1} N s push at {dir:.0}°: the balanced controller does not fall",
                    f0 * 0.15
                ),
                !o.outcome.summary.fallen,
                format!("max tilt {} °", f(o.outcome.summary.max_tilt_deg, 2)),
            ));
        }
    }
    md.push_str(
        "**Agrees / differs:** compare the flat and sloped series: on the slope the \
         body already leans uphill to keep the CoP inside, so a push that tips the robot \
         downhill (180°) meets a smaller margin, which is the thesis's \"cas limite\".\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
}

// ---------------------------------------------------------------- (d)

/// A slow-push case: an injected slow base rotation, or a physical ramped push.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum SlowCase {
    /// The IMU frames rotated as if the base tilted forward about the front
    /// edge at `rate_rad_s` from 1 s up to `angle_rad`, then held for `hold_s`.
    Injected {
        /// Tilt rate, rad/s.
        rate_rad_s: f64,
        /// Final tilt, rad.
        angle_rad: f64,
        /// Hold time after the ramp, s.
        hold_s: f64,
    },
    /// A forward push at 0.9 m ramping from 0 to `force_n` over `ramp_s`, held 3 s.
    Physical {
        /// Peak force, N.
        force_n: f64,
        /// Ramp time, s.
        ramp_s: f64,
    },
}

fn slow_rates(quick: bool) -> Vec<f64> {
    grid(
        quick,
        vec![0.002, 0.01, 0.2],
        vec![0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2],
    )
}

const SLOW_ANGLE: f64 = 0.05;

fn slow_cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for r in slow_rates(quick) {
        v.push(Case::new(
            format!("injected-{r:.3}rad_s"),
            SlowCase::Injected {
                rate_rad_s: r,
                angle_rad: SLOW_ANGLE,
                hold_s: 6.0,
            },
        ));
    }
    let ramps: &[f64] = if quick {
        &[0.5, 10.0]
    } else {
        &[0.5, 2.0, 10.0, 30.0]
    };
    for &ramp in ramps {
        v.push(Case::new(
            format!("physical-30N-ramp{ramp:.1}s"),
            SlowCase::Physical {
                force_n: 30.0,
                ramp_s: ramp,
            },
        ));
    }
    v
}

/// What a slow-push case gives.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SlowOut {
    /// The run.
    pub outcome: Outcome,
    /// Injected (or, physical, true) tilt at the end of the ramp, rad.
    pub tilt_at_ramp_end_rad: f64,
    /// The observer's reported tilt at the end of the ramp, rad.
    pub reported_tilt_at_ramp_end_rad: f64,
    /// The observer's slope at the end of the ramp, rad.
    pub reported_slope_at_ramp_end_rad: f64,
    /// Reported tilt at the end of the hold, rad.
    pub reported_tilt_at_end_rad: f64,
    /// Reported slope at the end of the hold, rad.
    pub reported_slope_at_end_rad: f64,
    /// Largest true tilt rate, rad/s (physical pushes).
    pub max_true_tilt_rate_rad_s: f64,
    /// The observer's tilt lean (not thresholded) at the end of the ramp, rad.
    pub tilt_lean_at_ramp_end_rad: f64,
}

fn run_slow(params: &Value) -> Result<Value, ExpError> {
    let case: SlowCase = serde_json::from_value(params.clone())?;
    let start = 1.0;
    match case {
        SlowCase::Injected {
            rate_rad_s,
            angle_rad,
            hold_s,
        } => {
            let ramp_end = start + angle_rad / rate_rad_s;
            let duration = ramp_end + hold_s;
            let hook = Box::new(
                move |t: f64, frame: &mut omnimpc_hw_interface::SensorFrame| {
                    let theta = (rate_rad_s * (t - start)).clamp(0.0, angle_rad);
                    let rate = if t > start && theta < angle_rad {
                        rate_rad_s
                    } else {
                        0.0
                    };
                    // The base rotated by theta about its y axis (top towards +x):
                    // the specific force reads R_y(theta)^T f.
                    let (s, c) = theta.sin_cos();
                    let a = frame.imu_accelerometer_m_s2;
                    frame.imu_accelerometer_m_s2 = [c * a[0] - s * a[2], a[1], s * a[0] + c * a[2]];
                    frame.imu_gyroscope_rad_s[1] += rate;
                },
            );
            let config = Config::default();
            let controller = Controller::new(config)?;
            let outcome = closed_loop_custom(
                controller,
                SimSettings::default(),
                course(&[(0.0, 0.0, 0.0, 0.0)], duration),
                Some(5),
                Some(hook),
            )?;
            let t = outcome.trace.clone().unwrap_or_default();
            let at = |name: &str, time: f64| -> f64 {
                let pts = t.points(name);
                pts.iter()
                    .min_by(|a, b| (a.0 - time).abs().total_cmp(&(b.0 - time).abs()))
                    .map_or(f64::NAN, |p| p.1.to_radians())
            };
            let out = SlowOut {
                tilt_at_ramp_end_rad: angle_rad,
                reported_tilt_at_ramp_end_rad: at("tilt_est_deg", ramp_end),
                reported_slope_at_ramp_end_rad: at("slope_est_deg", ramp_end),
                reported_tilt_at_end_rad: at("tilt_est_deg", duration),
                reported_slope_at_end_rad: at("slope_est_deg", duration),
                max_true_tilt_rate_rad_s: 0.0,
                tilt_lean_at_ramp_end_rad: at("tilt_lean_x_deg", ramp_end - 0.05).abs(),
                outcome,
            };
            Ok(serde_json::to_value(out)?)
        }
        SlowCase::Physical { force_n, ramp_s } => {
            let mut c = PushCase::standing(Strategy::BalancedOnly, 0.0, force_n);
            c.ramp_s = ramp_s;
            c.duration_s = ramp_s + 3.0;
            c.start_s = start;
            c.run_s = start + ramp_s + 4.0;
            c.trace_every = 1;
            let v = run_push(&serde_json::to_value(&c)?)?;
            let p: PushOut = serde_json::from_value(v)?;
            let t = p.outcome.trace.clone().unwrap_or_default();
            let tilt = t.points("tilt_deg");
            let mut max_rate: f64 = 0.0;
            for w in tilt.windows(2) {
                let dt = w[1].0 - w[0].0;
                if dt > 0.0 {
                    max_rate = max_rate.max(((w[1].1 - w[0].1).to_radians() / dt).abs());
                }
            }
            let ramp_end = start + ramp_s;
            let at = |name: &str, time: f64| -> f64 {
                t.points(name)
                    .iter()
                    .min_by(|a, b| (a.0 - time).abs().total_cmp(&(b.0 - time).abs()))
                    .map_or(f64::NAN, |p| p.1.to_radians())
            };
            let out = SlowOut {
                tilt_at_ramp_end_rad: at("tilt_deg", ramp_end),
                reported_tilt_at_ramp_end_rad: at("tilt_est_deg", ramp_end),
                reported_slope_at_ramp_end_rad: at("slope_est_deg", ramp_end),
                reported_tilt_at_end_rad: at("tilt_est_deg", c.run_s),
                reported_slope_at_end_rad: at("slope_est_deg", c.run_s),
                max_true_tilt_rate_rad_s: max_rate,
                tilt_lean_at_ramp_end_rad: at("tilt_lean_x_deg", ramp_end).abs(),
                outcome: p.outcome,
            };
            Ok(serde_json::to_value(out)?)
        }
    }
}

/// The observer's expected reported tilt at the end of a ramp at `rate` to
/// `angle` (its closed form, `docs/observer.md`): above the freeze rate the
/// slope is frozen (the whole tilt is reported); below, the slope low-pass
/// (time constant `tau`) follows the ramp and lags it by `rate tau (1 - e^(-T/tau))`.
pub fn expected_reported_tilt(rate: f64, angle: f64, tau: f64, freeze: f64) -> f64 {
    if rate > freeze {
        angle
    } else {
        let t = angle / rate;
        (rate * tau * (1.0 - (-t / tau).exp())).min(angle)
    }
}

fn slow_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let defaults = Config::default().observer;
    let (tau, freeze) = (
        defaults.slope_time_constant_s,
        defaults.slope_freeze_rate_rad_s,
    );
    let mut md = format!(
        "**Thesis (IV.3.4, V.4.2):** \"toute variation de l'angle est considérée comme \
         un push; problèmes si on perturbe le robot avec une dynamique lente\", \
         \"problème de détection push / pente\".\n\n**Setup, injected:** the plant \
         cannot hold a slow tilt: a horizontal push either leaves it on three wheels (no \
         inclination at all) or tips it past the point of no return within a second (see \
         the physical cases below). So the slow tilt is injected into the IMU frames the \
         controller reads: the accelerometer rotated and the gyroscope's pitch rate \
         increased as if the base leaned forward at a constant rate from 1 s up to \
         {SLOW_ANGLE} rad ({:.1}°), then held 6 s; everything else (wheels, legs, \
         physics) is the real closed loop. The absorbed share is `1 - reported tilt / \
         injected tilt` at the end of the ramp. The expectation is the observer's closed \
         form (slope time constant {tau} s, freeze rate {freeze} rad/s): above the \
         freeze rate the slope is frozen and the whole tilt is reported; below, the slope \
         low-pass lags the ramp by `rate tau (1 - e^(-T/tau))`.\n\n**Setup, physical:** \
         a forward push at 0.9 m ramped from 0 to 30 N (above the static tip force, about \
         25 N) over the ramp time, then held 3 s, balanced controller.\n\n",
        SLOW_ANGLE.to_degrees()
    );
    let mut rows = Vec::new();
    let mut prow = Vec::new();
    let mut checks = Vec::new();
    let (mut measured, mut expected) = (Vec::new(), Vec::new());
    let mut threshold: Option<f64> = None;
    let mut taus: Vec<f64> = Vec::new();
    let mut cases: Vec<(SlowCase, SlowOut)> = records
        .iter()
        .map(|r| Ok((r.params::<SlowCase>()?, r.get::<SlowOut>()?)))
        .collect::<Result<_, ExpError>>()?;
    cases.sort_by(|a, b| {
        let key = |c: &SlowCase| match c {
            SlowCase::Injected { rate_rad_s, .. } => *rate_rad_s,
            SlowCase::Physical { ramp_s, .. } => 1000.0 + ramp_s,
        };
        key(&a.0).total_cmp(&key(&b.0))
    });
    for (c, o) in &cases {
        match c {
            SlowCase::Injected {
                rate_rad_s,
                angle_rad,
                ..
            } => {
                let absorbed = 1.0 - o.reported_tilt_at_ramp_end_rad / angle_rad;
                let exp =
                    1.0 - expected_reported_tilt(*rate_rad_s, *angle_rad, tau, freeze) / angle_rad;
                measured.push((rate_rad_s.log10(), absorbed));
                expected.push((rate_rad_s.log10(), exp));
                // The slope low-pass's lag of a ramp is rate * tau once the
                // ramp lasts a few tau: the measured effective tau.
                if *rate_rad_s < freeze {
                    taus.push(o.tilt_lean_at_ramp_end_rad / rate_rad_s);
                }
                if absorbed < 0.5 && threshold.is_none() {
                    threshold = Some(*rate_rad_s);
                }
                rows.push(vec![
                    f(*rate_rad_s, 3),
                    f(angle_rad / rate_rad_s, 1),
                    f(o.tilt_lean_at_ramp_end_rad.to_degrees(), 3),
                    f(o.reported_tilt_at_ramp_end_rad.to_degrees(), 2),
                    f(o.reported_slope_at_ramp_end_rad.to_degrees(), 2),
                    f(absorbed, 2),
                    f(exp, 2),
                    f(o.reported_slope_at_end_rad.to_degrees(), 2),
                    f(o.outcome.summary.min_cop_margin_m, 4),
                    f(o.outcome.summary.travel_m, 3),
                ]);
                if *rate_rad_s <= 0.002 {
                    checks.push(Check::new(
                        format!(
                            "injected {rate_rad_s} rad/s (slow): most of the tilt is taken for slope"
                        ),
                        absorbed > 0.5,
                        format!("absorbed {} (closed form {})", f(absorbed, 2), f(exp, 2)),
                    ));
                }
                if *rate_rad_s > freeze {
                    checks.push(Check::new(
                        format!(
                            "injected {rate_rad_s} rad/s (fast): reported as tilt (absorbed < 0.2)"
                        ),
                        absorbed < 0.2,
                        format!("absorbed {} (closed form {})", f(absorbed, 2), f(exp, 2)),
                    ));
                }
            }
            SlowCase::Physical { force_n, ramp_s } => {
                let s = &o.outcome.summary;
                prow.push(vec![
                    f(*force_n, 0),
                    f(*ramp_s, 1),
                    f(s.max_tilt_deg, 2),
                    f(o.max_true_tilt_rate_rad_s, 3),
                    f(o.outcome.extra.max_tilt_estimate_rad.to_degrees(), 2),
                    f(o.outcome.extra.final_slope_estimate_rad.to_degrees(), 2),
                    yn(s.fallen),
                ]);
            }
        }
    }
    md.push_str(&plot::table(
        &[
            "tilt rate rad/s",
            "ramp s",
            "tilt lean at ramp end (unthresholded) °",
            "reported tilt at ramp end °",
            "reported slope at ramp end °",
            "absorbed share",
            "expected (closed form)",
            "reported slope after 6 s hold °",
            "min true CoP margin m",
            "base travel m",
        ],
        &rows,
    ));
    md.push_str(&format!(
        "**Threshold:** the tilt is mostly (> 50 %) absorbed into the slope below \
         **{} rad/s** ({}). Over the 6 s hold the rest is absorbed too (a held tilt is \
         believed to be a slope after a few time constants), and the controller then \
         plans for a slope that is not there: the min true CoP margin and base travel \
         columns show what that does to the real robot.\n\n",
        threshold.map_or("-".into(), |t| f(t, 3)),
        threshold.map_or("no rate absorbed less than half".into(), |t| format!(
            "{:.2}°/s",
            t.to_degrees()
        ))
    ));
    if !taus.is_empty() {
        let lo = taus.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = taus.iter().copied().fold(0.0, f64::max);
        if lo >= 0.75 * tau && hi <= 1.1 * tau {
            md.push_str(&format!(
                "**Against the closed form:** below the freeze rate the slope estimate lags \
                 the ramp by `rate x tau_eff` with tau_eff = {}-{} s (the unthresholded tilt \
                 lean at the end of the ramp / rate), as `slope_time_constant_s` = {tau} s \
                 predicts (the shorter ramps have not reached the steady lag yet).\n\n",
                f(lo, 2),
                f(hi, 2)
            ));
        } else {
            md.push_str(&format!(
                "**Differs from the closed form:** below the freeze rate the slope estimate \
                 lags the ramp by `rate x tau_eff` with tau_eff = {}-{} s (the unthresholded \
                 tilt lean at the end of the ramp / rate), not `rate x {tau}` s: the \
                 observer's slope filter is adaptive (faster once the gyro has been \
                 quiet and the CoP is well inside, `docs/observer.md`), the closed form \
                 here assumes `slope_time_constant_s` throughout.\n\n",
                f(lo, 2),
                f(hi, 2)
            ));
        }
    }
    let far: Vec<String> = cases
        .iter()
        .filter(|(c, o)| matches!(c, SlowCase::Injected { .. }) && o.outcome.summary.travel_m > 0.5)
        .map(|(c, o)| match c {
            SlowCase::Injected { rate_rad_s, .. } => format!(
                "{} rad/s: {} m",
                f(*rate_rad_s, 3),
                f(o.outcome.summary.travel_m, 2)
            ),
            SlowCase::Physical { .. } => String::new(),
        })
        .collect();
    if !far.is_empty() {
        md.push_str(&format!(
            "**The other side of the hypothesis:** where the injected tilt is reported as a \
             tilt, the controller's recovery strategy (default `[supervisor]` strategy) acts \
             on it although all three wheels are on the ground, and the base travels ({}). \
             Nothing in the IMU distinguishes this phantom tilt from a real one; the thesis \
             trusts the IMU the same way.\n\n",
            far.join(", ")
        ));
    }
    md.push_str(&plot::lines(
        ctx,
        &Labels {
            file: "slow-push-absorbed",
            title: "Slow tilt taken for a slope: absorbed share vs tilt rate",
            x: "log10 tilt rate (rad/s)",
            y: "share of the tilt absorbed into the slope",
            caption: "Thesis IV.3.4 / V.4.2, \"problèmes si on perturbe le robot avec une \
                      dynamique lente\": measured in closed loop (injected IMU tilt) \
                      against the observer's closed form.",
        },
        &[
            Series::markers("measured", measured),
            Series::reference("closed form", expected),
        ],
        true,
    )?);
    md.push_str("Physical ramped pushes (balanced controller):\n\n");
    md.push_str(&plot::table(
        &[
            "force N",
            "ramp s",
            "max true tilt °",
            "max true tilt rate rad/s",
            "max reported tilt °",
            "reported slope at the end °",
            "fallen",
        ],
        &prow,
    ));
    md.push_str(
        "**Agrees / differs:** the failure mode the thesis names is reproduced and \
         located: the hypothesis \"a constant inclination is slope\" turns a slow enough \
         tilt into a believed slope. On this plant a real push cannot produce such a slow \
         tilt: the physical table shows a 30 N push held at 0.9 m tipping the robot over \
         whatever its ramp time, the tilt growing at rad/s once past the tipping point, \
         far above the freeze rate (the balanced controller has no tilt mode to stop it). \
         The failure needs a disturbance that holds the robot tilted, e.g. leaning on an obstacle.\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
}
