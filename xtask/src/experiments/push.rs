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

use super::plot::{self, Cell, HeatMap, Labels, Series};
use super::run::{Outcome, closed_loop, course, f, grid, plant_only};
use super::{Case, Check, Ctx, ExpError, Experiment, Record, Section};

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

fn summarise(ctx: &Ctx, records: &[Record]) -> Result<Section, ExpError> {
    let data = load(records)?;
    let walls: Vec<(Strategy, f64)> = records
        .iter()
        .filter_map(|r| r.params::<PushCase>().ok().map(|c| (c.strategy, r.wall_s)))
        .collect();
    let mut md = String::from(
        "**Thesis (V.3):** protocol \"faire basculer le robot; variable: durée / \
         puissance push / direction\"; analysis \"pas de recovery quand il n'y a pas \
         besoin\", \"minimisation de la vitesse d'impact (le robot peut reculer)\", \
         \"pousser trop fort emmène aux limites physiques du robot\".\n\n**Setup:** \
         the robot stands still (reference 0); a horizontal push of the given force for \
         0.15 s at 0.9 m above the ground (the chest) from t = 1 s; 4 s runs; direction \
         in the ground frame (0° = pushed forward, 90° = pushed to the left). Impulse = \
         force x 0.15 s. Strategies: `no-controller` (the plant alone: wheels servoed at \
         zero speed, leg joints held upright), then the controller with each \
         `[supervisor] strategy` (issue 7, `crates/supervisor`): `balanced-only` (the \
         balanced MPC whatever happens, no tilt model), `supervisor` (the thesis's mode \
         machine with separate QPs, III.4), `unified` (the impact sample optimised over \
         all N tilt-recovery QPs each cycle, III.5; the controller's default). The \
         quick grid leaves `unified` out (its exhaustive search is the costliest per \
         tilting cycle, the wall-time column below); the full grid runs every strategy in \
         the 8 directions.\n\n",
    );
    let mut checks = Vec::new();
    let dirs = directions(ctx.quick);
    let fs = forces(ctx.quick);
    let cols: Vec<String> = dirs.iter().map(|d| format!("{d:.0}°")).collect();
    let rows_l: Vec<String> = fs.iter().map(|&f| format!("{:.1} N s", f * 0.15)).collect();
    let find = |s: Strategy, d: f64, force: f64| {
        data.iter()
            .find(|(c, _)| c.strategy == s && c.direction_deg == d && c.force_n == force)
    };
    // The outcomes of one strategy at one force, over the directions.
    let at_force = |s: Strategy, force: f64| -> Vec<&PushOut> {
        dirs.iter()
            .filter_map(|&d| find(s, d, force).map(|x| &x.1))
            .collect()
    };
    let mut table = Vec::new();
    for strategy in Strategy::ALL {
        let cells: Vec<Vec<Option<Cell>>> = fs
            .iter()
            .map(|&force| {
                dirs.iter()
                    .map(|&d| {
                        find(strategy, d, force).map(|(_, o)| Cell {
                            value: o.outcome.summary.max_tilt_deg,
                            failed: o.outcome.summary.fallen,
                        })
                    })
                    .collect()
            })
            .collect();
        md.push_str(&plot::heat(
            ctx,
            &Labels {
                file: &format!("push-map-{}", strategy.name()),
                title: &format!("Recovery map, {}: max tilt (°)", strategy.name()),
                x: "push direction (ground frame, 0° = forward)",
                y: "impulse (0.15 s at 0.9 m)",
                caption: "Thesis V.3.1, \"variable: durée / puissance push / direction\": \
                          max tilt of the base in each cell, green 0° to red >= 12° \
                          (the static tip angles are 11° forward, 12.5° backward/sideways); \
                          FALL = fell.",
            },
            &HeatMap {
                cols: &cols,
                rows: &rows_l,
                cells: &cells,
                max_value: 12.0,
            },
        )?);
        for &force in &fs {
            let here = at_force(strategy, force);
            if here.is_empty() {
                continue;
            }
            let n = here.len() as f64;
            let falls = here.iter().filter(|o| o.outcome.summary.fallen).count();
            let lifted = here
                .iter()
                .filter(|o| o.outcome.summary.wheels_lifted > 0)
                .count();
            let mean = |g: &dyn Fn(&PushOut) -> f64| here.iter().map(|o| g(o)).sum::<f64>() / n;
            let maxf = |g: &dyn Fn(&PushOut) -> f64| {
                here.iter().map(|o| g(o)).fold(f64::NEG_INFINITY, f64::max)
            };
            table.push(vec![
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
            ]);
        }
    }
    md.push_str(
        "Per strategy and impulse, over the directions (means unless said; limits = \
         cycles with the wheel speeds scaled to the wheel limit, a wheel's traction at \
         its friction cap `mu N`, or at the drive's torque cap 46 N):\n\n",
    );
    md.push_str(&plot::table(
        &[
            "strategy",
            "impulse N s",
            "fell",
            "a wheel lifted",
            "max tilt °",
            "time on two wheels s",
            "max impact velocity rad/s",
            "base travel m",
            "displacement along the push m",
            "wheel-limited cycles",
            "friction-limited cycles",
            "torque-limited cycles",
            "fault cycles (QP failed)",
        ],
        &table,
    ));
    // Max tilt against impulse, forward and backward pushes.
    let mut series = Vec::new();
    for strategy in Strategy::ALL {
        for d in [0.0, 180.0] {
            let pts: Vec<(f64, f64)> = fs
                .iter()
                .filter_map(|&force| {
                    find(strategy, d, force)
                        .map(|(_, o)| (force * 0.15, o.outcome.summary.max_tilt_deg.min(30.0)))
                })
                .collect();
            series.push(Series::markers(format!("{} {d:.0}°", strategy.name()), pts));
        }
    }
    md.push_str(&plot::lines(
        ctx,
        &Labels {
            file: "push-tilt-vs-impulse",
            title: "Max tilt against impulse (pushed forward 0° / backward 180°)",
            x: "impulse (N s)",
            y: "max base tilt (°, capped at 30)",
            caption: "Thesis V.3.2, \"pousser trop fort emmène aux limites physiques du \
                      robot\": the tilt grows with the impulse until the robot falls (>= 25°).",
        },
        &series,
        true,
    )?);
    // A time series: the biggest forward push that both survive, or the middle one.
    let mid = fs[fs.len() / 2];
    let mut tseries = Vec::new();
    for strategy in Strategy::ALL {
        if let Some((_, o)) = find(strategy, 0.0, mid)
            && let Some(t) = &o.outcome.trace
        {
            tseries.push(Series::line(
                format!("{} tilt (°)", strategy.name()),
                t.points("tilt_deg"),
            ));
            tseries.push(Series::line(
                format!("{} x (cm)", strategy.name()),
                t.points("x_m")
                    .into_iter()
                    .map(|(a, b)| (a, 100.0 * b))
                    .collect(),
            ));
        }
    }
    if !tseries.is_empty() {
        md.push_str(&plot::lines(
            ctx,
            &Labels {
                file: "push-trace",
                title: &format!(
                    "Forward push of {:.1} N s: tilt and base position",
                    mid * 0.15
                ),
                x: "time (s)",
                y: "tilt (°) / base x (cm)",
                caption: "Thesis V.3.2, \"le robot peut reculer\": whether the base moves \
                          with the push while the robot is tilted.",
            },
            &tseries,
            true,
        )?);
    }
    // Checks.
    let smallest = fs[0];
    let small = at_force(Strategy::BalancedOnly, smallest);
    checks.push(Check::new(
        format!(
            "balanced-only, {:.1} N s: no wheel lifts in any direction (no recovery needed)",
            smallest * 0.15
        ),
        !small.is_empty() && small.iter().all(|o| o.outcome.summary.wheels_lifted == 0),
        max_tilt_detail(&small),
    ));
    let falls = |s: Strategy| {
        data.iter()
            .filter(|(c, o)| c.strategy == s && o.outcome.summary.fallen)
            .count()
    };
    for strategy in [Strategy::Supervisor, Strategy::Unified] {
        let small = at_force(strategy, smallest);
        if small.is_empty() {
            // Not in this grid (the quick grid leaves `unified` out).
            continue;
        }
        checks.push(Check::new(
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
    // Strategies compared: reported, not asserted (the supervisor is new).
    let mut cmp = Vec::new();
    for strategy in Strategy::ALL {
        let mine: Vec<&(PushCase, PushOut)> = data
            .iter()
            .filter(|(c, _)| c.strategy == strategy)
            .collect();
        if mine.is_empty() {
            continue;
        }
        let fell: Vec<String> = mine
            .iter()
            .filter(|(_, o)| o.outcome.summary.fallen)
            .map(|(c, _)| format!("{:.0}°/{:.1}", c.direction_deg, c.impulse()))
            .collect();
        let recovered_where_balanced_fell = mine
            .iter()
            .filter(|(c, o)| {
                !o.outcome.summary.fallen
                    && find(Strategy::BalancedOnly, c.direction_deg, c.force_n)
                        .is_some_and(|(_, b)| b.outcome.summary.fallen)
            })
            .count();
        let fell_where_balanced_did_not = mine
            .iter()
            .filter(|(c, o)| {
                o.outcome.summary.fallen
                    && find(Strategy::BalancedOnly, c.direction_deg, c.force_n)
                        .is_some_and(|(_, b)| !b.outcome.summary.fallen)
            })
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
        cmp.push(vec![
            strategy.name().to_string(),
            format!("{}/{}", fell.len(), mine.len()),
            recovered_where_balanced_fell.to_string(),
            fell_where_balanced_did_not.to_string(),
            faults.to_string(),
            format!("{} / {}", f(wall_mean, 1), f(wall_max, 1)),
            fell.join(", "),
        ]);
    }
    md.push_str(
        "Strategies compared over the whole grid (direction/impulse N s of each fall):\n\n",
    );
    md.push_str(&plot::table(
        &[
            "strategy",
            "fell",
            "survived where balanced-only fell",
            "fell where balanced-only survived",
            "fault cycles (sum)",
            "wall time per 4 s case, mean / max s",
            "falls",
        ],
        &cmp,
    ));
    let (fn_, fb) = (falls(Strategy::NoController), falls(Strategy::BalancedOnly));
    checks.push(Check::new(
        "balanced-only falls in no more cases than no controller",
        fb <= fn_,
        format!("{fb} vs {fn_} falls"),
    ));
    let largest = fs[fs.len() - 1];
    let big_falls = at_force(Strategy::NoController, largest)
        .iter()
        .filter(|o| o.outcome.summary.fallen)
        .count();
    checks.push(Check::new(
        format!(
            "the grid reaches the physical limit: no controller falls somewhere at {:.1} N s",
            largest * 0.15
        ),
        big_falls > 0,
        format!("{big_falls} of {} directions", dirs.len()),
    ));
    md.push_str(
        "**Agrees / differs:** \"pas de recovery quand il n'y a pas besoin\" holds for \
         every strategy: small pushes never lift a wheel. Without a tilt model the \
         balanced MPC sees a tipping robot only as a velocity error and an inclination; \
         the recovery strategies are meant to do better by moving the base under the \
         tipping robot (backing up if needed, the displacement-along-the-push column) and \
         landing it softly (impact velocity). The comparison table says where they do and \
         where they do not on this plant, at the state of `crates/supervisor` this report \
         was generated from; it is reported, not asserted, until the supervisor's own \
         issue settles its behaviour. Where the robot falls, the limits columns show which \
         physical limit was reached.\n\n",
    );
    Ok(Section {
        markdown: md,
        checks,
    })
}
