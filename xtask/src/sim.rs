//! `cargo xtask sim`: open-loop scenarios on the simulated Pepper.
//!
//! Prints, per scenario, the largest tilt, the wheels that lifted, the base
//! displacement, whether the robot fell, the wall time and the real-time
//! factor (simulated time / wall time). `--json` prints one JSON object per
//! scenario instead; `--out LOG.mcap` records the sensor and command frames
//! through the hw-interface crate's MCAP recorder (with `--scenario all`, one
//! file per scenario: `LOG-<scenario>.mcap`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use omnimpc_hw_interface::log::McapRecorder;
use omnimpc_sim::PepperSim;
use omnimpc_sim::scenario::{self, Scenario};

use crate::TaskError;

/// Arguments of `cargo xtask sim`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenario: stand, stand-slope5, drive, push, or all.
    #[arg(long, default_value = "all")]
    scenario: String,
    /// Print one JSON object per scenario (one per line).
    #[arg(long)]
    json: bool,
    /// Record the frames to this MCAP file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// The robot description.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/pepper.urdf"))]
    urdf: PathBuf,
    /// Instead of the scenarios: time the testbench's closed loop (the
    /// controller on the nominal plant, the standard course on flat ground,
    /// no recording) `--runs` times and print each run's real-time factor
    /// (wall and thread CPU time, set-up apart) and the medians.
    #[arg(long)]
    bench: bool,
    /// Runs of `--bench`.
    #[arg(long, default_value_t = 5)]
    runs: usize,
}

fn out_path(base: &Path, scenario: Scenario, several: bool) -> PathBuf {
    if !several {
        return base.to_path_buf();
    }
    let stem = base
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sim".to_owned());
    let ext = base
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mcap".to_owned());
    base.with_file_name(format!("{stem}-{}.{ext}", scenario.name()))
}

/// Run the scenarios and print the report.
pub fn run(args: &Args) -> Result<(), TaskError> {
    if args.bench {
        return bench(args);
    }
    let scenarios: Vec<Scenario> = if args.scenario == "all" {
        Scenario::ALL.to_vec()
    } else {
        match Scenario::from_name(&args.scenario) {
            Some(s) => vec![s],
            None => {
                let names: Vec<&str> = Scenario::ALL.iter().map(|s| s.name()).collect();
                return Err(format!(
                    "unknown scenario `{}` (expected one of {names:?} or `all`)",
                    args.scenario
                )
                .into());
            }
        }
    };
    let several = scenarios.len() > 1;
    for scenario in scenarios {
        let sim = PepperSim::from_urdf_file(&args.urdf, scenario.settings())?;
        let started = Instant::now();
        let summary = match &args.out {
            None => {
                let mut sim = sim;
                scenario::run_driver(scenario, &mut sim, |s| s)?
            }
            Some(base) => {
                let path = out_path(base, scenario, several);
                let mut recorder = McapRecorder::create(sim, &path)
                    .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
                let summary = scenario::run_driver(scenario, &mut recorder, |r| r.driver())?;
                recorder
                    .finish()
                    .map_err(|e| format!("cannot finish {}: {e}", path.display()))?;
                summary
            }
        };
        let wall_s = started.elapsed().as_secs_f64();
        let realtime_factor = summary.simulated_s / wall_s.max(1e-9);
        if args.json {
            let line = serde_json::json!({
                "scenario": summary.scenario,
                "max_tilt_deg": summary.max_tilt_deg,
                "wheels_lifted": summary.wheels_lifted,
                "displacement_m": summary.displacement_m,
                "fallen": summary.fallen,
                "realtime_factor": realtime_factor,
                "simulated_s": summary.simulated_s,
                "wall_s": wall_s,
            });
            println!("{line}");
        } else {
            let lifted = if summary.wheels_lifted.is_empty() {
                "none".to_owned()
            } else {
                summary.wheels_lifted.join(", ")
            };
            println!(
                "{:<13} max tilt {:7.3} deg | lifted: {:<24} | displacement {:.4} m | fallen: {:<3} | {:.1} s simulated in {:.3} s wall, {:.0}x real time",
                summary.scenario,
                summary.max_tilt_deg,
                lifted,
                summary.displacement_m,
                if summary.fallen { "yes" } else { "no" },
                summary.simulated_s,
                wall_s,
                realtime_factor
            );
        }
    }
    Ok(())
}

/// `--bench`: the closed loop's real-time factor, `--runs` times.
fn bench(args: &Args) -> Result<(), TaskError> {
    let run = omnimpc_testbench::closed_loop::CourseRun {
        course: omnimpc_controller::Course::standard(),
        ..Default::default()
    };
    let bench = omnimpc_testbench::throughput::closed_loop_bench(&run, args.runs)?;
    if args.json {
        println!("{}", serde_json::to_string(&bench)?);
        return Ok(());
    }
    let cpu = |f: Option<f64>| f.map_or_else(|| "-".to_owned(), |f| format!("{f:.0}x"));
    for (i, r) in bench.runs.iter().enumerate() {
        println!(
            "run {}: {:.1} s simulated ({} cycles) in {:.3} s wall, {}x real time; thread CPU {} s, {}; set-up {:.3} s",
            i + 1,
            r.simulated_s,
            r.cycles,
            r.loop_wall_s,
            format_args!("{:.0}", r.realtime_factor),
            r.loop_cpu_s
                .map_or_else(|| "-".to_owned(), |c| format!("{c:.3}")),
            cpu(r.cpu_realtime_factor),
            r.setup_s
        );
    }
    println!(
        "median of {} runs: {:.0}x real time (wall), {} (thread CPU time)",
        bench.runs.len(),
        bench.median_realtime_factor,
        cpu(bench.median_cpu_realtime_factor)
    );
    Ok(())
}
