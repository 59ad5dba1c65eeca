//! How fast the testbench's closed loop runs: simulated time over wall time
//! (and over the thread's CPU time, the figure a loaded machine does not
//! disturb), with the set-up (building the plant and the controller) timed
//! apart. The benchmark page and `cargo xtask sim --bench` call
//! [`closed_loop_realtime_factor`] and [`closed_loop_bench`].

use std::time::Instant;

use omnimpc_controller::Controller;
use omnimpc_sim::PepperSim;
use serde::Serialize;

use crate::closed_loop::{CourseRun, CourseSummary, RunError};
use crate::meters::CourseMeter;
use crate::script::Script;
use crate::stats::{median, sorted};
use crate::tilting_bench::{cpu_s_since, thread_cpu_ns};

/// One timed run of the closed loop.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ClosedLoopThroughput {
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Control cycles run.
    pub cycles: u64,
    /// Wall time of building the plant and the controller, s (not in the factors).
    pub setup_s: f64,
    /// Wall time of the loop (plant steps, controller steps, the course meter), s.
    pub loop_wall_s: f64,
    /// CPU time of the calling thread over the loop, s (`None` where the
    /// thread clock is unavailable).
    pub loop_cpu_s: Option<f64>,
    /// `simulated_s / loop_wall_s`.
    pub realtime_factor: f64,
    /// `simulated_s / loop_cpu_s`: the factor without the time other
    /// processes took the CPU.
    pub cpu_realtime_factor: Option<f64>,
    /// What the run did (the same as [`crate::closed_loop::run_course`] gives).
    pub summary: CourseSummary,
}

/// Several timed runs of the same closed loop and their medians.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ClosedLoopBench {
    /// Every run, in order.
    pub runs: Vec<ClosedLoopThroughput>,
    /// Median of the runs' [`ClosedLoopThroughput::realtime_factor`].
    pub median_realtime_factor: f64,
    /// Median of the runs' CPU-time factors (`None` if a run had none).
    pub median_cpu_realtime_factor: Option<f64>,
}

fn ratio(simulated_s: f64, taken_s: f64) -> f64 {
    if taken_s > 0.0 {
        simulated_s / taken_s
    } else {
        f64::INFINITY
    }
}

/// Run `run` once on a fresh simulator of the nominal plant (no recording)
/// and time the loop apart from the set-up.
pub fn closed_loop_realtime_factor(run: &CourseRun) -> Result<ClosedLoopThroughput, RunError> {
    let setup = Instant::now();
    let mut sim = PepperSim::from_urdf_str(
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        run.sim.clone(),
    )?;
    let mut controller = Controller::new(run.config.clone())?;
    let script = Script::course(&run.course);
    let mut course = CourseMeter::for_controller(&controller);
    let setup_s = setup.elapsed().as_secs_f64();
    let cpu_start = thread_cpu_ns();
    let wall = Instant::now();
    let cycles = crate::run(&mut controller, &mut sim, &script, &mut [&mut course])?;
    let loop_wall_s = wall.elapsed().as_secs_f64();
    let loop_cpu_s = cpu_s_since(cpu_start);
    let summary = course.into_summary();
    let simulated_s = summary.duration_s;
    Ok(ClosedLoopThroughput {
        simulated_s,
        cycles,
        setup_s,
        loop_wall_s,
        loop_cpu_s,
        realtime_factor: ratio(simulated_s, loop_wall_s),
        cpu_realtime_factor: loop_cpu_s.map(|c| ratio(simulated_s, c)),
        summary,
    })
}

/// [`closed_loop_realtime_factor`] `runs` times (at least once) and the medians.
pub fn closed_loop_bench(run: &CourseRun, runs: usize) -> Result<ClosedLoopBench, RunError> {
    let runs = (0..runs.max(1))
        .map(|_| closed_loop_realtime_factor(run))
        .collect::<Result<Vec<_>, _>>()?;
    let wall = sorted(runs.iter().map(|r| r.realtime_factor).collect());
    let cpu: Option<Vec<f64>> = runs.iter().map(|r| r.cpu_realtime_factor).collect();
    Ok(ClosedLoopBench {
        median_realtime_factor: median(&wall),
        median_cpu_realtime_factor: cpu.map(|c| median(&sorted(c))),
        runs,
    })
}
