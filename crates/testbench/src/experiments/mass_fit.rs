//! V.2 (d) and annex B: one mass vs two masses, the reduced model's masses
//! and heights fitted to the full (rapier, URDF) robot by least squares on
//! the true CoP of simulated motions.
//!
//! Parametrisation that makes the fit linear: with `M` the total mass, `b`
//! the base mass position, `c` the upper body's CoM (forward kinematics of the
//! true joints), `w = m_c / M`, the two-mass CoP on flat ground is
//!
//! ```text
//! d - b = w (c - b) - [(1 - w) h_b] b''/g - [w h_c] c''/g
//! ```
//!
//! linear in `theta = (w, (1 - w) h_b, w h_c)`: ordinary least squares over
//! the x and y rows of every sample, then `h_b = theta_2 / (1 - w)`,
//! `h_c = theta_3 / w`. The one-mass model rigid with the base (the
//! controller's `mass_model = "one"`): `d - b = R(yaw) r0 - h b''/g`, linear
//! in `(r0x, r0y, h)`.

use omnimpc_controller::{Config, Controller};
use omnimpc_model::RobotModel;
use omnimpc_sim::SimSettings;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::report::Series;
use super::run::{Outcome, closed_loop_custom, f, grid, named_course, versus, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};

/// The text of the section.
fn text() -> Template {
    Template::parse(
        "mass_fit.md",
        include_str!("../../templates/experiments/mass_fit.md"),
    )
}

const G: f64 = 9.81;

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "mass-model",
        thesis: "V.2 (d), annex B",
        title: "One mass vs two masses; masses and heights fitted to the URDF",
        cases,
        run,
        summarise,
    }
}

/// A case: record a motion, or run the closed loop with a model variant.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum MassCase {
    /// Drive the full robot through `course` (closed loop) and record `b`,
    /// `c`, the true CoP and CoM every cycle.
    Motion {
        /// Course name.
        course: String,
        /// Whether the fit uses it (otherwise it validates).
        train: bool,
    },
    /// The closed loop on `course` with the MPC's model replaced.
    Closed {
        /// `two-urdf`, `two-fitted` or `one-urdf`.
        model: String,
        /// Course name.
        course: String,
    },
}

fn train_motions(quick: bool) -> Vec<&'static str> {
    grid(quick, vec!["standard"], vec!["standard", "step05"])
}

fn test_motions(quick: bool) -> Vec<&'static str> {
    grid(
        quick,
        vec!["sideways"],
        vec!["sideways", "circle", "reverse"],
    )
}

const MODELS: [&str; 3] = ["two-urdf", "two-fitted", "one-urdf"];

fn cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    for (list, train) in [(train_motions(quick), true), (test_motions(quick), false)] {
        for c in list {
            v.push(Case::new(
                format!("motion-{c}"),
                MassCase::Motion {
                    course: c.into(),
                    train,
                },
            ));
        }
    }
    let closed_course = "step05";
    for m in MODELS {
        v.push(Case::new(
            format!("closed-{m}"),
            MassCase::Closed {
                model: m.into(),
                course: closed_course.into(),
            },
        ));
    }
    v
}

/// One recorded motion: per cycle, ground frame.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Motion {
    /// Control period, s.
    pub dt: f64,
    /// Base yaw, rad.
    pub yaw: Vec<f64>,
    /// Base mass position, m.
    pub b: Vec<[f64; 2]>,
    /// Upper-body CoM, m.
    pub c: Vec<[f64; 2]>,
    /// True CoP from the contact forces, m.
    pub cop: Vec<[f64; 2]>,
    /// True whole-robot CoM, m.
    pub com: Vec<[f64; 2]>,
    /// Whether all three wheels touch.
    pub three_wheels: Vec<bool>,
}

fn record_motion(course: &str) -> Result<Motion, ExpError> {
    let model = RobotModel::pepper()?;
    let base_com = model.leg.base_com();
    let leg = model.leg.clone();
    let mut motion = Motion {
        dt: 0.01,
        ..Motion::default()
    };
    let run = crate::closed_loop::CourseRun {
        config: Config::default(),
        sim: SimSettings::default(),
        course: named_course(course)?,
    };
    crate::closed_loop::run_course_observed(&run, None, |_, _, truth| {
        let (s, co) = truth.base_yaw_rad.sin_cos();
        let rot = |v: [f64; 2]| [co * v[0] - s * v[1], s * v[0] + co * v[1]];
        let p = truth.base_position_m;
        let rb = rot([base_com[0], base_com[1]]);
        let b = [p[0] + rb[0], p[1] + rb[1]];
        let (off, _) = leg.body_offset(&truth.leg_joint_positions_rad);
        let ro = rot(off);
        motion.yaw.push(truth.base_yaw_rad);
        motion.b.push(b);
        motion.c.push([b[0] + ro[0], b[1] + ro[1]]);
        motion.cop.push(truth.cop_m.unwrap_or([f64::NAN; 2]));
        motion.com.push([truth.com_m[0], truth.com_m[1]]);
        motion
            .three_wheels
            .push(truth.wheels_touching.iter().all(|&w| w));
    })?;
    Ok(motion)
}

/// One row of a least-squares problem: the x and y rows of a sample.
#[derive(Clone, Copy, Debug)]
struct Sample {
    yaw: f64,
    b: [f64; 2],
    c: [f64; 2],
    b2: [f64; 2],
    c2: [f64; 2],
    com: [f64; 2],
    com2: [f64; 2],
    cop: [f64; 2],
}

fn second_difference(p: &[[f64; 2]], k: usize, dt: f64) -> [f64; 2] {
    [
        (p[k + 1][0] - 2.0 * p[k][0] + p[k - 1][0]) / (dt * dt),
        (p[k + 1][1] - 2.0 * p[k][1] + p[k - 1][1]) / (dt * dt),
    ]
}

fn samples(m: &Motion) -> Vec<Sample> {
    let n = m.b.len();
    let mut out = Vec::new();
    for k in 1..n.saturating_sub(1) {
        if !(m.three_wheels[k - 1] && m.three_wheels[k] && m.three_wheels[k + 1]) {
            continue;
        }
        if !(m.cop[k][0].is_finite() && m.cop[k][1].is_finite()) {
            continue;
        }
        out.push(Sample {
            yaw: m.yaw[k],
            b: m.b[k],
            c: m.c[k],
            b2: second_difference(&m.b, k, m.dt),
            c2: second_difference(&m.c, k, m.dt),
            com: m.com[k],
            com2: second_difference(&m.com, k, m.dt),
            cop: m.cop[k],
        });
    }
    out
}

/// Ordinary least squares `min |A x - y|` through the normal equations
/// (Gaussian elimination with partial pivoting); `None` if singular.
pub fn least_squares(rows: &[Vec<f64>], y: &[f64]) -> Option<Vec<f64>> {
    let n = rows.first()?.len();
    let mut a = vec![vec![0.0; n + 1]; n];
    for (row, &yi) in rows.iter().zip(y) {
        for i in 0..n {
            for j in 0..n {
                a[i][j] += row[i] * row[j];
            }
            a[i][n] += row[i] * yi;
        }
    }
    for col in 0..n {
        let pivot = (col..n).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))?;
        if a[pivot][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, pivot);
        for r in 0..n {
            if r != col {
                let factor = a[r][col] / a[col][col];
                for k in col..=n {
                    a[r][k] -= factor * a[col][k];
                }
            }
        }
    }
    Some((0..n).map(|i| a[i][n] / a[i][i]).collect())
}

/// A reduced model's CoP predictor.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ModelFit {
    /// Name.
    pub name: String,
    /// How it was obtained.
    pub how: String,
    /// Upper-body mass share `m_c / M` (1-mass models: none).
    pub upper_share: Option<f64>,
    /// Base mass height (two masses) or the single mass's height, m.
    pub h_b: f64,
    /// Upper-body height, m (two masses).
    pub h_c: Option<f64>,
    /// Offset of the single mass from `b`, base frame, m (one mass rigid with the base).
    pub offset: Option<[f64; 2]>,
}

impl ModelFit {
    fn predict(&self, s: &Sample) -> [f64; 2] {
        match (self.upper_share, self.h_c, self.offset) {
            (Some(w), Some(hc), _) => {
                let mut d = [0.0; 2];
                for i in 0..2 {
                    d[i] = s.b[i] + w * (s.c[i] - s.b[i])
                        - ((1.0 - w) * self.h_b * s.b2[i] + w * hc * s.c2[i]) / G;
                }
                d
            }
            (_, _, Some(r)) => {
                let (sn, co) = s.yaw.sin_cos();
                let rr = [co * r[0] - sn * r[1], sn * r[0] + co * r[1]];
                [
                    s.b[0] + rr[0] - self.h_b * s.b2[0] / G,
                    s.b[1] + rr[1] - self.h_b * s.b2[1] / G,
                ]
            }
            _ => [
                s.com[0] - self.h_b * s.com2[0] / G,
                s.com[1] - self.h_b * s.com2[1] / G,
            ],
        }
    }

    fn rms_error(&self, samples: &[Sample]) -> f64 {
        let mut sq = 0.0;
        for s in samples {
            let d = self.predict(s);
            sq += (d[0] - s.cop[0]).powi(2) + (d[1] - s.cop[1]).powi(2);
        }
        (sq / samples.len().max(1) as f64).sqrt()
    }
}

fn urdf_models() -> Result<Vec<ModelFit>, ExpError> {
    let model = RobotModel::pepper()?;
    let m = &model.reduced.masses;
    if m.len() != 2 {
        return Err("the default model is not two-mass".into());
    }
    let total = model.total_mass_kg;
    let b = model.leg.base_com();
    Ok(vec![
        ModelFit {
            name: "two masses (URDF)".into(),
            how: "partition of the URDF at the knee (docs/model.md)".into(),
            upper_share: Some(m[1].mass_kg / total),
            h_b: m[0].height_m,
            h_c: Some(m[1].height_m),
            offset: None,
        },
        ModelFit {
            name: "one mass (URDF)".into(),
            how: "whole robot at its zero-posture CoM, rigid with the base".into(),
            upper_share: None,
            h_b: model.com_m[2],
            h_c: None,
            offset: Some([model.com_m[0] - b[0], model.com_m[1] - b[1]]),
        },
    ])
}

fn fit_models(train: &[Sample]) -> Result<Vec<ModelFit>, ExpError> {
    let mut out = Vec::new();
    // Two masses: theta = (w, (1-w) h_b, w h_c).
    let (mut rows, mut y) = (Vec::new(), Vec::new());
    for s in train {
        for i in 0..2 {
            rows.push(vec![s.c[i] - s.b[i], -s.b2[i] / G, -s.c2[i] / G]);
            y.push(s.cop[i] - s.b[i]);
        }
    }
    let th = least_squares(&rows, &y).ok_or("two-mass fit: singular normal equations")?;
    let w = th[0];
    out.push(ModelFit {
        name: "two masses (fitted)".into(),
        how: "least squares on the true CoP (annex B)".into(),
        upper_share: Some(w),
        h_b: th[1] / (1.0 - w),
        h_c: Some(th[2] / w),
        offset: None,
    });
    // One mass rigid with the base: (r0x, r0y, h).
    let (mut rows, mut y) = (Vec::new(), Vec::new());
    for s in train {
        let (sn, co) = s.yaw.sin_cos();
        rows.push(vec![co, -sn, -s.b2[0] / G]);
        y.push(s.cop[0] - s.b[0]);
        rows.push(vec![sn, co, -s.b2[1] / G]);
        y.push(s.cop[1] - s.b[1]);
    }
    let th = least_squares(&rows, &y).ok_or("one-mass fit: singular normal equations")?;
    out.push(ModelFit {
        name: "one mass (fitted)".into(),
        how: "least squares on the true CoP, mass rigid with the base".into(),
        upper_share: None,
        h_b: th[2],
        h_c: None,
        offset: Some([th[0], th[1]]),
    });
    // One mass at the true CoM: h only.
    let (mut rows, mut y) = (Vec::new(), Vec::new());
    for s in train {
        for i in 0..2 {
            rows.push(vec![-s.com2[i] / G]);
            y.push(s.cop[i] - s.com[i]);
        }
    }
    let th = least_squares(&rows, &y).ok_or("CoM fit: singular normal equations")?;
    out.push(ModelFit {
        name: "one mass at the true CoM (fitted)".into(),
        how:
            "least squares on the true CoP, the mass follows the true CoM (not a controller model)"
                .into(),
        upper_share: None,
        h_b: th[0],
        h_c: None,
        offset: None,
    });
    Ok(out)
}

fn fitted_two_mass(quick: bool) -> Result<ModelFit, ExpError> {
    let mut train = Vec::new();
    for c in train_motions(quick) {
        train.extend(samples(&record_motion(c)?));
    }
    fit_models(&train)?
        .into_iter()
        .next()
        .ok_or_else(|| "no fit".into())
}

/// Outcome of a closed-loop case with its model.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct ClosedOut {
    model: ModelFit,
    outcome: Outcome,
}

fn run(params: &Value) -> Result<Value, ExpError> {
    let case: MassCase = serde_json::from_value(params.clone())?;
    match case {
        MassCase::Motion { course, .. } => Ok(serde_json::to_value(record_motion(&course)?)?),
        MassCase::Closed { model, course } => {
            let mut config = Config::default();
            let fit = match model.as_str() {
                "two-urdf" => urdf_models()?.remove(0),
                // The fit is redone inside the case (deterministic) so the
                // case stays independent of the others; always on the full
                // training set.
                "two-fitted" => fitted_two_mass(false)?,
                "one-urdf" => urdf_models()?.remove(1),
                other => return Err(format!("unknown model {other:?}").into()),
            };
            if fit.upper_share.is_none() {
                // One mass: the controller's one-mass model (the whole robot
                // at its CoM, rigid with the base; the leg held at the
                // reference posture).
                config.robot.mass_model = omnimpc_model::MassModel::One;
            }
            let mut robot = RobotModel::new(&config.robot, &config.support)?;
            let total = robot.total_mass_kg;
            let masses = &mut robot.reduced.masses;
            masses[0].height_m = fit.h_b;
            if let (Some(w), Some(hc), [base, upper]) =
                (fit.upper_share, fit.h_c, masses.as_mut_slice())
            {
                base.mass_kg = (1.0 - w) * total;
                upper.mass_kg = w * total;
                upper.height_m = hc;
            }
            let controller = Controller::with_model(config, robot)?;
            let outcome = closed_loop_custom(
                controller,
                SimSettings::default(),
                named_course(&course)?,
                Some(5),
                None,
            )?;
            Ok(serde_json::to_value(ClosedOut {
                model: fit,
                outcome,
            })?)
        }
    }
}

/// The records of the experiment, sorted by kind.
#[derive(Default)]
struct Loaded {
    train: Vec<Sample>,
    test: Vec<Sample>,
    /// Names of the training and held-out motions.
    motion_names: (Vec<String>, Vec<String>),
    /// The closed-loop cases by model name.
    closed: Vec<(String, ClosedOut)>,
}

fn load(records: &[Record]) -> Result<Loaded, ExpError> {
    let mut l = Loaded::default();
    for r in records {
        match r.params::<MassCase>()? {
            MassCase::Motion { course, train: t } => {
                let s = samples(&r.get::<Motion>()?);
                if t {
                    l.train.extend(s);
                    l.motion_names.0.push(course);
                } else {
                    l.test.extend(s);
                    l.motion_names.1.push(course);
                }
            }
            MassCase::Closed { model, .. } => l.closed.push((model, r.get::<ClosedOut>()?)),
        }
    }
    Ok(l)
}

/// `(model name, CoP RMS error on the training, on the held-out samples)`.
type ModelError = (String, f64, f64);

fn summarise(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let mut out = Section::with_intro(t.get("intro")?);
    let mut l = load(records)?;
    if l.train.is_empty() {
        out.check(Check::new("training motions present", false, "none"));
        return Ok(out);
    }
    let mut models = urdf_models()?;
    models.extend(fit_models(&l.train)?);
    out.para(&t.fill(
        "motions",
        &[
            ("train", &l.motion_names.0.join(", ")),
            ("train_samples", &l.train.len().to_string()),
            ("test", &l.motion_names.1.join(", ")),
            ("test_samples", &l.test.len().to_string()),
        ],
    )?);
    let errors = fit_table(&t, &mut out, &models, &l)?;
    fit_checks(&mut out, &errors);
    error_plot(ctx, &t, &mut out, &errors)?;
    trace_plot(ctx, &t, &mut out, records, &models)?;
    if !l.closed.is_empty() {
        closed_table(&t, &mut out, &mut l.closed)?;
    }
    let fitted_hb = models
        .iter()
        .find(|m| m.name == "two masses (fitted)")
        .map_or(f64::NAN, |m| m.h_b);
    let urdf_hb = models.first().map_or(f64::NAN, |m| m.h_b);
    let direction = if fitted_hb < urdf_hb {
        "lower"
    } else {
        "higher"
    };
    out.para(&t.fill(
        "agrees",
        &[
            ("direction", direction),
            ("fitted", &f(fitted_hb, 3)),
            ("urdf", &f(urdf_hb, 3)),
        ],
    )?);
    Ok(out)
}

/// The table of the models and their CoP errors; returns the errors.
fn fit_table(
    t: &Template,
    out: &mut Section,
    models: &[ModelFit],
    l: &Loaded,
) -> Result<Vec<ModelError>, ExpError> {
    let mut rows = Vec::new();
    let mut errors = Vec::new();
    for m in models {
        let e_train = m.rms_error(&l.train);
        let e_test = if l.test.is_empty() {
            f64::NAN
        } else {
            m.rms_error(&l.test)
        };
        errors.push((m.name.clone(), e_train, e_test));
        let total = 28.681;
        rows.push(vec![
            m.name.clone(),
            m.how.clone(),
            m.upper_share.map_or("-".into(), |w| {
                format!("{} / {}", f((1.0 - w) * total, 2), f(w * total, 2))
            }),
            f(m.h_b, 4),
            m.h_c.map_or("-".into(), |h| f(h, 4)),
            m.offset
                .map_or("-".into(), |o| format!("({}, {})", f(o[0], 4), f(o[1], 4))),
            f(1000.0 * e_train, 2),
            f(1000.0 * e_test, 2),
        ]);
    }
    out.table(t.get("fit-table")?, &rows);
    Ok(errors)
}

fn fit_checks(out: &mut Section, errors: &[ModelError]) {
    let get = |name: &str| errors.iter().find(|e| e.0 == name).cloned();
    let (Some(two), Some(one), Some(two_u), Some(one_u)) = (
        get("two masses (fitted)"),
        get("one mass (fitted)"),
        get("two masses (URDF)"),
        get("one mass (URDF)"),
    ) else {
        return;
    };
    // (name, passed, label of the first figure, the two CoP errors in m)
    for (name, passed, label, a, b) in [
        (
            "the fitted two-mass model has a smaller CoP error than the fitted one-mass model",
            two.1 < one.1,
            "training ",
            two.1,
            one.1,
        ),
        (
            "...also on the held-out motions",
            two.2 < one.2,
            "",
            two.2,
            one.2,
        ),
        (
            "the URDF two-mass model beats the URDF one-mass model",
            two_u.1 < one_u.1,
            "training ",
            two_u.1,
            one_u.1,
        ),
        (
            "the fit does not do worse than the URDF values on its training data",
            two.1 <= two_u.1 + 1e-9,
            "",
            two.1,
            two_u.1,
        ),
    ] {
        let detail = versus(label, 1000.0 * a, "", 1000.0 * b, 2, "mm");
        out.check(Check::new(name, passed, detail));
    }
}

fn error_plot(
    ctx: &Ctx,
    t: &Template,
    out: &mut Section,
    errors: &[ModelError],
) -> Result<(), ExpError> {
    let cats: Vec<String> = errors.iter().map(|e| e.0.replace(" (", "\n(")).collect();
    let labels = t.labels("figure-error", &[])?;
    let categories = cats
        .iter()
        .map(|c| c.replace('\n', " "))
        .map(|c| c.replace("one mass at the true CoM", "CoM"))
        .map(|c| c.replace("two masses", "2m").replace("one mass", "1m"))
        .collect::<Vec<_>>();
    let series = vec![
        (
            "training motions".to_string(),
            errors.iter().map(|e| 1000.0 * e.1).collect(),
        ),
        (
            "held-out motions".to_string(),
            errors.iter().map(|e| 1000.0 * e.2).collect(),
        ),
    ];
    out.bars(ctx, labels, categories, series);
    Ok(())
}

/// A time series of the predictions on the first held-out motion.
fn trace_plot(
    ctx: &Ctx,
    t: &Template,
    out: &mut Section,
    records: &[Record],
    models: &[ModelFit],
) -> Result<(), ExpError> {
    let Some(r) = records.iter().find(|r| {
        matches!(
            r.params::<MassCase>(),
            Ok(MassCase::Motion { train: false, .. })
        )
    }) else {
        return Ok(());
    };
    let m = r.get::<Motion>()?;
    let s = samples(&m);
    let pick = |fit: &ModelFit| -> Vec<(f64, f64)> {
        s.iter()
            .enumerate()
            .step_by(3)
            .map(|(k, x)| (k as f64 * m.dt, 1000.0 * (fit.predict(x)[1] - x.b[1])))
            .collect()
    };
    let mut series = vec![Series::line(
        "true CoP",
        s.iter()
            .enumerate()
            .step_by(3)
            .map(|(k, x)| (k as f64 * m.dt, 1000.0 * (x.cop[1] - x.b[1])))
            .collect(),
    )];
    for name in ["two masses (fitted)", "one mass (fitted)"] {
        if let Some(fit) = models.iter().find(|x| x.name == name) {
            series.push(Series::line(name, pick(fit)));
        }
    }
    let course = match r.params::<MassCase>()? {
        MassCase::Motion { course, .. } => course,
        MassCase::Closed { course, .. } => course,
    };
    out.lines(
        ctx,
        t.labels("figure-trace", &[("course", &course)])?,
        series,
        true,
    );
    Ok(())
}

/// The closed loop with each MPC model, and its check.
fn closed_table(
    t: &Template,
    out: &mut Section,
    closed: &mut [(String, ClosedOut)],
) -> Result<(), ExpError> {
    out.para(t.get("closed-intro")?);
    let mut rows = Vec::new();
    closed.sort_by_key(|(m, _)| MODELS.iter().position(|x| x == m));
    for (name, c) in closed.iter() {
        let s = &c.outcome.summary;
        rows.push(vec![
            name.clone(),
            f(s.tracking_rms_m_s, 4),
            f(s.min_cop_margin_m, 4),
            f(c.outcome.extra.jerk_rms_m_s3, 3),
            s.wheels_lifted.to_string(),
            yn(s.fallen),
        ]);
    }
    out.table(t.get("closed-table")?, &rows);
    let find = |n: &str| closed.iter().find(|(m, _)| m == n).map(|x| &x.1);
    if let (Some(two), Some(one)) = (find("two-urdf"), find("one-urdf")) {
        let (a, b) = (
            two.outcome.summary.tracking_rms_m_s,
            one.outcome.summary.tracking_rms_m_s,
        );
        out.check(Check::new(
            "closed loop: the two-mass MPC tracks at least as well as the one-mass MPC, which cannot lean",
            a <= b,
            versus("", a, "", b, 4, "m/s"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn least_squares_recovers_an_exact_linear_model() {
        let theta = [0.43, 0.05, 0.34];
        let mut rows = Vec::new();
        let mut y = Vec::new();
        for k in 0..50 {
            let x = k as f64;
            let row = vec![(0.3 * x).sin(), (0.7 * x).cos(), 0.01 * x];
            y.push(row.iter().zip(theta).map(|(a, t)| a * t).sum());
            rows.push(row);
        }
        let fit = least_squares(&rows, &y).expect("regular");
        for (a, b) in fit.iter().zip(theta) {
            assert!((a - b).abs() < 1e-10, "{a} vs {b}");
        }
    }

    #[test]
    fn one_parameter_fit_matches_the_closed_form() {
        // min sum (y - h x)^2  =>  h = sum(x y) / sum(x^2)
        let x: Vec<f64> = (0..20).map(|k| (k as f64 * 0.37).sin()).collect();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(k, v)| 0.8 * v + 0.01 * (k as f64).cos())
            .collect();
        let closed = x.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>()
            / x.iter().map(|a| a * a).sum::<f64>();
        let rows: Vec<Vec<f64>> = x.iter().map(|&v| vec![v]).collect();
        let fit = least_squares(&rows, &y).expect("regular");
        assert!((fit[0] - closed).abs() < 1e-12);
    }

    #[test]
    fn singular_problems_are_reported() {
        let rows = vec![vec![1.0, 2.0], vec![2.0, 4.0]];
        assert!(least_squares(&rows, &[1.0, 2.0]).is_none());
    }
}
