//! The QP sequences of the export scenarios, generated in process, and their
//! solution by a [`QpSolver`] backend: shared by `cargo xtask bench` and
//! `tests/bench_agreement.rs`.
//!
//! A sequence is what `cargo xtask qp-export --every 1` would write for one
//! scenario (the same [`run_scenario`] run, the same QPs: for `tilt` the
//! chosen candidate of the impact-time search), kept in memory with the
//! horizon `horizon.steps` overridden. `H` and `C` are stored once per
//! *structure* (a run of consecutive cycles with bit-identical `H` and `C`);
//! every cycle stores only `g`, the simple bounds, `lower` and `upper`.
//! Solving a sequence calls `prepare` at every structure change (mode change,
//! rebuilt `C`, another impact sample) and `solve` every cycle, warm-started.

use std::time::Instant;

use omnimpc_controller::{Config, ControllerError};
use omnimpc_model::{ModelError, RobotModel};
use omnimpc_qp_formulation::{ActiveSetSettings, ActiveSetSolver, DenseQp, QpError, QpSolver};
use omnimpc_supervisor::scenario::{Scenario, ScenarioError, run_scenario};

/// Iteration cap of the active-set solver used by the bench and to generate
/// the sequences: high enough for the cold first solve of every structure
/// (cold solves of disturbed states need about 1200 working-set changes,
/// above the solver's default cap of 1000).
pub const ACTIVE_SET_MAX_ITERATIONS: usize = 20_000;

impl From<ControllerError> for BenchError {
    fn from(error: ControllerError) -> Self {
        Self::Config(Box::new(error))
    }
}

/// Why a sequence could not be generated, solved or compared.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The robot model could not be built from the configuration.
    #[error("robot model: {0}")]
    Model(#[from] ModelError),
    /// The configuration could not be read.
    #[error("configuration: {0}")]
    Config(#[source] Box<ControllerError>),
    /// A solver setting was rejected.
    #[error("solver settings: {0}")]
    Settings(QpError),
    /// The scripted scenario run failed (update, generator solve or decode).
    #[error("generating scenario {scenario} at N = {horizon}: {source}")]
    Generation {
        /// Scenario name.
        scenario: &'static str,
        /// Horizon steps.
        horizon: usize,
        /// The scenario run's error.
        source: Box<ScenarioError>,
    },
    /// `prepare` failed at a structure change.
    #[error(
        "{backend}: prepare failed in scenario {scenario}, N = {horizon}, cycle {cycle}: {source}"
    )]
    Prepare {
        /// Scenario name.
        scenario: &'static str,
        /// Horizon steps.
        horizon: usize,
        /// Backend name.
        backend: &'static str,
        /// Control-cycle index.
        cycle: usize,
        /// The solver's error.
        source: QpError,
    },
    /// `solve` failed.
    #[error(
        "{backend}: solve failed in scenario {scenario}, N = {horizon}, cycle {cycle} (pass {pass}): {source}"
    )]
    Solve {
        /// Scenario name.
        scenario: &'static str,
        /// Horizon steps.
        horizon: usize,
        /// Backend name.
        backend: &'static str,
        /// Control-cycle index.
        cycle: usize,
        /// Pass over the sequence, from 0.
        pass: usize,
        /// The solver's error.
        source: QpError,
    },
    /// Two runs that cannot be compared (different sequences, no common cycle).
    #[error("cannot compare runs: {0}")]
    Mismatch(String),
    /// Invalid arguments (empty selection, zero passes).
    #[error("invalid argument: {0}")]
    Argument(String),
}

/// The per-cycle data of a sequence.
#[derive(Clone, Debug)]
struct CycleData {
    index: usize,
    structure: usize,
    mode: &'static str,
    gradient: Vec<f64>,
    bounds_lower: Vec<f64>,
    bounds_upper: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// The QPs of one scenario at one horizon, every control cycle.
#[derive(Clone, Debug)]
pub struct QpSequence {
    scenario: Scenario,
    horizon: usize,
    /// One QP per structure: its `H` and `C` (its vectors are those of the
    /// structure's first cycle).
    structures: Vec<DenseQp>,
    cycles: Vec<CycleData>,
}

fn same_matrices(a: &DenseQp, b: &DenseQp) -> bool {
    let (n, m) = (a.n(), a.m());
    if b.n() != n
        || b.m() != m
        || a.hessian.nrows() != b.hessian.nrows()
        || a.hessian.ncols() != b.hessian.ncols()
        || a.constraints.nrows() != b.constraints.nrows()
        || a.constraints.ncols() != b.constraints.ncols()
    {
        return false;
    }
    for j in 0..a.hessian.ncols() {
        for i in 0..a.hessian.nrows() {
            if a.hessian[(i, j)].to_bits() != b.hessian[(i, j)].to_bits() {
                return false;
            }
        }
    }
    for j in 0..a.constraints.ncols() {
        for i in 0..a.constraints.nrows() {
            if a.constraints[(i, j)].to_bits() != b.constraints[(i, j)].to_bits() {
                return false;
            }
        }
    }
    true
}

/// An active-set solver with the bench's iteration cap
/// ([`ACTIVE_SET_MAX_ITERATIONS`]), other settings default.
pub fn bench_active_set() -> Result<ActiveSetSolver, BenchError> {
    bench_active_set_with(ActiveSetSettings::default().eliminate_slacks)
}

/// [`bench_active_set`] with the slack elimination
/// (`ActiveSetSettings::eliminate_slacks`) on or off.
pub fn bench_active_set_with(eliminate_slacks: bool) -> Result<ActiveSetSolver, BenchError> {
    ActiveSetSolver::new(ActiveSetSettings {
        max_iterations: ACTIVE_SET_MAX_ITERATIONS,
        eliminate_slacks,
        ..ActiveSetSettings::default()
    })
    .map_err(BenchError::Settings)
}

impl QpSequence {
    /// Run `scenario` with `config`'s `horizon.steps` replaced by `horizon`
    /// and record every cycle's QP. The run itself (the state of every cycle)
    /// is driven by active-set solvers with the bench's iteration cap, as
    /// `cargo xtask qp-export --solver active-set` does.
    pub fn generate(
        scenario: Scenario,
        config: &Config,
        horizon: usize,
    ) -> Result<Self, BenchError> {
        if horizon == 0 {
            return Err(BenchError::Argument(
                "the horizon must be at least 1".into(),
            ));
        }
        let mut settings = config.mpc.clone();
        settings.horizon.steps = horizon;
        let model = RobotModel::new(&config.robot, &config.support)?;
        // fail here on invalid settings rather than fall back in the closure
        bench_active_set()?;
        let mut make_solver = || -> Box<dyn QpSolver + Send> {
            match bench_active_set() {
                Ok(s) => Box::new(s),
                Err(_) => Box::new(ActiveSetSolver::default()),
            }
        };
        let mut structures: Vec<DenseQp> = Vec::new();
        let mut cycles = Vec::new();
        run_scenario(scenario, &model, &settings, &mut make_solver, &mut |c| {
            let qp = c.qp;
            let structure = match structures.last() {
                Some(last) if same_matrices(last, qp) => structures.len() - 1,
                _ => {
                    structures.push(qp.clone());
                    structures.len() - 1
                }
            };
            cycles.push(CycleData {
                index: c.index,
                structure,
                mode: c.kind.name(),
                gradient: qp.gradient.clone(),
                bounds_lower: qp.bounds_lower.clone(),
                bounds_upper: qp.bounds_upper.clone(),
                lower: qp.lower.clone(),
                upper: qp.upper.clone(),
            });
        })
        .map_err(|source| BenchError::Generation {
            scenario: scenario.name(),
            horizon,
            source: Box::new(source),
        })?;
        Ok(Self {
            scenario,
            horizon,
            structures,
            cycles,
        })
    }

    /// The scenario.
    pub fn scenario(&self) -> Scenario {
        self.scenario
    }

    /// Horizon steps `N`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Number of cycles (QPs).
    pub fn len(&self) -> usize {
        self.cycles.len()
    }

    /// Whether the sequence has no cycle.
    pub fn is_empty(&self) -> bool {
        self.cycles.is_empty()
    }

    /// Number of structures (distinct consecutive `H`, `C`): the `prepare`
    /// calls of one pass.
    pub fn structure_count(&self) -> usize {
        self.structures.len()
    }

    /// Largest `(n, m)` over the structures (`m` general rows, bounds not
    /// counted).
    pub fn size(&self) -> (usize, usize) {
        self.structures
            .iter()
            .fold((0, 0), |(n, m), qp| (n.max(qp.n()), m.max(qp.m())))
    }

    /// Control-cycle index of position `position`.
    pub fn cycle_index(&self, position: usize) -> Option<usize> {
        self.cycles.get(position).map(|c| c.index)
    }

    /// Mode name (`balanced`, `tilt_recovery`, `landing`) at `position`.
    pub fn mode(&self, position: usize) -> Option<&'static str> {
        self.cycles.get(position).map(|c| c.mode)
    }

    /// Whether position `position` starts a structure (a `prepare` precedes
    /// its solve when the whole sequence is solved).
    pub fn starts_structure(&self, position: usize) -> bool {
        match position {
            0 => !self.cycles.is_empty(),
            p => match (self.cycles.get(p - 1), self.cycles.get(p)) {
                (Some(a), Some(b)) => a.structure != b.structure,
                _ => false,
            },
        }
    }

    /// The QP at `position`, rebuilt (allocates).
    pub fn qp(&self, position: usize) -> Option<DenseQp> {
        let c = self.cycles.get(position)?;
        let mut qp = self.structures.get(c.structure)?.clone();
        load_vectors(&mut qp, c);
        Some(qp)
    }

    /// At most about `max` positions spread evenly over the sequence (every
    /// `ceil(len / max)`-th from 0), plus every position that starts a
    /// structure (the cold solves), in increasing order.
    pub fn subsample(&self, max: usize) -> Vec<usize> {
        let stride = self.len().div_ceil(max.max(1)).max(1);
        (0..self.len())
            .filter(|&p| p % stride == 0 || self.starts_structure(p))
            .collect()
    }
}

fn load_vectors(qp: &mut DenseQp, c: &CycleData) {
    qp.gradient.copy_from_slice(&c.gradient);
    qp.bounds_lower.copy_from_slice(&c.bounds_lower);
    qp.bounds_upper.copy_from_slice(&c.bounds_upper);
    qp.lower.copy_from_slice(&c.lower);
    qp.upper.copy_from_slice(&c.upper);
}

/// One solve of a [`SequenceRun`].
#[derive(Clone, Debug)]
pub struct SolveRecord {
    /// Position in the sequence.
    pub position: usize,
    /// Pass over the sequence, from 0.
    pub pass: usize,
    /// Whether a `prepare` preceded this solve (cold for the active set).
    pub after_prepare: bool,
    /// Wall-clock time of the `solve` call alone, ns.
    pub solve_ns: u64,
    /// Iterations the backend reported.
    pub iterations: usize,
}

/// The result of solving (selected cycles of) a sequence with one backend.
#[derive(Debug)]
pub struct SequenceRun {
    /// Backend name.
    pub backend: &'static str,
    /// Scenario name.
    pub scenario: &'static str,
    /// Horizon steps.
    pub horizon: usize,
    /// Every solve of every pass, in order.
    pub solves: Vec<SolveRecord>,
    /// First pass: `(position, objective 1/2 x'Hx + g'x, solution)` per
    /// successful solve.
    pub solutions: Vec<(usize, f64, Vec<f64>)>,
    /// Failed solves ([`BenchError::Solve`], naming the cycle and pass): not
    /// timed, not compared; the solve after a failure starts from a fresh
    /// `prepare`.
    pub failures: Vec<BenchError>,
}

impl QpSequence {
    /// Solve the cycles at `positions` (increasing) with `solver`, `passes`
    /// times over. Each pass starts with a `prepare` (so the first solve is
    /// cold); within a pass `prepare` is called whenever the structure differs
    /// from the one prepared, and the solver stays warm otherwise. Only the
    /// `solve` call is timed ([`Instant`]). A failed `solve` is recorded in
    /// [`SequenceRun::failures`] and the run goes on; a failed `prepare` ends
    /// it with the error. The objective is recomputed from
    /// the QP and the backend's solution ([`DenseQp::objective`]) outside the
    /// timed region.
    pub fn solve_with(
        &self,
        solver: &mut dyn QpSolver,
        positions: &[usize],
        passes: usize,
    ) -> Result<SequenceRun, BenchError> {
        if passes == 0 {
            return Err(BenchError::Argument("at least one pass is needed".into()));
        }
        if let Some(&p) = positions.iter().find(|&&p| p >= self.len()) {
            return Err(BenchError::Argument(format!(
                "position {p} is beyond the sequence ({} cycles)",
                self.len()
            )));
        }
        let backend = solver.name();
        let scenario = self.scenario.name();
        let mut run = SequenceRun {
            backend,
            scenario,
            horizon: self.horizon,
            solves: Vec::with_capacity(positions.len() * passes),
            solutions: Vec::with_capacity(positions.len()),
            failures: Vec::new(),
        };
        for pass in 0..passes {
            let mut prepared: Option<usize> = None;
            let mut qp: Option<DenseQp> = None;
            for &position in positions {
                let c = &self.cycles[position];
                let after_prepare = prepared != Some(c.structure);
                if after_prepare {
                    let Some(template) = self.structures.get(c.structure) else {
                        return Err(BenchError::Mismatch(format!(
                            "cycle {} names structure {} of {}",
                            c.index,
                            c.structure,
                            self.structures.len()
                        )));
                    };
                    let mut fresh = template.clone();
                    load_vectors(&mut fresh, c);
                    solver
                        .prepare(&fresh)
                        .map_err(|source| BenchError::Prepare {
                            scenario,
                            horizon: self.horizon,
                            backend,
                            cycle: c.index,
                            source,
                        })?;
                    qp = Some(fresh);
                    prepared = Some(c.structure);
                }
                let Some(qp) = qp.as_mut() else {
                    return Err(BenchError::Mismatch("no prepared QP".into()));
                };
                load_vectors(qp, c);
                let start = Instant::now();
                let result = solver.solve(qp);
                let elapsed = start.elapsed();
                let info = match result {
                    Ok(info) => info,
                    Err(source) => {
                        run.failures.push(BenchError::Solve {
                            scenario,
                            horizon: self.horizon,
                            backend,
                            cycle: c.index,
                            pass,
                            source,
                        });
                        // start the next solve from a fresh prepare (cold)
                        prepared = None;
                        continue;
                    }
                };
                run.solves.push(SolveRecord {
                    position,
                    pass,
                    after_prepare,
                    solve_ns: u64::try_from(elapsed.as_nanos()).unwrap_or(u64::MAX),
                    iterations: info.iterations,
                });
                if pass == 0 {
                    let x = solver.solution().to_vec();
                    run.solutions.push((position, qp.objective(&x), x));
                }
            }
        }
        Ok(run)
    }
}

/// Timing statistics of a list of solve times.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TimeStats {
    /// Number of solves.
    pub count: usize,
    /// Median (the lower middle element for an even count), µs.
    pub median_us: f64,
    /// 99th percentile ([`crate::stats::percentile`], nearest rank), µs.
    pub p99_us: f64,
    /// Largest, µs.
    pub max_us: f64,
}

impl TimeStats {
    /// Statistics of `times_ns` (all zero when empty).
    pub fn from_ns(times_ns: &[u64]) -> Self {
        if times_ns.is_empty() {
            return Self::default();
        }
        let us = crate::stats::sorted(times_ns.iter().map(|&v| v as f64 * 1e-3).collect());
        Self {
            count: us.len(),
            median_us: crate::stats::median(&us),
            p99_us: crate::stats::percentile(&us, 99.0),
            max_us: us[us.len() - 1],
        }
    }
}

impl SequenceRun {
    /// Timing of every solve.
    pub fn all_times(&self) -> TimeStats {
        let t: Vec<u64> = self.solves.iter().map(|s| s.solve_ns).collect();
        TimeStats::from_ns(&t)
    }

    /// Timing of the warm solves only (those not preceded by a `prepare`).
    pub fn warm_times(&self) -> TimeStats {
        let t: Vec<u64> = self
            .solves
            .iter()
            .filter(|s| !s.after_prepare)
            .map(|s| s.solve_ns)
            .collect();
        TimeStats::from_ns(&t)
    }

    /// Timing of each cycle's fastest warm solve over the passes: per
    /// position, the minimum over the passes of the warm solves' times (a
    /// position never solved warm is left out). On a shared machine single
    /// solves are stalled now and then (by milliseconds, on this VM); the
    /// minimum over several passes of the same cycle removes those stalls
    /// while keeping the cycle's own cost, so these statistics repeat where
    /// the plain ones do not. With one pass they equal [`warm_times`](Self::warm_times).
    pub fn warm_times_min_over_passes(&self) -> TimeStats {
        let len = self
            .solves
            .iter()
            .map(|s| s.position + 1)
            .max()
            .unwrap_or(0);
        let mut best = vec![u64::MAX; len];
        for s in self.solves.iter().filter(|s| !s.after_prepare) {
            best[s.position] = best[s.position].min(s.solve_ns);
        }
        let t: Vec<u64> = best.into_iter().filter(|&v| v != u64::MAX).collect();
        TimeStats::from_ns(&t)
    }

    /// Largest iteration count of any solve.
    pub fn iterations_max(&self) -> usize {
        self.solves.iter().map(|s| s.iterations).max().unwrap_or(0)
    }

    /// Number of solves preceded by a `prepare`.
    pub fn prepares(&self) -> usize {
        self.solves.iter().filter(|s| s.after_prepare).count()
    }
}

/// How far two runs of the same sequence are apart, over the positions both
/// solved (first pass).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agreement {
    /// Number of positions compared.
    pub compared: usize,
    /// Largest `|f_a - f_b| / max(1, |f_b|)`.
    pub max_rel_objective_diff: f64,
    /// Cycle index where it occurs.
    pub objective_cycle: usize,
    /// Largest `max_i |x_a,i - x_b,i|`.
    pub max_solution_diff: f64,
    /// Cycle index where it occurs.
    pub solution_cycle: usize,
    /// Variable index where it occurs.
    pub solution_variable: usize,
}

/// Compare `a` with the reference `b` (the relative objective difference is
/// relative to `b`'s objective). Both must come from `sequence`.
pub fn compare(
    sequence: &QpSequence,
    a: &SequenceRun,
    b: &SequenceRun,
) -> Result<Agreement, BenchError> {
    if a.scenario != b.scenario || a.horizon != b.horizon {
        return Err(BenchError::Mismatch(format!(
            "{} N = {} against {} N = {}",
            a.scenario, a.horizon, b.scenario, b.horizon
        )));
    }
    let mut out = Agreement {
        compared: 0,
        max_rel_objective_diff: 0.0,
        objective_cycle: 0,
        max_solution_diff: 0.0,
        solution_cycle: 0,
        solution_variable: 0,
    };
    let mut j = 0;
    for (pa, fa, xa) in &a.solutions {
        while j < b.solutions.len() && b.solutions[j].0 < *pa {
            j += 1;
        }
        let Some((pb, fb, xb)) = b.solutions.get(j) else {
            break;
        };
        if pb != pa {
            continue;
        }
        if xa.len() != xb.len() {
            return Err(BenchError::Mismatch(format!(
                "solutions of length {} and {} at position {pa}",
                xa.len(),
                xb.len()
            )));
        }
        let cycle = sequence.cycle_index(*pa).unwrap_or(*pa);
        // NaN compares as the worst difference
        let rel = (fa - fb).abs() / fb.abs().max(1.0);
        if rel.is_nan() || rel > out.max_rel_objective_diff {
            out.max_rel_objective_diff = if rel.is_nan() { f64::INFINITY } else { rel };
            out.objective_cycle = cycle;
        }
        for (i, (u, v)) in xa.iter().zip(xb).enumerate() {
            let d = (u - v).abs();
            // NaN counts as infinitely far
            let d = if d.is_nan() { f64::INFINITY } else { d };
            if d > out.max_solution_diff {
                out.max_solution_diff = d;
                out.solution_cycle = cycle;
                out.solution_variable = i;
            }
        }
        out.compared += 1;
    }
    if out.compared == 0 {
        return Err(BenchError::Mismatch(format!(
            "{} and {} share no solved cycle in {} N = {}",
            a.backend, b.backend, a.scenario, a.horizon
        )));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_by_nearest_rank() {
        let t: Vec<u64> = (1..=200).map(|v| v * 1000).collect();
        let s = TimeStats::from_ns(&t);
        assert_eq!(s.count, 200);
        assert_eq!(s.median_us, 100.0);
        assert_eq!(s.p99_us, 198.0);
        assert_eq!(s.max_us, 200.0);
        let one = TimeStats::from_ns(&[5000]);
        assert_eq!((one.median_us, one.p99_us), (5.0, 5.0));
        assert_eq!(TimeStats::from_ns(&[]), TimeStats::default());
    }

    #[test]
    fn per_cycle_minima_ignore_a_stall_in_one_pass_and_the_cold_solves() {
        let record = |position, pass, after_prepare, solve_ns| SolveRecord {
            position,
            pass,
            after_prepare,
            solve_ns,
            iterations: 0,
        };
        let run = SequenceRun {
            backend: "b",
            scenario: "s",
            horizon: 1,
            solves: vec![
                record(0, 0, true, 900_000),
                record(1, 0, false, 50_000),
                record(2, 0, false, 3_000),
                record(0, 1, true, 800_000),
                record(1, 1, false, 4_000),
                record(2, 1, false, 7_000),
            ],
            solutions: Vec::new(),
            failures: Vec::new(),
        };
        let m = run.warm_times_min_over_passes();
        assert_eq!((m.count, m.median_us, m.max_us), (2, 3.0, 4.0));
        assert_eq!(run.warm_times().max_us, 50.0);
    }
}
