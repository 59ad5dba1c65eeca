//! Record a short closed-loop run to an MCAP file, then replay the log
//! through the whole pipeline and tell whether the recomputed commands are
//! bit for bit the recorded ones (the exit status says so too).
//!
//! `cargo run --release -p omnimpc-testbench --example replay_log`

use omnimpc_controller::{Config, Course};
use omnimpc_sim::SimSettings;
use omnimpc_testbench::TestbenchError;
use omnimpc_testbench::closed_loop::{CourseRun, run_course};
use omnimpc_testbench::replay::replay;

fn main() -> Result<std::process::ExitCode, TestbenchError> {
    let path = std::env::temp_dir().join(format!("omnimpc-replay-{}.mcap", std::process::id()));
    let run = CourseRun {
        config: Config::default(),
        sim: SimSettings::default(),
        course: Course::step(0.3, 0.0, 0.2, 2.0),
    };
    let recorded = run_course(&run, Some(&path))?;
    println!("recorded {} cycles to {}", recorded.cycles, path.display());
    let summary = replay(&path, None, None)?;
    // the log is no longer needed; a failure to remove it is not an error of the replay
    let _ = std::fs::remove_file(&path);
    println!(
        "replayed {} frames ({:.1} s) with the configuration from the {}",
        summary.frames, summary.duration_s, summary.config_source
    );
    println!(
        "commands bit-identical: {} (largest difference {:?})",
        if summary.bit_identical { "yes" } else { "no" },
        summary.max_command_diff
    );
    Ok(if summary.bit_identical {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::FAILURE
    })
}
