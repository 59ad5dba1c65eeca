//! The previewed-reference experiment: prints its table (markdown).
//!
//! `cargo run -p omnimpc-testbench --release --example preview`

use omnimpc_testbench::closed_loop::CourseRun;
use omnimpc_testbench::preview::{preview_experiment, preview_table};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let runs = preview_experiment(&CourseRun::default())?;
    print!("{}", preview_table(&runs));
    Ok(())
}
