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

pub mod feedback;
pub mod flat;
pub mod mass_fit;
pub mod plot;
pub mod push;
pub mod report;
pub mod run;
pub mod slope;
pub mod slow_push;

pub use report::{Figure, Section, Template};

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

fn grid_name(quick: bool) -> &'static str {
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

fn list(selected: &[&Experiment]) {
    for e in selected {
        println!(
            "{:<16} {:<10} quick {:>3} / full {:>3} cases  {}",
            e.name,
            e.thesis,
            (e.cases)(true).len(),
            (e.cases)(false).len(),
            e.title
        );
    }
}

/// The jobs of the selected experiments' grids that belong to `shard`, the
/// long cases first, and the total case count of the grids.
fn plan_jobs(
    selected: &[&Experiment],
    quick: bool,
    shard: Option<(usize, usize)>,
) -> (Vec<Job>, usize) {
    let mut jobs = Vec::new();
    let mut k = 0;
    for (e, experiment) in selected.iter().enumerate() {
        for case in (experiment.cases)(quick) {
            if in_shard(k, shard) {
                jobs.push(Job {
                    experiment: e,
                    case,
                });
            }
            k += 1;
        }
    }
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
    (jobs, k)
}

/// Run the selected grids (or the shard of them); `None` for a shard, which
/// only writes its records.
fn run_grids(
    args: &Args,
    selected: &[&Experiment],
    shard: Option<(usize, usize)>,
    wall: Instant,
) -> Result<Option<Vec<Record>>, ExpError> {
    let (jobs, total) = plan_jobs(selected, args.quick, shard);
    eprintln!(
        "experiments: {} case(s) of {} ({} grid{}), {} worker(s), output {}",
        jobs.len(),
        total,
        grid_name(args.quick),
        shard.map_or_else(String::new, |(i, n)| format!(", shard {i}/{n}")),
        args.jobs,
        args.out.display()
    );
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("creating {}: {e}", args.out.display()))?;
    let records = run_jobs(selected, jobs, args.quick, args.jobs, &args.out)?;
    if let Some((i, n)) = shard {
        println!(
            "shard {i}/{n}: {} case record(s) written under {} in {:.0} s; \
             build the report with `cargo xtask experiments --merge DIR...`",
            records.len(),
            args.out.join("raw").display(),
            wall.elapsed().as_secs_f64()
        );
        return Ok(None);
    }
    Ok(Some(records))
}

/// The records of the `--merge` directories (copied to `out`) and their grid.
fn merged(dirs: &[PathBuf], out: &Path) -> Result<(Vec<Record>, bool), ExpError> {
    let mut sets = Vec::new();
    for dir in dirs {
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
        write_record(out, r)?;
    }
    Ok((records, quick))
}

/// Whether `records` hold every case of the full grids of `selected`.
fn complete_full(selected: &[&Experiment], records: &[Record]) -> bool {
    selected.iter().all(|e| {
        (e.cases)(false).iter().all(|c| {
            records
                .iter()
                .any(|r| r.experiment == e.name && r.case == c.id)
        })
    })
}

/// Build the report with its figures linked under `link_prefix`, draw the
/// figures into `plot_dir` and write the markdown to `path`; returns the checks.
fn write_report(
    report: (&[&Experiment], &[Record], &str),
    quick: bool,
    link_prefix: &str,
    plot_dir: &Path,
    path: &Path,
) -> Result<Vec<(String, Check)>, ExpError> {
    let (selected, records, header) = report;
    let ctx = Ctx {
        link_prefix: link_prefix.into(),
        quick,
    };
    std::fs::create_dir_all(plot_dir)
        .map_err(|e| format!("creating {}: {e}", plot_dir.display()))?;
    let report = build_report(selected, records, &ctx, header)?;
    for figure in &report.figures {
        plot::render(plot_dir, figure)?;
    }
    std::fs::write(path, &report.markdown)
        .map_err(|e| format!("writing {}: {e}", path.display()))?;
    Ok(report.checks)
}

/// Print the checks; an error if one failed.
fn report_checks(checks: &[(String, Check)], wall: Instant) -> Result<(), ExpError> {
    let mut failed = 0;
    for (experiment, c) in checks {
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

/// Run the task.
pub fn run(args: &Args) -> Result<(), crate::TaskError> {
    plot::register_fonts()?;
    let all = registry();
    let selected = select(&all, &args.only)?;
    if args.list {
        list(&selected);
        return Ok(());
    }
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if shard.is_some() && !args.merge.is_empty() {
        return Err("--shard and --merge exclude each other".into());
    }
    let wall = Instant::now();
    let (records, quick, how) = if args.merge.is_empty() {
        let Some(records) = run_grids(args, &selected, shard, wall)? else {
            return Ok(());
        };
        let how = Provenance::Run {
            wall_s: wall.elapsed().as_secs_f64(),
            workers: args.jobs,
        };
        (records, args.quick, how)
    } else {
        let (records, quick) = merged(&args.merge, &args.out)?;
        (records, quick, Provenance::Merged)
    };
    let full = !quick && args.only.is_empty() && complete_full(&selected, &records);
    let header = header(&records, quick, &how)?;
    let report = (selected.as_slice(), records.as_slice(), header.as_str());
    let path = args.out.join("report.md");
    let checks = write_report(report, quick, "plots/", &args.out.join("plots"), &path)?;
    println!("report: {}", path.display());
    if !args.no_docs && (args.docs || full) {
        let docs = repo_root().join("docs");
        let (plots, path) = (docs.join("experiments"), docs.join("experiments.md"));
        write_report(report, quick, "experiments/", &plots, &path)?;
        println!("docs: {} and {}", path.display(), plots.display());
    }
    report_checks(&checks, wall)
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
