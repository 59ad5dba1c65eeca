//! `cargo xtask experiments`: the command line of the thesis's chapter V
//! experiments (`omnimpc_testbench::experiments`: the grids, runners and
//! summaries). Here: the arguments, the progress bar, the case records on
//! disk (`--shard I/N`, `--merge DIR...`), the figures drawn with plotters
//! (`plot.rs`) and the report written to `docs/experiments.md`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use omnimpc_testbench::experiments::{
    Check, Ctx, ExpError, Experiment, Provenance, Record, build_report, complete_full, grid_name,
    header, merge_records, parse_shard, plan_jobs, registry, select,
};

pub mod plot;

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

/// Run `jobs` on `workers` threads with a progress bar (a line per case
/// when stderr is not a terminal), writing each record under `out`.
fn run_with_progress(
    jobs: Vec<omnimpc_testbench::experiments::Job>,
    quick: bool,
    workers: usize,
    out: &Path,
) -> Result<Vec<Record>, ExpError> {
    let total = jobs.len();
    let bar = std::io::stderr().is_terminal().then(|| {
        let bar = indicatif::ProgressBar::new(total as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} {msg}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar
    });
    let mut records = Vec::with_capacity(total);
    let mut first_error: Option<ExpError> = None;
    omnimpc_testbench::experiments::run_jobs(jobs, quick, workers, |result| match result {
        Ok(record) => {
            match &bar {
                Some(bar) => {
                    bar.set_message(format!("{} {}", record.experiment, record.case));
                    bar.inc(1);
                }
                None => eprintln!(
                    "{}/{} {} {} ({:.1} s)",
                    records.len() + 1,
                    total,
                    record.experiment,
                    record.case,
                    record.wall_s
                ),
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
    });
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(records),
    }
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
    let mut records = run_with_progress(jobs, args.quick, args.jobs, &args.out)?;
    // In the order of `--merge` (by experiment and case), not the order the
    // workers finished in: the report of a run and of its merged records agree.
    records.sort_by(|a, b| (&a.experiment, &a.case).cmp(&(&b.experiment, &b.case)));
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
}
