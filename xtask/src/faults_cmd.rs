//! `cargo xtask faults`: the closed loop on the simulated robot under each
//! fault (`omnimpc_testbench::faults`), one row per fault and scenario;
//! docs/faults.md.

use std::path::PathBuf;

use omnimpc_controller::Config;
use omnimpc_testbench::faults::{Fault, Scenario, fault_table, run_fault};

/// The arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print the rows as JSON instead of a Markdown table.
    #[arg(long)]
    json: bool,
    /// Controller configuration (TOML); default: the built-in defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run only these faults (names as in the table, comma-separated).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
}

/// Run the faults and print the table.
pub fn run(args: &Args) -> Result<(), crate::TaskError> {
    let config = match &args.config {
        Some(path) => Config::from_toml_file(path)?,
        None => Config::default(),
    };
    let all = Fault::all();
    for name in &args.only {
        if !all.iter().any(|f| &f.name() == name) {
            let names: Vec<String> = all.iter().map(|f| f.name()).collect();
            return Err(format!("--only: no fault {name:?} (faults: {})", names.join(", ")).into());
        }
    }
    let mut rows = Vec::new();
    for fault in all {
        if !args.only.is_empty() && !args.only.contains(&fault.name()) {
            continue;
        }
        for scenario in Scenario::ALL {
            rows.push(run_fault(fault, scenario, &config)?);
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print!("{}", fault_table(&rows));
    }
    Ok(())
}
