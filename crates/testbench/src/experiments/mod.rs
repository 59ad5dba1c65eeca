//! The thesis's chapter V reproduced on the physics plant with the full
//! controller (issue 8): the experiments' grids, runners and the summaries
//! that turn their records into the report `docs/experiments.md` (`cargo
//! xtask experiments` is the command line: it runs the grids, writes the
//! records, draws the figures and writes the report).
//!
//! Every experiment is an entry of [`registry`]: a name, a grid of cases
//! (reduced with `quick`), a function that runs one case on a fresh
//! simulator and returns a JSON record, and a function that turns the records
//! of all its cases into a section of the report (tables, figures described
//! as data, checks). The report's text is in Markdown templates under
//! `crates/testbench/templates/experiments/` ([`Template`]). Cases are
//! independent and deterministic, so they can be sharded over machines
//! ([`in_shard`]) and merged afterwards ([`merge_records`]).

use std::collections::{BTreeMap, VecDeque};
use std::sync::{Mutex, mpsc};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use serde_json::Value;

pub mod arms;
pub mod feedback;
pub mod flat;
pub mod horizon;
pub mod mass_fit;
pub mod masses;
pub mod preview;
pub mod push;
pub mod report;
pub mod run;
pub mod slip;
pub mod slope;
pub mod slow_push;
pub mod tilt_rank;

pub use report::{Figure, Section, Template};

/// The error type of the experiments.
pub type ExpError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// One case of an experiment's grid.
#[derive(Clone, Debug)]
pub struct Case {
    /// Identifier, unique within the experiment (used as a file name).
    pub id: String,
    /// Parameters, interpreted by the experiment's run function.
    pub params: Value,
}

impl Case {
    /// A case from serialisable parameters.
    pub fn new(id: impl Into<String>, params: impl Serialize) -> Self {
        Self {
            id: id.into(),
            params: serde_json::to_value(params).unwrap_or(Value::Null),
        }
    }
}

/// The raw result of one case, as written to `raw/<experiment>/<case>.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Record {
    /// Experiment name.
    pub experiment: String,
    /// Case identifier.
    pub case: String,
    /// Whether the case belongs to the quick grid.
    pub quick: bool,
    /// The case's parameters.
    pub params: Value,
    /// What the experiment's run function returned.
    pub result: Value,
    /// Wall time of the case, s.
    pub wall_s: f64,
}

impl Record {
    /// The result deserialised into the experiment's own type.
    pub fn get<T: serde::de::DeserializeOwned>(&self) -> Result<T, ExpError> {
        serde_json::from_value(self.result.clone()).map_err(|e| {
            format!(
                "record {}/{}: unexpected result layout: {e}",
                self.experiment, self.case
            )
            .into()
        })
    }

    /// The parameters deserialised into the experiment's own type.
    pub fn params<T: serde::de::DeserializeOwned>(&self) -> Result<T, ExpError> {
        serde_json::from_value(self.params.clone()).map_err(|e| {
            format!(
                "record {}/{}: unexpected parameter layout: {e}",
                self.experiment, self.case
            )
            .into()
        })
    }
}

/// One regression check of the report.
#[derive(Clone, Debug, Serialize)]
pub struct Check {
    /// What is checked, in words.
    pub name: String,
    /// Whether it held.
    pub passed: bool,
    /// The figures behind it.
    pub detail: String,
}

impl Check {
    /// A check named `name` that held if `passed`.
    pub fn new(name: impl Into<String>, passed: bool, detail: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            passed,
            detail: detail.into(),
        }
    }
}

/// How a summarise function links its figures, and which grid it reads.
pub struct Ctx {
    /// Prefix of the image links in the markdown (relative to the report).
    pub link_prefix: String,
    /// Whether the records are of the quick grid.
    pub quick: bool,
}

/// An experiment of the registry.
pub struct Experiment {
    /// Name used by `--only` and in file names.
    pub name: &'static str,
    /// The thesis section it reproduces, e.g. `V.2 (a)`.
    pub thesis: &'static str,
    /// Section title.
    pub title: &'static str,
    /// The grid: quick (`true`) or full.
    pub cases: fn(bool) -> Vec<Case>,
    /// Run one case (its parameters) on a fresh plant.
    pub run: fn(&Value) -> Result<Value, ExpError>,
    /// Turn the records of the cases into a section.
    pub summarise: fn(&Ctx, &[Record]) -> Result<Section, ExpError>,
}

/// Every experiment, in report order.
pub fn registry() -> Vec<Experiment> {
    let mut all = flat::experiments();
    all.insert(3, mass_fit::experiment());
    all.push(push::experiment());
    all.extend(slope::experiments());
    all.push(horizon::experiment());
    all.push(preview::experiment());
    all.push(masses::experiment());
    all.push(arms::experiment());
    all.push(slip::experiment());
    all.push(tilt_rank::experiment());
    all
}

/// Parse `I/N` (1-based shard `I` of `N`).
pub fn parse_shard(text: &str) -> Result<(usize, usize), ExpError> {
    let bad = || -> ExpError {
        format!("--shard {text:?}: expected I/N with 1 <= I <= N (e.g. 2/4)").into()
    };
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let i: usize = i.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if n == 0 || i == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

/// Whether global case index `k` belongs to shard `(i, n)`.
pub fn in_shard(k: usize, shard: Option<(usize, usize)>) -> bool {
    match shard {
        Some((i, n)) => k % n == i - 1,
        None => true,
    }
}

/// The experiments selected by `--only` (all when empty), or an error naming
/// the unknown names.
pub fn select<'a>(all: &'a [Experiment], only: &[String]) -> Result<Vec<&'a Experiment>, ExpError> {
    if only.is_empty() {
        return Ok(all.iter().collect());
    }
    let unknown: Vec<&String> = only
        .iter()
        .filter(|n| !all.iter().any(|e| e.name == n.as_str()))
        .collect();
    if !unknown.is_empty() {
        let names: Vec<&str> = all.iter().map(|e| e.name).collect();
        return Err(format!(
            "--only: unknown experiment(s) {unknown:?}; known: {}",
            names.join(", ")
        )
        .into());
    }
    Ok(all
        .iter()
        .filter(|e| only.iter().any(|n| n == e.name))
        .collect())
}

/// Merge record sets: one record per (experiment, case), later sets win.
pub fn merge_records(sets: Vec<Vec<Record>>) -> Vec<Record> {
    let mut map: BTreeMap<(String, String), Record> = BTreeMap::new();
    for set in sets {
        for r in set {
            map.insert((r.experiment.clone(), r.case.clone()), r);
        }
    }
    map.into_values().collect()
}

/// One case of one experiment to run.
pub struct Job<'a> {
    /// Position of the experiment in the selection (the order of the report).
    pub index: usize,
    /// The experiment.
    pub experiment: &'a Experiment,
    /// The case.
    pub case: Case,
}

/// Run one case on a fresh plant: its record, with its wall time.
pub fn run_case(experiment: &Experiment, case: &Case, quick: bool) -> Result<Record, ExpError> {
    let start = Instant::now();
    (experiment.run)(&case.params)
        .map(|result| Record {
            experiment: experiment.name.to_string(),
            case: case.id.clone(),
            quick,
            params: case.params.clone(),
            result,
            wall_s: start.elapsed().as_secs_f64(),
        })
        .map_err(|e| -> ExpError { format!("{} / {}: {e}", experiment.name, case.id).into() })
}

/// Run `jobs` on `workers` threads (at least one); `done` is called on the
/// calling thread with each case's record or error, in completion order.
pub fn run_jobs(
    jobs: Vec<Job>,
    quick: bool,
    workers: usize,
    mut done: impl FnMut(Result<Record, ExpError>),
) {
    let queue = Mutex::new(jobs.into_iter().collect::<VecDeque<_>>());
    let (tx, rx) = mpsc::channel::<Result<Record, ExpError>>();
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            let queue = &queue;
            let tx = tx.clone();
            scope.spawn(move || {
                loop {
                    let job = match queue.lock() {
                        Ok(mut q) => q.pop_front(),
                        Err(_) => None,
                    };
                    let Some(job) = job else { break };
                    if tx.send(run_case(job.experiment, &job.case, quick)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for result in rx.iter() {
            done(result);
        }
    });
}

/// The jobs of the selected experiments' grids that belong to `shard`, the
/// long cases first, and the total case count of the grids.
pub fn plan_jobs<'a>(
    selected: &[&'a Experiment],
    quick: bool,
    shard: Option<(usize, usize)>,
) -> (Vec<Job<'a>>, usize) {
    let mut jobs = Vec::new();
    let mut k = 0;
    for (e, experiment) in selected.iter().enumerate() {
        for case in (experiment.cases)(quick) {
            if in_shard(k, shard) {
                jobs.push(Job {
                    index: e,
                    experiment,
                    case,
                });
            }
            k += 1;
        }
    }
    // The long cases (pushes with the recovery strategies) first, so the
    // workers finish together; each case is deterministic on its own.
    jobs.sort_by_key(|j| {
        let name = j.experiment.name;
        let heavy = name.contains("push") && !name.starts_with("slow");
        let strategy = j.case.params.get("strategy").and_then(|s| s.as_str());
        let rank = match strategy {
            Some("unified") => 0,
            Some("supervisor") => 1,
            _ if heavy => 2,
            _ => 3,
        };
        (rank, j.index)
    });
    (jobs, k)
}

/// Whether `records` hold every case of the full grids of `selected`.
pub fn complete_full(selected: &[&Experiment], records: &[Record]) -> bool {
    selected.iter().all(|e| {
        (e.cases)(false).iter().all(|c| {
            records
                .iter()
                .any(|r| r.experiment == e.name && r.case == c.id)
        })
    })
}

/// The frame of the report (header, contents, headings, checks tables).
fn frame() -> Template {
    Template::parse(
        "report.md",
        include_str!("../../templates/experiments/report.md"),
    )
}

/// How the records of a report were obtained, for its header.
pub enum Provenance {
    /// Run here: the wall time of the whole run, s, and the worker count.
    Run {
        /// Wall time, s.
        wall_s: f64,
        /// Worker threads.
        workers: usize,
    },
    /// Merged from earlier runs' records.
    Merged,
}

/// The page header: what the report is, and how this run was made.
pub fn header(records: &[Record], quick: bool, how: &Provenance) -> Result<String, ExpError> {
    let t = frame();
    let how = match how {
        Provenance::Run { wall_s, workers } => t.fill(
            "run-wall",
            &[
                ("wall", &format!("{wall_s:.0}")),
                ("workers", &workers.to_string()),
            ],
        )?,
        Provenance::Merged => {
            let wall: f64 = records.iter().map(|r| r.wall_s).sum();
            t.fill("run-merged", &[("wall", &format!("{wall:.0}"))])?
        }
    };
    let mut text = t.fill(
        "header",
        &[
            ("grid", grid_name(quick)),
            ("records", &records.len().to_string()),
            ("how", &how),
        ],
    )?;
    text.push('\n');
    Ok(text)
}

/// `quick` or `full`.
pub fn grid_name(quick: bool) -> &'static str {
    if quick { "quick" } else { "full" }
}

/// The section of one experiment, heading and checks table included.
fn experiment_section(
    t: &Template,
    experiment: &Experiment,
    records: &[Record],
    ctx: &Ctx,
) -> Result<Section, ExpError> {
    let mine: Vec<Record> = records
        .iter()
        .filter(|r| r.experiment == experiment.name)
        .cloned()
        .collect();
    let expected = (experiment.cases)(ctx.quick);
    let missing: Vec<&str> = expected
        .iter()
        .filter(|c| !mine.iter().any(|r| r.case == c.id))
        .map(|c| c.id.as_str())
        .collect();
    let wall: f64 = mine.iter().map(|r| r.wall_s).sum();
    let mut out = Section::default();
    out.para(&t.fill(
        "heading",
        &[
            ("anchor", experiment.name),
            ("thesis", experiment.thesis),
            ("title", experiment.title),
            ("name", experiment.name),
            ("cases", &mine.len().to_string()),
            ("grid", grid_name(ctx.quick)),
            ("wall", &format!("{wall:.0}")),
        ],
    )?);
    if !missing.is_empty() {
        out.para(&t.fill(
            "missing",
            &[
                ("count", &missing.len().to_string()),
                ("cases", &missing.join(", ")),
            ],
        )?);
    }
    if mine.is_empty() {
        out.check(Check::new(
            "records present",
            false,
            "no record of this experiment",
        ));
        return Ok(out);
    }
    let section = (experiment.summarise)(ctx, &mine)
        .map_err(|e| format!("summarising {}: {e}", experiment.name))?;
    out.markdown.push_str(&section.markdown);
    if !section.checks.is_empty() {
        let rows: Vec<Vec<String>> = section
            .checks
            .iter()
            .map(|c| {
                let result = if c.passed { "pass" } else { "**FAIL**" };
                vec![c.name.clone(), result.to_string(), c.detail.clone()]
            })
            .collect();
        out.table(t.get("checks")?, &rows);
    }
    out.checks.extend(section.checks);
    out.figures.extend(section.figures);
    Ok(out)
}

/// A built report.
pub struct Report {
    /// The markdown page.
    pub markdown: String,
    /// Every check with its experiment's name.
    pub checks: Vec<(String, Check)>,
    /// The figures the markdown links to.
    pub figures: Vec<Figure>,
}

/// The report of `records` under `header`.
pub fn build_report(
    experiments: &[&Experiment],
    records: &[Record],
    ctx: &Ctx,
    header: &str,
) -> Result<Report, ExpError> {
    let t = frame();
    let mut body = String::new();
    let mut checks = Vec::new();
    let mut figures = Vec::new();
    let mut toc = String::new();
    for experiment in experiments {
        toc.push_str(&t.fill(
            "toc-entry",
            &[
                ("thesis", experiment.thesis),
                ("title", experiment.title),
                ("anchor", experiment.name),
            ],
        )?);
        toc.push('\n');
        let section = experiment_section(&t, experiment, records, ctx)?;
        body.push_str(&section.markdown);
        checks.extend(
            section
                .checks
                .into_iter()
                .map(|c| (experiment.name.to_string(), c)),
        );
        figures.extend(section.figures);
    }
    let passed = checks.iter().filter(|(_, c)| c.passed).count();
    let mut md = String::new();
    md.push_str(header);
    md.push_str(&t.fill(
        "contents",
        &[
            ("passed", &passed.to_string()),
            ("total", &checks.len().to_string()),
        ],
    )?);
    md.push_str("\n\n");
    md.push_str(&toc);
    md.push_str(&body);
    Ok(Report {
        markdown: md,
        checks,
        figures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_cases() {
        let n = 3;
        let mut seen = [0; 10];
        for i in 1..=n {
            for (k, s) in seen.iter_mut().enumerate() {
                if in_shard(k, Some((i, n))) {
                    *s += 1;
                }
            }
        }
        assert!(seen.iter().all(|&s| s == 1));
        assert!(parse_shard("0/2").is_err());
        assert!(parse_shard("3/2").is_err());
        assert!(parse_shard("x").is_err());
        assert_eq!(parse_shard("2/4").ok(), Some((2, 4)));
    }

    #[test]
    fn unknown_experiment_names_are_reported() {
        let all = registry();
        let err = select(&all, &["nope".to_string()]).err().expect("an error");
        assert!(err.to_string().contains("nope"));
        assert_eq!(select(&all, &[]).expect("all").len(), all.len());
    }

    #[test]
    fn case_ids_are_unique_within_each_experiment() {
        for e in registry() {
            for quick in [true, false] {
                let cases = (e.cases)(quick);
                let mut ids: Vec<&str> = cases.iter().map(|c| c.id.as_str()).collect();
                ids.sort_unstable();
                let n = ids.len();
                ids.dedup();
                assert_eq!(ids.len(), n, "{} (quick {quick})", e.name);
            }
        }
    }
}
