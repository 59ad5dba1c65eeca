//! `cargo xtask replay LOG.mcap... [--jobs N] [--config FILE] [--out OUT.mcap]
//! [--json]`: feed each recorded log's sensor frames through the full pipeline
//! and compare the recomputed commands with the recorded ones; several logs
//! are replayed on `N` threads, one summary per log (in the given order) and a
//! total.

use std::io::IsTerminal;
use std::path::PathBuf;

use omnimpc_controller::Config;
use omnimpc_testbench::replay::{ReplaySummary, replay_observed};

/// Arguments of `cargo xtask replay`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MCAP logs to replay (see docs/log-format.md).
    #[arg(required = true)]
    logs: Vec<PathBuf>,
    /// Replay the logs on this many threads (each log on one).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Controller configuration (TOML); default: the one recorded in the log, else the defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Write the recomputed commands and diagnostics to this MCAP file (one log only).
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
    if let [log] = &args.logs[..] {
        let s = replay_one(log, config, args.out.as_deref())?;
        return print_summary(log, &s, args.json);
    }
    if args.out.is_some() {
        return Err("replay: --out takes one log, not several".into());
    }
    if args.jobs == 0 {
        return Err("replay: --jobs must be at least 1".into());
    }
    let start = std::time::Instant::now();
    let results = replay_many(&args.logs, &config, args.jobs);
    let wall_s = start.elapsed().as_secs_f64();
    let mut total = Total::default();
    let mut first_error = None;
    for (log, result) in args.logs.iter().zip(results) {
        match result {
            Ok(s) => {
                total.add(&s);
                print_summary(log, &s, args.json)?;
            }
            Err(e) => {
                eprintln!("replay {}: {e}", log.display());
                total.failed += 1;
                first_error.get_or_insert(e);
            }
        }
    }
    total.wall_s = wall_s;
    total.aggregate_realtime_factor = total.duration_s / wall_s.max(f64::MIN_POSITIVE);
    if args.json {
        println!("{}", serde_json::to_string(&total)?);
    } else {
        println!(
            "total: {} logs ({} failed), {} frames, {:.2} s of log, {}, {:.2} s wall on {} jobs \
             ({:.0}x real time, set-up included)",
            total.logs,
            total.failed,
            total.frames,
            total.duration_s,
            if total.bit_identical {
                "every command bit-identical"
            } else {
                "commands differ"
            },
            wall_s,
            args.jobs,
            total.aggregate_realtime_factor
        );
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// The sum of several replays.
#[derive(Debug, Default, serde::Serialize)]
struct Total {
    logs: usize,
    failed: usize,
    frames: u64,
    duration_s: f64,
    /// Every replayed log's commands are bit-identical.
    bit_identical: bool,
    /// Wall time of the whole batch, s (set-up included).
    wall_s: f64,
    /// The logs' total duration over `wall_s`.
    aggregate_realtime_factor: f64,
}

impl Total {
    fn add(&mut self, s: &ReplaySummary) {
        self.bit_identical = if self.logs == 0 {
            s.bit_identical
        } else {
            self.bit_identical && s.bit_identical
        };
        self.logs += 1;
        self.frames += s.frames;
        self.duration_s += s.duration_s;
    }
}

/// Replay `logs` on `jobs` threads (log `i` on thread `i % jobs`); the
/// results in the order of `logs`.
fn replay_many(
    logs: &[PathBuf],
    config: &Option<Config>,
    jobs: usize,
) -> Vec<Result<ReplaySummary, crate::TaskError>> {
    let mut results: Vec<Option<Result<ReplaySummary, crate::TaskError>>> =
        logs.iter().map(|_| None).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..jobs.min(logs.len()))
            .map(|job| {
                scope.spawn(move || {
                    (job..logs.len())
                        .step_by(jobs)
                        .map(|i| {
                            let r = replay_observed(&logs[i], config.clone(), None, |_, _| {})
                                .map_err(crate::TaskError::from);
                            (i, r)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        // a thread that panicked leaves its logs unanswered (below)
        for done in handles.into_iter().filter_map(|h| h.join().ok()) {
            done.into_iter().for_each(|(i, r)| results[i] = Some(r));
        }
    });
    results
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err("replay: a worker thread panicked".into())))
        .collect()
}

/// Replay one log with a progress bar on a terminal.
fn replay_one(
    log: &std::path::Path,
    config: Option<Config>,
    out: Option<&std::path::Path>,
) -> Result<ReplaySummary, crate::TaskError> {
    let mut progress: Option<indicatif::ProgressBar> = None;
    let terminal = std::io::stderr().is_terminal();
    let s = replay_observed(log, config, out, |done, total| {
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
    Ok(s)
}

/// Print the summary of one replay (one JSON object with `json`).
fn print_summary(
    log: &std::path::Path,
    s: &ReplaySummary,
    json: bool,
) -> Result<(), crate::TaskError> {
    if json {
        println!("{}", serde_json::to_string(s)?);
        return Ok(());
    }
    println!("replayed {}", log.display());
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
        "  step time median / p99 / max  {:.1} / {:.1} / {:.1} µs",
        s.step_time_median_us, s.step_time_p99_us, s.step_time_max_us
    );
    println!(
        "  real-time factor      {:.0}x (the replay loop; set-up before it {:.2} s)",
        s.realtime_factor, s.setup_s
    );
    if let Some(cpu) = s.cpu_realtime_factor {
        println!(
            "  over thread CPU time  {cpu:.0}x (the loop, without the time other processes took)"
        );
    }
    println!("  configuration         {}", s.config_source);
    if let Some(d) = &s.damage {
        println!("  log damage            {d}");
    }
    Ok(())
}
