//! The arm-gesture experiment: prints its table (markdown).
//!
//! `cargo run -p omnimpc-testbench --release --example arms`

use omnimpc_testbench::arms::{arms_experiment, arms_table};
use omnimpc_testbench::closed_loop::CourseRun;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let runs = arms_experiment(&CourseRun::default())?;
    print!("{}", arms_table(&runs));
    Ok(())
}
