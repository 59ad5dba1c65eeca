//! `cargo xtask ...`: omnimpc's developer and user tasks.
//!
//! Each subcommand lives in its own module with an `Args` struct and a `run`
//! function; this file only dispatches.

use clap::{Parser, Subcommand};

// Counts the allocations of `Controller::step` for the benchmark page
// (`bench --markdown`); a thread-local increment per allocation otherwise.
omnimpc_alloc_counter::install!();

mod bench;
mod bench_cpu_cmd;
mod demo;
mod episode_plot;
mod experiments;
mod faults_cmd;
mod model;
mod push_cmd;
mod push_sweep_cmd;
mod qp_export;
mod replay_cmd;
mod sim;

/// omnimpc tasks.
#[derive(Parser, Debug)]
#[command(
    name = "cargo xtask",
    version,
    about = "omnimpc developer and user tasks"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The main job: the closed-loop controller drives the simulated Pepper through the standard course, flat and on a 5° slope.
    Demo(demo::Args),
    /// Replay a recorded MCAP log through the full pipeline and compare the commands.
    Replay(replay_cmd::Args),
    /// Print the reduced model derived from the URDF (masses, heights, wheels, edges).
    Model(model::Args),
    /// Run a scripted MPC scenario (ramp, infeasible, slope, tilt, all) and export each cycle's QP and solution as JSON.
    QpExport(qp_export::Args),
    /// Run open-loop scenarios on the simulated Pepper (stand, stand-slope5, drive, push, all).
    Sim(sim::Args),
    /// Time both QP backends on the export scenarios' QP sequences (warm-started) and compare them.
    Bench(bench::Args),
    /// This build's figures for its CPU target (solver and whole step, µs), or the table comparing several builds (docs/benchmarks.md).
    BenchCpu(bench_cpu_cmd::Args),
    /// One closed-loop push on the simulated Pepper: max tilt, time on two wheels, impact velocity, base travel, recovered or fallen.
    Push(Box<push_cmd::Args>),
    /// The closed loop on the simulated robot under each fault (dropouts, NaN bursts, stuck encoders, IMU faults, jitter, clock glitches, slip, saturation, solver cap, extreme limits): outcome, worst command, diagnostics.
    Faults(faults_cmd::Args),
    /// Reproduce the thesis's chapter V experiments on the simulated Pepper and regenerate docs/experiments.md.
    Experiments(experiments::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo(args) => demo::run(&args),
        Command::Replay(args) => replay_cmd::run(&args),
        Command::Model(args) => model::run(&args),
        Command::QpExport(args) => qp_export::run(&args),
        Command::Sim(args) => sim::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::BenchCpu(args) => bench_cpu_cmd::run(&args),
        Command::Push(args) => push_cmd::run(&args),
        Command::Experiments(args) => experiments::run(&args),
        Command::Faults(args) => faults_cmd::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            let mut source = std::error::Error::source(error.as_ref());
            while let Some(cause) = source {
                eprintln!("  caused by: {cause}");
                source = cause.source();
            }
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error type every subcommand returns.
pub type TaskError = Box<dyn std::error::Error + Send + Sync + 'static>;
