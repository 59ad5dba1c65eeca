//! V.4 (d): the slow push that the observer takes for a slope: a slow base
//! rotation injected into the IMU frames, and physical ramped pushes. The
//! text is in `templates/experiments/slow_push.md`.

use omnimpc_controller::{Config, Controller};
use omnimpc_sim::SimSettings;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::push::{PushCase, PushOut, Strategy, run_push};
use super::report::Series;
use super::run::{Outcome, closed_loop_custom, course, f, grid, yn};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "slow-push",
        thesis: "V.4 (d)",
        title: "The slow push mistaken for a slope (the observer's failure mode)",
        cases: slow_cases,
        run: run_slow,
        summarise: slow_summary,
    }
}

/// The text of the section.
fn text() -> Template {
    Template::parse(
        "slow_push.md",
        include_str!("../../templates/experiments/slow_push.md"),
    )
}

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

/// The slope filter's defaults: `(time constant s, freeze rate rad/s)`.
fn slope_filter() -> (f64, f64) {
    let defaults = Config::default().observer;
    (
        defaults.slope_time_constant_s,
        defaults.slope_freeze_rate_rad_s,
    )
}

/// The slow-push records, injected by rate, then physical by ramp time.
fn load(records: &[Record]) -> Result<Vec<(SlowCase, SlowOut)>, ExpError> {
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
    Ok(cases)
}

/// What the injected cases give beyond their table rows.
#[derive(Default)]
struct Injected {
    rows: Vec<Vec<String>>,
    /// `(log10 rate, absorbed share)`, measured and by the closed form.
    measured: Vec<(f64, f64)>,
    expected: Vec<(f64, f64)>,
    /// The slowest rate absorbed less than half.
    threshold: Option<f64>,
    /// The effective slope time constants below the freeze rate, s.
    taus: Vec<f64>,
}

fn slow_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let (tau, freeze) = slope_filter();
    let mut out = Section::default();
    out.para(&t.fill(
        "intro",
        &[
            ("angle", &format!("{SLOW_ANGLE}")),
            ("angle_deg", &format!("{:.1}", SLOW_ANGLE.to_degrees())),
            ("tau", &format!("{tau}")),
            ("freeze", &format!("{freeze}")),
        ],
    )?);
    let cases = load(records)?;
    let mut inj = Injected::default();
    let mut prow = Vec::new();
    for (c, o) in &cases {
        match c {
            SlowCase::Injected {
                rate_rad_s,
                angle_rad,
                ..
            } => injected(&mut out, &mut inj, (*rate_rad_s, *angle_rad), o),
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
    out.table(t.get("table")?, &inj.rows);
    findings(&t, &mut out, &inj, &cases, tau)?;
    let labels = t.labels("figure-absorbed", &[])?;
    let series = vec![
        Series::markers("measured", inj.measured),
        Series::reference("closed form", inj.expected),
    ];
    out.lines(ctx, labels, series, true);
    out.para(t.get("physical-intro")?);
    out.table(t.get("physical-table")?, &prow);
    out.para(t.get("agrees")?);
    Ok(out)
}

/// The row, figures and checks of one injected case (`rate`, `angle`).
fn injected(out: &mut Section, inj: &mut Injected, (rate, angle): (f64, f64), o: &SlowOut) {
    let (tau, freeze) = slope_filter();
    let absorbed = 1.0 - o.reported_tilt_at_ramp_end_rad / angle;
    let exp = 1.0 - expected_reported_tilt(rate, angle, tau, freeze) / angle;
    inj.measured.push((rate.log10(), absorbed));
    inj.expected.push((rate.log10(), exp));
    // The slope low-pass's lag of a ramp is rate * tau once the
    // ramp lasts a few tau: the measured effective tau.
    if rate < freeze {
        inj.taus.push(o.tilt_lean_at_ramp_end_rad / rate);
    }
    if absorbed < 0.5 && inj.threshold.is_none() {
        inj.threshold = Some(rate);
    }
    inj.rows.push(vec![
        f(rate, 3),
        f(angle / rate, 1),
        f(o.tilt_lean_at_ramp_end_rad.to_degrees(), 3),
        f(o.reported_tilt_at_ramp_end_rad.to_degrees(), 2),
        f(o.reported_slope_at_ramp_end_rad.to_degrees(), 2),
        f(absorbed, 2),
        f(exp, 2),
        f(o.reported_slope_at_end_rad.to_degrees(), 2),
        f(o.outcome.summary.min_cop_margin_m, 4),
        f(o.outcome.summary.travel_m, 3),
    ]);
    if rate <= 0.002 {
        out.check(Check::new(
            format!("injected {rate} rad/s (slow): most of the tilt is taken for slope"),
            absorbed > 0.5,
            format!("absorbed {} (closed form {})", f(absorbed, 2), f(exp, 2)),
        ));
    }
    if rate > freeze {
        out.check(Check::new(
            format!("injected {rate} rad/s (fast): reported as tilt (absorbed < 0.2)"),
            absorbed < 0.2,
            format!("absorbed {} (closed form {})", f(absorbed, 2), f(exp, 2)),
        ));
    }
}

/// The threshold, the comparison with the closed form, and the cases where
/// the phantom tilt moved the base.
fn findings(
    t: &Template,
    out: &mut Section,
    inj: &Injected,
    cases: &[(SlowCase, SlowOut)],
    tau: f64,
) -> Result<(), ExpError> {
    let (threshold, threshold_deg) = match inj.threshold {
        Some(r) => (f(r, 3), format!("{:.2}°/s", r.to_degrees())),
        None => ("-".into(), t.get("threshold-none")?.to_string()),
    };
    out.para(&t.fill(
        "threshold",
        &[("threshold", &threshold), ("threshold_deg", &threshold_deg)],
    )?);
    if !inj.taus.is_empty() {
        let lo = inj.taus.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = inj.taus.iter().copied().fold(0.0, f64::max);
        let fragment = if lo >= 0.75 * tau && hi <= 1.1 * tau {
            "closed-form-agrees"
        } else {
            "closed-form-differs"
        };
        out.para(&t.fill(
            fragment,
            &[
                ("lo", &f(lo, 2)),
                ("hi", &f(hi, 2)),
                ("tau", &format!("{tau}")),
            ],
        )?);
    }
    let far: Vec<String> = cases
        .iter()
        .filter_map(|(c, o)| match c {
            SlowCase::Injected { rate_rad_s, .. } if o.outcome.summary.travel_m > 0.5 => {
                Some(format!(
                    "{} rad/s: {} m",
                    f(*rate_rad_s, 3),
                    f(o.outcome.summary.travel_m, 2)
                ))
            }
            _ => None,
        })
        .collect();
    if !far.is_empty() {
        out.para(&t.fill("far", &[("cases", &far.join(", "))])?);
    }
    Ok(())
}
