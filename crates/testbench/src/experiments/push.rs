//! V.3: pushes. Recovery maps over direction x impulse x strategy.
//!
//! The strategy is an axis of the grid ([`Strategy`]): the plant alone with
//! its posture held ([`Strategy::NoController`]), then the controller with
//! each `[supervisor] strategy` of `crates/supervisor` (issue 7). Adding a
//! strategy is one variant here, its [`Strategy::config_patch`] and an entry
//! of [`Strategy::ALL`].

use omnimpc_controller::Config;
use omnimpc_sim::{Push, SimSettings};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::report::{Cell, HeatMap, Series};
use super::run::{Outcome, closed_loop, course, f, grid, plant_only};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section, Template};

/// The text of the section.
fn text() -> Template {
    Template::parse(
        "push.md",
        include_str!("../../templates/experiments/push.md"),
    )
}

/// How the robot answers a push.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// No controller: the plant's servos hold the wheels at zero speed and the
    /// leg joints at the initial posture.
    NoController,
    /// The controller with the balanced MPC only (no tilt mode):
    /// `[supervisor] strategy = "balanced_only"`.
    BalancedOnly,
    /// The thesis's supervisor (seed III.4): separate QPs per mode, the impact
    /// time set by the supervisor's schedule: `strategy = "supervisor"`.
    Supervisor,
    /// The unified treatment (seed III.5), exhaustive over the impact sample:
    /// `strategy = "unified"` (the controller's default).
    Unified,
}

impl Strategy {
    /// The strategies of the grid, in report order.
    pub const ALL: [Strategy; 4] = [
        Strategy::NoController,
        Strategy::BalancedOnly,
        Strategy::Supervisor,
        Strategy::Unified,
    ];

    /// Name in case ids and tables.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::NoController => "no-controller",
            Strategy::BalancedOnly => "balanced-only",
            Strategy::Supervisor => "supervisor",
            Strategy::Unified => "unified",
        }
    }

    /// The controller configuration patch (TOML) selecting this strategy;
    /// `None` = run the plant without a controller.
    pub fn config_patch(self) -> Option<&'static str> {
        match self {
            Strategy::NoController => None,
            Strategy::BalancedOnly => Some("[supervisor]\nstrategy = \"balanced_only\"\n"),
            Strategy::Supervisor => Some("[supervisor]\nstrategy = \"supervisor\"\n"),
            Strategy::Unified => Some("[supervisor]\nstrategy = \"unified\"\n"),
        }
    }
}

/// One push case.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PushCase {
    /// Strategy.
    pub strategy: Strategy,
    /// Push direction in the ground frame, deg (0 = pushed forward, +x).
    pub direction_deg: f64,
    /// Force, N.
    pub force_n: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Height of the application point, m.
    pub height_m: f64,
    /// Push start, s.
    pub start_s: f64,
    /// Ramp time, s.
    pub ramp_s: f64,
    /// Run length, s.
    pub run_s: f64,
    /// Ground slope (uphill, pitch), deg.
    pub slope_deg: f64,
    /// Forward velocity reference from 0.5 s on, m/s.
    pub drive_m_s: f64,
    /// Trace every this many cycles (0 = none).
    pub trace_every: usize,
}

impl PushCase {
    /// A stand-still push of `force_n` for 0.15 s at 0.9 m, at 1 s, 4 s run.
    pub fn standing(strategy: Strategy, direction_deg: f64, force_n: f64) -> Self {
        Self {
            strategy,
            direction_deg,
            force_n,
            duration_s: 0.15,
            height_m: 0.9,
            start_s: 1.0,
            ramp_s: 0.0,
            run_s: 4.0,
            slope_deg: 0.0,
            drive_m_s: 0.0,
            trace_every: 0,
        }
    }

    /// The impulse, N s.
    pub fn impulse(&self) -> f64 {
        self.force_n * (self.duration_s - 0.5 * self.ramp_s)
    }
}

/// What a push case gives.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PushOut {
    /// The run.
    pub outcome: Outcome,
    /// Base displacement along the push direction, m (positive: moved with the push).
    pub along_push_m: f64,
}

/// Run a [`PushCase`].
pub fn run_push(params: &Value) -> Result<Value, ExpError> {
    let case: PushCase = serde_json::from_value(params.clone())?;
    let sim = SimSettings {
        slope_pitch_deg: case.slope_deg,
        pushes: vec![Push {
            force_n: case.force_n,
            duration_s: case.duration_s,
            height_m: case.height_m,
            direction_deg: case.direction_deg,
            start_s: case.start_s,
            ramp_s: case.ramp_s,
        }],
        ..SimSettings::default()
    };
    let trace = (case.trace_every > 0).then_some(case.trace_every);
    let outcome = match case.strategy.config_patch() {
        None => plant_only(sim, case.run_s, trace)?,
        Some(patch) => {
            let config = Config::from_toml_str(patch, "strategy patch")?;
            let legs = if case.drive_m_s != 0.0 {
                vec![(0.0, 0.0, 0.0, 0.0), (0.5, case.drive_m_s, 0.0, 0.0)]
            } else {
                vec![(0.0, 0.0, 0.0, 0.0)]
            };
            closed_loop(config, sim, course(&legs, case.run_s), trace)?
        }
    };
    let (s, c) = case.direction_deg.to_radians().sin_cos();
    let d = outcome.extra.displacement_m;
    Ok(serde_json::to_value(PushOut {
        along_push_m: d[0] * c + d[1] * s,
        outcome,
    })?)
}

fn directions(quick: bool) -> Vec<f64> {
    if quick {
        vec![0.0, 90.0, 180.0]
    } else {
        (0..8).map(|k| 45.0 * k as f64).collect()
    }
}

fn forces(quick: bool) -> Vec<f64> {
    grid(
        quick,
        vec![20.0, 50.0, 100.0],
        vec![20.0, 40.0, 60.0, 80.0, 100.0, 120.0],
    )
}

fn case_id(c: &PushCase) -> String {
    format!(
        "{}-dir{:03.0}-{:03.0}N",
        c.strategy.name(),
        c.direction_deg,
        c.force_n
    )
}

/// The strategies of the quick grid: the exhaustive unified search costs up
/// to 0.4 s of wall time per tilting cycle on the 2-core CI machine, so the
/// quick grid leaves it out.
pub fn quick_strategies() -> Vec<Strategy> {
    vec![
        Strategy::NoController,
        Strategy::BalancedOnly,
        Strategy::Supervisor,
    ]
}

fn cases(quick: bool) -> Vec<Case> {
    let mut v = Vec::new();
    let strategies = if quick {
        quick_strategies()
    } else {
        Strategy::ALL.to_vec()
    };
    for strategy in strategies {
        for &force in &forces(quick) {
            for &dir in &directions(quick) {
                let mut c = PushCase::standing(strategy, dir, force);
                if dir == 0.0 || dir == 180.0 {
                    c.trace_every = 2;
                }
                v.push(Case::new(case_id(&c), c));
            }
        }
    }
    v
}

/// The experiment.
pub fn experiment() -> Experiment {
    Experiment {
        name: "push-recovery",
        thesis: "V.3",
        title: "Pushes: recovery maps over direction, impulse and strategy",
        cases,
        run: run_push,
        summarise,
    }
}

/// Load push records.
pub fn load(records: &[Record]) -> Result<Vec<(PushCase, PushOut)>, ExpError> {
    records
        .iter()
        .map(|r| Ok((r.params::<PushCase>()?, r.get::<PushOut>()?)))
        .collect()
}

/// "max tilt X °": the largest max tilt of `outs` (0 if none), for a check's detail.
fn max_tilt_detail(outs: &[&PushOut]) -> String {
    let max = outs
        .iter()
        .map(|o| o.outcome.summary.max_tilt_deg)
        .fold(0.0, f64::max);
    format!("max tilt {} °", f(max, 2))
}

/// The records of a summary over the grid's directions and forces.
struct PushGrid<'a> {
    data: &'a [(PushCase, PushOut)],
    dirs: Vec<f64>,
    forces: Vec<f64>,
}

impl<'a> PushGrid<'a> {
    fn new(data: &'a [(PushCase, PushOut)], quick: bool) -> Self {
        Self {
            data,
            dirs: directions(quick),
            forces: forces(quick),
        }
    }

    fn find(&self, s: Strategy, d: f64, force: f64) -> Option<&'a (PushCase, PushOut)> {
        self.data
            .iter()
            .find(|(c, _)| c.strategy == s && c.direction_deg == d && c.force_n == force)
    }

    /// The outcomes of one strategy at one force, over the directions.
    fn at_force(&self, s: Strategy, force: f64) -> Vec<&'a PushOut> {
        self.dirs
            .iter()
            .filter_map(|&d| self.find(s, d, force).map(|x| &x.1))
            .collect()
    }

    /// The number of falls of one strategy over the grid.
    fn falls(&self, s: Strategy) -> usize {
        self.data
            .iter()
            .filter(|(c, o)| c.strategy == s && o.outcome.summary.fallen)
            .count()
    }
}

fn summarise(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let t = text();
    let data = load(records)?;
    let walls: Vec<(Strategy, f64)> = records
        .iter()
        .filter_map(|r| r.params::<PushCase>().ok().map(|c| (c.strategy, r.wall_s)))
        .collect();
    let g = PushGrid::new(&data, ctx.quick);
    let mut out = Section::default();
    out.para(t.get("intro")?);
    let mut table = Vec::new();
    for strategy in Strategy::ALL {
        recovery_map(ctx, &t, &mut out, &g, strategy)?;
        for &force in &g.forces {
            let here = g.at_force(strategy, force);
            if !here.is_empty() {
                table.push(impulse_row(strategy, force, &here));
            }
        }
    }
    out.para(t.get("impulse-intro")?);
    out.table(t.get("impulse-table")?, &table);
    tilt_plot(ctx, &t, &mut out, &g)?;
    trace_plot(ctx, &t, &mut out, &g)?;
    small_push_checks(&mut out, &g);
    let cmp: Vec<Vec<String>> = Strategy::ALL
        .into_iter()
        .filter_map(|strategy| comparison_row(&g, &walls, strategy))
        .collect();
    out.para(t.get("compare-intro")?);
    out.table(t.get("compare-table")?, &cmp);
    limit_checks(&mut out, &g);
    out.para(t.get("agrees")?);
    Ok(out)
}

/// The heat map of one strategy's max tilt over direction x impulse.
fn recovery_map(
    ctx: &Ctx,
    t: &Template,
    out: &mut Section,
    g: &PushGrid,
    strategy: Strategy,
) -> Result<(), ExpError> {
    let cells: Vec<Vec<Option<Cell>>> = g
        .forces
        .iter()
        .map(|&force| {
            g.dirs
                .iter()
                .map(|&d| {
                    g.find(strategy, d, force).map(|(_, o)| Cell {
                        value: o.outcome.summary.max_tilt_deg,
                        failed: o.outcome.summary.fallen,
                    })
                })
                .collect()
        })
        .collect();
    let labels = t.labels("figure-map", &[("strategy", strategy.name())])?;
    let map = HeatMap {
        cols: g.dirs.iter().map(|d| format!("{d:.0}°")).collect(),
        rows: g
            .forces
            .iter()
            .map(|&f| format!("{:.1} N s", f * 0.15))
            .collect(),
        cells,
        max_value: 12.0,
    };
    out.heat(ctx, labels, map);
    Ok(())
}

/// One strategy at one force, over the directions (`here`, not empty).
fn impulse_row(strategy: Strategy, force: f64, here: &[&PushOut]) -> Vec<String> {
    let n = here.len() as f64;
    let falls = here.iter().filter(|o| o.outcome.summary.fallen).count();
    let lifted = here
        .iter()
        .filter(|o| o.outcome.summary.wheels_lifted > 0)
        .count();
    let mean = |g: &dyn Fn(&PushOut) -> f64| here.iter().map(|o| g(o)).sum::<f64>() / n;
    let maxf =
        |g: &dyn Fn(&PushOut) -> f64| here.iter().map(|o| g(o)).fold(f64::NEG_INFINITY, f64::max);
    vec![
        strategy.name().into(),
        f(force * 0.15, 2),
        format!("{falls}/{}", here.len()),
        format!("{lifted}/{}", here.len()),
        f(mean(&|o| o.outcome.summary.max_tilt_deg), 2),
        f(mean(&|o| o.outcome.extra.two_wheel_time_s), 2),
        f(maxf(&|o| o.outcome.extra.impact_velocity_rad_s), 3),
        f(mean(&|o| o.outcome.summary.travel_m), 3),
        f(mean(&|o| o.along_push_m), 3),
        f(mean(&|o| o.outcome.extra.wheel_saturated_cycles as f64), 1),
        f(mean(&|o| o.outcome.extra.friction_limited_cycles as f64), 1),
        f(mean(&|o| o.outcome.extra.torque_limited_cycles as f64), 1),
        f(mean(&|o| o.outcome.summary.fault_cycles as f64), 1),
    ]
}

/// Max tilt against impulse, forward and backward pushes.
fn tilt_plot(ctx: &Ctx, t: &Template, out: &mut Section, g: &PushGrid) -> Result<(), ExpError> {
    let mut series = Vec::new();
    for strategy in Strategy::ALL {
        for d in [0.0, 180.0] {
            let pts: Vec<(f64, f64)> = g
                .forces
                .iter()
                .filter_map(|&force| {
                    g.find(strategy, d, force)
                        .map(|(_, o)| (force * 0.15, o.outcome.summary.max_tilt_deg.min(30.0)))
                })
                .collect();
            series.push(Series::markers(format!("{} {d:.0}°", strategy.name()), pts));
        }
    }
    out.lines(ctx, t.labels("figure-tilt", &[])?, series, true);
    Ok(())
}

/// A time series: the middle force of the grid, pushed forward.
fn trace_plot(ctx: &Ctx, t: &Template, out: &mut Section, g: &PushGrid) -> Result<(), ExpError> {
    let mid = g.forces[g.forces.len() / 2];
    let mut tseries = Vec::new();
    for strategy in Strategy::ALL {
        if let Some((_, o)) = g.find(strategy, 0.0, mid)
            && let Some(trace) = &o.outcome.trace
        {
            tseries.push(Series::line(
                format!("{} tilt (°)", strategy.name()),
                trace.points("tilt_deg"),
            ));
            tseries.push(Series::line(
                format!("{} x (cm)", strategy.name()),
                trace
                    .points("x_m")
                    .into_iter()
                    .map(|(a, b)| (a, 100.0 * b))
                    .collect(),
            ));
        }
    }
    if !tseries.is_empty() {
        let labels = t.labels(
            "figure-trace",
            &[("impulse", &format!("{:.1}", mid * 0.15))],
        )?;
        out.lines(ctx, labels, tseries, true);
    }
    Ok(())
}

/// No recovery when not needed: the smallest push lifts no wheel.
fn small_push_checks(out: &mut Section, g: &PushGrid) {
    let smallest = g.forces[0];
    let small = g.at_force(Strategy::BalancedOnly, smallest);
    out.check(Check::new(
        format!(
            "balanced-only, {:.1} N s: no wheel lifts in any direction (no recovery needed)",
            smallest * 0.15
        ),
        !small.is_empty() && small.iter().all(|o| o.outcome.summary.wheels_lifted == 0),
        max_tilt_detail(&small),
    ));
    for strategy in [Strategy::Supervisor, Strategy::Unified] {
        let small = g.at_force(strategy, smallest);
        if small.is_empty() {
            // Not in this grid (the quick grid leaves `unified` out).
            continue;
        }
        out.check(Check::new(
            format!(
                "{}, {:.1} N s: no wheel lifts and no failed cycle (no recovery when not needed)",
                strategy.name(),
                smallest * 0.15
            ),
            !small.is_empty()
                && small.iter().all(|o| {
                    o.outcome.summary.wheels_lifted == 0 && o.outcome.summary.fault_cycles == 0
                }),
            max_tilt_detail(&small),
        ));
    }
}

/// One strategy over the whole grid against balanced-only (reported, not
/// asserted: the supervisor is new); `None` if it is not in the grid.
fn comparison_row(
    g: &PushGrid,
    walls: &[(Strategy, f64)],
    strategy: Strategy,
) -> Option<Vec<String>> {
    let mine: Vec<&(PushCase, PushOut)> = g
        .data
        .iter()
        .filter(|(c, _)| c.strategy == strategy)
        .collect();
    if mine.is_empty() {
        return None;
    }
    let fell: Vec<String> = mine
        .iter()
        .filter(|(_, o)| o.outcome.summary.fallen)
        .map(|(c, _)| format!("{:.0}°/{:.1}", c.direction_deg, c.impulse()))
        .collect();
    let balanced_fell = |c: &PushCase| {
        g.find(Strategy::BalancedOnly, c.direction_deg, c.force_n)
            .map(|(_, b)| b.outcome.summary.fallen)
    };
    let recovered_where_balanced_fell = mine
        .iter()
        .filter(|(c, o)| !o.outcome.summary.fallen && balanced_fell(c) == Some(true))
        .count();
    let fell_where_balanced_did_not = mine
        .iter()
        .filter(|(c, o)| o.outcome.summary.fallen && balanced_fell(c) == Some(false))
        .count();
    let faults: u64 = mine
        .iter()
        .map(|(_, o)| o.outcome.summary.fault_cycles)
        .sum();
    let wall: Vec<f64> = walls
        .iter()
        .filter(|(s, _)| *s == strategy)
        .map(|w| w.1)
        .collect();
    let wall_max = wall.iter().copied().fold(0.0, f64::max);
    let wall_mean = wall.iter().sum::<f64>() / wall.len().max(1) as f64;
    Some(vec![
        strategy.name().to_string(),
        format!("{}/{}", fell.len(), mine.len()),
        recovered_where_balanced_fell.to_string(),
        fell_where_balanced_did_not.to_string(),
        faults.to_string(),
        format!("{} / {}", f(wall_mean, 1), f(wall_max, 1)),
        fell.join(", "),
    ])
}

/// The controller with a tilt mode (`supervisor`, and `unified`, the
/// default, where the grid runs it) does not make things worse than no
/// controller, and the grid reaches the physical limit. The balanced MPC
/// alone is not held to it: on a push that tips the robot it keeps driving
/// for a three-wheel CoP it cannot reach (its rows' slack grows) and may tip
/// it further than doing nothing would, which is the thesis's case for a
/// tilt mode; its count is in the checks' figures.
fn limit_checks(out: &mut Section, g: &PushGrid) {
    let (fn_, fb) = (
        g.falls(Strategy::NoController),
        g.falls(Strategy::BalancedOnly),
    );
    for strategy in [Strategy::Supervisor, Strategy::Unified] {
        if !g.data.iter().any(|(c, _)| c.strategy == strategy) {
            continue;
        }
        let fs = g.falls(strategy);
        out.check(Check::new(
            format!(
                "{} falls in no more cases than no controller",
                strategy.name()
            ),
            fs <= fn_,
            format!("{fs} vs {fn_} falls (balanced-only, no tilt mode: {fb})"),
        ));
    }
    let largest = g.forces[g.forces.len() - 1];
    let big_falls = g
        .at_force(Strategy::NoController, largest)
        .iter()
        .filter(|o| o.outcome.summary.fallen)
        .count();
    out.check(Check::new(
        format!(
            "the grid reaches the physical limit: no controller falls somewhere at {:.1} N s",
            largest * 0.15
        ),
        big_falls > 0,
        format!("{big_falls} of {} directions", g.dirs.len()),
    ));
}
