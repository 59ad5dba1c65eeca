//! `cargo xtask demo [--json] [--out LOG.mcap]`: the main job on the embedded
//! defaults. The closed-loop controller drives the simulated Pepper through the
//! standard course (stand, accelerate to 0.5 m/s, turn, stop) on flat ground and
//! again on a 5° slope (uphill), and the simulator's ground truth judges it.

use std::path::{Path, PathBuf};
use std::time::Instant;

use omnimpc_controller::{Config, Course};
use omnimpc_sim::SimSettings;
use omnimpc_testbench::closed_loop::{CourseRun, CourseSummary, Overall, run_course};
use serde::Serialize;

/// Arguments of `cargo xtask demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Record the flat-ground run to this MCAP file (sensors, commands,
    /// diagnostics, references, configuration); the slope run goes next to it
    /// as `<stem>-slope5.mcap`. Replay either with `cargo xtask replay`.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Controller configuration (TOML); default: the embedded defaults.
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Serialize)]
struct Part {
    name: &'static str,
    slope_deg: f64,
    #[serde(flatten)]
    summary: CourseSummary,
}

#[derive(Serialize)]
struct DemoOut {
    #[serde(flatten)]
    overall: Overall,
    wall_time_s: f64,
    parts: Vec<Part>,
}

fn slope_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map_or_else(|| "demo".into(), |s| s.to_string_lossy().into_owned());
    out.with_file_name(format!("{stem}-slope5.mcap"))
}

/// Run the task.
pub fn run(args: &Args) -> Result<(), crate::TaskError> {
    let config = match &args.config {
        Some(path) => Config::from_toml_file(path)?,
        None => Config::default(),
    };
    let wall = Instant::now();
    let mut parts = Vec::new();
    for (name, slope_deg) in [("flat", 0.0), ("slope 5° uphill", 5.0)] {
        if !args.json {
            eprintln!("running the standard course: {name} ...");
        }
        let run = CourseRun {
            config: config.clone(),
            sim: SimSettings {
                slope_pitch_deg: slope_deg,
                ..SimSettings::default()
            },
            course: Course::standard(),
        };
        let record = args.out.as_ref().map(|out| {
            if slope_deg == 0.0 {
                out.clone()
            } else {
                slope_path(out)
            }
        });
        let summary = run_course(&run, record.as_deref())?;
        parts.push(Part {
            name,
            slope_deg,
            summary,
        });
    }
    let summaries: Vec<&CourseSummary> = parts.iter().map(|p| &p.summary).collect();
    let out = DemoOut {
        overall: Overall::of(&summaries),
        wall_time_s: wall.elapsed().as_secs_f64(),
        parts,
    };
    if args.json {
        println!("{}", serde_json::to_string(&out)?);
        return Ok(());
    }
    println!(
        "omnimpc demo: the standard course (stand, 0.5 m/s, turn at 0.3 m/s and 0.6 rad/s, stop)"
    );
    println!(
        "track: against the reference rate-limited at the configured acceleration; raw: against \
         the reference as given; floor: the causal floor of the limits (ratio = raw / floor)"
    );
    println!(
        "{:<18} {:>10} {:>12} {:>9} {:>9} {:>6} {:>13} {:>9} {:>8} {:>7} {:>9}",
        "run",
        "track RMS",
        "track max",
        "raw RMS",
        "floor",
        "ratio",
        "min CoP marg",
        "lifted",
        "tilt°",
        "fallen",
        "travel"
    );
    println!(
        "{:<18} {:>10} {:>12} {:>9} {:>9} {:>6} {:>13} {:>9} {:>8} {:>7} {:>9}",
        "", "m/s", "m/s", "m/s", "m/s", "", "m", "wheels", "max", "", "m"
    );
    for p in &out.parts {
        let s = &p.summary;
        println!(
            "{:<18} {:>10.4} {:>12.4} {:>9.4} {:>9.4} {:>6.3} {:>13.4} {:>9} {:>8.3} {:>7} {:>9.3}",
            p.name,
            s.tracking_rms_m_s,
            s.tracking_max_m_s,
            s.raw_tracking_rms_m_s,
            s.floor_rms_m_s,
            s.floor_ratio,
            s.min_cop_margin_m,
            s.wheels_lifted,
            s.max_tilt_deg,
            if s.fallen { "yes" } else { "no" },
            s.travel_m
        );
    }
    println!(
        "overall: tracking RMS {:.4} m/s, smallest true-CoP margin {:.4} m, wheels lifted {}, fallen {}, {:.0} s simulated in {:.1} s",
        out.overall.tracking_rms_m_s,
        out.overall.min_cop_margin_m,
        out.overall.wheels_lifted,
        if out.overall.fallen { "yes" } else { "no" },
        out.overall.duration_s,
        out.wall_time_s
    );
    if let Some(path) = &args.out {
        println!(
            "recorded: {} and {}",
            path.display(),
            slope_path(path).display()
        );
    }
    Ok(())
}
