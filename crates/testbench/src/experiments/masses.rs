//! n masses in the closed loop (II.1.3, V.2): the standard course with the
//! one-, two- and three-mass models side by side, and (full grid) the loose
//! limits course on plants whose upper body's CoM is not the URDF's. The
//! runs of `examples/masses.rs` as an experiment (annex B's fit is the
//! `mass-model` experiment, `mass_fit.rs`); the text is in
//! `templates/experiments/masses.md`.

use omnimpc_controller::{Config, Course};
use omnimpc_model::{MassModel, RobotModel, RobotSettings};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::run::{f, grid, sanitize, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};
use crate::closed_loop::CourseSummary;
use crate::courses::{limits_course, loose_configuration, loose_plant, run_on_variant};
use crate::horizon_study::course_study;
use crate::plant_variant::select_variants;

fn text() -> Template {
    Template::parse(
        "masses.md",
        include_str!("../../templates/experiments/masses.md"),
    )
}

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "masses",
        thesis: "V.2 (n masses)",
        title: "One, two and three masses in the closed loop",
        cases,
        run,
        summarise,
    }
}

/// The mass counts compared.
const COUNTS: [usize; 3] = [1, 2, 3];

/// The controller's configuration with `count` masses: one (the robot
/// rigid with the base), two (base, upper body: the default) or three
/// (base, hip + thigh, torso: [`RobotSettings::pepper_three_masses`]).
fn configuration(count: usize) -> Result<Config, ExpError> {
    let mut config = Config::default();
    match count {
        1 => config.robot.mass_model = MassModel::One,
        2 => {}
        3 => config.robot = RobotSettings::pepper_three_masses(),
        other => return Err(format!("masses: no model with {other} masses (1, 2, 3)").into()),
    }
    Ok(config)
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct MassCase {
    masses: usize,
    /// `None`: the standard course on the URDF's plant; else the plant
    /// variant's name, on the loose limits course.
    variant: Option<String>,
}

fn cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    let variants = grid(
        quick,
        vec![None],
        vec![
            None,
            Some("nominal"),
            Some("com-fwd-3cm"),
            Some("com-back-3cm"),
        ],
    );
    for variant in variants {
        for masses in COUNTS {
            let id = format!("{}-{masses}", variant.unwrap_or("standard"));
            let variant = variant.map(str::to_string);
            v.push(Case::new(id, MassCase { masses, variant }));
        }
    }
    v
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct MassRecord {
    masses: usize,
    variant: Option<String>,
    summary: CourseSummary,
    /// Median and 99th percentile of the QP time, µs (the standard course).
    qp_time_us: Option<[f64; 2]>,
}

fn run(params: &Value) -> Result<Value, ExpError> {
    let case: MassCase = serde_json::from_value(params.clone())?;
    let config = configuration(case.masses)?;
    let (mut summary, qp_time_us) = match &case.variant {
        None => {
            let r = course_study(&config, &Course::standard(), config.mpc.horizon.steps)?;
            (r.summary, Some(r.qp_time_us))
        }
        Some(name) => {
            let variant = select_variants(name)?
                .pop()
                .ok_or_else(|| format!("masses: no plant variant {name:?}"))?;
            let sim = loose_plant(&variant.sim);
            let config = loose_configuration(&config);
            (
                run_on_variant(&variant, &config, &sim, &limits_course())?.summary,
                None,
            )
        }
    };
    sanitize(&mut summary);
    Ok(serde_json::to_value(MassRecord {
        masses: case.masses,
        variant: case.variant,
        summary,
        qp_time_us,
    })?)
}

fn summarise(_ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let mut runs: Vec<MassRecord> = records
        .iter()
        .map(|r| r.get::<MassRecord>())
        .collect::<Result<_, _>>()?;
    runs.sort_by(|a, b| (&a.variant, a.masses).cmp(&(&b.variant, b.masses)));
    let mut out = Section::with_intro(t.get("intro")?);
    let models: Vec<(usize, RobotModel)> = COUNTS
        .iter()
        .map(|&n| {
            let c = configuration(n)?;
            Ok((n, RobotModel::new(&c.robot, &c.support)?))
        })
        .collect::<Result<_, ExpError>>()?;
    out.table(t.get("model.table")?, &model_rows(&models));
    let standard: Vec<&MassRecord> = runs.iter().filter(|r| r.variant.is_none()).collect();
    out.table(t.get("course.table")?, &course_rows(&standard));
    let variants: Vec<&MassRecord> = runs.iter().filter(|r| r.variant.is_some()).collect();
    if !variants.is_empty() {
        out.table(t.get("variant.table")?, &variant_rows(&variants));
    }
    out.para(t.get("agrees")?);
    model_checks(&mut out, &models);
    for r in &standard {
        let s = &r.summary;
        out.check(Check::new(
            format!(
                "{} mass(es): the standard course within 5 % of the causal floor, no wheel lifted, no fall",
                r.masses
            ),
            s.floor_ratio < 1.05 && s.wheels_lifted == 0 && !s.fallen,
            format!(
                "floor ratio {}, {} wheel(s) lifted, fallen {}",
                f(s.floor_ratio, 3),
                s.wheels_lifted,
                yn(s.fallen)
            ),
        ));
    }
    for r in variants
        .iter()
        .filter(|r| r.variant.as_deref() != Some("nominal"))
    {
        let s = &r.summary;
        out.check(Check::new(
            format!(
                "{} mass(es) on {}: the loose limits course without a fall",
                r.masses,
                r.variant.as_deref().unwrap_or("")
            ),
            !s.fallen,
            format!(
                "min true CoP margin {} mm, {} wheel(s) lifted",
                f(1e3 * s.min_cop_margin_m, 1),
                s.wheels_lifted
            ),
        ));
    }
    Ok(out)
}

/// Each model's masses must add up to the URDF's total mass and first moment
/// `S = sum m h` (the same links, grouped differently): computed from the
/// URDF's links directly.
fn model_checks(out: &mut Section, models: &[(usize, RobotModel)]) {
    let Some((_, reference)) = models.iter().find(|(n, _)| *n == 2) else {
        return;
    };
    let urdf_mass = reference.description.total_mass_kg();
    for (n, model) in models {
        let m = model.reduced.total_mass_kg();
        let s: f64 = model
            .reduced
            .masses
            .iter()
            .map(|p| p.mass_kg * p.height_m)
            .sum();
        let s2: f64 = reference
            .reduced
            .masses
            .iter()
            .map(|p| p.mass_kg * p.height_m)
            .sum();
        out.check(Check::new(
            format!("{n} mass(es): the model has {n} masses, the URDF's total mass and the two-mass model's S = Σ m h"),
            model.reduced.len() == *n && (m - urdf_mass).abs() < 1e-9 && (s - s2).abs() < 1e-3,
            format!(
                "{} masses, M {} vs URDF {} kg, S {} vs {} kg m",
                model.reduced.len(),
                f(m, 3),
                f(urdf_mass, 3),
                f(s, 4),
                f(s2, 4)
            ),
        ));
    }
}

fn model_rows(models: &[(usize, RobotModel)]) -> Vec<Vec<String>> {
    models
        .iter()
        .map(|(n, model)| {
            let masses: Vec<String> = model
                .reduced
                .masses
                .iter()
                .map(|p| {
                    format!(
                        "{} {} kg at {} m",
                        p.name,
                        f(p.mass_kg, 3),
                        f(p.height_m, 4)
                    )
                })
                .collect();
            vec![n.to_string(), masses.join("; ")]
        })
        .collect()
}

fn course_rows(runs: &[&MassRecord]) -> Vec<Vec<String>> {
    runs.iter()
        .map(|r| {
            let s = &r.summary;
            let q = r.qp_time_us.unwrap_or([f64::NAN; 2]);
            vec![
                r.masses.to_string(),
                f(s.tracking_rms_m_s, 4),
                f(s.raw_tracking_rms_m_s, 4),
                f(s.floor_ratio, 3),
                f(s.yaw_rate_rms_rad_s, 4),
                f(1e3 * s.min_cop_margin_m, 1),
                format!(
                    "({}, {})",
                    f(1e3 * s.mean_body_offset_base_m[0], 1),
                    f(1e3 * s.mean_body_offset_base_m[1], 1)
                ),
                s.wheels_lifted.to_string(),
                yn(s.fallen),
                format!("{} / {}", f(q[0], 0), f(q[1], 0)),
            ]
        })
        .collect()
}

fn variant_rows(runs: &[&MassRecord]) -> Vec<Vec<String>> {
    runs.iter()
        .map(|r| {
            let s = &r.summary;
            vec![
                r.variant.clone().unwrap_or_default(),
                r.masses.to_string(),
                f(s.raw_tracking_rms_m_s, 4),
                f(s.floor_ratio, 3),
                f(1e3 * s.min_cop_margin_m, 1),
                s.wheels_lifted.to_string(),
                yn(s.fallen),
            ]
        })
        .collect()
}
