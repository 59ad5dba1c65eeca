//! The time of whole control steps in tilting cycles (issue 19, bounded
//! time): the sensor frames of simulated pushes that tilt the robot are
//! recorded once (closed loop, default controller, no clock), then replayed
//! into a controller of each strategy and thread count with the real clock
//! injected, and every step whose mode is `tilting` is timed around
//! `Controller::step` (observer, search, actuation). The criterion benchmark
//! `cargo bench -p omnimpc-testbench --bench tilting_step` and
//! `cargo xtask bench --tilting` use it.

use std::sync::Arc;
use std::time::Instant;

use omnimpc_controller::{Config, Controller, StdClock};
use omnimpc_hw_interface::{RobotDriver, SensorFrame};
use omnimpc_sim::{PepperSim, Push, SimSettings};
use omnimpc_supervisor::RecoveryStrategy;
use serde::Serialize;

use crate::TestbenchError;
use crate::stats::{percentile, sorted};

/// The pushes whose frames are replayed: 60 N for 0.2 s at 0.9 m from
/// 0°, 90° and 135° (each tilts the robot about another edge).
pub const PUSH_DIRECTIONS_DEG: [f64; 3] = [0.0, 90.0, 135.0];

/// The frames of one simulated push.
#[derive(Clone, Debug)]
pub struct PushFrames {
    /// Push direction, degrees.
    pub direction_deg: f64,
    /// Every cycle's sensor frame, from the start.
    pub frames: Vec<SensorFrame>,
}

/// Record the frames of the pushes of [`PUSH_DIRECTIONS_DEG`] (3 s each,
/// the push at 0.5 s) with the default controller in the loop.
pub fn record_pushes() -> Result<Vec<PushFrames>, TestbenchError> {
    PUSH_DIRECTIONS_DEG
        .iter()
        .map(|&direction_deg| {
            let settings = SimSettings {
                pushes: vec![Push {
                    force_n: 60.0,
                    duration_s: 0.2,
                    height_m: 0.9,
                    direction_deg,
                    start_s: 0.5,
                    ramp_s: 0.0,
                }],
                ..SimSettings::default()
            };
            let mut sim = PepperSim::from_urdf_str(omnimpc_model::PEPPER_URDF, "pepper", settings)?;
            let mut controller = Controller::new(Config::default())?;
            let mut frames = Vec::with_capacity(300);
            for _ in 0..300 {
                let frame = sim.read_sensors()?;
                let commands = controller.step(&frame);
                frames.push(frame);
                sim.write_commands(&commands)?;
            }
            Ok(PushFrames {
                direction_deg,
                frames,
            })
        })
        .collect()
}

/// A controller of `strategy` on `threads` threads, with the real clock
/// (the budget in force) if `budgeted`, without a clock otherwise (every
/// candidate solved, `qp_time_us` 0).
pub fn timed_controller(
    strategy: RecoveryStrategy,
    threads: usize,
    budgeted: bool,
) -> Result<Controller, TestbenchError> {
    let mut config = Config::default();
    config.supervisor.strategy = strategy;
    config.supervisor.threads = threads;
    let mut controller = Controller::new(config)?;
    if budgeted {
        controller.set_clock(Arc::new(StdClock::new()));
    }
    Ok(controller)
}

/// One tilting step: its wall time and its diagnostics' figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltingStep {
    /// `Controller::step`, µs.
    pub step_us: f64,
    /// CPU time of the calling thread in the step, µs (NaN where the
    /// platform does not tell): the step's own cost on a loaded machine
    /// (the search's workers excluded).
    pub cpu_us: f64,
    /// The diagnostics' `qp_time_us`.
    pub qp_time_us: f64,
    /// QPs solved.
    pub qp_count: u32,
    /// The budget cut the search.
    pub budget_spent: bool,
}

/// Replay each of `pushes` into a fresh [`timed_controller`] and time every
/// step whose mode after the step is `tilting` (for `balanced_only`, which
/// never enters it: every step whose estimate has a wheel lifted).
pub fn time_tilting_steps(
    case: BenchCase,
    pushes: &[PushFrames],
) -> Result<Vec<TiltingStep>, TestbenchError> {
    let mut steps = Vec::new();
    for push in pushes {
        let mut controller = timed_controller(case.strategy, case.threads, case.budgeted)?;
        for frame in &push.frames {
            let cpu_start = thread_cpu_ns();
            let start = Instant::now();
            let _ = controller.step(frame);
            let step_us = start.elapsed().as_secs_f64() * 1e6;
            let cpu_us = cpu_s_since(cpu_start).map_or(f64::NAN, |s| s * 1e6);
            let d = controller.diagnostics();
            let tilted = match case.strategy {
                RecoveryStrategy::BalancedOnly => d.tilt_lifted_wheel.is_some(),
                _ => d.mode_name() == "tilting",
            };
            if tilted {
                steps.push(TiltingStep {
                    step_us,
                    cpu_us,
                    qp_time_us: d.qp_time_us,
                    qp_count: d.qp_count,
                    budget_spent: d.search_budget_spent,
                });
            }
        }
    }
    Ok(steps)
}

/// CPU time of the calling thread, ns (`clock_gettime` with
/// `CLOCK_THREAD_CPUTIME_ID`; `None` where it fails).
pub(crate) fn thread_cpu_ns() -> Option<u64> {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid, writable timespec; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    (rc == 0).then(|| t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64)
}

/// The calling thread's CPU time since the reading `start` of
/// [`thread_cpu_ns`], s (`None` if either reading failed).
pub(crate) fn cpu_s_since(start: Option<u64>) -> Option<f64> {
    match (start, thread_cpu_ns()) {
        (Some(a), Some(b)) => Some(b.saturating_sub(a) as f64 * 1e-9),
        _ => None,
    }
}

/// The figures of one strategy and thread count.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TiltingTimes {
    /// Strategy name.
    pub strategy: String,
    /// Threads of the search (the unified strategy only uses more than one).
    pub threads: usize,
    /// With the clock and the budget (otherwise every candidate is solved).
    pub budgeted: bool,
    /// Tilting steps timed.
    pub cycles: usize,
    /// Median of the whole step, µs.
    pub median_us: f64,
    /// 99th percentile (nearest rank), µs.
    pub p99_us: f64,
    /// Longest step, µs.
    pub max_us: f64,
    /// Median CPU time of the calling thread per step, µs.
    pub cpu_median_us: f64,
    /// Its 99th percentile, µs.
    pub cpu_p99_us: f64,
    /// Longest `qp_time_us`.
    pub max_qp_time_us: f64,
    /// Cycles the budget cut the search.
    pub budget_spent_cycles: usize,
    /// Mean QPs per tilting cycle.
    pub mean_qp_count: f64,
}

/// The figures of `steps`.
pub fn summarize(case: BenchCase, steps: &[TiltingStep]) -> TiltingTimes {
    let times = sorted(steps.iter().map(|s| s.step_us).collect());
    let cpu = sorted(steps.iter().map(|s| s.cpu_us).collect());
    let n = steps.len().max(1) as f64;
    TiltingTimes {
        strategy: case.strategy.name().to_string(),
        threads: case.threads,
        budgeted: case.budgeted,
        cycles: steps.len(),
        median_us: percentile(&times, 50.0),
        p99_us: percentile(&times, 99.0),
        max_us: times.last().copied().unwrap_or(0.0),
        cpu_median_us: percentile(&cpu, 50.0),
        cpu_p99_us: percentile(&cpu, 99.0),
        max_qp_time_us: steps.iter().fold(0.0, |m, s| m.max(s.qp_time_us)),
        budget_spent_cycles: steps.iter().filter(|s| s.budget_spent).count(),
        mean_qp_count: steps.iter().map(|s| f64::from(s.qp_count)).sum::<f64>() / n,
    }
}

/// One configuration of the benchmark.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchCase {
    /// The strategy.
    pub strategy: RecoveryStrategy,
    /// Its threads.
    pub threads: usize,
    /// With the clock and the budget.
    pub budgeted: bool,
}

/// `balanced_only` (one thread: it has no search), the strategies with a
/// search, one thread and two, with the budget; then the unified strategy
/// without it (every candidate, the search's full cost).
pub fn cases() -> Vec<BenchCase> {
    let mut cases = vec![BenchCase {
        strategy: RecoveryStrategy::BalancedOnly,
        threads: 1,
        budgeted: true,
    }];
    for strategy in [
        RecoveryStrategy::Unified,
        RecoveryStrategy::UnifiedSearch,
        RecoveryStrategy::Supervisor,
    ] {
        for threads in [1, 2] {
            cases.push(BenchCase {
                strategy,
                threads,
                budgeted: true,
            });
        }
    }
    for threads in [1, 2] {
        cases.push(BenchCase {
            strategy: RecoveryStrategy::Unified,
            threads,
            budgeted: false,
        });
    }
    cases
}

/// Every case of [`cases`] over the frames of [`record_pushes`], `passes`
/// times each (the steps of all passes pooled).
pub fn run(passes: usize) -> Result<Vec<TiltingTimes>, TestbenchError> {
    let pushes = record_pushes()?;
    let mut out = Vec::new();
    for case in cases() {
        let mut steps = Vec::new();
        for _ in 0..passes.max(1) {
            steps.extend(time_tilting_steps(case, &pushes)?);
        }
        out.push(summarize(case, &steps));
    }
    Ok(out)
}

/// `rows` as a Markdown table, with the budget `budget_us`.
pub fn markdown(rows: &[TiltingTimes], budget_us: f64) -> String {
    let mut s = format!(
        "Whole `Controller::step` in tilting cycles (the frames of 60 N pushes for 0.2 s from \
         0°, 90° and 135°, replayed), N = 16, budget {budget_us:.0} µs; µs, wall clock \
         (median, p99, max) and CPU time of the calling thread (cpu median, cpu p99), \
         percentiles by nearest rank.\n\n\
         | strategy | threads | budget | cycles | median | p99 | max | cpu median | cpu p99 | max qp_time_us | budget cut | QPs per cycle |\n\
         |---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {} | {:.1} |\n",
            r.strategy,
            r.threads,
            if r.budgeted { "yes" } else { "no" },
            r.cycles,
            r.median_us,
            r.p99_us,
            r.max_us,
            r.cpu_median_us,
            r.cpu_p99_us,
            r.max_qp_time_us,
            r.budget_spent_cycles,
            r.mean_qp_count
        ));
    }
    s
}
