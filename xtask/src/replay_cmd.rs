//! `cargo xtask replay LOG.mcap [--config FILE] [--out OUT.mcap] [--json]`:
//! feed a recorded log's sensor frames through the full pipeline and compare
//! the recomputed commands with the recorded ones.

use std::io::IsTerminal;
use std::path::PathBuf;

use omnimpc_controller::Config;
use omnimpc_testbench::replay::replay_observed;

/// Arguments of `cargo xtask replay`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MCAP log to replay (see docs/log-format.md).
    log: PathBuf,
    /// Controller configuration (TOML); default: the one recorded in the log, else the defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Write the recomputed commands and diagnostics to this MCAP file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

/// Run the task.
pub fn run(args: &Args) -> Result<(), crate::TaskError> {
    let config = match &args.config {
        Some(path) => Some(Config::from_toml_file(path)?),
        None => None,
    };
    let mut progress: Option<indicatif::ProgressBar> = None;
    let terminal = std::io::stderr().is_terminal();
    let s = replay_observed(&args.log, config, args.out.as_deref(), |done, total| {
        if !terminal {
            return;
        }
        let bar = progress.get_or_insert_with(|| {
            let bar = indicatif::ProgressBar::new(total);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "replay {bar:40} {pos}/{len} frames {elapsed} (eta {eta})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar
        });
        bar.set_position(done);
    })?;
    if let Some(bar) = progress {
        bar.finish_and_clear();
    }
    if args.json {
        println!("{}", serde_json::to_string(&s)?);
        return Ok(());
    }
    println!("replayed {}", args.log.display());
    println!("  frames                {}", s.frames);
    println!("  duration              {:.2} s", s.duration_s);
    println!("  modes visited         {}", s.modes.join(", "));
    match s.max_command_diff {
        Some(d) => println!(
            "  max |command diff|    {d:e} ({})",
            if s.bit_identical {
                "bit-for-bit identical"
            } else {
                "differs"
            }
        ),
        None => println!("  max |command diff|    (the log holds no commands)"),
    }
    println!(
        "  QP time median / p99  {:.1} / {:.1} µs",
        s.qp_time_median_us, s.qp_time_p99_us
    );
    println!(
        "  real-time factor      {:.0}x (the replay loop; set-up before it {:.2} s)",
        s.realtime_factor, s.setup_s
    );
    println!("  configuration         {}", s.config_source);
    if let Some(d) = &s.damage {
        println!("  log damage            {d}");
    }
    Ok(())
}
