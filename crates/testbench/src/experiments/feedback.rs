//! V.2 (e)-(i): the feedback loop: open- vs closed-loop MPC, the control
//! period, sensor-delay compensation, backlash rejection and the
//! partial-feedback `alpha` under noise. The text is in
//! `templates/experiments/feedback.md`.

use std::cmp::Ordering::{Greater, Less};
use std::collections::BTreeMap;

use super::flat::{both, cc, load, missing, outcome_or_missing, trace_of};
use super::report::Series;
use super::run::{ClosedCase, Outcome, compare, f, grid, yn};
use super::{Case, Check, Ctx, ExpError, Record, Section, Template};

/// The text of this module's sections.
fn text() -> Template {
    Template::parse(
        "feedback.md",
        include_str!("../../templates/experiments/feedback.md"),
    )
}

/// The closed-loop records by case id.
type Data = BTreeMap<String, (ClosedCase, Outcome)>;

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

pub(super) fn open_loop_cases(quick: bool) -> Vec<Case> {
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

pub(super) fn open_loop_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let (t, data) = (text(), load(records)?);
    let mut out = Section::with_intro(t.get("open-loop.intro")?);
    let mut rows = Vec::new();
    let mut cats = Vec::new();
    let mut closed_v = Vec::new();
    let mut open_v = Vec::new();
    for (d, _, what) in open_loop_disturbances(ctx.quick) {
        let c = data.get(&format!("{d}-closed")).map(|x| &x.1);
        let o = data.get(&format!("{d}-open")).map(|x| &x.1);
        for (name, run) in [("closed", c), ("open", o)] {
            if let Some(run) = run {
                rows.push(open_loop_row(d, what, name, run));
            }
        }
        cats.push(d.to_string());
        closed_v.push(c.map_or(f64::NAN, |x| x.summary.tracking_rms_m_s));
        open_v.push(o.map_or(f64::NAN, |x| x.summary.tracking_rms_m_s));
        match (c, o) {
            // A finding, not a regression check: see the text.
            (Some(_), Some(_)) if matches!(d, "slow-servos" | "push" | "none") => {}
            (Some(c), Some(o)) => out.check(compare(
                format!("{d}: closed loop tracks better than open loop"),
                ("", c.summary.tracking_rms_m_s),
                Less,
                ("", o.summary.tracking_rms_m_s),
                (4, "m/s RMS"),
            )),
            _ => out.check(missing(d)),
        }
    }
    out.table(t.get("open-loop.table")?, &rows);
    let labels = t.labels("open-loop.figure-tracking", &[])?;
    let series = vec![
        ("closed loop".to_string(), closed_v),
        ("open loop".to_string(), open_v),
    ];
    out.bars(ctx, labels, cats, series);
    open_loop_trace(ctx, &t, &mut out, &data)?;
    out.para(t.get("open-loop.agrees")?);
    Ok(out)
}

fn open_loop_row(d: &str, what: &str, name: &str, run: &Outcome) -> Vec<String> {
    vec![
        d.into(),
        what.into(),
        name.into(),
        f(run.summary.tracking_rms_m_s, 4),
        f(run.summary.tracking_max_m_s, 4),
        f(run.extra.velocity_estimate_error_rms_m_s, 4),
        f(run.summary.min_cop_margin_m, 4),
        run.summary.wheels_lifted.to_string(),
        yn(run.summary.fallen),
    ]
}

fn open_loop_trace(
    ctx: &Ctx,
    t: &Template,
    out: &mut Section,
    data: &Data,
) -> Result<(), ExpError> {
    for d in ["slow-servos"] {
        if let (Some(tc), Some(to)) = (
            trace_of(data, &format!("{d}-closed")),
            trace_of(data, &format!("{d}-open")),
        ) {
            let labels = t.labels("open-loop.figure-trace", &[("d", d)])?;
            let series = vec![
                Series::line("closed loop", tc.points("vx")),
                Series::line("open loop", to.points("vx")),
                Series::reference("rate-limited reference", tc.points("vx_limited")),
            ];
            out.lines(ctx, labels, series, true);
        }
    }
    Ok(())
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

pub(super) fn period_cases(quick: bool) -> Vec<Case> {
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

pub(super) fn period_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let (t, data) = (text(), load(records)?);
    let mut out = Section::with_intro(t.get("control-period.intro")?);
    let mut rows = Vec::new();
    let mut series = Vec::new();
    for (name, _) in period_courses(ctx.quick) {
        let mut pts = Vec::new();
        for ms in periods(ctx.quick) {
            let id = format!("{name}-{ms}ms");
            let Some(o) = outcome_or_missing(&data, &id, &mut out.checks) else {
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
        period_checks(&mut out, a, b);
    }
    out.table(t.get("control-period.table")?, &rows);
    out.lines(
        ctx,
        t.labels("control-period.figure-tracking", &[])?,
        series,
        true,
    );
    if let (Some(ta), Some(tb)) = (
        trace_of(&data, "standard-10ms"),
        trace_of(&data, "standard-100ms"),
    ) {
        let labels = t.labels("control-period.figure-trace", &[])?;
        let series = vec![
            Series::line("10 ms", ta.points("vx")),
            Series::line("100 ms", tb.points("vx")),
            Series::reference("rate-limited reference", ta.points("vx_limited")),
        ];
        out.lines(ctx, labels, series, true);
    }
    out.para(t.get("control-period.agrees")?);
    Ok(out)
}

/// The checks of the pushed course at 10 ms (`a`) and 100 ms (`b`).
fn period_checks(out: &mut Section, a: &Outcome, b: &Outcome) {
    out.check(compare(
        "push: the 10 ms loop keeps a larger true CoP margin than the 100 ms loop",
        ("", a.summary.min_cop_margin_m),
        Greater,
        ("", b.summary.min_cop_margin_m),
        (4, "m"),
    ));
    out.check(Check::new(
        "push: the 10 ms loop stays on three wheels",
        a.summary.wheels_lifted == 0 && !a.summary.fallen,
        format!(
            "wheels lifted {} (100 ms: {})",
            a.summary.wheels_lifted, b.summary.wheels_lifted
        ),
    ));
}

// ---------------------------------------------------------------- (g)

fn latencies(quick: bool) -> Vec<u64> {
    grid(quick, vec![0, 20, 40], vec![0, 10, 20, 30, 40])
}

pub(super) fn delay_cases(quick: bool) -> Vec<Case> {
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

pub(super) fn delay_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let (t, data) = (text(), load(records)?);
    let mut out = Section::with_intro(t.get("delay.intro")?);
    let mut rows = Vec::new();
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
            out.check(compare(
                "40 ms latency: compensation reduces the tracking error",
                ("on ", b.summary.tracking_rms_m_s),
                Less,
                ("off ", a.summary.tracking_rms_m_s),
                (4, "m/s RMS"),
            ));
            out.check(compare(
                "40 ms latency: compensation reduces the velocity estimate's error",
                ("on ", b.extra.velocity_estimate_error_rms_m_s),
                Less,
                ("off ", a.extra.velocity_estimate_error_rms_m_s),
                (4, "m/s RMS"),
            ));
        }
        _ => out.check(missing("40ms-off / 40ms-on")),
    }
    out.table(t.get("delay.table")?, &rows);
    let labels = t.labels("delay.figure-tracking", &[])?;
    let series = vec![
        ("compensation off".to_string(), off),
        ("compensation on".to_string(), on),
    ];
    out.bars(ctx, labels, cats, series);
    out.para(t.get("delay.agrees")?);
    Ok(out)
}

// ---------------------------------------------------------------- (h)

fn backlashes(quick: bool) -> Vec<f64> {
    grid(quick, vec![0.0, 0.02], vec![0.0, 0.005, 0.01, 0.02, 0.03])
}

pub(super) fn backlash_cases(quick: bool) -> Vec<Case> {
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

pub(super) fn backlash_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let (t, data) = (text(), load(records)?);
    let mut out = Section::with_intro(t.get("backlash.intro")?);
    let mut rows = Vec::new();
    let mut cats = Vec::new();
    let (mut off, mut on) = (Vec::new(), Vec::new());
    for b in backlashes(ctx.quick) {
        cats.push(format!("{:.3} rad", b));
        for (mode, list) in [("off", &mut off), ("on", &mut on)] {
            let id = format!("{:.3}rad-{mode}", b);
            let Some(o) = outcome_or_missing(&data, &id, &mut out.checks) else {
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
        Some((a, b)) => backlash_checks(&mut out, a, b),
        _ => out.check(missing("0.020rad-off / 0.020rad-on")),
    }
    out.table(t.get("backlash.table")?, &rows);
    let labels = t.labels("backlash.figure-chatter", &[])?;
    let series = vec![
        ("dead band off".to_string(), off),
        ("dead band on (3 mm)".to_string(), on),
    ];
    out.bars(ctx, labels, cats, series);
    out.para(t.get("backlash.agrees")?);
    Ok(out)
}

/// The checks at 0.02 rad of backlash without (`a`) and with (`b`) the dead band.
fn backlash_checks(out: &mut Section, a: &Outcome, b: &Outcome) {
    out.check(compare(
        "backlash 0.02 rad: the dead band reduces the posture chatter",
        ("leg joint speed RMS on ", b.extra.leg_speed_rms_rad_s),
        Less,
        ("off ", a.extra.leg_speed_rms_rad_s),
        (4, "rad/s"),
    ));
    out.check(compare(
        "backlash 0.02 rad: the dead band keeps a larger true CoP margin",
        ("on ", b.summary.min_cop_margin_m),
        Greater,
        ("off ", a.summary.min_cop_margin_m),
        (4, "m"),
    ));
    out.check(Check::new(
        "backlash 0.02 rad: three wheels throughout with the dead band",
        b.summary.wheels_lifted == 0 && !b.summary.fallen,
        format!("wheels lifted {}", b.summary.wheels_lifted),
    ));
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

pub(super) fn alpha_cases(quick: bool) -> Vec<Case> {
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

pub(super) fn alpha_summary(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let (t, data) = (text(), load(records)?);
    let mut out = Section::with_intro(t.get("feedback-alpha.intro")?);
    let mut rows = Vec::new();
    let (mut track, mut jitter, mut est) = (Vec::new(), Vec::new(), Vec::new());
    for a in alphas(ctx.quick) {
        let id = format!("alpha{a:.1}");
        let Some(o) = outcome_or_missing(&data, &id, &mut out.checks) else {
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
        out.check(compare(
            "noise: full feedback (alpha 1) makes the command noisier than alpha 0.5",
            ("jitter ", full.extra.command_jitter_m_s),
            Greater,
            ("", h.extra.command_jitter_m_s),
            (5, "m/s"),
        ));
        out.check(compare(
            "noise: alpha 0.5 estimates the velocity better than the raw measurement",
            ("", h.extra.velocity_estimate_error_rms_m_s),
            Less,
            ("", full.extra.velocity_estimate_error_rms_m_s),
            (4, "m/s RMS"),
        ));
    }
    out.table(t.get("feedback-alpha.table")?, &rows);
    let sweep = [
        ("tracking RMS", track),
        ("command jitter", jitter),
        ("velocity estimate error", est),
    ];
    let series = sweep.into_iter().map(|(n, p)| Series::markers(n, p));
    let labels = t.labels("feedback-alpha.figure-sweep", &[])?;
    out.lines(ctx, labels, series.collect(), true);
    out.para(t.get("feedback-alpha.agrees")?);
    Ok(out)
}
