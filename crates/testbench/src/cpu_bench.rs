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

use omnimpc_qp_formulation::{ActiveSetSettings, ActiveSetSolver};

use crate::qp_bench::{ACTIVE_SET_MAX_ITERATIONS, BenchError, QpSequence, TimeStats};
use crate::run_loop::Pilot;
use crate::script::Script;

/// The figures of one build.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CpuFigures {
    /// The x86 extensions the build was compiled for (`sse2`, `sse4.2`, `avx`, `avx2`, `fma`).
    pub target_features: Vec<String>,
    /// Whether this machine's CPU has AVX2 (the solver's run-time kernels).
    pub cpu_has_avx2: bool,
    /// One entry per solver sequence and kernel choice.
    pub solver: Vec<SolverFigure>,
    /// The controller's `step` on the standard course (the AVX2 kernels
    /// allowed).
    pub step: StepFigure,
    /// The same with `vector_extensions = false`.
    pub step_without_vector_extensions: StepFigure,
}

/// `Controller::step` over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepFigure {
    /// Median, µs.
    pub median_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Largest, µs.
    pub max_us: f64,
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
    /// `ActiveSetSettings::vector_extensions`: the AVX2 kernels allowed
    /// (used when the CPU has AVX2); off, the code any x86 CPU runs.
    pub vector_extensions: bool,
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

/// Whether the CPU running this has AVX2.
fn cpu_has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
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
        for vector_extensions in [true, false] {
            let mut solver = ActiveSetSolver::new(ActiveSetSettings {
                max_iterations: ACTIVE_SET_MAX_ITERATIONS,
                vector_extensions,
                ..ActiveSetSettings::default()
            })
            .map_err(BenchError::Settings)?;
            let run = sequence.solve_with(&mut solver, &positions, passes)?;
            let warm = run.warm_times();
            solver_figures.push(SolverFigure {
                scenario: scenario.name().to_owned(),
                horizon,
                vector_extensions,
                median_us: warm.median_us,
                p99_us: warm.p99_us,
            });
        }
    }
    let mut steps = Vec::new();
    for vector_extensions in [true, false] {
        let mut config = config.clone();
        config.solver.active_set.vector_extensions = vector_extensions;
        steps.push(time_steps(&config)?);
    }
    Ok(CpuFigures {
        target_features: target_features(),
        cpu_has_avx2: cpu_has_avx2(),
        solver: solver_figures,
        step: steps[0],
        step_without_vector_extensions: steps[1],
    })
}

/// `Controller::step` timed over the standard course on flat ground.
fn time_steps(config: &Config) -> Result<StepFigure, BenchError> {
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
    Ok(StepFigure {
        median_us: step.median_us,
        p99_us: step.p99_us,
        max_us: step.max_us,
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
    line("x86 extensions compiled in".into(), &|f| {
        f.target_features.join(" ")
    });
    line("CPU has AVX2".into(), &|f| {
        if f.cpu_has_avx2 { "yes" } else { "no" }.to_owned()
    });
    if let Some((_, first)) = builds.first() {
        for (i, s) in first.solver.iter().enumerate() {
            let kernels = if s.vector_extensions {
                "AVX2 kernels"
            } else {
                "no vector kernels"
            };
            let pick = |f: &CpuFigures, p99: bool| {
                f.solver.get(i).map_or("-".to_owned(), |s| {
                    format!("{:.1}", if p99 { s.p99_us } else { s.median_us })
                })
            };
            for (stat, p99) in [("median", false), ("p99", true)] {
                line(
                    format!(
                        "active set {} N={}, {kernels}: warm {stat} (µs)",
                        s.scenario, s.horizon
                    ),
                    &|f| pick(f, p99),
                );
            }
        }
    }
    for (kernels, pick) in [
        (
            "AVX2 kernels",
            (|f: &CpuFigures| f.step) as fn(&CpuFigures) -> StepFigure,
        ),
        ("no vector kernels", |f: &CpuFigures| {
            f.step_without_vector_extensions
        }),
    ] {
        line(format!("step, {kernels}: median (µs)"), &|f| {
            format!("{:.1}", pick(f).median_us)
        });
        line(format!("step, {kernels}: p99 (µs)"), &|f| {
            format!("{:.1}", pick(f).p99_us)
        });
        line(format!("step, {kernels}: max (µs)"), &|f| {
            format!("{:.1}", pick(f).max_us)
        });
    }
    out
}
