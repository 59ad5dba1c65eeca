//! V.2 (d) and annex B: how many point masses and split where, fitted by
//! least squares on the true CoP of simulated motions of plants that are
//! not the URDF the model is built from (the testbench's plant variants),
//! chosen on held-out motions, and the chosen model handed to the MPC.
//!
//! The fit and its linear parametrisation are in [`fit`]; the plants, the
//! recording and the fitted model the controller is built on in [`plant`].

pub mod fit;
pub mod plant;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use self::fit::{Fit, Motion, PARSIMONY, Split};
use self::plant::{CLOSED_COURSE, PlantFits, closed_on_plant, fit_plant, plants};
use super::run::{Outcome, f, grid, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};

/// The text of the section.
fn text() -> Template {
    Template::parse(
        "mass_fit.md",
        include_str!("../../templates/experiments/mass_fit.md"),
    )
}

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "mass-model",
        thesis: "V.2 (d), annex B",
        title: "How many masses, split where: fitted on plants that are not the URDF",
        cases,
        run,
        summarise,
    }
}

/// A case: record a motion on a plant, or run the closed loop on it.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum MassCase {
    /// Drive the plant through `course` (default controller) and record it.
    Motion {
        /// Plant name ([`plant::plant`]).
        plant: String,
        /// Course name.
        course: String,
        /// Whether the fit uses it (otherwise it validates).
        train: bool,
    },
    /// The closed loop on the plant with the URDF's two-mass model or the
    /// model annex B chooses and fits on the motions `train` / `test`.
    Closed {
        /// Plant name.
        plant: String,
        /// Whether the MPC gets the fitted chosen model.
        fitted: bool,
        /// Training motions of the fit.
        train: Vec<String>,
        /// Held-out motions of the choice.
        test: Vec<String>,
    },
}

fn train_motions(quick: bool) -> Vec<String> {
    grid(
        quick,
        vec![plant::SWEEP, "standard"],
        vec![plant::SWEEP, "standard", "step05"],
    )
    .into_iter()
    .map(String::from)
    .collect()
}

fn test_motions(quick: bool) -> Vec<String> {
    grid(
        quick,
        vec!["sideways"],
        vec!["sideways", "circle", "reverse"],
    )
    .into_iter()
    .map(String::from)
    .collect()
}

fn cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    let (train, test) = (train_motions(quick), test_motions(quick));
    for p in plants(quick) {
        for (list, is_train) in [(&train, true), (&test, false)] {
            for c in list {
                v.push(Case::new(
                    format!("motion-{p}-{c}"),
                    MassCase::Motion {
                        plant: p.into(),
                        course: c.clone(),
                        train: is_train,
                    },
                ));
            }
        }
        for fitted in [false, true] {
            v.push(Case::new(
                format!("closed-{p}-{}", if fitted { "fitted" } else { "urdf" }),
                MassCase::Closed {
                    plant: p.into(),
                    fitted,
                    train: train.clone(),
                    test: test.clone(),
                },
            ));
        }
    }
    v
}

/// Outcome of a closed-loop case: the fitted model it ran (none: URDF).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct ClosedOut {
    fit: Option<Fit>,
    outcome: Outcome,
}

fn run(params: &Value) -> Result<Value, ExpError> {
    match serde_json::from_value(params.clone())? {
        MassCase::Motion { plant, course, .. } => {
            let variant = plant::plant(&plant)?;
            Ok(serde_json::to_value(plant::record_motion(
                &variant, &course,
            )?)?)
        }
        MassCase::Closed {
            plant,
            fitted,
            train,
            test,
        } => {
            let variant = plant::plant(&plant)?;
            // The fit is redone inside the case (deterministic) so that the
            // case stays independent of the others.
            let fit = if fitted {
                let record = |list: &[String]| -> Result<Vec<Motion>, ExpError> {
                    list.iter()
                        .map(|c| plant::record_motion(&variant, c))
                        .collect()
                };
                let fits = fit_plant(&record(&train)?, &record(&test)?)?;
                Some(chosen_fit(&fits)?.clone())
            } else {
                None
            };
            let outcome = closed_on_plant(&variant, fit.as_ref())?;
            Ok(serde_json::to_value(ClosedOut { fit, outcome })?)
        }
    }
}

fn chosen_fit(fits: &PlantFits) -> Result<&Fit, ExpError> {
    fits.fits
        .iter()
        .map(|f| &f.0)
        .find(|f| f.split == fits.chosen)
        .ok_or_else(|| "annex B: the chosen candidate has no fit".into())
}

/// A plant's records.
#[derive(Default)]
struct PlantRecords {
    train: Vec<Motion>,
    test: Vec<Motion>,
    names: (Vec<String>, Vec<String>),
    /// `(fitted, outcome)`.
    closed: Vec<(bool, ClosedOut)>,
}

/// The records by plant, in the order of [`plants`] (full grid).
fn load(records: &[Record]) -> Result<Vec<(String, PlantRecords)>, ExpError> {
    let mut by: BTreeMap<String, PlantRecords> = BTreeMap::new();
    for r in records {
        match r.params::<MassCase>()? {
            MassCase::Motion {
                plant,
                course,
                train,
            } => {
                let e = by.entry(plant).or_default();
                let m = r.get::<Motion>()?;
                if train {
                    e.train.push(m);
                    e.names.0.push(course);
                } else {
                    e.test.push(m);
                    e.names.1.push(course);
                }
            }
            MassCase::Closed { plant, fitted, .. } => {
                let out = r.get::<ClosedOut>()?;
                by.entry(plant).or_default().closed.push((fitted, out));
            }
        }
    }
    let order = plants(false);
    let mut v: Vec<_> = by.into_iter().collect();
    v.sort_by_key(|(p, _)| order.iter().position(|o| o == p));
    Ok(v)
}

fn summarise(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let mut out = Section::with_intro(t.get("intro")?);
    let loaded = load(records)?;
    let Some((_, first)) = loaded.first() else {
        out.check(Check::new("motions present", false, "none"));
        return Ok(out);
    };
    out.para(&t.fill(
        "motions",
        &[
            ("train", &first.names.0.join(", ")),
            ("test", &first.names.1.join(", ")),
            ("parsimony", &format!("{:.0}", 100.0 * PARSIMONY)),
        ],
    )?);
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for (name, recs) in &loaded {
        let fits = fit_plant(&recs.train, &recs.test)?;
        fit_rows(name, &fits, &mut rows);
        all.push((name.clone(), fits));
    }
    out.table(t.get("fit-table")?, &rows);
    error_plot(ctx, &t, &mut out, &all)?;
    fit_checks(&mut out, &all)?;
    closed_table(&t, &mut out, &loaded, &all)?;
    out.para(t.get("agrees")?);
    Ok(out)
}

fn join(v: &[f64], scale: f64, digits: usize) -> String {
    v.iter()
        .map(|x| f(scale * x, digits))
        .collect::<Vec<_>>()
        .join(" / ")
}

fn fit_rows(plant: &str, fits: &PlantFits, rows: &mut Vec<Vec<String>>) {
    let row = |how: &str, (fit, tr, te): &(Fit, f64, f64), chosen: &str| {
        vec![
            plant.to_string(),
            format!("{}, {how}", fit.split.name()),
            join(&fit.shares, 1.0, 3),
            join(&fit.heights, 1.0, 3),
            format!(
                "({}, {})",
                f(1000.0 * fit.offset_m[0], 1),
                f(1000.0 * fit.offset_m[1], 1)
            ),
            f(1000.0 * tr, 2),
            f(1000.0 * te, 2),
            chosen.to_string(),
        ]
    };
    for u in &fits.urdf {
        rows.push(row("URDF", u, ""));
    }
    for e in &fits.fits {
        let chosen = if e.0.split == fits.chosen {
            "**yes**"
        } else if !e.0.physical() {
            "not physical"
        } else {
            ""
        };
        rows.push(row("fitted", e, chosen));
    }
}

fn error_plot(
    ctx: &Ctx,
    t: &Template,
    out: &mut Section,
    all: &[(String, PlantFits)],
) -> Result<(), ExpError> {
    let Some((_, first)) = all.first() else {
        return Ok(());
    };
    let mut categories: Vec<String> = first
        .urdf
        .iter()
        .map(|u| format!("{} URDF", u.0.split.label()))
        .collect();
    categories.extend(
        first
            .fits
            .iter()
            .map(|e| format!("{} fitted", e.0.split.label())),
    );
    let series = all
        .iter()
        .map(|(name, fits)| {
            let v = fits
                .urdf
                .iter()
                .chain(&fits.fits)
                .map(|e| 1000.0 * e.2)
                .collect();
            (name.clone(), v)
        })
        .collect();
    out.bars(ctx, t.labels("figure-error", &[])?, categories, series);
    Ok(())
}

/// Tolerance on a fitted mass share against the plant's own partition (the
/// fit's resolution: on the URDF plant the share comes out 0.011 high).
const SHARE_TOLERANCE: f64 = 0.015;
/// A held-out CoP error of the URDF's two-mass model above this marks a
/// plant the URDF model gets wrong, m.
const WRONG_MODEL_M: f64 = 0.0015;
/// Relative tolerance on a fitted CoP offset against the plant's CoM shift.
const OFFSET_TOLERANCE: f64 = 0.3;

fn fitted(fits: &PlantFits, split: Split) -> Option<&(Fit, f64, f64)> {
    fits.fits.iter().find(|e| e.0.split == split)
}

fn fit_checks(out: &mut Section, all: &[(String, PlantFits)]) -> Result<(), ExpError> {
    let urdf2 = Fit::urdf(Split::Two)?;
    let urdf3 = Fit::urdf(Split::Three)?;
    for (name, fits) in all {
        let variant = plant::plant(name)?;
        let chosen = fitted(fits, fits.chosen).ok_or("no chosen fit")?;
        let u = fits.urdf.iter().find(|u| u.0.split == Split::Two);
        if let Some(u) = u {
            out.check(Check::new(
                format!("{name}: the chosen model ({}) predicts the held-out CoP at least as well as the URDF's two masses", fits.chosen.name()),
                chosen.2 <= u.2,
                format!("{} vs {} mm", f(1000.0 * chosen.2, 2), f(1000.0 * u.2, 2)),
            ));
        }
        let two = fitted(fits, Split::Two).ok_or("no two-mass fit")?;
        let (own, own3) = (
            plant::plant_partition(&variant, Split::Two)?,
            plant::plant_partition(&variant, Split::Three)?,
        );
        let (w, w_plant, w_urdf) = (two.0.shares[1], own.shares[1], urdf2.shares[1]);
        let (t, t_plant, t_urdf) = (
            fitted(fits, Split::Three).map_or(f64::NAN, |e| e.0.shares[2]),
            own3.shares[2],
            urdf3.shares[2],
        );
        // Whether the upper body's inside changed by more than the fit
        // resolves: then the URDF's kinematics misplace the upper body's CoM
        // and two masses cannot represent it; a smaller change can only be
        // checked to the resolution.
        let inside = (t_plant / w_plant - t_urdf / w_urdf).abs() > 0.01
            && ((w_plant - w_urdf).abs() > SHARE_TOLERANCE
                || (t_plant - t_urdf).abs() > SHARE_TOLERANCE);
        if inside {
            let half_way = |fit: f64, plant: f64, urdf: f64| {
                (fit - urdf) * (plant - urdf) >= 0.5 * (plant - urdf).powi(2)
            };
            out.check(Check::new(
                format!("{name}: the fitted upper-body share (two masses) and torso share (three masses) move from the URDF's at least half way to the plant's"),
                half_way(w, w_plant, w_urdf) && half_way(t, t_plant, t_urdf),
                format!(
                    "two: {} vs plant {} (URDF {}); torso: {} vs plant {} (URDF {})",
                    f(w, 4), f(w_plant, 4), f(w_urdf, 4), f(t, 4), f(t_plant, 4), f(t_urdf, 4)
                ),
            ));
        } else {
            out.check(Check::new(
                format!("{name}: the fitted upper-body share m_c/M is within {SHARE_TOLERANCE} of the plant's own partition"),
                (w - w_plant).abs() <= SHARE_TOLERANCE,
                format!("{} vs {} (URDF model {})", f(w, 4), f(w_plant, 4), f(w_urdf, 4)),
            ));
        }
        let shift = plant::plant_com_shift(&variant)?;
        if !inside && shift[0].abs() > 0.002 {
            let o = two.0.offset_m[0];
            out.check(Check::new(
                format!("{name}: the shifted CoM appears in the fitted CoP offset (two masses, x) within {:.0} %", 100.0 * OFFSET_TOLERANCE),
                (o - shift[0]).abs() <= OFFSET_TOLERANCE * shift[0].abs(),
                format!("{} vs the plant's CoM shift {} mm", f(1000.0 * o, 1), f(1000.0 * shift[0], 1)),
            ));
        }
    }
    Ok(())
}

/// The closed loop with the URDF and the fitted models on each plant.
fn closed_table(
    t: &Template,
    out: &mut Section,
    loaded: &[(String, PlantRecords)],
    all: &[(String, PlantFits)],
) -> Result<(), ExpError> {
    out.para(&t.fill("closed-intro", &[("course", CLOSED_COURSE)])?);
    let mut rows = Vec::new();
    for (name, recs) in loaded {
        let mut closed: Vec<_> = recs.closed.iter().collect();
        closed.sort_by_key(|c| c.0);
        for (_, c) in &closed {
            let s = &c.outcome.summary;
            let model = c
                .fit
                .as_ref()
                .map_or("2 (base, upper body), URDF".into(), |f| {
                    format!("{}, fitted", f.split.name())
                });
            rows.push(vec![
                name.clone(),
                model,
                f(s.tracking_rms_m_s, 5),
                f(s.raw_tracking_rms_m_s, 5),
                f(1000.0 * s.min_cop_margin_m, 2),
                s.wheels_lifted.to_string(),
                yn(s.fallen),
            ]);
        }
        let urdf = closed.iter().find(|c| c.1.fit.is_none());
        let fit = closed
            .iter()
            .find_map(|c| c.1.fit.as_ref().map(|f| (f, &c.1)));
        let stored = all.iter().find(|a| &a.0 == name).map(|a| &a.1);
        if let (Some(u), Some((fit, c)), Some(stored)) = (urdf, fit, stored) {
            let (a, b) = (&u.1.outcome.summary, &c.outcome.summary);
            let same_fit = chosen_fit(stored).is_ok_and(|s| s == fit);
            let differ = (a.raw_tracking_rms_m_s - b.raw_tracking_rms_m_s).abs() >= 1e-5
                || (a.min_cop_margin_m - b.min_cop_margin_m).abs() >= 1e-5;
            out.check(Check::new(
                format!("{name}: the fitted model reaches the MPC (the closed case refits the summary's chosen model, and its figures differ from the URDF model's)"),
                same_fit && differ,
                format!(
                    "margin {} vs {} mm, raw tracking {} vs {} m/s",
                    f(1000.0 * b.min_cop_margin_m, 2),
                    f(1000.0 * a.min_cop_margin_m, 2),
                    f(b.raw_tracking_rms_m_s, 5),
                    f(a.raw_tracking_rms_m_s, 5)
                ),
            ));
            let wrong = stored
                .urdf
                .iter()
                .any(|u| u.0.split == Split::Two && u.2 > WRONG_MODEL_M);
            if wrong {
                out.check(Check::new(
                    format!("{name} (URDF model's held-out CoP error above {} mm): the fitted model keeps more true CoP margin", 1000.0 * WRONG_MODEL_M),
                    b.min_cop_margin_m > a.min_cop_margin_m,
                    format!("{} vs {} mm", f(1000.0 * b.min_cop_margin_m, 2), f(1000.0 * a.min_cop_margin_m, 2)),
                ));
            }
            out.check(Check::new(
                format!("{name}: neither model falls or lifts a wheel"),
                !a.fallen && !b.fallen && a.wheels_lifted == 0 && b.wheels_lifted == 0,
                format!("lifted {} / {}", a.wheels_lifted, b.wheels_lifted),
            ));
        }
    }
    out.table(t.get("closed-table")?, &rows);
    Ok(())
}
