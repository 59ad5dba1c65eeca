//! Issue 19's push sweep: pushes at 0.9 m from 8 directions, over a ladder of
//! impulses and push durations, with every recovery strategy (and none), on
//! each plant of [`sweep_variants`]; and its table: the largest recovered
//! impulse per plant, duration, direction and strategy next to the physical
//! limit ([`omnimpc_model::RecoveryLimit`] of the variant's robot), and the
//! cells where the default strategy fails but `balanced_only` recovers.
//!
//! Every case is one [`run_push`] on a fresh plant, deterministic on its own,
//! so the grid shards like the experiments ([`crate::experiments::in_shard`],
//! case records merged with [`crate::experiments::merge_records`]); `cargo
//! xtask push --sweep` is the command line.

use std::collections::BTreeMap;

use omnimpc_controller::Config;
use omnimpc_model::{RecoveryLimit, RecoveryLimitSettings, RobotDescription, RobotModel};
use omnimpc_supervisor::RecoveryStrategy;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::experiments::{Case, Ctx, ExpError, Experiment, Job, Record, Section, in_shard};
use crate::plant_variant::{NamedVariant, PlantVariant, select_variants, sweep_variants};
use crate::push::{PushRun, PushSummary, run_push};

/// The experiment name of the sweep's records (`raw/push_sweep/<case>.json`).
pub const EXPERIMENT: &str = "push_sweep";

/// The strategies of the sweep, in table order (`none`: no controller).
pub const STRATEGIES: [&str; 4] = ["none", "balanced_only", "supervisor", "unified"];

/// What the sweep runs: the product of its lists.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepGrid {
    /// Plant names ([`sweep_variants`]).
    pub variants: Vec<String>,
    /// Push directions, degrees (0 = forward, 90 = left).
    pub directions_deg: Vec<f64>,
    /// Impulses `F t`, N·s, ascending.
    pub impulses_n_s: Vec<f64>,
    /// Push durations, s.
    pub durations_s: Vec<f64>,
    /// Strategy names ([`STRATEGIES`]).
    pub strategies: Vec<String>,
}

fn eight_directions() -> Vec<f64> {
    (0..8).map(|k| 45.0 * k as f64).collect()
}

impl SweepGrid {
    /// Issue 19's grid: every variant, 8 directions, 3 to 24 N·s in steps of
    /// 1.5, pushes of 0.1 and 0.2 s, the four strategies.
    pub fn full() -> Self {
        Self {
            variants: sweep_variants()
                .iter()
                .map(|v| v.name.to_string())
                .collect(),
            directions_deg: eight_directions(),
            impulses_n_s: (0..15).map(|k| 3.0 + 1.5 * k as f64).collect(),
            durations_s: vec![0.1, 0.2],
            strategies: STRATEGIES.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// The quick grid: nominal, `torque-6` and `mu-0.5`, 8 directions,
    /// 8 / 12 / 16 N·s, 0.15 s (under two minutes on two cores in release).
    pub fn quick() -> Self {
        Self {
            variants: ["nominal", "torque-6", "mu-0.5"].map(String::from).to_vec(),
            directions_deg: eight_directions(),
            impulses_n_s: vec![8.0, 12.0, 16.0],
            durations_s: vec![0.15],
            strategies: STRATEGIES.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// Every case, variant-major (the order sharding counts in).
    pub fn cases(&self) -> Vec<SweepCase> {
        let mut cases = Vec::new();
        for variant in &self.variants {
            for &duration_s in &self.durations_s {
                for &direction_deg in &self.directions_deg {
                    for &impulse_n_s in &self.impulses_n_s {
                        for strategy in &self.strategies {
                            cases.push(SweepCase {
                                variant: variant.clone(),
                                strategy: strategy.clone(),
                                direction_deg,
                                impulse_n_s,
                                duration_s,
                            });
                        }
                    }
                }
            }
        }
        cases
    }
}

/// One push of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepCase {
    /// Plant name.
    pub variant: String,
    /// Strategy name (`none`: no controller).
    pub strategy: String,
    /// Direction, degrees.
    pub direction_deg: f64,
    /// Impulse, N·s.
    pub impulse_n_s: f64,
    /// Duration, s.
    pub duration_s: f64,
}

/// The strategy a name gives (`None`: no controller).
pub fn parse_strategy(name: &str) -> Result<Option<RecoveryStrategy>, ExpError> {
    if name == "none" {
        return Ok(None);
    }
    RecoveryStrategy::from_name(name)
        .map(Some)
        .ok_or_else(|| format!("strategy {name:?}: unknown; use {}", STRATEGIES.join(", ")).into())
}

impl SweepCase {
    /// Identifier, unique in a grid (a file name).
    pub fn id(&self) -> String {
        format!(
            "{}_{:.2}s_{:03.0}deg_{:05.2}Ns_{}",
            self.variant, self.duration_s, self.direction_deg, self.impulse_n_s, self.strategy
        )
    }

    /// The closed-loop push of the case (`run_push` runs it).
    pub fn push_run(&self) -> Result<PushRun, ExpError> {
        let variant = select_variants(&self.variant)?
            .pop()
            .ok_or_else(|| format!("case {}: no variant", self.id()))?;
        if !(self.duration_s > 0.0 && self.impulse_n_s >= 0.0) {
            return Err(
                format!("case {}: duration and impulse must be positive", self.id()).into(),
            );
        }
        let strategy = parse_strategy(&self.strategy)?;
        let force = self.impulse_n_s / self.duration_s;
        let mut run = PushRun::new(force, self.duration_s, self.direction_deg, 0.0, strategy);
        run.sim = variant.sim;
        run.plant = variant.plant;
        Ok(run)
    }

    /// Run the case.
    pub fn run(&self) -> Result<PushSummary, ExpError> {
        Ok(run_push(&self.push_run()?)?)
    }
}

fn run_case_value(params: &Value) -> Result<Value, ExpError> {
    let case: SweepCase = serde_json::from_value(params.clone())
        .map_err(|e| format!("push_sweep: not a sweep case: {e}"))?;
    Ok(serde_json::to_value(case.run()?)?)
}

fn grid_cases(quick: bool) -> Vec<Case> {
    let grid = if quick {
        SweepGrid::quick()
    } else {
        SweepGrid::full()
    };
    grid.cases().iter().map(|c| Case::new(c.id(), c)).collect()
}

fn no_section(_: &Ctx, _: &[Record]) -> Result<Section, ExpError> {
    Err("push_sweep: its table is `sweep_table`, not a report section".into())
}

/// The sweep as an [`Experiment`] (for [`crate::experiments::run_jobs`]);
/// not part of the experiments' registry: its table is [`sweep_table`].
pub fn experiment() -> Experiment {
    Experiment {
        name: EXPERIMENT,
        thesis: "issue 19",
        title: "push sweep over plant variants",
        cases: grid_cases,
        run: run_case_value,
        summarise: no_section,
    }
}

/// The jobs of `grid` that belong to `shard` (`I/N`, 1-based), the
/// controller cases first, and the total case count.
pub fn plan_sweep<'a>(
    experiment: &'a Experiment,
    grid: &SweepGrid,
    shard: Option<(usize, usize)>,
) -> (Vec<Job<'a>>, usize) {
    let cases = grid.cases();
    let total = cases.len();
    let mut jobs: Vec<Job<'a>> = cases
        .iter()
        .enumerate()
        .filter(|(k, _)| in_shard(*k, shard))
        .map(|(_, c)| Job {
            index: 0,
            experiment,
            case: Case::new(c.id(), c),
        })
        .collect();
    let rank = |j: &Job| match j.case.params.get("strategy").and_then(Value::as_str) {
        Some("unified") => 0,
        Some("supervisor") => 1,
        Some("balanced_only") => 2,
        _ => 3,
    };
    jobs.sort_by_key(|j| rank(j));
    (jobs, total)
}

/// Run the cases of `grid` in `shard` on `workers` threads: their records,
/// sorted by case id (whatever order they finished in).
pub fn run_sweep(
    grid: &SweepGrid,
    shard: Option<(usize, usize)>,
    workers: usize,
    mut done: impl FnMut(&Record),
) -> Result<Vec<Record>, ExpError> {
    let experiment = experiment();
    let (jobs, _) = plan_sweep(&experiment, grid, shard);
    let mut records = Vec::new();
    let mut first_error = None;
    crate::experiments::run_jobs(jobs, false, workers, |r| match r {
        Ok(record) => {
            done(&record);
            records.push(record);
        }
        Err(e) => {
            first_error.get_or_insert(e);
        }
    });
    if let Some(e) = first_error {
        return Err(e);
    }
    records.sort_by(|a, b| a.case.cmp(&b.case));
    Ok(records)
}

/// One strategy in one direction of one plant and duration.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StrategyCell {
    /// The largest impulse of the ladder below which every push was
    /// recovered, N·s (0 if the smallest was not).
    pub largest_n_s: f64,
    /// The pushes recovered, of the ladder.
    pub recovered: usize,
    /// The pushes that made the robot fall.
    pub fallen: usize,
    /// Control cycles, summed over the ladder's pushes, in which the leg IK
    /// failed (`leg_ik_failures` of the push summaries; issue 19: none).
    pub leg_ik_failures: u64,
}

/// One direction of one plant and push duration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepRow {
    /// Plant name.
    pub variant: String,
    /// Push duration, s.
    pub duration_s: f64,
    /// Direction, degrees.
    pub direction_deg: f64,
    /// The physical limit for this push duration on the variant's robot and
    /// wheel torque ([`omnimpc_model::DirectionLimit::base_and_leg_n_s`]), N·s.
    pub limit_n_s: f64,
    /// The limit with base motion only (`base_motion_n_s`), N·s.
    pub limit_base_only_n_s: f64,
    /// Per strategy name.
    pub strategies: BTreeMap<String, StrategyCell>,
    /// The default strategy's largest recovered impulse over `limit_n_s`
    /// (issue 19's target: at least 0.8); `None` if it is not in the sweep.
    pub default_over_limit: Option<f64>,
}

/// A push the default strategy does not recover but `balanced_only` does.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Regression {
    /// The push (its `strategy` is the default's).
    pub case: SweepCase,
    /// Whether the default strategy let the robot fall (else: not settled).
    pub fallen: bool,
}

/// The sweep's table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepTable {
    /// The default strategy's name (`Config::default()`).
    pub default_strategy: String,
    /// Rows, by variant (in [`sweep_variants`] order), duration, direction.
    pub rows: Vec<SweepRow>,
    /// Pushes where the default strategy fails and `balanced_only` recovers.
    pub regressions: Vec<Regression>,
    /// Per variant: pushes recovered by each strategy.
    pub recovered_totals: BTreeMap<String, BTreeMap<String, usize>>,
    /// The pushes with a leg IK failure in some cycle (issue 19: none).
    pub leg_ik_failures: Vec<IkFailure>,
}

/// A push of the sweep in which the leg IK failed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IkFailure {
    /// The push.
    pub case: SweepCase,
    /// Control cycles with a failed IK.
    pub cycles: u64,
}

/// The physical limit per direction of `variant`'s robot for pushes of
/// `duration_s` at 0.9 m ([`RecoveryLimit`], the variant's wheel torque and
/// wheel speed limit): `(with base and leg, base only)` per direction, N·s.
pub fn physical_limits(
    variant: &NamedVariant,
    duration_s: f64,
    directions_deg: &[f64],
) -> Result<Vec<(f64, f64)>, ExpError> {
    let robot = if variant.plant == PlantVariant::default() {
        RobotModel::pepper()?
    } else {
        let description = RobotDescription::from_urdf_str(&variant.plant.urdf()?, "variant")?;
        RobotModel::from_description(description, &Default::default(), &Default::default())?
    };
    let settings = RecoveryLimitSettings {
        push_duration_s: duration_s,
        wheel_torque_n_m: variant.wheel_torque_n_m(),
        wheel_speed_rad_s: variant.sim.wheel_speed_limit_rad_s,
        ..RecoveryLimitSettings::default()
    };
    let limit = RecoveryLimit::new(&robot, &settings)?;
    directions_deg
        .iter()
        .map(|&d| {
            let l = limit.direction_limit(d)?;
            Ok((l.base_and_leg_n_s, l.base_motion_n_s))
        })
        .collect()
}

type Key = (usize, u64, u64);
/// Per strategy, per impulse (its bits): the case and its outcome.
type Ladders = BTreeMap<String, BTreeMap<u64, (SweepCase, PushSummary)>>;

fn key_of(order: &[&str], case: &SweepCase) -> Result<Key, ExpError> {
    let v = order
        .iter()
        .position(|n| *n == case.variant)
        .ok_or_else(|| format!("record {}: unknown variant", case.id()))?;
    Ok((v, case.duration_s.to_bits(), case.direction_deg.to_bits()))
}

/// Turn the sweep's records (of one run or merged shards) into its table.
pub fn sweep_table(records: &[Record]) -> Result<SweepTable, ExpError> {
    let variants = sweep_variants();
    let order: Vec<&str> = variants.iter().map(|v| v.name).collect();
    let default_strategy = Config::default().supervisor.strategy.name().to_string();
    // (variant, duration, direction) -> strategy -> impulse (bits) -> summary
    let mut cells: BTreeMap<Key, Ladders> = BTreeMap::new();
    for r in records.iter().filter(|r| r.experiment == EXPERIMENT) {
        let case: SweepCase = r.params()?;
        let summary: PushSummary = r.get()?;
        cells
            .entry(key_of(&order, &case)?)
            .or_default()
            .entry(case.strategy.clone())
            .or_default()
            .insert(case.impulse_n_s.to_bits(), (case, summary));
    }
    let mut table = SweepTable {
        default_strategy,
        rows: Vec::new(),
        regressions: Vec::new(),
        recovered_totals: BTreeMap::new(),
        leg_ik_failures: Vec::new(),
    };
    for (&(v, duration_bits, direction_bits), by_strategy) in &cells {
        let (duration_s, direction_deg) = (
            f64::from_bits(duration_bits),
            f64::from_bits(direction_bits),
        );
        let (limit_n_s, limit_base_only_n_s) =
            physical_limits(&variants[v], duration_s, &[direction_deg])?[0];
        let mut row = SweepRow {
            variant: order[v].to_string(),
            duration_s,
            direction_deg,
            limit_n_s,
            limit_base_only_n_s,
            strategies: BTreeMap::new(),
            default_over_limit: None,
        };
        for (strategy, ladder) in by_strategy {
            let mut cell = StrategyCell::default();
            let mut unbroken = true;
            for (case, s) in ladder.values() {
                cell.recovered += usize::from(s.recovered);
                cell.fallen += usize::from(s.fallen);
                cell.leg_ik_failures += s.leg_ik_failures;
                if s.leg_ik_failures > 0 {
                    table.leg_ik_failures.push(IkFailure {
                        case: case.clone(),
                        cycles: s.leg_ik_failures,
                    });
                }
                unbroken &= s.recovered;
                if unbroken {
                    cell.largest_n_s = case.impulse_n_s;
                }
            }
            *table
                .recovered_totals
                .entry(row.variant.clone())
                .or_default()
                .entry(strategy.clone())
                .or_default() += cell.recovered;
            row.strategies.insert(strategy.clone(), cell);
        }
        if let Some(cell) = row.strategies.get(&table.default_strategy) {
            row.default_over_limit = Some(cell.largest_n_s / limit_n_s);
        }
        if let (Some(default), Some(balanced)) = (
            by_strategy.get(&table.default_strategy),
            by_strategy.get("balanced_only"),
        ) {
            for (bits, (case, s)) in default {
                let recovered_balanced = balanced.get(bits).is_some_and(|(_, b)| b.recovered);
                if !s.recovered && recovered_balanced {
                    table.regressions.push(Regression {
                        case: case.clone(),
                        fallen: s.fallen,
                    });
                }
            }
        }
        table.rows.push(row);
    }
    Ok(table)
}

impl SweepTable {
    /// The table as markdown: per variant and duration, a row per direction
    /// with the limit and each strategy's largest recovered impulse.
    pub fn markdown(&self) -> String {
        let mut out = String::new();
        let mut strategies: Vec<&str> = STRATEGIES.to_vec();
        for row in &self.rows {
            for s in row.strategies.keys() {
                if !strategies.contains(&s.as_str()) {
                    strategies.push(s);
                }
            }
        }
        out.push_str(&format!(
            "| plant | push s | direction | limit N·s | {} | {} / limit | IK failures |\n",
            strategies.join(" | "),
            self.default_strategy
        ));
        out.push_str(&format!(
            "|---|---|---|---|{}---|---|\n",
            "---|".repeat(strategies.len())
        ));
        for row in &self.rows {
            let cells: Vec<String> = strategies
                .iter()
                .map(|s| {
                    row.strategies
                        .get(*s)
                        .map_or("–".into(), |c| format!("{:.1}", c.largest_n_s))
                })
                .collect();
            let ratio = row
                .default_over_limit
                .map_or("–".into(), |r| format!("{:.0} %", 100.0 * r));
            let ik: u64 = row.strategies.values().map(|c| c.leg_ik_failures).sum();
            out.push_str(&format!(
                "| {} | {:.2} | {:.0}° | {:.2} | {} | {ratio} | {ik} |\n",
                row.variant,
                row.duration_s,
                row.direction_deg,
                row.limit_n_s,
                cells.join(" | ")
            ));
        }
        out.push_str(&format!(
            "\nPushes the default strategy ({}) does not recover but balanced_only does: {}\n",
            self.default_strategy,
            self.regressions.len()
        ));
        for r in &self.regressions {
            out.push_str(&format!(
                "- {} {:.2} s {:.0}° {:.1} N·s ({})\n",
                r.case.variant,
                r.case.duration_s,
                r.case.direction_deg,
                r.case.impulse_n_s,
                if r.fallen { "falls" } else { "unsettled" }
            ));
        }
        out.push_str(&format!(
            "\nPushes with a leg IK failure: {}\n",
            self.leg_ik_failures.len()
        ));
        for f in &self.leg_ik_failures {
            let c = &f.case;
            out.push_str(&format!(
                "- {} {:.2} s {:.0}° {:.1} N·s {}: {} cycle(s)\n",
                c.variant, c.duration_s, c.direction_deg, c.impulse_n_s, c.strategy, f.cycles
            ));
        }
        out.push_str("\nRecovered pushes per plant:");
        for (variant, totals) in &self.recovered_totals {
            let parts: Vec<String> = totals.iter().map(|(s, n)| format!("{s} {n}")).collect();
            out.push_str(&format!("\n- {variant}: {}", parts.join(", ")));
        }
        out.push('\n');
        out
    }
}
