//! Figures of one build for one CPU (`cargo xtask bench-cpu`, the benchmark
//! page's "Builds for other CPUs" section): the active-set solver on the
//! bench's QP sequences, and the controller's whole `step` on the standard
//! course, each in µs. Built with different `-C target-cpu` (the default
//! x86-64, `x86-64-v2` without AVX, Pepper's Atom `silvermont`), the same
//! code shows what the vector extensions are worth.

use std::time::Instant;

use omnimpc_controller::{Config, Controller, ControllerError, Course};
use omnimpc_hw_interface::{CommandFrame, SensorFrame};
use omnimpc_sim::{PepperSim, SimSettings};
use omnimpc_supervisor::scenario::Scenario;
use serde::{Deserialize, Serialize};

use crate::qp_bench::{BenchError, QpSequence, TimeStats, bench_active_set};
use crate::run_loop::Pilot;
use crate::script::Script;

/// The figures of one build.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CpuFigures {
    /// The x86 extensions the build was compiled for (`sse2`, `sse4.2`, `avx`, `avx2`, `fma`).
    pub target_features: Vec<String>,
    /// One entry per solver sequence.
    pub solver: Vec<SolverFigure>,
    /// The controller's `step` on the standard course, µs.
    pub step_median_us: f64,
    /// Its 99th percentile, µs.
    pub step_p99_us: f64,
    /// Its largest, µs.
    pub step_max_us: f64,
    /// Steps timed.
    pub steps: usize,
}

/// The active-set solver on one sequence (warm solves).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverFigure {
    /// Scenario name.
    pub scenario: String,
    /// Horizon N.
    pub horizon: usize,
    /// Median warm solve, µs.
    pub median_us: f64,
    /// 99th percentile of the warm solves, µs.
    pub p99_us: f64,
}

/// The x86 extensions this build may use.
pub fn target_features() -> Vec<String> {
    let mut out = Vec::new();
    if cfg!(target_feature = "sse2") {
        out.push("sse2".to_owned());
    }
    if cfg!(target_feature = "sse4.2") {
        out.push("sse4.2".to_owned());
    }
    if cfg!(target_feature = "avx") {
        out.push("avx".to_owned());
    }
    if cfg!(target_feature = "avx2") {
        out.push("avx2".to_owned());
    }
    if cfg!(target_feature = "fma") {
        out.push("fma".to_owned());
    }
    out
}

/// The controller, its `step` timed (the times preallocated).
struct TimedController {
    controller: Controller,
    times_ns: Vec<u64>,
}

impl Pilot for TimedController {
    fn set_velocity_reference(&mut self, reference: [f64; 3]) -> Result<(), ControllerError> {
        Pilot::set_velocity_reference(&mut self.controller, reference)
    }

    fn step(&mut self, time_s: f64, sensors: &SensorFrame) -> CommandFrame {
        let start = Instant::now();
        let commands = Pilot::step(&mut self.controller, time_s, sensors);
        self.times_ns.push(start.elapsed().as_nanos() as u64);
        commands
    }

    fn controller(&self) -> Option<&Controller> {
        Some(&self.controller)
    }
}

/// Measure this build: the active-set solver on `scenarios` at horizon 16
/// (`passes` passes), and `step` over the standard course on flat ground.
pub fn measure(
    config: &Config,
    scenarios: &[Scenario],
    passes: usize,
) -> Result<CpuFigures, BenchError> {
    let mut solver_figures = Vec::new();
    for &scenario in scenarios {
        let horizon = config.mpc.horizon.steps;
        let sequence = QpSequence::generate(scenario, config, horizon)?;
        let positions: Vec<usize> = (0..sequence.len()).collect();
        let mut solver = bench_active_set()?;
        let run = sequence.solve_with(&mut solver, &positions, passes)?;
        let warm = run.warm_times();
        solver_figures.push(SolverFigure {
            scenario: scenario.name().to_owned(),
            horizon,
            median_us: warm.median_us,
            p99_us: warm.p99_us,
        });
    }
    let course = Course::standard();
    let script = Script::course(&course);
    let mut sim = PepperSim::from_urdf_str(
        omnimpc_model::PEPPER_URDF,
        omnimpc_model::BUILTIN_SOURCE,
        SimSettings::default(),
    )
    .map_err(|e| BenchError::Argument(format!("simulated plant: {e}")))?;
    let mut pilot = TimedController {
        controller: Controller::new(config.clone())?,
        times_ns: Vec::with_capacity(2000),
    };
    crate::run(&mut pilot, &mut sim, &script, &mut [])
        .map_err(|e| BenchError::Argument(format!("closed loop: {e}")))?;
    let step = TimeStats::from_ns(&pilot.times_ns);
    Ok(CpuFigures {
        target_features: target_features(),
        solver: solver_figures,
        step_median_us: step.median_us,
        step_p99_us: step.p99_us,
        step_max_us: step.max_us,
        steps: step.count,
    })
}

/// The page section comparing builds: `(label, figures)` in column order.
pub fn cpu_table(builds: &[(String, CpuFigures)]) -> String {
    let mut out = String::from("| figure |");
    for (label, _) in builds {
        out.push_str(&format!(" {label} |"));
    }
    out.push_str("\n|---|");
    out.push_str(&"---:|".repeat(builds.len()));
    out.push('\n');
    let mut line = |name: String, value: &dyn Fn(&CpuFigures) -> String| {
        out.push_str(&format!("| {name} |"));
        for (_, f) in builds {
            out.push_str(&format!(" {} |", value(f)));
        }
        out.push('\n');
    };
    line("x86 extensions".into(), &|f| f.target_features.join(" "));
    if let Some((_, first)) = builds.first() {
        for (i, s) in first.solver.iter().enumerate() {
            let pick = |f: &CpuFigures, p99: bool| {
                f.solver.get(i).map_or("-".to_owned(), |s| {
                    format!("{:.1}", if p99 { s.p99_us } else { s.median_us })
                })
            };
            line(
                format!(
                    "active set {} N={}: warm median (µs)",
                    s.scenario, s.horizon
                ),
                &|f| pick(f, false),
            );
            line(
                format!("active set {} N={}: warm p99 (µs)", s.scenario, s.horizon),
                &|f| pick(f, true),
            );
        }
    }
    line("step, standard course: median (µs)".into(), &|f| {
        format!("{:.1}", f.step_median_us)
    });
    line("step: p99 (µs)".into(), &|f| {
        format!("{:.1}", f.step_p99_us)
    });
    line("step: max (µs)".into(), &|f| {
        format!("{:.1}", f.step_max_us)
    });
    out
}
