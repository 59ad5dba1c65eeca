//! `cargo xtask bench`: solve the QP sequence of every export scenario, at
//! several horizons, warm-started with the active-set solver and with
//! clarabel, and report per (scenario, N, backend) the solve-time median and
//! p99, the largest iteration count and how far the two backends are apart.
//! The sequences are generated in process (`omnimpc_testbench::qp_bench`), not read from
//! exported files.

use std::io::Write;
use std::path::PathBuf;

use omnimpc_controller::Config;
use omnimpc_qp_formulation::{ClarabelSettings, ClarabelSolver, QpSolver};
use omnimpc_supervisor::scenario::Scenario;
use omnimpc_testbench::qp_bench::{
    ACTIVE_SET_MAX_ITERATIONS, Agreement, BenchError, QpSequence, SequenceRun,
    bench_active_set_with, compare,
};
use serde::Serialize;

use crate::TaskError;

mod cycle;
mod markdown;

/// Arguments of `bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// One JSON object per line instead of the table.
    #[arg(long)]
    json: bool,
    /// Instead of the QP table: the whole `Controller::step` in tilting
    /// cycles, every strategy with a search, one thread and two
    /// (`omnimpc_testbench::tilting_bench`; Markdown, or JSON with `--json`;
    /// `--repeat` passes): the table of docs/supervisor.md.
    #[arg(long)]
    tilting: bool,
    /// The benchmark page in Markdown (the machine, the settings and one
    /// table): `cargo xtask bench --markdown > docs/benchmarks.md`.
    #[arg(long, conflicts_with = "json")]
    markdown: bool,
    /// With `--markdown`: a page in a minute or two (the QP scenarios
    /// ramp and tilt at N = 16 unless given, one run of each real-time
    /// factor, no instruction count).
    #[arg(long, requires = "markdown")]
    quick: bool,
    /// Comma-separated scenarios (ramp, infeasible, slope, tilt) or all.
    #[arg(long, default_value = "all")]
    scenarios: String,
    /// Comma-separated horizons N (steps).
    #[arg(long, default_value = "16,20,30")]
    horizons: String,
    /// Passes over each sequence per backend (each pass starts cold); the
    /// timing statistics are over all passes, the comparison over the first.
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// Clarabel's gap and feasibility tolerance (`ClarabelSettings::tolerance`).
    #[arg(long, default_value_t = ClarabelSettings::default().tolerance)]
    clarabel_tolerance: f64,
    /// Polish clarabel's points (`ClarabelSettings::polish`: the
    /// equality-constrained QP on its active set, solved exactly); the
    /// polish is inside clarabel's timed solve.
    #[arg(long)]
    clarabel_polish: bool,
    /// Controller configuration (TOML); default: Pepper's defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Time the active-set solver only (no clarabel run, no agreement
    /// columns): for profiling the active set, e.g. under callgrind.
    #[arg(long)]
    no_clarabel: bool,
    /// Time the active-set solver with its slack elimination off
    /// (`ActiveSetSettings::eliminate_slacks = false`: the softened QP is
    /// solved as it is), for comparison.
    #[arg(long)]
    no_slack_elimination: bool,
}

/// One output line (`--json`): the first seven keys are the interface. The
/// diffs (active set against clarabel, over the cycles both solved) are the
/// same on both backends' lines; `null` when no cycle was solved by both.
#[derive(Serialize)]
struct Row<'a> {
    scenario: &'a str,
    horizon: usize,
    backend: &'a str,
    median_us: f64,
    p99_us: f64,
    iterations_max: usize,
    max_rel_objective_diff: f64,
    max_solution_diff: f64,
    max_rel_objective_diff_cycle: usize,
    max_solution_diff_cycle: usize,
    max_solution_diff_variable: usize,
    compared_cycles: usize,
    clarabel_tolerance: f64,
    n: usize,
    m: usize,
    cycles: usize,
    solves: usize,
    prepares: usize,
    failed_solves: usize,
    max_us: f64,
    warm_median_us: f64,
    warm_p99_us: f64,
    /// Median and p99 of each cycle's fastest warm solve over the passes
    /// (`SequenceRun::warm_times_min_over_passes`; with `--repeat 1` the same
    /// as the warm figures).
    warm_min_median_us: f64,
    warm_min_p99_us: f64,
    active_set_max_iterations: usize,
}

fn parse_scenarios(text: &str) -> Result<Vec<Scenario>, BenchError> {
    let mut out = Vec::new();
    for name in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        if name == "all" {
            out.extend(Scenario::ALL);
            continue;
        }
        out.push(Scenario::from_name(name).ok_or_else(|| {
            BenchError::Argument(format!(
                "unknown scenario {name:?}: expected ramp, infeasible, slope, tilt or all"
            ))
        })?);
    }
    let mut seen = Vec::new();
    out.retain(|s| {
        let new = !seen.contains(s);
        seen.push(*s);
        new
    });
    if out.is_empty() {
        return Err(BenchError::Argument("--scenarios names no scenario".into()));
    }
    Ok(out)
}

fn parse_horizons(text: &str) -> Result<Vec<usize>, BenchError> {
    let mut out = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let n: usize = item.parse().map_err(|_| {
            BenchError::Argument(format!("--horizons: {item:?} is not a positive integer"))
        })?;
        if n == 0 {
            return Err(BenchError::Argument(
                "--horizons: N must be at least 1".into(),
            ));
        }
        if !out.contains(&n) {
            out.push(n);
        }
    }
    if out.is_empty() {
        return Err(BenchError::Argument("--horizons names no horizon".into()));
    }
    Ok(out)
}

fn row<'a>(
    sequence: &QpSequence,
    run: &'a SequenceRun,
    agreement: &Agreement,
    clarabel_tolerance: f64,
) -> Row<'a> {
    let all = run.all_times();
    let warm = run.warm_times();
    let warm_min = run.warm_times_min_over_passes();
    let (n, m) = sequence.size();
    Row {
        scenario: run.scenario,
        horizon: run.horizon,
        backend: run.backend,
        median_us: all.median_us,
        p99_us: all.p99_us,
        iterations_max: run.iterations_max(),
        max_rel_objective_diff: agreement.max_rel_objective_diff,
        max_solution_diff: agreement.max_solution_diff,
        max_rel_objective_diff_cycle: agreement.objective_cycle,
        max_solution_diff_cycle: agreement.solution_cycle,
        max_solution_diff_variable: agreement.solution_variable,
        compared_cycles: agreement.compared,
        clarabel_tolerance,
        n,
        m,
        cycles: sequence.len(),
        solves: all.count,
        prepares: run.prepares(),
        failed_solves: run.failures.len(),
        max_us: all.max_us,
        warm_median_us: warm.median_us,
        warm_p99_us: warm.p99_us,
        warm_min_median_us: warm_min.median_us,
        warm_min_p99_us: warm_min.p99_us,
        active_set_max_iterations: ACTIVE_SET_MAX_ITERATIONS,
    }
}

/// The table's columns: name, width, left-aligned.
const COLUMNS: [(&str, usize, bool); 18] = [
    ("scenario", 10, true),
    ("N", 3, false),
    ("n", 4, false),
    ("m", 4, false),
    ("cycles", 6, false),
    ("backend", 10, true),
    ("solves", 6, false),
    ("prep", 4, false),
    ("fail", 4, false),
    ("median_us", 10, false),
    ("p99_us", 10, false),
    ("max_us", 10, false),
    ("warm_med", 10, false),
    ("warm_p99", 10, false),
    ("min_p99", 8, false),
    ("it_max", 6, false),
    ("rel_obj", 9, false),
    ("max_dx", 9, false),
];

/// The cells of a row, in the order of [`COLUMNS`].
fn cells(r: &Row<'_>) -> [String; 18] {
    let us = |v: f64| format!("{v:.1}");
    let diff = |v: f64| format!("{v:.1e}");
    [
        r.scenario.to_string(),
        r.horizon.to_string(),
        r.n.to_string(),
        r.m.to_string(),
        r.cycles.to_string(),
        r.backend.to_string(),
        r.solves.to_string(),
        r.prepares.to_string(),
        r.failed_solves.to_string(),
        us(r.median_us),
        us(r.p99_us),
        us(r.max_us),
        us(r.warm_median_us),
        us(r.warm_p99_us),
        us(r.warm_min_p99_us),
        r.iterations_max.to_string(),
        diff(r.max_rel_objective_diff),
        diff(r.max_solution_diff),
    ]
}

/// `texts` padded to the columns' widths, separated by a space.
fn aligned<'a>(texts: impl Iterator<Item = &'a str>) -> String {
    let padded: Vec<String> = texts
        .zip(COLUMNS)
        .map(|(t, (_, width, left))| {
            if left {
                format!("{t:<width$}")
            } else {
                format!("{t:>width$}")
            }
        })
        .collect();
    padded.join(" ")
}

fn print_table_header(out: &mut impl Write, repeat: usize) -> std::io::Result<()> {
    writeln!(
        out,
        "# warm-started solves of every cycle; active-set iteration cap {ACTIVE_SET_MAX_ITERATIONS} (for the cold first solve of each structure); {repeat} pass(es) per backend"
    )?;
    writeln!(
        out,
        "# times: the solve call alone (wall clock), all successful solves / warm = solves not right after a prepare / min_p99 = p99 of each cycle's fastest warm solve over the passes (robust to the machine's stalls; use --repeat 10 or more); fail = failed solves (not timed, not compared; see stderr); diffs: active set vs clarabel, |f_as - f_cl| / max(1, |f_cl|) and max |x_as - x_cl|"
    )?;
    writeln!(out, "{}", aligned(COLUMNS.iter().map(|c| c.0)))
}

fn print_table_row(out: &mut impl Write, r: &Row<'_>) -> std::io::Result<()> {
    let cells = cells(r);
    writeln!(out, "{}", aligned(cells.iter().map(String::as_str)))
}

/// The solver runs of one (scenario, horizon): the sequence, one run per
/// backend, and their agreement.
fn bench_case(
    args: &Args,
    config: &Config,
    scenario: Scenario,
    horizon: usize,
    progress: &str,
) -> Result<(QpSequence, Vec<SequenceRun>, Agreement), TaskError> {
    let name = scenario.name();
    eprintln!("{progress} {name} N = {horizon}: generating the QP sequence");
    let sequence = QpSequence::generate(scenario, config, horizon)?;
    let positions: Vec<usize> = (0..sequence.len()).collect();
    let mut active_set = bench_active_set_with(!args.no_slack_elimination)?;
    let mut clarabel = ClarabelSolver::new(ClarabelSettings {
        tolerance: args.clarabel_tolerance,
        polish: args.clarabel_polish,
        ..ClarabelSettings::default()
    })
    .map_err(BenchError::Settings)?;
    let mut runs = Vec::with_capacity(2);
    let solvers: Vec<&mut dyn QpSolver> = if args.no_clarabel {
        vec![&mut active_set]
    } else {
        vec![&mut active_set, &mut clarabel]
    };
    for solver in solvers {
        eprintln!(
            "{progress} {name} N = {horizon}: {} cycles ({} structures), {} x {}",
            sequence.len(),
            sequence.structure_count(),
            args.repeat,
            solver.name()
        );
        let run = sequence.solve_with(solver, &positions, args.repeat)?;
        for failure in run.failures.iter().take(3) {
            eprintln!("warning: {failure}");
        }
        if run.failures.len() > 3 {
            eprintln!(
                "warning: {} more failed {} solves in {name} N = {horizon}",
                run.failures.len() - 3,
                solver.name(),
            );
        }
        runs.push(run);
    }
    if let Some(r) = active_set.slack_elimination() {
        eprintln!(
            "{progress} {name} N = {horizon}: active set, last pass: the hard problem ({} slacks removed, {} rows) answered {} solves, the softened one {}",
            r.slacks, r.hard_rows, r.hard_solves, r.soft_solves
        );
    }
    let no_agreement = Agreement {
        compared: 0,
        max_rel_objective_diff: f64::NAN,
        objective_cycle: 0,
        max_solution_diff: f64::NAN,
        solution_cycle: 0,
        solution_variable: 0,
    };
    let agreement = match runs.as_slice() {
        [a, b] => match compare(&sequence, a, b) {
            Ok(a) => a,
            Err(e) => {
                // no cycle solved by both: report the timings, no diffs
                eprintln!("warning: {e}");
                no_agreement
            }
        },
        // --no-clarabel: noted once before the first scenario
        _ => no_agreement,
    };
    Ok((sequence, runs, agreement))
}

/// Run the benchmark.
pub fn run(args: &Args) -> Result<(), TaskError> {
    if args.tilting {
        return run_tilting(args);
    }
    let quick = args.quick && args.scenarios == "all" && args.horizons == "16,20,30";
    let scenarios = parse_scenarios(if quick { "ramp,tilt" } else { &args.scenarios })?;
    let horizons = parse_horizons(if quick { "16" } else { &args.horizons })?;
    if args.repeat == 0 {
        return Err(BenchError::Argument("--repeat must be at least 1".into()).into());
    }
    let config = match &args.config {
        Some(path) => Config::from_toml_file(path).map_err(BenchError::from)?,
        None => Config::default(),
    };
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if args.markdown {
        markdown::print_header(&mut out, args)?;
    } else if !args.json {
        print_table_header(&mut out, args.repeat)?;
    }
    out.flush()?;
    if args.no_clarabel {
        eprintln!("# clarabel not run (--no-clarabel): agreement columns are NaN");
    }
    let total = scenarios.len() * horizons.len();
    let mut done = 0usize;
    for &scenario in &scenarios {
        for &horizon in &horizons {
            done += 1;
            let progress = format!("[{done}/{total}]");
            let (sequence, runs, agreement) =
                bench_case(args, &config, scenario, horizon, &progress)?;
            for run in &runs {
                let r = row(&sequence, run, &agreement, args.clarabel_tolerance);
                if args.markdown {
                    markdown::print_row(&mut out, &r)?;
                } else if args.json {
                    serde_json::to_writer(&mut out, &r)?;
                    writeln!(out)?;
                } else {
                    print_table_row(&mut out, &r)?;
                }
            }
            out.flush()?;
        }
    }
    if args.markdown {
        markdown::print_footer(&mut out)?;
        crate::bench_cpu_cmd::print_page_section(&mut out)?;
        cycle::print_section(&mut out, args.quick)?;
    }
    Ok(())
}

/// `--tilting`: the tilting-step table.
fn run_tilting(args: &Args) -> Result<(), TaskError> {
    let rows = omnimpc_testbench::tilting_bench::run(args.repeat.max(1))?;
    if args.json {
        for r in &rows {
            println!("{}", serde_json::to_string(r)?);
        }
    } else {
        let budget = Config::default().supervisor.tilting_budget_us;
        print!(
            "{}",
            omnimpc_testbench::tilting_bench::markdown(&rows, budget)
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arguments_are_parsed_and_rejected_with_a_message() {
        assert_eq!(parse_scenarios("all").unwrap(), Scenario::ALL.to_vec());
        assert_eq!(
            parse_scenarios("tilt, ramp,tilt").unwrap(),
            vec![Scenario::Tilt, Scenario::Ramp]
        );
        assert!(
            parse_scenarios("ramp,walk")
                .unwrap_err()
                .to_string()
                .contains("walk")
        );
        assert!(parse_scenarios(",").is_err());
        assert_eq!(parse_horizons("16,20,30").unwrap(), vec![16, 20, 30]);
        assert!(parse_horizons("16,0").is_err());
        assert!(parse_horizons("x").is_err());
        assert!(parse_horizons("").is_err());
    }
}
