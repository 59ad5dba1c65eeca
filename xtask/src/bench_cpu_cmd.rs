//! `cargo xtask bench-cpu`: the figures of this build for its CPU target
//! (`omnimpc_testbench::cpu_bench`): one JSON line, or the benchmark page's
//! table of several builds' lines (docs/benchmarks.md, "Builds for other CPUs").

use std::path::PathBuf;

use omnimpc_controller::Config;
use omnimpc_supervisor::scenario::Scenario;
use omnimpc_testbench::cpu_bench::{CpuFigures, cpu_table, measure};

/// The arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Passes over each solver sequence.
    #[arg(long, default_value_t = 3)]
    passes: usize,
    /// Instead of measuring: the Markdown table of these `LABEL=FILE` pairs
    /// (each file one JSON line of `bench-cpu`), in column order.
    #[arg(long, num_args = 1..)]
    table: Vec<String>,
}

/// Measure and print one JSON line, or print the table.
pub fn run(args: &Args) -> Result<(), crate::TaskError> {
    if !args.table.is_empty() {
        let mut builds = Vec::new();
        for pair in &args.table {
            let (label, file) = pair
                .split_once('=')
                .ok_or_else(|| format!("--table: {pair:?} is not LABEL=FILE"))?;
            let path = PathBuf::from(file);
            let text =
                std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            let figures: CpuFigures = serde_json::from_str(text.trim())
                .map_err(|e| format!("{}: {e}", path.display()))?;
            builds.push((label.to_owned(), figures));
        }
        print!("{}", cpu_table(&builds));
        return Ok(());
    }
    let figures = measure(
        &Config::default(),
        &[Scenario::Ramp, Scenario::Tilt],
        args.passes,
    )?;
    println!("{}", serde_json::to_string(&figures)?);
    Ok(())
}
