//! `cargo xtask bench-cpu`: the figures of this build for its CPU target
//! (`omnimpc_testbench::cpu_bench`): one JSON line (`--save LABEL` keeps it
//! as `docs/benchmarks-cpu/LABEL.json`), or the table of several builds'
//! lines. `cargo xtask bench --markdown` ends the benchmark page with the
//! table of the saved builds (docs/benchmarks.md, "Builds for other CPUs").

use std::io::Write;
use std::path::{Path, PathBuf};

use omnimpc_controller::Config;
use omnimpc_supervisor::scenario::Scenario;
use omnimpc_testbench::cpu_bench::{CpuFigures, cpu_table, measure};

/// The arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Passes over each solver sequence.
    #[arg(long, default_value_t = 3)]
    passes: usize,
    /// Also save the line as `docs/benchmarks-cpu/LABEL.json` (the page's
    /// columns: `default`, `x86-64-v2`, `silvermont`).
    #[arg(long)]
    save: Option<String>,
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
    let line = serde_json::to_string(&figures)?;
    println!("{line}");
    if let Some(label) = &args.save {
        let path = saved_dir().join(format!("{label}.json"));
        std::fs::write(&path, format!("{line}\n"))
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

/// Where `--save` keeps the builds' lines.
fn saved_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/benchmarks-cpu")
}

/// The builds the page shows, in column order (`RUSTFLAGS="-C target-cpu=..."`).
const PAGE_BUILDS: [&str; 3] = ["default", "x86-64-v2", "silvermont"];

/// The benchmark page's section on builds for other CPUs, from the saved
/// lines (nothing if none is saved).
pub fn print_page_section(out: &mut impl Write) -> Result<(), crate::TaskError> {
    let mut builds = Vec::new();
    for label in PAGE_BUILDS {
        let path = saved_dir().join(format!("{label}.json"));
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let figures: CpuFigures =
            serde_json::from_str(text.trim()).map_err(|e| format!("{}: {e}", path.display()))?;
        builds.push((label.to_owned(), figures));
    }
    if builds.is_empty() {
        return Ok(());
    }
    writeln!(out)?;
    writeln!(out, "## Builds for other CPUs (`cargo xtask bench-cpu`)")?;
    writeln!(out)?;
    writeln!(
        out,
        "The same code built for the default x86-64 target (SSE2), with `RUSTFLAGS=\"-C target-cpu=x86-64-v2\"` (SSE4.2, no AVX) and with `-C target-cpu=silvermont` (Pepper's Atom E3845: SSE4.2, no AVX), each run on this machine by `cargo xtask bench-cpu --save LABEL` from the build's own target directory. The active-set solver picks its AVX2 kernels at run time when the CPU has them, whatever the build: the rows \"no vector kernels\" (`[solver.active_set] vector_extensions = false`) are the code a CPU without AVX2 runs. Active set: warm solves of the ramp and tilt sequences at N = 16, 3 passes; step: `Controller::step` wall clock over the standard course on flat ground (1000 cycles). A faster core than the Atom runs every column: the columns compare the builds, not the robot's CPU."
    )?;
    writeln!(out)?;
    write!(out, "{}", cpu_table(&builds))?;
    Ok(())
}
