//! The whole-cycle section of the benchmark page (issue 21): `Controller::step`
//! per kind of cycle over recorded runs, the tilting cycles per strategy,
//! the replay and simulation real-time factors, the allocations per step
//! (this binary's counting allocator) and the instructions per step
//! (callgrind, when `valgrind` is installed and `--quick` is not given).

use std::io::Write;
use std::path::Path;
use std::process::Command;

use omnimpc_controller::{Config, Course};
use omnimpc_testbench::closed_loop::{CourseRun, run_course};
use omnimpc_testbench::stats::{percentile, sorted};
use omnimpc_testbench::step_bench::{TimedStep, markdown_rows, record_runs, time_steps_counted};

use crate::TaskError;

/// The function whose calls callgrind counts.
const STEP_SYMBOL: &str = "omnimpc_controller::controller::Controller::step";

/// Print the section; `runs` passes of the real-time factors (median).
pub fn print_section(out: &mut impl Write, quick: bool) -> Result<(), TaskError> {
    let passes = if quick { 1 } else { 5 };
    writeln!(out)?;
    writeln!(out, "## The whole cycle")?;
    writeln!(out)?;
    step_table(out)?;
    tilting_table(out)?;
    let dir = std::env::temp_dir().join(format!("omnimpc-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let log = dir.join("demo.mcap");
    factors(out, &log, passes)?;
    if quick {
        writeln!(out)?;
        writeln!(out, "Instructions per step: not counted (`--quick`).")?;
    } else {
        instructions(out, &log, &dir)?;
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

/// `Controller::step` per run and kind of cycle, and the allocations.
fn step_table(out: &mut impl Write) -> Result<(), TaskError> {
    let runs = record_runs()?;
    let counting = omnimpc_alloc_counter::is_counting();
    let mut all: Vec<TimedStep> = Vec::new();
    let mut allocations = 0usize;
    writeln!(
        out,
        "`Controller::step`, wall clock, µs (median, p99, max by nearest rank), over every cycle of runs recorded once in the closed loop (defaults, N = 16) and replayed into a fresh controller (`omnimpc_testbench::step_bench`; criterion: `cargo bench -p omnimpc-testbench --bench step`): the standard course (stand, 0.5 m/s, a turn at 0.3 m/s and 0.6 rad/s, a stop) on flat ground and on a 5° slope, and the three tilting pushes of the tilting bench. balanced: balanced cycles without a yaw replan; replan: with one (the rows turned, the solver's row data updated); tilting: the impact search (unified, no clock: every candidate); other: landing, safe stop; all cycles: every cycle of the run, whatever its kind (the course with a turn: the flat and slope runs)."
    )?;
    writeln!(out)?;
    writeln!(out, "| run | mode | steps | median | p99 | max |")?;
    writeln!(out, "|---|---|---:|---:|---:|---:|")?;
    for run in &runs {
        let (steps, allocated) =
            time_steps_counted(run, &omnimpc_alloc_counter::thread_allocations)?;
        allocations += allocated;
        write!(out, "{}", markdown_rows(&run.name, &steps))?;
        all.extend(steps);
    }
    write!(out, "{}", markdown_rows("all", &all))?;
    writeln!(out)?;
    if counting {
        writeln!(
            out,
            "Allocations per step: {allocations} in {} steps (the counting allocator of `crates/alloc-counter`, installed in `xtask`; the allocation tests of each crate prove 0 in every mode).",
            all.len()
        )?;
    } else {
        writeln!(
            out,
            "Allocations per step: not counted (no counting allocator)."
        )?;
    }
    Ok(())
}

/// The tilting cycles per strategy and thread count, the budget in force.
fn tilting_table(out: &mut impl Write) -> Result<(), TaskError> {
    let rows = omnimpc_testbench::tilting_bench::run(1)?;
    let budget = Config::default().supervisor.tilting_budget_us;
    writeln!(out)?;
    write!(
        out,
        "{}",
        omnimpc_testbench::tilting_bench::markdown(&rows, budget)
    )?;
    Ok(())
}

/// The replay and simulation real-time factors (median of `passes`).
fn factors(out: &mut impl Write, log: &Path, passes: usize) -> Result<(), TaskError> {
    let run = CourseRun {
        config: Config::default(),
        sim: Default::default(),
        course: Course::standard(),
    };
    run_course(&run, Some(log))?;
    let sim = omnimpc_testbench::throughput::closed_loop_bench(&run, passes)?;
    let mut replay = Vec::new();
    let mut replay_cpu = Vec::new();
    let mut identical = true;
    for _ in 0..passes {
        let summary = omnimpc_testbench::replay::replay(log, None, None)?;
        identical &= summary.bit_identical;
        replay.push(summary.realtime_factor);
        replay_cpu.extend(summary.cpu_realtime_factor);
    }
    // the runs' factors, `decimals` after the point
    let list = |v: &[f64], decimals: usize| {
        v.iter()
            .map(|x| format!("{x:.decimals$}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let median_of = |v: &[f64]| percentile(&sorted(v.to_vec()), 50.0);
    writeln!(out)?;
    writeln!(
        out,
        "Replay (`omnimpc_testbench::replay::replay` of the standard course's log, flat, 10 s; the log's duration over the replay loop's time): median {:.0}× real time over wall time in {passes} run(s) ({}); over the thread's CPU time {} ({}); commands bit-identical: {}.",
        median_of(&replay),
        list(&replay, 0),
        if replay_cpu.len() == replay.len() {
            format!("{:.0}×", median_of(&replay_cpu))
        } else {
            "not available".to_string()
        },
        list(&replay_cpu, 0),
        if identical { "yes" } else { "no" }
    )?;
    let wall: Vec<f64> = sim.runs.iter().map(|r| r.realtime_factor).collect();
    let cpu: Vec<f64> = sim
        .runs
        .iter()
        .filter_map(|r| r.cpu_realtime_factor)
        .collect();
    writeln!(out)?;
    writeln!(
        out,
        "Simulation (the testbench's closed loop on the standard course, flat, 10 s, set-up apart: `omnimpc_testbench::throughput::closed_loop_bench`, also `cargo xtask sim --bench`): median {:.1}× real time over wall time in {passes} run(s) ({}); over the thread's CPU time {} ({}).",
        sim.median_realtime_factor,
        list(&wall, 1),
        sim.median_cpu_realtime_factor
            .map_or("not available".to_string(), |f| format!("{f:.1}×")),
        list(&cpu, 1)
    )?;
    Ok(())
}

/// Instructions per step by callgrind over the replay of `log`: one dump
/// per call of `step`, the median, p99 and max, and the yaw-replan cycles
/// (those whose dump names the solver's `update_constraint*`,
/// `update_turned_rows` or `load_turned_rows`), with and without cycle 1.
fn instructions(out: &mut impl Write, log: &Path, dir: &Path) -> Result<(), TaskError> {
    writeln!(out)?;
    let exe = std::env::current_exe()?;
    let base = dir.join("cg.out");
    let status = Command::new("valgrind")
        .arg("--tool=callgrind")
        // every dump names its functions in full (else a name is written
        // once and later dumps refer to it by number)
        .arg("--compress-strings=no")
        .arg(format!("--callgrind-out-file={}", base.display()))
        .arg(format!("--toggle-collect={STEP_SYMBOL}"))
        .arg(format!("--dump-after={STEP_SYMBOL}"))
        .arg(&exe)
        .arg("replay")
        .arg(log)
        .arg("--json")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status();
    if !status.is_ok_and(|s| s.success()) {
        writeln!(
            out,
            "Instructions per step: not counted (`valgrind` not available)."
        )?;
        return Ok(());
    }
    let mut steps: Vec<(usize, f64, bool)> = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let Some(index) = name
            .strip_prefix("cg.out.")
            .and_then(|k| k.parse::<usize>().ok())
        else {
            continue;
        };
        let text = std::fs::read_to_string(&path)?;
        let total = text
            .lines()
            .find_map(|l| l.strip_prefix("totals: "))
            .and_then(|t| t.trim().parse::<f64>().ok());
        let replan = text.lines().any(|l| {
            l.starts_with("fn=") && (l.contains("update_constraint") || l.contains("turned_rows"))
        });
        if let Some(total) = total {
            steps.push((index, total, replan));
        }
    }
    steps.sort_by_key(|s| s.0);
    let all = sorted(steps.iter().map(|s| s.1).collect());
    let replans: Vec<f64> = steps.iter().filter(|s| s.2).map(|s| s.1).collect();
    let mean = replans.iter().sum::<f64>() / replans.len().max(1) as f64;
    // without cycle 1 (dump 1: the first load, construction rather than a replan)
    let later: Vec<f64> = steps
        .iter()
        .filter(|s| s.2 && s.0 > 1)
        .map(|s| s.1)
        .collect();
    let later_mean = later.iter().sum::<f64>() / later.len().max(1) as f64;
    writeln!(
        out,
        "Instructions per step (callgrind, `--toggle-collect` and `--dump-after` on `{STEP_SYMBOL}`, over the replay of that log, {} steps; independent of the machine's load): median {:.0} k, p99 {:.0} k, max {:.0} k; the {} yaw-replan cycles (and the cycles that load new rows) {:.0} k on average, {:.0} k over the {} without cycle 1 (the first load, construction rather than a replan) (docs/controller.md gives the recipe).",
        all.len(),
        percentile(&all, 50.0) * 1e-3,
        percentile(&all, 99.0) * 1e-3,
        all.last().copied().unwrap_or(0.0) * 1e-3,
        replans.len(),
        mean * 1e-3,
        later_mean * 1e-3,
        later.len()
    )?;
    Ok(())
}
