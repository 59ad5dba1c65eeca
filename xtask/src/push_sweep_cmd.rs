//! `cargo xtask push --sweep`: issue 19's push sweep over plant variants
//! (`omnimpc_testbench::push_sweep`), sharded and merged like `cargo xtask
//! experiments` (the same record files, `write_record` / `read_records`).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use omnimpc_testbench::experiments::{ExpError, merge_records, parse_shard};
use omnimpc_testbench::push_sweep::{SweepGrid, parse_strategy, run_sweep, sweep_table};

use crate::experiments::{read_records, write_record};

/// The sweep's arguments (flattened into `cargo xtask push`).
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// Start from the quick grid (nominal, torque-6, mu-0.5; 8 / 12 / 16 N·s;
    /// 0.15 s) instead of the full one; the lists below override either.
    #[arg(long)]
    quick: bool,
    /// Plant variants, comma-separated, or `all`.
    #[arg(long)]
    variants: Option<String>,
    /// Push directions, degrees, comma-separated (default: the 8 of 45°).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    directions: Vec<f64>,
    /// Push durations, s, comma-separated.
    #[arg(long, value_delimiter = ',')]
    durations: Vec<f64>,
    /// Impulses, N·s, comma-separated.
    #[arg(long, value_delimiter = ',')]
    impulses: Vec<f64>,
    /// Strategies, comma-separated (none, balanced_only, supervisor, unified, unified_search).
    #[arg(long, value_delimiter = ',')]
    strategies: Vec<String>,
    /// Run only the cases whose index `k` has `k % N == I - 1` (`I/N`, 1-based).
    #[arg(long)]
    shard: Option<String>,
    /// Build the table from the records under these output directories instead of running.
    #[arg(long, num_args = 1..)]
    merge: Vec<PathBuf>,
    /// Output directory of the case records (`raw/push_sweep/`).
    #[arg(long, default_value = "target/push-sweep")]
    out: PathBuf,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
}

fn grid(args: &SweepArgs) -> Result<SweepGrid, ExpError> {
    let mut grid = if args.quick {
        SweepGrid::quick()
    } else {
        SweepGrid::full()
    };
    if let Some(list) = &args.variants {
        grid.variants = omnimpc_testbench::plant_variant::select_variants(list)?
            .iter()
            .map(|v| v.name.to_string())
            .collect();
    }
    if !args.directions.is_empty() {
        grid.directions_deg = args.directions.clone();
    }
    if !args.durations.is_empty() {
        grid.durations_s = args.durations.clone();
    }
    if !args.impulses.is_empty() {
        let mut impulses = args.impulses.clone();
        impulses.sort_by(f64::total_cmp);
        grid.impulses_n_s = impulses;
    }
    if !args.strategies.is_empty() {
        for s in &args.strategies {
            parse_strategy(s)?;
        }
        grid.strategies = args.strategies.clone();
    }
    for (name, v, ok) in grid
        .durations_s
        .iter()
        .map(|&d| ("--durations", d, d > 0.0 && d < 2.0))
        .chain(
            grid.directions_deg
                .iter()
                .map(|&d| ("--directions", d, true)),
        )
        .chain(
            grid.impulses_n_s
                .iter()
                .map(|&j| ("--impulses", j, j >= 0.0)),
        )
    {
        if !v.is_finite() || !ok {
            return Err(format!("{name} {v}: out of range").into());
        }
    }
    Ok(grid)
}

/// Run (a shard of) the sweep or merge records, then print the table.
pub fn run(args: &SweepArgs, json: bool) -> Result<(), crate::TaskError> {
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if shard.is_some() && !args.merge.is_empty() {
        return Err("--shard and --merge exclude each other".into());
    }
    let wall = Instant::now();
    let records = if args.merge.is_empty() {
        let grid = grid(args)?;
        let total = grid.cases().len();
        eprintln!(
            "push sweep: {total} case(s){}, {} worker(s), records under {}",
            shard.map_or_else(String::new, |(i, n)| format!(", shard {i}/{n}")),
            args.jobs,
            args.out.display()
        );
        let verbose = !std::io::stderr().is_terminal();
        let mut done = 0usize;
        let mut write_error = None;
        let records = run_sweep(&grid, shard, args.jobs, |record| {
            done += 1;
            if verbose && done.is_multiple_of(50) {
                eprintln!("{done} cases, {:.0} s", wall.elapsed().as_secs_f64());
            }
            if let Err(e) = write_record(&args.out, record) {
                write_error.get_or_insert(e);
            }
        })?;
        if let Some(e) = write_error {
            return Err(e);
        }
        if let Some((i, n)) = shard {
            println!(
                "shard {i}/{n}: {} case record(s) under {} in {:.0} s; \
                 the table: `cargo xtask push --sweep --merge DIR...`",
                records.len(),
                args.out.join("raw").display(),
                wall.elapsed().as_secs_f64()
            );
            return Ok(());
        }
        records
    } else {
        let mut sets = Vec::new();
        for dir in &args.merge {
            sets.push(read_records(dir)?);
        }
        merge_records(sets)
    };
    let table = sweep_table(&records)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&table)?);
    } else {
        print!("{}", table.markdown());
        eprintln!(
            "{} case(s) in {:.0} s",
            records.len(),
            wall.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
