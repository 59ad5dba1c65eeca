//! II.3.1: why the MPC must predict (the limit accelerations with and
//! without a horizon) and how long the horizon must be (the standard course
//! per `N`): the cases of [`crate::horizon_study`] as an experiment. The text
//! is in `templates/experiments/horizon.md`.

use std::cmp::Ordering::{Greater, Less};

use omnimpc_controller::{Config, Course};
use omnimpc_model::RobotModel;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::report::Series;
use super::run::{compare, f, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};
use crate::horizon_study::{
    CourseAtHorizon, LimitRun, StaticLimits, course_study, limit_acceleration, static_limits,
};

fn text() -> Template {
    Template::parse(
        "horizon.md",
        include_str!("../../templates/experiments/horizon.md"),
    )
}

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "horizon",
        thesis: "II.3.1",
        title: "Why predict: limit accelerations and the horizon length",
        cases,
        run,
        summarise,
    }
}

/// The horizons of the grid.
fn horizons(quick: bool) -> Vec<usize> {
    if quick {
        vec![1, 2, 16]
    } else {
        vec![1, 2, 4, 8, 16, 24]
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum HorizonCase {
    /// The step and stop on the MPC's own model, limits lifted.
    Limit { steps: usize },
    /// The standard course on the simulator.
    Course { steps: usize },
}

fn cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for steps in horizons(quick) {
        v.push(Case::new(
            format!("limit-{steps}"),
            HorizonCase::Limit { steps },
        ));
        v.push(Case::new(
            format!("course-{steps}"),
            HorizonCase::Course { steps },
        ));
    }
    v
}

fn run(params: &Value) -> Result<Value, ExpError> {
    let config = Config::default();
    Ok(match serde_json::from_value(params.clone())? {
        HorizonCase::Limit { steps } => {
            let model = RobotModel::new(&config.robot, &config.support)?;
            serde_json::to_value(limit_acceleration(&model, &config.mpc, steps)?)?
        }
        HorizonCase::Course { steps } => {
            serde_json::to_value(course_study(&config, &Course::standard(), steps)?)?
        }
    })
}

fn summarise(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let config = Config::default();
    let model = RobotModel::new(&config.robot, &config.support)?;
    let limits = static_limits(&model, config.mpc.limits.body_offset_x_m);
    let mut limit_runs = Vec::new();
    let mut course_runs = Vec::new();
    for r in records {
        match r.params::<HorizonCase>()? {
            HorizonCase::Limit { .. } => limit_runs.push(r.get::<LimitRun>()?),
            HorizonCase::Course { .. } => course_runs.push(r.get::<CourseAtHorizon>()?),
        }
    }
    limit_runs.sort_by_key(|r| r.steps);
    course_runs.sort_by_key(|r| r.steps);
    let mut out = Section::with_intro(t.get("intro")?);
    out.para(&t.fill(
        "closed-form",
        &[
            ("start_rigid", &f(limits.start_rigid_m_s2, 2)),
            ("start_leaned", &f(limits.start_leaned_m_s2, 2)),
            ("stop_rigid", &f(limits.stop_rigid_m_s2, 2)),
            ("stop_leaned", &f(limits.stop_leaned_m_s2, 2)),
            ("lean", &f(config.mpc.limits.body_offset_x_m, 2)),
        ],
    )?);
    out.table(t.get("limit.table")?, &limit_rows(&limit_runs));
    let points = |g: fn(&LimitRun) -> f64| -> Vec<(f64, f64)> {
        limit_runs.iter().map(|r| (r.steps as f64, g(r))).collect()
    };
    let span = |v: f64| vec![(1.0, v), (24.0, v)];
    let series = vec![
        Series::markers("MPC: braking", points(|r| r.stop_peak_m_s2)),
        Series::markers("MPC: starting", points(|r| r.start_peak_m_s2)),
        Series::reference("rigid: braking", span(limits.stop_rigid_m_s2)),
        Series::reference("leaned: braking", span(limits.stop_leaned_m_s2)),
        Series::reference("rigid: starting", span(limits.start_rigid_m_s2)),
    ];
    out.lines(ctx, t.labels("limit.figure", &[])?, series, true);
    out.table(t.get("course.table")?, &course_rows(&course_runs));
    out.para(t.get("agrees")?);
    checks(&mut out, &limits, &limit_runs, &course_runs);
    Ok(out)
}

fn limit_rows(runs: &[LimitRun]) -> Vec<Vec<String>> {
    runs.iter()
        .map(|r| {
            vec![
                r.steps.to_string(),
                f(r.horizon_s, 1),
                f(r.start_peak_m_s2, 2),
                r.time_to_speed_s.map_or("never".into(), |v| f(v, 2)),
                f(r.stop_peak_m_s2, 2),
                f(r.stop_time_s, 2),
                f(r.stop_distance_m, 3),
                f(r.min_cop_margin_m, 4),
                f(r.max_body_offset_m, 3),
                f(r.max_upper_acceleration_m_s2, 1),
            ]
        })
        .collect()
}

fn course_rows(runs: &[CourseAtHorizon]) -> Vec<Vec<String>> {
    runs.iter()
        .map(|r| {
            let s = &r.summary;
            vec![
                r.steps.to_string(),
                f(s.raw_tracking_rms_m_s, 4),
                f(s.floor_ratio, 3),
                f(s.max_overshoot_m_s, 4),
                f(s.min_cop_margin_m, 4),
                s.wheels_lifted.to_string(),
                yn(s.fallen),
                format!("{} / {}", f(r.qp_time_us[0], 0), f(r.qp_time_us[1], 0)),
            ]
        })
        .collect()
}

fn checks(out: &mut Section, limits: &StaticLimits, lim: &[LimitRun], course: &[CourseAtHorizon]) {
    let limit = |n: usize| lim.iter().find(|r| r.steps == n);
    let on_course = |n: usize| course.iter().find(|r| r.steps == n);
    if let Some(one) = on_course(1) {
        out.check(Check::new(
            "N = 1 (one sample ahead) does not hold the robot on the simulator",
            one.summary.fallen || one.summary.wheels_lifted > 0,
            format!(
                "fallen {}, {} wheel(s) lifted",
                yn(one.summary.fallen),
                one.summary.wheels_lifted
            ),
        ));
    }
    if let Some(nominal) = on_course(16) {
        out.check(Check::new(
            "N = 16 (the default) drives the course within 5 % of the causal floor, no wheel lifted",
            nominal.summary.floor_ratio < 1.05 && nominal.summary.wheels_lifted == 0,
            format!("floor ratio {}", f(nominal.summary.floor_ratio, 3)),
        ));
    }
    if let Some(long) = limit(16) {
        out.check(compare(
            "N = 16 brakes harder than the rigid robot's limit (it leans back first)",
            ("", long.stop_peak_m_s2),
            Greater,
            ("", limits.stop_rigid_m_s2),
            (2, "m/s²"),
        ));
        if let Some(short) = limit(2) {
            out.check(compare(
                "N = 16 settles its stop sooner than N = 2",
                ("", long.stop_time_s),
                Less,
                ("", short.stop_time_s),
                (2, "s"),
            ));
        }
    }
}
