//! `cargo xtask experiments`: the thesis's chapter V reproduced on the physics
//! plant with the full controller (issue 8).
//!
//! Every experiment is an entry of [`registry`]: a name, a grid of cases
//! (reduced with `--quick`), a function that runs one case on a fresh
//! simulator and returns a JSON record, and a function that turns the records
//! of all its cases into a section of the report (tables, plots, checks).
//! Cases are independent and deterministic, so they can be sharded over
//! machines (`--shard I/N`) and merged afterwards (`--merge DIR...`).

use std::collections::{BTreeMap, VecDeque};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use serde_json::Value;

pub mod flat;
pub mod mass_fit;
pub mod plot;
pub mod push;
pub mod run;
pub mod slope;

/// The error type of the experiments.
pub type ExpError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Arguments of `cargo xtask experiments`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Run the reduced grid (a few minutes; what CI runs).
    #[arg(long)]
    quick: bool,
    /// Comma-separated experiment names (default: all). `--list` shows them.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Output directory for raw records, plots and the report.
    #[arg(long, default_value = "target/experiments")]
    out: PathBuf,
    /// Run only the cases whose global index `k` has `k % N == I - 1` (`I/N`, 1-based).
    #[arg(long)]
    shard: Option<String>,
    /// Rebuild the report from the raw records of these output directories
    /// (of shards or earlier runs) instead of running anything.
    #[arg(long, num_args = 1..)]
    merge: Vec<PathBuf>,
    /// Worker threads running cases in parallel.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Also write `docs/experiments.md` and `docs/experiments/` (default: only
    /// for a complete full run, i.e. neither `--quick`, `--only` nor `--shard`).
    #[arg(long)]
    docs: bool,
    /// Never write into `docs/`.
    #[arg(long, conflicts_with = "docs")]
    no_docs: bool,
    /// List the experiments and their case counts, then exit.
    #[arg(long)]
    list: bool,
}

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

/// A section of the report.
#[derive(Clone, Debug, Default)]
pub struct Section {
    /// Markdown body (without the heading).
    pub markdown: String,
    /// The checks of this experiment.
    pub checks: Vec<Check>,
}

/// Where a summarise function puts its plots and how the report links them.
pub struct Ctx {
    /// Directory the PNG and SVG files go to.
    pub plot_dir: PathBuf,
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

/// The repository whose `docs/` a full run writes: the current directory if
/// it is an omnimpc checkout (has `xtask/Cargo.toml` and `docs/`), else the
/// one this binary was built from.
fn repo_root() -> PathBuf {
    let here = PathBuf::from(".");
    if here.join("xtask").join("Cargo.toml").is_file() && here.join("docs").is_dir() {
        return here;
    }
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

fn case_file_name(id: &str) -> String {
    id.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Write `record` under `out/raw/<experiment>/<case>.json`.
pub fn write_record(out: &Path, record: &Record) -> Result<(), ExpError> {
    let dir = out.join("raw").join(&record.experiment);
    std::fs::create_dir_all(&dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    let path = dir.join(format!("{}.json", case_file_name(&record.case)));
    let text = serde_json::to_string_pretty(record)?;
    std::fs::write(&path, text).map_err(|e| format!("writing {}: {e}", path.display()))?;
    Ok(())
}

/// Read every record under `dir/raw/`.
pub fn read_records(dir: &Path) -> Result<Vec<Record>, ExpError> {
    let raw = dir.join("raw");
    let entries = std::fs::read_dir(&raw).map_err(|e| {
        format!(
            "--merge {}: cannot read {} ({e}); expected the --out directory of a run",
            dir.display(),
            raw.display()
        )
    })?;
    let mut records = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| format!("reading {}: {e}", raw.display()))?;
        let path = entry.path();
        if !path.is_dir() {
            continue;
        }
        let files =
            std::fs::read_dir(&path).map_err(|e| format!("reading {}: {e}", path.display()))?;
        for file in files {
            let file = file
                .map_err(|e| format!("reading {}: {e}", path.display()))?
                .path();
            if file.extension().and_then(|e| e.to_str()) != Some("json") {
                continue;
            }
            let text = std::fs::read_to_string(&file)
                .map_err(|e| format!("reading {}: {e}", file.display()))?;
            let record: Record = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not a case record: {e}", file.display()))?;
            records.push(record);
        }
    }
    Ok(records)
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

struct Job {
    experiment: usize,
    case: Case,
}

fn run_jobs(
    experiments: &[&Experiment],
    jobs: Vec<Job>,
    quick: bool,
    workers: usize,
    out: &Path,
) -> Result<Vec<Record>, ExpError> {
    let total = jobs.len();
    let queue = Arc::new(Mutex::new(jobs.into_iter().collect::<VecDeque<_>>()));
    let (tx, rx) = mpsc::channel::<Result<Record, ExpError>>();
    let terminal = std::io::stderr().is_terminal();
    let bar = if terminal {
        let bar = indicatif::ProgressBar::new(total as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} {msg}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Some(bar)
    } else {
        None
    };
    let mut records = Vec::with_capacity(total);
    let mut first_error: Option<ExpError> = None;
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            let queue = Arc::clone(&queue);
            let tx = tx.clone();
            scope.spawn(move || {
                loop {
                    let job = match queue.lock() {
                        Ok(mut q) => q.pop_front(),
                        Err(_) => None,
                    };
                    let Some(job) = job else { break };
                    let experiment = experiments[job.experiment];
                    let start = Instant::now();
                    let result = (experiment.run)(&job.case.params)
                        .map(|result| Record {
                            experiment: experiment.name.to_string(),
                            case: job.case.id.clone(),
                            quick,
                            params: job.case.params.clone(),
                            result,
                            wall_s: start.elapsed().as_secs_f64(),
                        })
                        .map_err(|e| -> ExpError {
                            format!("{} / {}: {e}", experiment.name, job.case.id).into()
                        });
                    if tx.send(result).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (done, result) in rx.iter().enumerate() {
            match result {
                Ok(record) => {
                    let line = format!(
                        "{}/{} {} {} ({:.1} s)",
                        done + 1,
                        total,
                        record.experiment,
                        record.case,
                        record.wall_s
                    );
                    match &bar {
                        Some(bar) => {
                            bar.set_message(format!("{} {}", record.experiment, record.case));
                            bar.inc(1);
                        }
                        None => eprintln!("{line}"),
                    }
                    if let Err(e) = write_record(out, &record) {
                        first_error.get_or_insert(e);
                    }
                    records.push(record);
                }
                Err(e) => {
                    eprintln!("case failed: {e}");
                    first_error.get_or_insert(e);
                }
            }
        }
    });
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(records),
    }
}

/// Build the report from records; returns the markdown and the checks.
fn build_report(
    experiments: &[&Experiment],
    records: &[Record],
    ctx: &Ctx,
    header: &str,
) -> Result<(String, Vec<(String, Check)>), ExpError> {
    let mut body = String::new();
    let mut checks = Vec::new();
    let mut toc = String::new();
    for experiment in experiments {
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
        let anchor = experiment.name.to_string();
        toc.push_str(&format!(
            "- [{} {}](#{anchor})\n",
            experiment.thesis, experiment.title
        ));
        body.push_str(&format!(
            "\n<a id=\"{anchor}\"></a>\n## {} {}\n\n`--only {}`: {} cases ({} grid)",
            experiment.thesis,
            experiment.title,
            experiment.name,
            mine.len(),
            if ctx.quick { "quick" } else { "full" }
        ));
        let wall: f64 = mine.iter().map(|r| r.wall_s).sum();
        body.push_str(&format!(", {wall:.0} s of wall time.\n\n"));
        if !missing.is_empty() {
            body.push_str(&format!(
                "**{} case(s) missing from the records:** {}.\n\n",
                missing.len(),
                missing.join(", ")
            ));
        }
        if mine.is_empty() {
            checks.push((
                experiment.name.to_string(),
                Check::new("records present", false, "no record of this experiment"),
            ));
            continue;
        }
        let section = (experiment.summarise)(ctx, &mine)
            .map_err(|e| format!("summarising {}: {e}", experiment.name))?;
        body.push_str(&section.markdown);
        if !section.checks.is_empty() {
            body.push_str("\n**Checks** (the regression assertions of `--quick`):\n\n| check | result | figures |\n|---|---|---|\n");
            for c in &section.checks {
                body.push_str(&format!(
                    "| {} | {} | {} |\n",
                    c.name,
                    if c.passed { "pass" } else { "**FAIL**" },
                    c.detail
                ));
            }
            body.push('\n');
        }
        for c in section.checks {
            checks.push((experiment.name.to_string(), c));
        }
    }
    let passed = checks.iter().filter(|(_, c)| c.passed).count();
    let mut md = String::new();
    md.push_str(header);
    md.push_str(&format!(
        "\n**Checks: {passed} of {} passed.**\n\n## Contents\n\n{toc}",
        checks.len()
    ));
    md.push_str(&body);
    Ok((md, checks))
}

const HEADER: &str = "# Experiments: the thesis's chapter V on the simulated Pepper

<!-- Generated by `cargo xtask experiments`; do not edit by hand. -->

Generated by `cargo xtask experiments` (`xtask/src/experiments/`): every
experiment that the seed's chapter V lists, run on the physics plant
(`crates/sim`, rapier3d: real wheel contacts, leg servos, IMU) with the full
closed-loop controller (`crates/controller`: observer, balanced MPC, active-set
QP, actuation, and the `[supervisor]` with its default strategy `unified`)
on the embedded defaults (`data/pepper.toml`), judged by the
plant's ground truth (true velocity, true centre of pressure from the contact
forces, wheels touching, tilt). The thesis's chapter V is a list of bullet
points without figures; each section quotes the bullet it reproduces.

Conventions of the tables: *tracking RMS* is the RMS of the true base velocity
minus the reference rate-limited at the configured acceleration (0.55 m/s²);
*min CoP margin* is the smallest distance of the true CoP inside the triangle
of the true wheel contacts (negative: a wheel lifts); *jerk RMS* is the RMS of
the base jerk the MPC applied (its first plan sample); slopes are `+` uphill
(the ground rises ahead of the robot).

Reproduce: `cargo xtask experiments` (full sweep, writes this page),
`cargo xtask experiments --quick` (reduced grid, what CI runs),
`--only NAME,...`, `--shard I/N` then `--merge DIR...`.
";

/// Run the task.
pub fn run(args: &Args) -> Result<(), crate::TaskError> {
    plot::register_fonts()?;
    let all = registry();
    let selected = select(&all, &args.only)?;
    if args.list {
        for e in &selected {
            println!(
                "{:<16} {:<10} quick {:>3} / full {:>3} cases  {}",
                e.name,
                e.thesis,
                (e.cases)(true).len(),
                (e.cases)(false).len(),
                e.title
            );
        }
        return Ok(());
    }
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if shard.is_some() && !args.merge.is_empty() {
        return Err("--shard and --merge exclude each other".into());
    }
    let wall = Instant::now();
    let (records, quick) = if args.merge.is_empty() {
        let mut jobs = Vec::new();
        let mut k = 0;
        for (e, experiment) in selected.iter().enumerate() {
            for case in (experiment.cases)(args.quick) {
                if in_shard(k, shard) {
                    jobs.push(Job {
                        experiment: e,
                        case,
                    });
                }
                k += 1;
            }
        }
        eprintln!(
            "experiments: {} case(s) of {} ({} grid{}), {} worker(s), output {}",
            jobs.len(),
            k,
            if args.quick { "quick" } else { "full" },
            shard.map_or_else(String::new, |(i, n)| format!(", shard {i}/{n}")),
            args.jobs,
            args.out.display()
        );
        std::fs::create_dir_all(&args.out)
            .map_err(|e| format!("creating {}: {e}", args.out.display()))?;
        // The long cases (pushes with the recovery strategies) first, so the
        // workers finish together; each case is deterministic on its own.
        jobs.sort_by_key(|j| {
            let name = selected[j.experiment].name;
            let heavy = name.contains("push") && !name.starts_with("slow");
            let strategy = j.case.params.get("strategy").and_then(|s| s.as_str());
            let rank = match strategy {
                Some("unified") => 0,
                Some("supervisor") => 1,
                _ if heavy => 2,
                _ => 3,
            };
            (rank, j.experiment)
        });
        let records = run_jobs(&selected, jobs, args.quick, args.jobs, &args.out)?;
        if let Some((i, n)) = shard {
            println!(
                "shard {i}/{n}: {} case record(s) written under {} in {:.0} s; \
                 build the report with `cargo xtask experiments --merge DIR...`",
                records.len(),
                args.out.join("raw").display(),
                wall.elapsed().as_secs_f64()
            );
            return Ok(());
        }
        (records, args.quick)
    } else {
        let mut sets = Vec::new();
        for dir in &args.merge {
            sets.push(read_records(dir)?);
        }
        let records = merge_records(sets);
        if records.is_empty() {
            return Err("--merge: no case records found in the given directories".into());
        }
        let quick = records.iter().all(|r| r.quick);
        if !records.iter().all(|r| r.quick == quick) {
            return Err("--merge: the directories mix quick and full records".into());
        }
        for r in &records {
            write_record(&args.out, r)?;
        }
        (records, quick)
    };
    let complete_full = !quick
        && args.only.is_empty()
        && selected.iter().all(|e| {
            (e.cases)(false).iter().all(|c| {
                records
                    .iter()
                    .any(|r| r.experiment == e.name && r.case == c.id)
            })
        });
    let header = format!(
        "{HEADER}\nThis run: {} grid, {} case records{}.\n",
        if quick { "quick" } else { "full" },
        records.len(),
        if args.merge.is_empty() {
            format!(
                ", {:.0} s of wall time on {} worker(s)",
                wall.elapsed().as_secs_f64(),
                args.jobs
            )
        } else {
            format!(
                " (merged; the cases' own wall times sum to {:.0} s)",
                records.iter().map(|r| r.wall_s).sum::<f64>()
            )
        }
    );
    let ctx = Ctx {
        plot_dir: args.out.join("plots"),
        link_prefix: "plots/".into(),
        quick,
    };
    std::fs::create_dir_all(&ctx.plot_dir)
        .map_err(|e| format!("creating {}: {e}", ctx.plot_dir.display()))?;
    let (md, checks) = build_report(&selected, &records, &ctx, &header)?;
    let report = args.out.join("report.md");
    std::fs::write(&report, &md).map_err(|e| format!("writing {}: {e}", report.display()))?;
    println!("report: {}", report.display());
    let write_docs = !args.no_docs && (args.docs || complete_full);
    if write_docs {
        let root = repo_root();
        let docs_ctx = Ctx {
            plot_dir: root.join("docs").join("experiments"),
            link_prefix: "experiments/".into(),
            quick,
        };
        std::fs::create_dir_all(&docs_ctx.plot_dir)
            .map_err(|e| format!("creating {}: {e}", docs_ctx.plot_dir.display()))?;
        let (md, _) = build_report(&selected, &records, &docs_ctx, &header)?;
        let path = root.join("docs").join("experiments.md");
        std::fs::write(&path, md).map_err(|e| format!("writing {}: {e}", path.display()))?;
        println!(
            "docs: {} and {}",
            path.display(),
            docs_ctx.plot_dir.display()
        );
    }
    let mut failed = 0;
    for (experiment, c) in &checks {
        println!(
            "[{}] {experiment}: {} ({})",
            if c.passed { "pass" } else { "FAIL" },
            c.name,
            c.detail
        );
        if !c.passed {
            failed += 1;
        }
    }
    println!(
        "{} of {} checks passed; {:.0} s",
        checks.len() - failed,
        checks.len(),
        wall.elapsed().as_secs_f64()
    );
    if failed > 0 {
        return Err(format!("{failed} experiment check(s) failed").into());
    }
    Ok(())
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

    fn record(experiment: &str, case: &str, value: f64) -> Record {
        Record {
            experiment: experiment.into(),
            case: case.into(),
            quick: true,
            params: serde_json::json!({ "x": value }),
            result: serde_json::json!({ "y": value }),
            wall_s: 0.0,
        }
    }

    #[test]
    fn records_round_trip_and_merge_one_per_case() {
        let base = std::env::temp_dir().join(format!("omnimpc-exp-test-{}", std::process::id()));
        let (a, b) = (base.join("a"), base.join("b"));
        write_record(&a, &record("e1", "c/1", 1.0)).expect("write");
        write_record(&a, &record("e1", "c2", 2.0)).expect("write");
        write_record(&b, &record("e1", "c2", 3.0)).expect("write");
        write_record(&b, &record("e2", "c1", 4.0)).expect("write");
        let sets = vec![
            read_records(&a).expect("read a"),
            read_records(&b).expect("read b"),
        ];
        let merged = merge_records(sets);
        assert_eq!(merged.len(), 3);
        let c2 = merged.iter().find(|r| r.case == "c2").expect("c2");
        assert_eq!(c2.result["y"], 3.0, "the later set wins");
        assert!(
            merged.iter().any(|r| r.case == "c/1"),
            "ids are kept, file names sanitised"
        );
        assert!(read_records(&base.join("missing")).is_err());
        let _ = std::fs::remove_dir_all(&base);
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
