//! Slip (II.1.3, III.3.2.1, V.4.2): traction on a μ = 0.3 floor, flat and
//! uphill to 8°, with and without the MPC's traction rows
//! (`limits.traction_mu`), and the observer's slip detector on injected slip
//! (a slippery floor under wheels whose encoders read their rims). The runs
//! of `examples/slip.rs` and `tests/slip_detection.rs` as an experiment; the
//! text is in `templates/experiments/slip.md`.

use std::cmp::Ordering::Less;

use omnimpc_controller::{Config, Controller, Course, CourseLeg};
use omnimpc_model::{RobotModel, TractionModel, gravity_on_slope};
use omnimpc_sim::{GroundTruth, SensorNoise, SimSettings};
use omnimpc_supervisor::Mode;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::run::{compare, f, grid, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};
use crate::closed_loop::{CourseRun, run_course_observed};

fn text() -> Template {
    Template::parse(
        "slip.md",
        include_str!("../../templates/experiments/slip.md"),
    )
}

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "slip",
        thesis: "V.4.2",
        title: "Slip: traction on a μ = 0.3 floor up to 8°, and the slip detector",
        cases,
        run,
        summarise,
    }
}

/// Floor friction of the traction runs.
const MU: f64 = 0.3;
/// The delay the detector is held to (docs/observer.md "Wheel slip"), s:
/// from the first cycle a touching wheel slides by more than
/// [`SLIDING_M_S`] to the flag.
pub const STATED_DELAY_S: f64 = 0.1;
/// Sliding (rim minus ground speed) from which the delay counts, m/s (the
/// detector's `observer.slip.velocity_threshold_m_s`).
pub const SLIDING_M_S: f64 = 0.05;
/// Sliding that counts as the slip's onset, m/s.
pub const ONSET_M_S: f64 = 0.02;
/// A flag within this long after a wheel slid by [`ONSET_M_S`] is a true
/// one, s (the flag's hold and the residual's decay).
pub const TRUE_FLAG_WINDOW_S: f64 = 0.5;
/// A touching wheel whose traction reaches this share of `μ N` is
/// friction-limited.
const AT_CAP: f64 = 0.98;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
enum SlipCase {
    /// Stand 1 s, 0.5 m/s uphill from 1 s to 4 s, stop; 6 s on μ 0.3.
    /// `strict`: the rows with `limits.traction_keeps_hold` off.
    Traction {
        slope_deg: f64,
        rows: bool,
        #[serde(default)]
        strict: bool,
    },
    /// Stand 2.5 s, drive off at 0.5 m/s to 5.5 s on a floor of `mu` under
    /// wheels whose encoders read their rims.
    Detect { mu: f64, noise: bool },
    /// The standard course on the default floor (μ 0.8), rims read, uphill
    /// `slope_deg`, with sensor noise: no flag expected.
    Nominal { slope_deg: f64 },
}

fn cases(quick: bool) -> Vec<Case> {
    let slopes = grid(quick, vec![5.0], vec![0.0, 5.0, 6.5, 7.5, 8.0]);
    let mut v = Vec::new();
    for slope_deg in slopes {
        // (rows, strict): off, on; where standing needs more than the cap,
        // also the rows without the release
        let mut variants = vec![(false, false), (true, false)];
        if slope_deg >= 8.0 {
            variants.push((true, true));
        }
        for (rows, strict) in variants {
            let suffix = if strict { "-strict" } else { "" };
            let id = format!("traction-{slope_deg}deg-{}{suffix}", on_off(rows));
            let case = SlipCase::Traction {
                slope_deg,
                rows,
                strict,
            };
            v.push(Case::new(id, case));
        }
    }
    for noise in grid(quick, vec![false], vec![false, true]) {
        let id = format!("detect-ice{}", if noise { "-noise" } else { "" });
        v.push(Case::new(id, SlipCase::Detect { mu: 0.05, noise }));
    }
    if !quick {
        for slope_deg in [0.0, 5.0] {
            let id = format!("nominal-{slope_deg:.0}deg-noise");
            v.push(Case::new(id, SlipCase::Nominal { slope_deg }));
        }
    }
    v
}

fn on_off(rows: bool) -> &'static str {
    if rows { "rows" } else { "no-rows" }
}

/// What a traction case records.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct TractionRecord {
    slope_deg: f64,
    rows: bool,
    /// The rows with `limits.traction_keeps_hold` off.
    #[serde(default)]
    strict: bool,
    /// Balanced cycles whose plan released the rows that hold the robot
    /// against the slope (`Plan::traction_hold_released`).
    #[serde(default)]
    released_cycles: u64,
    /// Largest `|f_i| / N_i` the plan asked for over the rows' samples, in
    /// balanced cycles (the controller's own slope estimate); `None` when a
    /// planned wheel load was not positive.
    planned_mu: Option<f64>,
    /// Balanced cycles with a plan, and all cycles.
    balanced_cycles: u64,
    cycles: u64,
    /// Cycles without a plan (solver failure, fallback), and the first, s.
    planless_cycles: u64,
    first_planless_s: Option<f64>,
    /// Largest traction slack of the plans (units of the normal load).
    slack: f64,
    /// RMS and largest measured slip of the touching wheels, m/s.
    slip_rms_m_s: f64,
    slip_max_m_s: f64,
    /// Cycles with a touching wheel's traction at 98 % of `μ N`.
    friction_limited_cycles: u64,
    travel_m: f64,
    /// Base displacement up the slope (along the robot's initial heading)
    /// from the first to the last cycle, m: negative when it ran downhill.
    uphill_m: f64,
    min_cop_margin_m: f64,
    fallen: bool,
    qp_iterations_per_cycle: f64,
}

/// What a run watched by [`watch_slip`] showed (times from the start, s).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SlipWatch {
    /// What was run.
    pub label: String,
    /// Whether slip was injected (a slippery floor under sliding rims).
    pub injected: bool,
    /// First time a touching wheel slid by more than [`ONSET_M_S`].
    pub onset_s: Option<f64>,
    /// First time a touching wheel slid by more than [`SLIDING_M_S`].
    pub sliding_from_s: Option<f64>,
    /// First time the diagnostics flagged slip.
    pub flagged_from_s: Option<f64>,
    /// Cycles flagged.
    pub flagged_cycles: u32,
    /// Flags without a wheel sliding by [`ONSET_M_S`] in the last
    /// [`TRUE_FLAG_WINDOW_S`].
    pub false_flags: u32,
    /// Cycles a touching wheel slid by more than [`SLIDING_M_S`].
    pub sliding_cycles: u32,
    /// Largest sliding of a touching wheel, m/s.
    pub max_sliding_m_s: f64,
    /// Largest slip score.
    pub max_score: f64,
    /// Whether the robot fell.
    pub fallen: bool,
}

impl SlipWatch {
    /// From the first cycle a wheel slid by more than [`SLIDING_M_S`] to
    /// the flag, s (infinite if either never came).
    pub fn delay_s(&self) -> f64 {
        match (self.sliding_from_s, self.flagged_from_s) {
            (Some(slid), Some(flagged)) => flagged - slid,
            _ => f64::INFINITY,
        }
    }
}

fn run(params: &Value) -> Result<Value, ExpError> {
    Ok(match serde_json::from_value(params.clone())? {
        SlipCase::Traction {
            slope_deg,
            rows,
            strict,
        } => serde_json::to_value(traction(slope_deg, rows, strict)?)?,
        SlipCase::Detect { mu, noise } => {
            let sim = SimSettings {
                wheel_friction_mu: mu,
                noise: if noise {
                    noise_levels()
                } else {
                    SensorNoise::default()
                },
                ..sliding_plant()
            };
            let label = format!("μ {mu}, flat{}", if noise { ", sensor noise" } else { "" });
            serde_json::to_value(watch_slip(label, true, sim, drive_off(0.5))?)?
        }
        SlipCase::Nominal { slope_deg } => {
            let sim = SimSettings {
                slope_pitch_deg: slope_deg,
                noise: noise_levels(),
                ..sliding_plant()
            };
            let label = format!("standard course, μ 0.8, {slope_deg:.0}° uphill, sensor noise");
            serde_json::to_value(watch_slip(label, false, sim, Course::standard())?)?
        }
    })
}

/// Stand 1 s, 0.5 m/s uphill from 1 s to 4 s, stop; 6 s.
fn uphill_course() -> Course {
    Course {
        legs: vec![leg(0.0, 0.0), leg(1.0, 0.5), leg(4.0, 0.0)],
        duration_s: 6.0,
    }
}

/// Stand 2.5 s (the detector settles for 2 s), drive off at `vx` m/s, hold it to 5.5 s.
pub fn drive_off(vx_m_s: f64) -> Course {
    Course {
        legs: vec![leg(0.0, 0.0), leg(2.5, vx_m_s)],
        duration_s: 5.5,
    }
}

fn leg(start_s: f64, vx_m_s: f64) -> CourseLeg {
    CourseLeg {
        start_s,
        vx_m_s,
        vy_m_s: 0.0,
        wz_rad_s: 0.0,
    }
}

/// The plant whose friction-limited wheels slide and whose encoders read
/// their rims (`SimSettings::wheel_rim_slides`).
pub fn sliding_plant() -> SimSettings {
    SimSettings {
        wheel_rim_slides: true,
        ..SimSettings::default()
    }
}

/// The sensor noise of the closed-loop detection runs, per sample.
pub fn noise_levels() -> SensorNoise {
    SensorNoise {
        wheel_speed_rad_s: 0.1,
        leg_joint_rad: 0.004,
        accelerometer_m_s2: 0.1,
        gyroscope_rad_s: 0.01,
        seed: 11,
    }
}

/// Largest `|f_i| / N_i` of the plan's first `samples` samples (infinite
/// when a planned load is not positive); `None` without a balanced plan.
fn planned_ratio(
    controller: &Controller,
    traction: &TractionModel,
    masses: &[f64],
    samples: usize,
) -> Option<f64> {
    if controller.diagnostics().mode != Some(Mode::Balanced) {
        return None;
    }
    let plan = controller.last_plan()?;
    let gravity = controller.estimate().slope.gravity_m_s2;
    let mut worst = 0.0f64;
    for s in plan.samples.iter().take(samples) {
        for w in s.wheel_forces(traction, masses, gravity) {
            worst = worst.max(w.friction_needed());
        }
    }
    Some(worst)
}

fn traction(slope_deg: f64, rows: bool, strict: bool) -> Result<TractionRecord, ExpError> {
    let mut config = Config::default();
    if rows {
        config.mpc.limits.traction_mu = MU;
        config.mpc.limits.traction_keeps_hold = !strict;
    }
    let samples = config.mpc.limits.traction_samples;
    let sim = SimSettings {
        wheel_friction_mu: MU,
        slope_pitch_deg: slope_deg,
        ..SimSettings::default()
    };
    let model = RobotModel::new(&config.robot, &config.support)?;
    let traction = model.traction()?;
    let masses: Vec<f64> = model.reduced.masses.iter().map(|p| p.mass_kg).collect();
    let mut r = TractionRecord {
        slope_deg,
        rows,
        strict,
        planned_mu: Some(0.0),
        ..TractionRecord::default()
    };
    let (mut slip_sq, mut slip_n, mut iterations) = (0.0, 0.0, 0u64);
    let run = CourseRun {
        config,
        sim,
        course: uphill_course(),
    };
    let mut start_x_m = None;
    let summary = run_course_observed(&run, None, |t, controller, truth| {
        r.cycles += 1;
        let x = truth.base_position_m[0];
        r.uphill_m = x - *start_x_m.get_or_insert(x);
        iterations += u64::from(controller.diagnostics().qp_iterations);
        match controller.last_plan() {
            Some(plan) => r.slack = r.slack.max(plan.slacks.traction),
            None => {
                r.planless_cycles += 1;
                r.first_planless_s.get_or_insert(t);
            }
        }
        if let Some(ratio) = planned_ratio(controller, &traction, &masses, samples) {
            r.balanced_cycles += 1;
            let released = controller
                .last_plan()
                .is_some_and(|p| p.traction_hold_released);
            r.released_cycles += u64::from(released);
            r.planned_mu = r
                .planned_mu
                .filter(|_| ratio.is_finite())
                .map(|m| m.max(ratio));
        }
        let mut limited = false;
        for w in (0..3).filter(|&w| truth.wheels_touching[w]) {
            let slip = truth.wheel_slip_m_s[w];
            slip_sq += slip * slip;
            slip_n += 1.0;
            r.slip_max_m_s = r.slip_max_m_s.max(slip.abs());
            let cap = MU * truth.wheel_normal_forces_n[w];
            limited |= cap > 0.0 && truth.wheel_traction_forces_n[w].abs() >= AT_CAP * cap;
        }
        r.friction_limited_cycles += u64::from(limited);
    })?;
    r.slip_rms_m_s = (slip_sq / f64::max(slip_n, 1.0)).sqrt();
    r.travel_m = if summary.travel_m.is_finite() {
        summary.travel_m
    } else {
        0.0
    };
    r.min_cop_margin_m = summary.min_cop_margin_m.max(-1.0);
    r.fallen = summary.fallen;
    r.qp_iterations_per_cycle = iterations as f64 / r.cycles.max(1) as f64;
    Ok(r)
}

/// Largest sliding (rim minus ground speed) of the touching wheels, m/s.
fn sliding(truth: &GroundTruth) -> f64 {
    (0..3)
        .filter(|&w| truth.wheels_touching[w])
        .map(|w| truth.wheel_sliding_m_s[w].abs())
        .fold(0.0, f64::max)
}

/// Run the default controller over `course` on the plant `sim` and watch
/// its slip detector against the plant's wheels (`injected`: whether the
/// run is meant to slip).
pub fn watch_slip(
    label: String,
    injected: bool,
    sim: SimSettings,
    course: Course,
) -> Result<SlipWatch, ExpError> {
    let run = CourseRun {
        config: Config::default(),
        sim,
        course,
    };
    let mut seen = SlipWatch {
        label,
        injected,
        ..SlipWatch::default()
    };
    let mut last_onset_s = f64::NEG_INFINITY;
    let summary = run_course_observed(&run, None, |t, controller, truth| {
        let d = controller.diagnostics();
        let s = sliding(truth);
        seen.max_sliding_m_s = seen.max_sliding_m_s.max(s);
        seen.max_score = seen.max_score.max(d.slip_score);
        if s > ONSET_M_S {
            seen.onset_s.get_or_insert(t);
            last_onset_s = t;
        }
        if s > SLIDING_M_S {
            seen.sliding_cycles += 1;
            seen.sliding_from_s.get_or_insert(t);
        }
        if d.wheel_slip {
            seen.flagged_cycles += 1;
            seen.false_flags += u32::from(t - last_onset_s > TRUE_FLAG_WINDOW_S);
            seen.flagged_from_s.get_or_insert(t);
        }
    })?;
    seen.fallen = summary.fallen;
    Ok(seen)
}

/// The traction the wheels must give on `slope_deg` uphill while the
/// masses accelerate by `accel_m_s2` up the slope, as the least
/// `max_i |f_i| / N_i` any CoP allows: `[free, in the MPC's triangle]`. The
/// split of a ground force over the three omniwheels is fixed (`f_i`); the
/// loads `N_i = W lambda_i` follow the CoP's barycentric coordinates. Free,
/// the best is `sum |f_i| / W` (`lambda_i` proportional to `|f_i|`); with the
/// CoP kept `margin` inside every edge (`lambda_i >= margin |beta_i|`, the
/// support settings' smallest edge margin) it is the least `t` with
/// `sum_i max(|f_i| / (t W), margin |beta_i|) <= 1` (bisection). Third, at
/// the CoP the largest forward lean of the upper body gives (`lean_m`, the
/// MPC's `limits.body_offset_x_m`): `D_x = rest_x + (m_c / M) lean - S (a -
/// g_x) / (M g_n)` from the masses' rest offsets (the static CoP of
/// docs/math.md §4; the slope's gravity moves it downhill).
fn needed_friction(
    model: &RobotModel,
    traction: &TractionModel,
    (margin_m, lean_m): (f64, f64),
    slope_deg: f64,
    accel: f64,
) -> [f64; 3] {
    let g = gravity_on_slope(
        model.gravity_m_s2,
        slope_deg.to_radians(),
        std::f64::consts::PI,
    );
    let m = model.reduced.total_mass_kg();
    let force = [m * (accel - g[0]), -m * g[1]];
    let load = -m * g[2];
    let share = traction
        .wheel_forces(force, 0.0, [0.0; 2], load)
        .map(|w| w.tangential_n.abs() / load);
    let floor = traction.barycentric.map(|b| margin_m * b[0].hypot(b[1]));
    let fits = |t: f64| {
        share
            .iter()
            .zip(&floor)
            .map(|(s, l)| (s / t).max(*l))
            .sum::<f64>()
            <= 1.0
    };
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if fits(mid) { hi = mid } else { lo = mid }
    }
    let reduced = &model.reduced;
    let mut cop = [0.0; 2];
    for (p, r) in reduced.masses.iter().zip(model.reference_offsets_m()) {
        for a in 0..2 {
            cop[a] += p.mass_kg * r[a] / m;
        }
    }
    cop[0] += (1.0 - reduced.masses[0].mass_kg / m) * lean_m
        - reduced.sum_mass_height() * (accel - g[0]) / (m * -g[2]);
    cop[1] += reduced.sum_mass_height() * g[1] / (m * -g[2]);
    let leaned = share
        .iter()
        .zip(&traction.barycentric)
        .map(|(s, b)| {
            let lambda = b[0] * cop[0] + b[1] * cop[1] + b[2];
            if lambda > 0.0 {
                s / lambda
            } else {
                f64::INFINITY
            }
        })
        .fold(0.0, f64::max);
    [share.iter().sum(), hi, leaned]
}

fn summarise(_ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let config = Config::default();
    let model = RobotModel::new(&config.robot, &config.support)?;
    let traction_model = model.traction()?;
    let cap = MU - config.mpc.limits.traction_margin;
    let accel = config.mpc.limits.base_acceleration_m_s2;
    let mut traction_runs = Vec::new();
    let mut detections = Vec::new();
    for r in records {
        match r.params::<SlipCase>()? {
            SlipCase::Traction { .. } => traction_runs.push(r.get::<TractionRecord>()?),
            _ => detections.push(r.get::<SlipWatch>()?),
        }
    }
    traction_runs.sort_by(|a, b| {
        (a.slope_deg, a.rows, a.strict)
            .partial_cmp(&(b.slope_deg, b.rows, b.strict))
            .unwrap_or(Less)
    });
    let mut out = Section::with_intro(&t.fill("intro", &[("cap", &f(cap, 2))])?);
    let margin = config
        .support
        .edge_margins_m
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let lean = config.mpc.limits.body_offset_x_m;
    // [standing, accelerating] x [free CoP, CoP in the MPC's triangle]
    let needed = |slope: f64| {
        [0.0, accel].map(|a| needed_friction(&model, &traction_model, (margin, lean), slope, a))
    };
    // standing in the rest posture (no lean): where the rows release
    let at_rest =
        |slope: f64| needed_friction(&model, &traction_model, (margin, 0.0), slope, 0.0)[2];
    let rows: Vec<Vec<String>> = traction_runs
        .iter()
        .map(|r| traction_row(r, needed(r.slope_deg), at_rest(r.slope_deg)))
        .collect();
    out.table(t.get("traction.table")?, &rows);
    out.table(
        t.get("detect.table")?,
        &detections.iter().map(detect_row).collect::<Vec<_>>(),
    );
    // the slope at which `need` reaches `level`
    let crossing = |need: &dyn Fn(f64) -> f64, level: f64| {
        let (mut lo, mut hi) = (0.0, 30.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if need(mid) > level {
                hi = mid
            } else {
                lo = mid
            }
        }
        f(lo, 1)
    };
    let limit = |which: usize, level: f64| crossing(&|s| needed(s)[which][2], level);
    // what the strict rows did on the steepest slope, and the injected runs' late flags
    let strict_outcome =
        traction_runs
            .iter()
            .rfind(|r| r.strict)
            .map_or("(not run in this grid)".into(), |r| {
                let end = if r.fallen {
                    "and falls".to_string()
                } else {
                    format!(
                        "its true CoP margin down to {} cm",
                        f(100.0 * r.min_cop_margin_m, 2)
                    )
                };
                format!("runs {} m down the slope, {end}", f(-r.uphill_m, 1))
            });
    let late_flags = detections
        .iter()
        .filter(|d| d.injected)
        .map(|d| format!("{} in *{}*", d.false_flags, d.label))
        .collect::<Vec<_>>()
        .join(", ");
    out.para(&t.fill(
        "agrees",
        &[
            ("cap", &f(cap, 2)),
            ("mu", &f(MU, 1)),
            ("accel", &f(accel, 2)),
            ("stand_cap", &limit(0, cap)),
            ("stand_mu", &limit(0, MU)),
            ("accel_cap", &limit(1, cap)),
            ("accel_mu", &limit(1, MU)),
            ("rest_cap", &crossing(&at_rest, cap)),
            ("strict", &strict_outcome),
            ("late_flags", &late_flags),
        ],
    )?);
    traction_checks(
        &mut out,
        &traction_runs,
        cap,
        &|s| needed(s).map(|v| v[2]),
        &at_rest,
    );
    detect_checks(&mut out, &detections);
    Ok(out)
}

fn traction_row(r: &TractionRecord, needed: [[f64; 3]; 2], at_rest: f64) -> Vec<String> {
    vec![
        r.slope_deg.to_string(),
        match (r.rows, r.strict) {
            (false, _) => "off".into(),
            (true, false) => format!("μ {MU}"),
            (true, true) => format!("μ {MU}, strict"),
        },
        if r.rows {
            r.released_cycles.to_string()
        } else {
            "—".into()
        },
        format!("{} / {}", f(needed[0][0], 3), f(needed[1][0], 3)),
        format!("{} / {}", f(needed[0][1], 3), f(needed[1][1], 3)),
        format!("{} / {}", f(needed[0][2], 3), f(needed[1][2], 3)),
        f(at_rest, 3),
        r.planned_mu
            .map_or("∞ (a wheel unloaded)".into(), |v| f(v, 3)),
        f(r.slack, 3),
        r.friction_limited_cycles.to_string(),
        f(1e3 * r.slip_rms_m_s, 1),
        f(1e3 * r.slip_max_m_s, 1),
        format!("{} / {}", r.balanced_cycles, r.cycles),
        match r.first_planless_s {
            Some(t) => format!("{} (from {} s)", r.planless_cycles, f(t, 2)),
            None => "0".into(),
        },
        f(r.travel_m, 3),
        f(r.uphill_m, 3),
        f(100.0 * r.min_cop_margin_m, 2),
        yn(r.fallen),
        f(r.qp_iterations_per_cycle, 2),
    ]
}

fn detect_row(r: &SlipWatch) -> Vec<String> {
    let opt = |v: Option<f64>| v.map_or("never".into(), |v| f(v, 2));
    let delay = if r.delay_s().is_finite() {
        f(r.delay_s(), 2)
    } else {
        "—".into()
    };
    vec![
        r.label.clone(),
        opt(r.onset_s),
        opt(r.sliding_from_s),
        opt(r.flagged_from_s),
        delay,
        r.flagged_cycles.to_string(),
        r.false_flags.to_string(),
        f(1e3 * r.max_sliding_m_s, 0),
        f(r.max_score, 3),
        yn(r.fallen),
    ]
}

/// `needed(slope)`: `[standing, accelerating]` at the largest forward
/// lean; `at_rest(slope)`: standing in the rest posture.
fn traction_checks(
    out: &mut Section,
    runs: &[TractionRecord],
    cap: f64,
    needed: &dyn Fn(f64) -> [f64; 2],
    at_rest: &dyn Fn(f64) -> f64,
) {
    let find = |slope: f64, rows: bool, strict: bool| {
        runs.iter()
            .find(|r| r.slope_deg == slope && r.rows == rows && r.strict == strict)
    };
    for with in runs.iter().filter(|r| r.rows && !r.strict) {
        let s = with.slope_deg;
        let [standing, accelerating] = needed(s);
        let without = find(s, false, false);
        let strict = find(s, true, true);
        let rest = at_rest(s);
        if rest <= cap {
            out.check(Check::new(
                format!(
                    "{s}°, traction rows: the planned traction never exceeds the cap μ − margin in balanced mode (standing in the rest posture needs {})",
                    f(rest, 3)
                ),
                with.planned_mu.is_some_and(|m| m <= cap + 1e-6)
                    && with.slack <= 1e-6
                    && with.released_cycles == 0,
                format!(
                    "planned max {} vs cap {}, slack {}, hold released in {} of {} balanced cycles",
                    with.planned_mu.map_or("∞".into(), |m| f(m, 4)),
                    f(cap, 2),
                    f(with.slack, 4),
                    with.released_cycles,
                    with.balanced_cycles
                ),
            ));
            if let Some(without) = without.filter(|w| w.friction_limited_cycles > 0) {
                out.check(compare(
                    format!("{s}°: fewer friction-limited cycles with the rows than without"),
                    ("rows ", with.friction_limited_cycles as f64),
                    Less,
                    ("no rows ", without.friction_limited_cycles as f64),
                    (0, "cycles"),
                ));
                out.check(compare(
                    format!("{s}°: less slip (RMS) with the rows than without"),
                    ("rows ", 1e3 * with.slip_rms_m_s),
                    Less,
                    ("no rows ", 1e3 * without.slip_rms_m_s),
                    (2, "mm/s"),
                ));
            }
        } else {
            out.check(Check::new(
                format!(
                    "{s}°: standing in the rest posture needs more than the cap, the rows release their hold direction, and the robot stays up without running downhill"
                ),
                with.released_cycles > 0 && !with.fallen && with.uphill_m > 0.0,
                format!(
                    "needed standing at rest {} (at the largest lean {}) vs cap {}; hold released in {} of {} balanced cycles, uphill {} m, fallen {}",
                    f(rest, 3),
                    f(standing, 3),
                    f(cap, 2),
                    with.released_cycles,
                    with.balanced_cycles,
                    f(with.uphill_m, 3),
                    yn(with.fallen)
                ),
            ));
            if let Some(without) = without {
                out.check(Check::new(
                    format!("{s}°: the wheels slip no more with the released rows than without the rows (RMS, within 5 %)"),
                    with.slip_rms_m_s <= 1.05 * without.slip_rms_m_s,
                    format!(
                        "rows {} vs no rows {} mm/s; friction-limited cycles {} vs {}",
                        f(1e3 * with.slip_rms_m_s, 2),
                        f(1e3 * without.slip_rms_m_s, 2),
                        with.friction_limited_cycles,
                        without.friction_limited_cycles
                    ),
                ));
            }
            if let Some(strict) = strict {
                out.check(Check::new(
                    format!(
                        "{s}°, strict rows (no release): meeting the cap means running downhill"
                    ),
                    strict.uphill_m < -0.5,
                    format!(
                        "uphill {} m, fallen {}, slack {}",
                        f(strict.uphill_m, 3),
                        yn(strict.fallen),
                        f(strict.slack, 3)
                    ),
                ));
            }
        }
        if let Some(without) = without.filter(|_| accelerating > MU) {
            out.check(Check::new(
                format!(
                    "{s}°, no rows: accelerating needs more than the floor's μ at the largest lean ({}), and the wheels are friction-limited",
                    f(accelerating, 3)
                ),
                without.friction_limited_cycles > 0,
                format!(
                    "{} friction-limited cycles, slip RMS {} mm/s, travel {} m",
                    without.friction_limited_cycles,
                    f(1e3 * without.slip_rms_m_s, 1),
                    f(without.travel_m, 3)
                ),
            ));
        }
    }
}

fn detect_checks(out: &mut Section, runs: &[SlipWatch]) {
    for r in runs {
        if r.injected {
            let delay = r.delay_s();
            out.check(Check::new(
                format!(
                    "{}: injected slip flagged within the stated {STATED_DELAY_S} s of the wheels sliding, no fall",
                    r.label
                ),
                delay <= STATED_DELAY_S + 1e-9 && !r.fallen,
                format!(
                    "sliding > {SLIDING_M_S} m/s from {} s, flagged from {} s: delay {} s; fallen {}",
                    r.sliding_from_s.map_or("never".into(), |t| f(t, 2)),
                    r.flagged_from_s.map_or("never".into(), |t| f(t, 2)),
                    f(delay, 2),
                    yn(r.fallen)
                ),
            ));
        } else {
            out.check(Check::new(
                format!("{}: no false slip flag, no fall", r.label),
                r.false_flags == 0 && !r.fallen && r.max_score > 1e-3,
                format!(
                    "false flags {}, sliding cycles {}, largest score {} (> 0.001: the detector ran), fallen {}",
                    r.false_flags,
                    r.sliding_cycles,
                    f(r.max_score, 3),
                    yn(r.fallen)
                ),
            ));
        }
    }
}
