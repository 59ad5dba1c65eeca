//! V.2: no disturbance, flat ground (except (d), in `mass_fit.rs`): an
//! infeasible and feasible trajectories, weight sets, open- vs closed-loop
//! MPC, the control period, delay compensation, backlash rejection and the
//! partial-feedback `alpha` under noise.

use std::cmp::Ordering::{Greater, Less};
use std::collections::BTreeMap;

use super::plot::{self, Labels, Series};
use super::run::{ClosedCase, Outcome, Trace, compare, f, grid, run_closed_case, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section};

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

fn missing(id: &str) -> Check {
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
            cases: open_loop_cases,
            run: run_closed_case,
            summarise: open_loop_summary,
        },
        Experiment {
            name: "control-period",
            thesis: "V.2 (f)",
            title: "A control period faster than the MPC sampling",
            cases: period_cases,
            run: run_closed_case,
            summarise: period_summary,
        },
        Experiment {
            name: "delay",
            thesis: "V.2 (g)",
            title: "Sensor-delay compensation under latency",
            cases: delay_cases,
            run: run_closed_case,
            summarise: delay_summary,
        },
        Experiment {
            name: "backlash",
            thesis: "V.2 (h)",
            title: "Backlash rejection (dead band) with backlash in the leg joints",
            cases: backlash_cases,
            run: run_closed_case,
            summarise: backlash_summary,
        },
        Experiment {
            name: "feedback-alpha",
            thesis: "V.2 (i)",
            title: "Partial feedback alpha under sensor noise",
            cases: alpha_cases,
            run: run_closed_case,
            summarise: alpha_summary,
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
fn both<'a>(
    data: &'a BTreeMap<String, (ClosedCase, Outcome)>,
    a: &str,
    b: &str,
) -> Option<(&'a Outcome, &'a Outcome)> {
    Some((&data.get(a)?.1, &data.get(b)?.1))
}

/// The outcome of case `id`, or `None` with a failed presence check pushed.
fn outcome_or_missing<'a>(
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
    let data = load(records)?;
    let mut md = String::from(
        "**Thesis (V.2.1):** \"Trajectoire non réalisable (test de faisabilité)\": a \
         reference the robot cannot follow must degrade gracefully. MATH.md 7.1: soft \
         constraints wherever infeasibility would leave the robot without a command.\n\n\
         **Setup:** velocity references beyond the limits (`limits.base_velocity_m_s` 0.55 m/s, \
         the wheel limit 6.28 rad/s = 0.50 m/s forward / 0.44 m/s sideways, yaw rate 2 rad/s), \
         default configuration, flat ground.\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    for &(id, what) in courses_of(ctx.quick, INFEASIBLE_COURSES) {
        let Some(o) = outcome_or_missing(&data, id, &mut checks) else {
            continue;
        };
        let s = &o.summary;
        let e = &o.extra;
        rows.push(vec![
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
        ]);
        let ok =
            !s.fallen && s.wheels_lifted == 0 && s.min_cop_margin_m > 0.0 && s.fault_cycles == 0;
        checks.push(Check::new(
            format!("{id}: never tips (no wheel lifts, true CoP inside, no fault)"),
            ok,
            format!(
                "min CoP margin {} m, wheels lifted {}, faults {}",
                f(s.min_cop_margin_m, 4),
                s.wheels_lifted,
                s.fault_cycles
            ),
        ));
        checks.push(Check::new(
            format!("{id}: speed saturates at the limit (<= 0.55 m/s + 2 cm/s)"),
            e.max_speed_m_s <= 0.57,
            format!("max true speed {} m/s", f(e.max_speed_m_s, 3)),
        ));
    }
    if let Some((_, o)) = data.get("fast1") {
        checks.push(Check::new(
            "fast1: it does go as fast as the wheels allow (>= 0.45 m/s)",
            o.extra.max_speed_m_s >= 0.45,
            format!("max true speed {} m/s", f(o.extra.max_speed_m_s, 3)),
        ));
    }
    md.push_str(&plot::table(
        &[
            "course",
            "reference",
            "max speed m/s",
            "wheel-limited cycles",
            "max slack",
            "min CoP margin m",
            "wheels lifted",
            "max tilt °",
            "fallen",
            "fault cycles",
        ],
        &rows,
    ));
    for id in ["fast1", "reverse"] {
        if let Some(t) = trace_of(&data, id) {
            let series = vec![
                Series::line("true vx", t.points("vx")),
                Series::line("true vy", t.points("vy")),
                Series::reference("reference vx", t.points("vx_ref")),
                Series::reference("limit 0.55 m/s", t.t.iter().map(|&x| (x, 0.55)).collect()),
            ];
            md.push_str(&plot::lines(
                ctx,
                &Labels {
                    file: &format!("infeasible-{id}"),
                    title: &format!("Infeasible reference ({id}): true velocity"),
                    x: "time (s)",
                    y: "velocity (m/s)",
                    caption: "Thesis V.2.1, infeasible trajectory: the reference (grey) \
                              exceeds the limits; the true velocity saturates.",
                },
                &series,
                true,
            )?);
            let margin = vec![Series::line("true CoP margin", t.points("cop_margin_m"))];
            if id == "fast1" {
                md.push_str(&plot::lines(
                    ctx,
                    &Labels {
                        file: "infeasible-fast1-margin",
                        title: "Infeasible reference (fast1): true CoP margin",
                        x: "time (s)",
                        y: "CoP distance inside the triangle (m)",
                        caption: "Thesis V.2.1: the CoP stays inside the support triangle \
                                  (margin > 0) while the reference is infeasible.",
                    },
                    &margin,
                    true,
                )?);
            }
        }
    }
    md.push_str(
        "**Agrees / differs:** as the thesis requires, an infeasible reference never \
         leaves the robot without a command nor tips it: the MPC's velocity polygon and the \
         wheel-speed scaling cap the speed and the CoP stays inside. Sideways, the wheel \
         limit (0.44 m/s) is below the MPC's 0.55 m/s, so the actuation's uniform scaling \
         is what saturates (the wheel-limited cycles). The thesis gives no figures.\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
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
    let data = load(records)?;
    let mut md = String::from(
        "**Thesis (V.2.1):** \"Trajectoire réalisable (test de suivi)\": track a \
         reference within the limits.\n\n**Setup:** default configuration, flat ground; \
         the error is against the reference rate-limited at 0.55 m/s² (what a base \
         within its acceleration limit can do).\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    for &(id, what) in courses_of(ctx.quick, FEASIBLE_COURSES) {
        let Some(o) = outcome_or_missing(&data, id, &mut checks) else {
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
        checks.push(Check::new(
            format!("{id}: tracking RMS < 0.04 m/s, no wheel lifts"),
            s.tracking_rms_m_s < 0.04 && s.wheels_lifted == 0 && !s.fallen,
            format!(
                "RMS {} m/s, lifted {}",
                f(s.tracking_rms_m_s, 4),
                s.wheels_lifted
            ),
        ));
    }
    md.push_str(&plot::table(
        &[
            "course",
            "reference",
            "tracking RMS m/s",
            "max m/s",
            "yaw-rate RMS rad/s",
            "min CoP margin m",
            "jerk RMS m/s³",
            "wheels lifted",
        ],
        &rows,
    ));
    if let Some(t) = trace_of(&data, "standard") {
        md.push_str(&plot::lines(
            ctx,
            &Labels {
                file: "feasible-standard",
                title: "Standard course: velocity tracking",
                x: "time (s)",
                y: "velocity (m/s), yaw rate (rad/s)",
                caption: "Thesis V.2.1, feasible trajectory (test de suivi): true forward \
                          velocity and yaw rate against the reference and its rate-limited form.",
            },
            &[
                Series::line("true vx (m/s)", t.points("vx")),
                Series::line("true wz (rad/s)", t.points("wz")),
                Series::reference("reference vx", t.points("vx_ref")),
                Series::reference("rate-limited vx", t.points("vx_limited")),
                Series::reference("reference wz", t.points("wz_ref")),
            ],
            true,
        )?);
        md.push_str(&plot::lines(
            ctx,
            &Labels {
                file: "feasible-standard-margin",
                title: "Standard course: true CoP margin and body lean",
                x: "time (s)",
                y: "distance (m)",
                caption: "Thesis V.2.1: the CoP margin (distance inside the support \
                          triangle) and the estimated body offset c - b (world x) along the course.",
            },
            &[
                Series::line("true CoP margin", t.points("cop_margin_m")),
                Series::line("estimated c - b, x", t.points("body_x_m")),
            ],
            true,
        )?);
    }
    md.push_str(
        "**Agrees / differs:** the thesis reports tracking without figures; here the \
         error is a few cm/s RMS, concentrated in the transients (the wheel servos' lag \
         and the MPC's jerk limit) and no wheel lifts.\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
}

// ---------------------------------------------------------------- (c)

const WEIGHT_SETS: [(&str, &str, &str); 4] = [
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
    ("smooth", "[weights]\njerk = 0.01\n", "jerk 0.01"),
];

fn weight_courses(quick: bool) -> Vec<&'static str> {
    grid(quick, vec!["step05"], vec!["step05", "standard"])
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
    let data = load(records)?;
    let mut md = String::from(
        "**Thesis (V.2.2):** \"Intérêt du choix des pondérations\", \"vers une \
         adaptation automatique des pondérations\": the weights trade tracking against \
         robustness.\n\n**Setup:** four weight sets (the rest as `data/pepper.toml`: \
         velocity 1, CoP centring 0.1, posture 1, jerk 1e-4); `step05` = 0.5 m/s, then \
         -0.3 m/s, then stop (hard reversals); `standard` = the demo's course.\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    let mut scatter = Vec::new();
    for course in weight_courses(ctx.quick) {
        for (name, _, what) in WEIGHT_SETS {
            let id = format!("{course}-{name}");
            let Some(o) = outcome_or_missing(&data, &id, &mut checks) else {
                continue;
            };
            let s = &o.summary;
            rows.push(vec![
                course.into(),
                name.into(),
                what.into(),
                f(s.tracking_rms_m_s, 4),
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
    md.push_str(&plot::table(
        &[
            "course",
            "set",
            "weights",
            "tracking RMS m/s",
            "min CoP margin m",
            "jerk RMS m/s³",
            "mean c - b x m",
        ],
        &rows,
    ));
    let get = |set: &str| data.get(&format!("step05-{set}")).map(|(_, o)| o);
    if let (Some(t), Some(r), Some(d), Some(s)) = (
        get("tracking"),
        get("robust"),
        get("default"),
        get("smooth"),
    ) {
        checks.push(Check::new(
            "step05: the robust set keeps a larger true CoP margin than the tracking set",
            r.summary.min_cop_margin_m > t.summary.min_cop_margin_m,
            format!(
                "{} m vs {} m",
                f(r.summary.min_cop_margin_m, 4),
                f(t.summary.min_cop_margin_m, 4)
            ),
        ));
        checks.push(Check::new(
            "step05: ...and pays for it in tracking (trade-off)",
            r.summary.tracking_rms_m_s > t.summary.tracking_rms_m_s,
            format!(
                "{} m/s vs {} m/s",
                f(r.summary.tracking_rms_m_s, 4),
                f(t.summary.tracking_rms_m_s, 4)
            ),
        ));
        checks.push(compare(
            "step05: a larger jerk weight lowers the applied jerk",
            ("", s.extra.jerk_rms_m_s3),
            Less,
            ("", d.extra.jerk_rms_m_s3),
            (3, "m/s³"),
        ));
    }
    if !scatter.is_empty() {
        md.push_str(&plot::lines(
            ctx,
            &Labels {
                file: "weights-tradeoff",
                title: "Weight sets on step05: tracking vs CoP margin",
                x: "tracking RMS (m/s)",
                y: "min true CoP margin (m)",
                caption: "Thesis V.2.2, \"intérêt du choix des pondérations\": each weight \
                          set is one point; up and left is better.",
            },
            &scatter,
            false,
        )?);
        let cats: Vec<String> = WEIGHT_SETS.iter().map(|w| w.0.to_string()).collect();
        let jerks: Vec<f64> = WEIGHT_SETS
            .iter()
            .map(|w| get(w.0).map_or(f64::NAN, |o| o.extra.jerk_rms_m_s3))
            .collect();
        md.push_str(&plot::bars(
            ctx,
            &Labels {
                file: "weights-jerk",
                title: "Weight sets on step05: applied base jerk",
                x: "weight set",
                y: "jerk RMS (m/s³)",
                caption: "Thesis V.2.2: the jerk weight smooths the motion.",
            },
            &cats,
            &[("jerk RMS".to_string(), jerks)],
        )?);
    }
    md.push_str(
        "**Agrees / differs:** the trade-off the thesis names is there: weighting the CoP \
         centring buys margin at the price of tracking, and the jerk weight smooths the \
         command. No automatic adaptation of the weights is implemented (the thesis only \
         suggests it).\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
}

// ---------------------------------------------------------------- (e)

/// Open loop = the observer's partial feedback at 1e-4 on every measured
/// quantity: the MPC starts from its own prediction (error time constant of
/// the order of 10^4 cycles, 100 s).
pub const OPEN_LOOP: &str = "[observer]\nbase_position_feedback = 0.0001\nbase_velocity_feedback = 0.0001\nupper_body_position_feedback = 0.0001\n";

fn open_loop_disturbances(quick: bool) -> Vec<(&'static str, &'static str, &'static str)> {
    let mut v = vec![
        (
            "slow-servos",
            "wheel_servo_stiffness_n_m = 3000.0\nwheel_servo_damping_n_s_m = 150.0\n",
            "wheel servos 7x softer (the base lags its command)",
        ),
        (
            "push",
            "[[pushes]]\nforce_n = 20.0\nduration_s = 1.0\nheight_m = 0.9\ndirection_deg = 180.0\nstart_s = 2.0\n",
            "20 N backward for 1 s at 0.9 m while driving",
        ),
    ];
    v.push(("slope3", "slope_pitch_deg = 3.0\n", "3° uphill"));
    if !quick {
        v.push(("none", "", "no disturbance"));
    }
    v
}

fn open_loop_cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for (d, sim, what) in open_loop_disturbances(quick) {
        for (loop_name, config) in [("closed", ""), ("open", OPEN_LOOP)] {
            v.push(Case::new(
                format!("{d}-{loop_name}"),
                cc(
                    "standard",
                    config,
                    sim,
                    5,
                    &[("disturbance", d), ("loop", loop_name), ("what", what)],
                    &[],
                ),
            ));
        }
    }
    v
}

fn open_loop_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let data = load(records)?;
    let mut md = String::from(
        "**Thesis (V.2.1):** \"open et close-loop mpc\"; V.1: \"feedback en position de \
         mpc\".\n\n**Setup:** the standard course under a disturbance. *Closed loop* = the \
         defaults (the MPC starts from the observer's estimate). *Open loop* = the same \
         controller with the observer's partial-feedback factors at 1e-4 (`[observer]` \
         `base_position_feedback`, `base_velocity_feedback`, `upper_body_position_feedback`): \
         the MPC then starts every cycle from its own prediction, as an open-loop MPC \
         does (the inclination estimate still reads the IMU).\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    let mut cats = Vec::new();
    let mut closed_v = Vec::new();
    let mut open_v = Vec::new();
    for (d, _, what) in open_loop_disturbances(ctx.quick) {
        let c = data.get(&format!("{d}-closed")).map(|x| &x.1);
        let o = data.get(&format!("{d}-open")).map(|x| &x.1);
        for (name, out) in [("closed", c), ("open", o)] {
            if let Some(out) = out {
                rows.push(vec![
                    d.into(),
                    what.into(),
                    name.into(),
                    f(out.summary.tracking_rms_m_s, 4),
                    f(out.summary.tracking_max_m_s, 4),
                    f(out.extra.velocity_estimate_error_rms_m_s, 4),
                    f(out.summary.min_cop_margin_m, 4),
                    out.summary.wheels_lifted.to_string(),
                    yn(out.summary.fallen),
                ]);
            }
        }
        cats.push(d.to_string());
        closed_v.push(c.map_or(f64::NAN, |x| x.summary.tracking_rms_m_s));
        open_v.push(o.map_or(f64::NAN, |x| x.summary.tracking_rms_m_s));
        match (c, o) {
            // A finding, not a regression check: see the text.
            (Some(_), Some(_)) if d == "slow-servos" => {}
            (Some(c), Some(o)) => checks.push(compare(
                format!("{d}: closed loop tracks better than open loop"),
                ("", c.summary.tracking_rms_m_s),
                Less,
                ("", o.summary.tracking_rms_m_s),
                (4, "m/s RMS"),
            )),
            _ => checks.push(missing(d)),
        }
    }
    md.push_str(&plot::table(
        &[
            "disturbance",
            "what",
            "loop",
            "tracking RMS m/s",
            "max m/s",
            "estimate error RMS m/s",
            "min CoP margin m",
            "wheels lifted",
            "fallen",
        ],
        &rows,
    ));
    md.push_str(&plot::bars(
        ctx,
        &Labels {
            file: "open-loop-tracking",
            title: "Open- vs closed-loop MPC: tracking error",
            x: "disturbance",
            y: "tracking RMS (m/s)",
            caption: "Thesis V.2.1, open and closed-loop MPC: the same controller \
                      starting from its own prediction (open) or from the observer (closed).",
        },
        &cats,
        &[
            ("closed loop".to_string(), closed_v),
            ("open loop".to_string(), open_v),
        ],
    )?);
    for d in ["slow-servos"] {
        if let (Some(tc), Some(to)) = (
            trace_of(&data, &format!("{d}-closed")),
            trace_of(&data, &format!("{d}-open")),
        ) {
            md.push_str(&plot::lines(
                ctx,
                &Labels {
                    file: &format!("open-loop-{d}"),
                    title: &format!("Open- vs closed-loop MPC ({d}): forward velocity"),
                    x: "time (s)",
                    y: "true forward velocity (m/s)",
                    caption: "Thesis V.2.1: with the base lagging its command, only the \
                              closed loop sees (and corrects) the lag.",
                },
                &[
                    Series::line("closed loop", tc.points("vx")),
                    Series::line("open loop", to.points("vx")),
                    Series::reference("rate-limited reference", tc.points("vx_limited")),
                ],
                true,
            )?);
        }
    }
    md.push_str(
        "**Agrees / differs:** the thesis lists the comparison without figures. With the \
         plant's default servos, a push or a slope, the closed loop tracks better: the \
         open-loop MPC keeps planning from a state that is not the robot's. **It differs \
         with slow wheel servos:** there the closed loop tracks markedly *worse*. The base \
         lags its command; the velocity feedback (`alpha` 0.5) pulls the MPC's initial \
         velocity down to the lagging measurement, and since the command is the plan's \
         velocity one control period later, the command follows the measurement and loses \
         the lead the servo needs to catch up. The open loop keeps commanding the planned \
         profile and the servo's own integral catches up. This is the same mechanism that \
         made the observer's base acceleration feedback default to 0 (`docs/observer.md`); \
         it is reported here, not asserted.\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
}

// ---------------------------------------------------------------- (f)

fn periods(quick: bool) -> Vec<u64> {
    grid(quick, vec![10, 100], vec![10, 20, 50, 100])
}

fn period_courses(_quick: bool) -> Vec<(&'static str, &'static str)> {
    vec![
        ("standard", ""),
        (
            "standard-push",
            "[[pushes]]\nforce_n = 40.0\nduration_s = 0.2\nheight_m = 0.9\ndirection_deg = 180.0\nstart_s = 2.0\n",
        ),
    ]
}

fn period_cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for (name, push) in period_courses(quick) {
        for ms in periods(quick) {
            let config = format!(
                "[horizon]\ncontrol_period_s = {}\n[observer]\nmax_frame_interval_s = 0.25\n",
                ms as f64 / 1000.0
            );
            let sim = format!("control_period_ns = {}\n{push}", ms * 1_000_000);
            let every = (50 / ms).max(1) as usize;
            v.push(Case::new(
                format!("{name}-{ms}ms"),
                cc(
                    "standard",
                    &config,
                    &sim,
                    every,
                    &[("course", name)],
                    &[("period_ms", ms as f64)],
                ),
            ));
        }
    }
    v
}

fn period_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let data = load(records)?;
    let mut md = String::from(
        "**Thesis (V.2.2):** \"Intérêt d'une boucle fermée plus rapide que \
         l'échantillonage du mpc\".\n\n**Setup:** MPC sampling period T = 100 ms (N = 16, \
         1.6 s) in every case; the control period (sensor frame, QP solve, command) is \
         10 ms (default) or up to 100 ms = T (`[horizon] control_period_s` and the plant's \
         `control_period_ns`). `standard-push` adds 40 N backward for 0.2 s at 2 s. The \
         ground truth is sampled once per control period.\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    let mut series = Vec::new();
    for (name, _) in period_courses(ctx.quick) {
        let mut pts = Vec::new();
        for ms in periods(ctx.quick) {
            let id = format!("{name}-{ms}ms");
            let Some(o) = outcome_or_missing(&data, &id, &mut checks) else {
                continue;
            };
            let s = &o.summary;
            rows.push(vec![
                name.into(),
                ms.to_string(),
                f(s.tracking_rms_m_s, 4),
                f(s.tracking_max_m_s, 4),
                f(s.min_cop_margin_m, 4),
                f(s.max_tilt_deg, 2),
                s.wheels_lifted.to_string(),
                yn(s.fallen),
            ]);
            pts.push((ms as f64, s.tracking_rms_m_s));
        }
        series.push(Series::markers(name, pts));
    }
    if let Some((a, b)) = both(&data, "standard-push-10ms", "standard-push-100ms") {
        checks.push(compare(
            "push: the 10 ms loop keeps a larger true CoP margin than the 100 ms loop",
            ("", a.summary.min_cop_margin_m),
            Greater,
            ("", b.summary.min_cop_margin_m),
            (4, "m"),
        ));
        checks.push(Check::new(
            "push: the 10 ms loop stays on three wheels",
            a.summary.wheels_lifted == 0 && !a.summary.fallen,
            format!(
                "wheels lifted {} (100 ms: {})",
                a.summary.wheels_lifted, b.summary.wheels_lifted
            ),
        ));
    }
    md.push_str(&plot::table(
        &[
            "course",
            "control period ms",
            "tracking RMS m/s",
            "max m/s",
            "min CoP margin m",
            "max tilt °",
            "wheels lifted",
            "fallen",
        ],
        &rows,
    ));
    md.push_str(&plot::lines(
        ctx,
        &Labels {
            file: "control-period",
            title: "Control period vs tracking (MPC sampling 100 ms)",
            x: "control period (ms)",
            y: "tracking RMS (m/s)",
            caption: "Thesis V.2.2, \"intérêt d'une boucle fermée plus rapide que \
                      l'échantillonnage du MPC\".",
        },
        &series,
        true,
    )?);
    if let (Some(ta), Some(tb)) = (
        trace_of(&data, "standard-10ms"),
        trace_of(&data, "standard-100ms"),
    ) {
        md.push_str(&plot::lines(
            ctx,
            &Labels {
                file: "control-period-trace",
                title: "Standard course: 10 ms vs 100 ms control period",
                x: "time (s)",
                y: "true forward velocity (m/s)",
                caption: "Thesis V.2.2: at 100 ms the command is a staircase held for a \
                          whole MPC sample.",
            },
            &[
                Series::line("10 ms", ta.points("vx")),
                Series::line("100 ms", tb.points("vx")),
                Series::reference("rate-limited reference", ta.points("vx_limited")),
            ],
            true,
        )?);
    }
    md.push_str(
        "**Agrees / differs:** under a push the thesis's claim holds: the 10 ms loop \
         answers the disturbance ten times sooner and keeps the CoP well inside, where the \
         100 ms loop lets it reach the edge. **Without a disturbance it differs:** the \
         slower loops track slightly *better* here. The command of a cycle is the plan's \
         velocity one control period ahead, so at 100 ms it leads the wheel servos by a \
         whole sample, which hides their lag; the truth is also sampled only once per \
         control period, which flatters the slow loops' CoP margins.\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
}

// ---------------------------------------------------------------- (g)

fn latencies(quick: bool) -> Vec<u64> {
    grid(quick, vec![0, 20, 40], vec![0, 10, 20, 30, 40])
}

fn delay_cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for ms in latencies(quick) {
        let modes: &[&str] = if ms == 0 { &["off"] } else { &["off", "on"] };
        for &mode in modes {
            let config = if mode == "on" {
                format!("[observer]\nsensor_latency_s = {}\n", ms as f64 / 1000.0)
            } else {
                String::new()
            };
            v.push(Case::new(
                format!("{ms}ms-{mode}"),
                cc(
                    "step05",
                    &config,
                    &format!("sensor_latency_ns = {}\n", ms * 1_000_000),
                    5,
                    &[("compensation", mode)],
                    &[("latency_ms", ms as f64)],
                ),
            ));
        }
    }
    v
}

fn delay_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let data = load(records)?;
    let mut md = String::from(
        "**Thesis (V.1, V.2.2):** \"Extrapolation pour compenser le retard capteur\", \
         \"influence de la compensation du retard dans le suivi de trajectoire\".\n\n\
         **Setup:** the plant delays every sensor frame by the latency (whole 10 ms \
         periods); compensation *on* = the observer extrapolates its estimate over the \
         same latency (`[observer] sensor_latency_s`), *off* = 0. Course `step05` (0.5 m/s, \
         -0.3 m/s, stop).\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    let mut cats = Vec::new();
    let (mut off, mut on) = (Vec::new(), Vec::new());
    for ms in latencies(ctx.quick) {
        cats.push(format!("{ms} ms"));
        let a = data.get(&format!("{ms}ms-off")).map(|x| &x.1);
        let b = if ms == 0 {
            a
        } else {
            data.get(&format!("{ms}ms-on")).map(|x| &x.1)
        };
        off.push(a.map_or(f64::NAN, |o| o.summary.tracking_rms_m_s));
        on.push(b.map_or(f64::NAN, |o| o.summary.tracking_rms_m_s));
        for (mode, o) in [("off", a), ("on", if ms == 0 { None } else { b })] {
            if let Some(o) = o {
                rows.push(vec![
                    ms.to_string(),
                    mode.into(),
                    f(o.summary.tracking_rms_m_s, 4),
                    f(o.summary.tracking_max_m_s, 4),
                    f(o.extra.velocity_estimate_error_rms_m_s, 4),
                    f(o.summary.min_cop_margin_m, 4),
                    o.summary.wheels_lifted.to_string(),
                ]);
            }
        }
    }
    match both(&data, "40ms-off", "40ms-on") {
        Some((a, b)) => {
            checks.push(compare(
                "40 ms latency: compensation reduces the tracking error",
                ("on ", b.summary.tracking_rms_m_s),
                Less,
                ("off ", a.summary.tracking_rms_m_s),
                (4, "m/s RMS"),
            ));
            checks.push(compare(
                "40 ms latency: compensation reduces the velocity estimate's error",
                ("on ", b.extra.velocity_estimate_error_rms_m_s),
                Less,
                ("off ", a.extra.velocity_estimate_error_rms_m_s),
                (4, "m/s RMS"),
            ));
        }
        _ => checks.push(missing("40ms-off / 40ms-on")),
    }
    md.push_str(&plot::table(
        &[
            "latency ms",
            "compensation",
            "tracking RMS m/s",
            "max m/s",
            "velocity estimate error RMS m/s",
            "min CoP margin m",
            "wheels lifted",
        ],
        &rows,
    ));
    md.push_str(&plot::bars(
        ctx,
        &Labels {
            file: "delay-tracking",
            title: "Sensor latency: tracking with and without compensation",
            x: "sensor latency",
            y: "tracking RMS (m/s)",
            caption: "Thesis V.2.2, \"influence de la compensation du retard dans le suivi \
                      de trajectoire\".",
        },
        &cats,
        &[
            ("compensation off".to_string(), off),
            ("compensation on".to_string(), on),
        ],
    )?);
    md.push_str(
        "**Agrees / differs:** as the thesis says, the compensation matters for \
         tracking: without it the delayed state inside the loop makes the base overshoot \
         and oscillate, and the tracking error grows with the latency; with it the error \
         stays near the no-latency level. The estimate-error column (RMS over the whole \
         course, dominated by its constant-speed phases) changes much less than the \
         tracking: the harm is the delay inside the loop, not the size of the estimate's \
         error. The thesis gives no figures.\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
}

// ---------------------------------------------------------------- (h)

fn backlashes(quick: bool) -> Vec<f64> {
    grid(quick, vec![0.0, 0.02], vec![0.0, 0.005, 0.01, 0.02, 0.03])
}

fn backlash_cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for b in backlashes(quick) {
        for (mode, config) in [
            ("off", "[observer]\ndead_band_m = [0.0, 0.0]\n"),
            ("on", ""),
        ] {
            v.push(Case::new(
                format!("{:.3}rad-{mode}", b),
                cc(
                    "standard",
                    config,
                    &format!("leg_backlash_rad = {b}\n"),
                    5,
                    &[("dead_band", mode)],
                    &[("backlash_rad", b)],
                ),
            ));
        }
    }
    v
}

fn backlash_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let data = load(records)?;
    let mut md = String::from(
        "**Thesis (V.1, V.2.2):** \"Rejeter le jeu mécanique (threshold)\", \
         \"nécessité de rejeter le jeu mécanique\".\n\n**Setup:** the plant's leg joints \
         have a dead band of the given total width between servo and link \
         (`leg_backlash_rad`); rejection *on* = the observer's play operator of half-width \
         3 mm on the measured `c - b` (default `dead_band_m`), *off* = 0. Standard \
         course.\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    let mut cats = Vec::new();
    let (mut off, mut on) = (Vec::new(), Vec::new());
    for b in backlashes(ctx.quick) {
        cats.push(format!("{:.3} rad", b));
        for (mode, list) in [("off", &mut off), ("on", &mut on)] {
            let id = format!("{:.3}rad-{mode}", b);
            let Some(o) = outcome_or_missing(&data, &id, &mut checks) else {
                list.push(f64::NAN);
                continue;
            };
            list.push(o.extra.leg_speed_rms_rad_s);
            rows.push(vec![
                f(b, 3),
                mode.into(),
                f(o.summary.tracking_rms_m_s, 4),
                f(o.extra.leg_speed_rms_rad_s, 4),
                f(o.extra.command_jitter_m_s, 5),
                f(o.summary.min_cop_margin_m, 4),
                o.summary.wheels_lifted.to_string(),
                yn(o.summary.fallen),
            ]);
        }
    }
    // 0.02 rad is in both grids (the quick grid's largest).
    match both(&data, "0.020rad-off", "0.020rad-on") {
        Some((a, b)) => {
            checks.push(compare(
                "backlash 0.02 rad: the dead band reduces the posture chatter",
                ("leg joint speed RMS on ", b.extra.leg_speed_rms_rad_s),
                Less,
                ("off ", a.extra.leg_speed_rms_rad_s),
                (4, "rad/s"),
            ));
            checks.push(compare(
                "backlash 0.02 rad: the dead band keeps a larger true CoP margin",
                ("on ", b.summary.min_cop_margin_m),
                Greater,
                ("off ", a.summary.min_cop_margin_m),
                (4, "m"),
            ));
            checks.push(Check::new(
                "backlash 0.02 rad: three wheels throughout with the dead band",
                b.summary.wheels_lifted == 0 && !b.summary.fallen,
                format!("wheels lifted {}", b.summary.wheels_lifted),
            ));
        }
        _ => checks.push(missing("0.020rad-off / 0.020rad-on")),
    }
    md.push_str(&plot::table(
        &[
            "backlash rad",
            "dead band",
            "tracking RMS m/s",
            "leg joint speed RMS rad/s",
            "command jitter m/s",
            "min CoP margin m",
            "wheels lifted",
            "fallen",
        ],
        &rows,
    ));
    md.push_str(&plot::bars(
        ctx,
        &Labels {
            file: "backlash-chatter",
            title: "Leg backlash: posture chatter with and without the dead band",
            x: "leg joint backlash (total)",
            y: "true leg joint speed RMS (rad/s)",
            caption: "Thesis V.2.2, \"nécessité de rejeter le jeu mécanique\".",
        },
        &cats,
        &[
            ("dead band off".to_string(), off),
            ("dead band on (3 mm)".to_string(), on),
        ],
    )?);
    md.push_str(
        "**Agrees / differs:** as the thesis says, the backlash must be rejected: \
         without the dead band the observer follows the play of the gears, the MPC \
         re-plans the posture from it and the legs chatter (joint speed column), which \
         eats the CoP margin as the backlash grows; with the 3 mm play operator the \
         posture stays calm and the margin is kept up to 0.02 rad. At 0.03 rad of play \
         (1.7°) a wheel lifts with or without it: the play is then larger than the \
         dead band (0.03 rad at the 0.46 m from the knee to the upper body's CoM is \
         1.4 cm).\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
}

// ---------------------------------------------------------------- (i)

/// Sensor noise of the alpha sweep (white, per sample).
pub const NOISE: &str = "[noise]\nwheel_speed_rad_s = 0.1\nleg_joint_rad = 0.002\naccelerometer_m_s2 = 0.05\ngyroscope_rad_s = 0.005\nseed = 7\n";

fn alphas(quick: bool) -> Vec<f64> {
    grid(
        quick,
        vec![0.2, 0.5, 1.0],
        vec![0.1, 0.2, 0.3, 0.5, 0.7, 1.0],
    )
}

fn alpha_cases(quick: bool) -> Vec<Case> {
    alphas(quick)
        .into_iter()
        .map(|a| {
            Case::new(
                format!("alpha{a:.1}"),
                cc(
                    "standard",
                    &format!("[observer]\nbase_velocity_feedback = {a}\n"),
                    NOISE,
                    0,
                    &[],
                    &[("alpha", a)],
                ),
            )
        })
        .collect()
}

fn alpha_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let data = load(records)?;
    let mut md = String::from(
        "**Thesis (V.1, V.2.2):** \"Stabilisation en utilisant seulement une partie de \
         sensor\", \"dû aux bruits, ne pas utiliser entièrement sensor\".\n\n**Setup:** \
         sensor noise (white, per 10 ms sample): wheel speeds 0.1 rad/s, leg joints \
         0.002 rad, accelerometer 0.05 m/s², gyroscope 0.005 rad/s; the base velocity's \
         partial feedback `alpha` (`[observer] base_velocity_feedback`, x0 = alpha x_measured \
         + (1 - alpha) x_predicted) swept; standard course.\n\n",
    );
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    let (mut track, mut jitter, mut est) = (Vec::new(), Vec::new(), Vec::new());
    for a in alphas(ctx.quick) {
        let id = format!("alpha{a:.1}");
        let Some(o) = outcome_or_missing(&data, &id, &mut checks) else {
            continue;
        };
        rows.push(vec![
            f(a, 1),
            f(o.summary.tracking_rms_m_s, 4),
            f(o.extra.command_jitter_m_s, 5),
            f(o.extra.velocity_estimate_error_rms_m_s, 4),
            f(o.summary.min_cop_margin_m, 4),
            o.summary.wheels_lifted.to_string(),
        ]);
        track.push((a, o.summary.tracking_rms_m_s));
        jitter.push((a, o.extra.command_jitter_m_s));
        est.push((a, o.extra.velocity_estimate_error_rms_m_s));
    }
    if let Some((h, full)) = both(&data, "alpha0.5", "alpha1.0") {
        checks.push(compare(
            "noise: full feedback (alpha 1) makes the command noisier than alpha 0.5",
            ("jitter ", full.extra.command_jitter_m_s),
            Greater,
            ("", h.extra.command_jitter_m_s),
            (5, "m/s"),
        ));
        checks.push(compare(
            "noise: alpha 0.5 estimates the velocity better than the raw measurement",
            ("", h.extra.velocity_estimate_error_rms_m_s),
            Less,
            ("", full.extra.velocity_estimate_error_rms_m_s),
            (4, "m/s RMS"),
        ));
    }
    md.push_str(&plot::table(
        &[
            "alpha",
            "tracking RMS m/s",
            "command jitter m/s",
            "velocity estimate error RMS m/s",
            "min CoP margin m",
            "wheels lifted",
        ],
        &rows,
    ));
    md.push_str(&plot::lines(
        ctx,
        &Labels {
            file: "feedback-alpha",
            title: "Partial feedback alpha under sensor noise",
            x: "alpha (base velocity feedback)",
            y: "RMS (m/s)",
            caption: "Thesis V.2.2, \"dû aux bruits, ne pas utiliser entièrement sensor\": \
                      command jitter (cycle-to-cycle change of the commanded velocity), \
                      estimate error and tracking error against alpha.",
        },
        &[
            Series::markers("tracking RMS", track),
            Series::markers("command jitter", jitter),
            Series::markers("velocity estimate error", est),
        ],
        true,
    )?);
    md.push_str(
        "**Agrees / differs:** as the thesis says, taking the full sensor value (alpha = \
         1) passes the noise into the command; a partial feedback filters it at the price \
         of a few cycles of lag.\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
}
