//! The unified impact search of MATH.md section 8, and the supervisor's
//! fixed-schedule alternative, over the tilt-recovery QPs of all three edges.
//!
//! For a tilt about one edge and an impact at sample `k` the problem is one QP
//! ([`ProblemKind::TiltRecovery`]). [`ImpactSearch`] holds one problem and one
//! solver per edge and per `k = 1..N` (each keeps its factorization and warm
//! start) and, each cycle, solves
//! - all `N` of the tilting edge on a fixed pool of threads (exhaustive), or
//! - a few, by local descent over `k` from the previous choice (search), or
//! - the one of a schedule (the supervisor strategy),
//!
//! and keeps the feasible plan of least objective (the least violating one
//! when none is feasible). Construction allocates everything (threads too);
//! a cycle allocates nothing. The plans do not depend on the number of
//! threads: each candidate's solve depends only on its own history.

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

use omnimpc_model::{ControllerConfig, RobotModel};
use omnimpc_qp_formulation::{
    MpcProblem, MpcState, Plan, ProblemKind, QpSolver, Reference, TiltState,
};

use crate::error::SupervisorError;
use crate::settings::RecoveryStrategy;

/// A boxed solver the search can move to its worker threads.
pub type SendSolver = Box<dyn QpSolver + Send>;

/// What one candidate's last solve gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CandidateOutcome {
    /// The solve (update, solve, decode) succeeded.
    pub solved: bool,
    /// Its plan recovers within the tolerance (slacks of `psi >= 0` and of the
    /// impact row).
    pub feasible: bool,
    /// Full cost of the plan: QP objective plus the constant it leaves out
    /// ([`MpcProblem::objective_constant`]), comparable between impact
    /// samples (infinite when not solved).
    pub objective: f64,
    /// Largest of the two recovery slacks, rad (infinite when not solved).
    pub violation_rad: f64,
    /// Solver iterations.
    pub iterations: usize,
}

impl Default for CandidateOutcome {
    fn default() -> Self {
        Self {
            solved: false,
            feasible: false,
            objective: f64::INFINITY,
            violation_rad: f64::INFINITY,
            iterations: 0,
        }
    }
}

impl CandidateOutcome {
    /// Ordering key: feasible plans by objective, then infeasible ones by
    /// violation, then failures.
    fn key(&self) -> (u8, f64) {
        if !self.solved {
            (2, f64::INFINITY)
        } else if self.feasible {
            (0, self.objective)
        } else {
            (1, self.violation_rad)
        }
    }

    fn better_than(&self, other: &Self) -> bool {
        let (a, b) = (self.key(), other.key());
        a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
    }
}

struct Candidate {
    problem: MpcProblem,
    solver: SendSolver,
    plan: Plan,
    outcome: CandidateOutcome,
}

impl Candidate {
    fn solve(&mut self, state: &MpcState, tolerance_rad: f64) {
        self.outcome = CandidateOutcome::default();
        if self.problem.update(state, &Reference::default()).is_err() {
            return;
        }
        if self.problem.constraints_changed()
            && self.solver.update_constraints(self.problem.qp()).is_err()
        {
            return;
        }
        let info = match self.solver.solve(self.problem.qp()) {
            Ok(info) => info,
            Err(_) => {
                self.solver.reset_warm_start();
                return;
            }
        };
        if self
            .problem
            .decode(self.solver.solution(), state, &mut self.plan)
            .is_err()
        {
            return;
        }
        let s = self.plan.slacks;
        let finite = self
            .plan
            .first_jerks_m_s3
            .iter()
            .flatten()
            .all(|j| j.is_finite());
        if !finite {
            return;
        }
        self.outcome = CandidateOutcome {
            solved: true,
            feasible: self
                .problem
                .check_recovery(&self.plan, tolerance_rad)
                .is_ok(),
            // full cost: the candidates' objective rows differ
            objective: info.objective + self.problem.objective_constant(),
            violation_rad: s.terminal_tilt_rad.max(s.negative_tilt_rad),
            iterations: info.iterations,
        };
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Solve one candidate, turning a panic inside it into a failed outcome (the
/// search must answer every cycle).
fn solve_guarded(candidate: &Mutex<Candidate>, state: &MpcState, tolerance_rad: f64) {
    let mut c = lock(candidate);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        c.solve(state, tolerance_rad);
    }));
    if result.is_err() {
        c.outcome = CandidateOutcome::default();
        c.solver.reset_warm_start();
    }
}

struct Job {
    generation: u64,
    edge: usize,
    busy_workers: usize,
    tolerance_rad: f64,
    quit: bool,
}

struct Shared {
    /// Edge-major: `edge * steps + index`.
    candidates: Vec<Mutex<Candidate>>,
    steps: usize,
    threads: usize,
    state: Mutex<MpcState>,
    job: Mutex<Job>,
    start: Condvar,
    done: Condvar,
}

fn worker(shared: Arc<Shared>, index: usize, mut state: MpcState) {
    let mut seen = 0;
    loop {
        let (edge, tolerance) = {
            let mut job = lock(&shared.job);
            while job.generation == seen && !job.quit {
                job = shared
                    .start
                    .wait(job)
                    .unwrap_or_else(|poisoned| poisoned.into_inner());
            }
            if job.quit {
                return;
            }
            seen = job.generation;
            (job.edge, job.tolerance_rad)
        };
        state.copy_from(&lock(&shared.state));
        for i in (index..shared.steps).step_by(shared.threads) {
            solve_guarded(
                &shared.candidates[edge * shared.steps + i],
                &state,
                tolerance,
            );
        }
        let mut job = lock(&shared.job);
        job.busy_workers -= 1;
        if job.busy_workers == 0 {
            shared.done.notify_all();
        }
    }
}

/// What the search chose this cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SearchResult {
    /// Edge, as the wheel it lifts.
    pub lifted_wheel: usize,
    /// Chosen candidate, `impact_step - 1`.
    pub index: usize,
    /// The planned impact sample `k*` (1..=N).
    pub impact_step: usize,
    /// Whether the chosen plan recovers within the tolerance.
    pub feasible: bool,
    /// Its objective.
    pub objective: f64,
    /// Predicted time to the impact, s (`k* T`).
    pub impact_time_s: f64,
    /// Predicted tilt rate just before the impact, rad/s (negative: falling back).
    pub impact_rate_rad_s: f64,
    /// QPs solved this cycle.
    pub qp_count: u32,
    /// Solver iterations summed over them.
    pub iterations: usize,
}

/// Per-episode memory of the strategies.
#[derive(Clone, Copy, Debug, Default)]
struct Episode {
    lifted_wheel: usize,
    previous_index: Option<usize>,
    scheduled_impact_s: f64,
}

/// The tilt-recovery problems of the three edges and the strategies over them.
pub struct ImpactSearch {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
    strategy: RecoveryStrategy,
    steps: usize,
    period_s: f64,
    control_period_s: f64,
    tolerance_rad: f64,
    supervisor_recovery_time_s: f64,
    switch_margin: f64,
    evaluated: Vec<bool>,
    episode: Option<Episode>,
}

impl std::fmt::Debug for ImpactSearch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ImpactSearch")
            .field("strategy", &self.strategy)
            .field("steps", &self.steps)
            .field("threads", &self.shared.threads)
            .finish_non_exhaustive()
    }
}

impl Drop for ImpactSearch {
    fn drop(&mut self) {
        lock(&self.shared.job).quit = true;
        self.shared.start.notify_all();
        for handle in self.workers.drain(..) {
            let _ = handle.join();
        }
    }
}

impl ImpactSearch {
    /// Build the `3 N` problems (flat gravity given by `gravity_m_s2`), one
    /// solver each from `make_solver`, prime every solver, and start
    /// `threads - 1` workers (only for [`RecoveryStrategy::Unified`]).
    pub fn new(
        model: &RobotModel,
        config: &ControllerConfig,
        gravity_m_s2: [f64; 3],
        strategy: RecoveryStrategy,
        threads: usize,
        tolerance_rad: f64,
        supervisor_recovery_time_s: f64,
        switch_margin: f64,
        make_solver: &mut dyn FnMut() -> Result<SendSolver, omnimpc_qp_formulation::QpError>,
    ) -> Result<Self, SupervisorError> {
        let steps = config.horizon.steps;
        let threads = if strategy == RecoveryStrategy::Unified {
            threads.clamp(1, steps.max(1))
        } else {
            1
        };
        let mut candidates = Vec::with_capacity(3 * steps);
        let rest = MpcState::at_rest(model, model.base_mass_position_m(), 0.0);
        for lifted_wheel in 0..3 {
            let mut primer = rest.clone();
            primer.tilt = Some(TiltState {
                lifted_wheel,
                angle_rad: 0.02,
                rate_rad_s: 0.1,
            });
            for impact_step in 1..=steps {
                let formulation = |source| SupervisorError::Formulation {
                    lifted_wheel,
                    impact_step,
                    source,
                };
                let solver_error = |source| SupervisorError::Solver {
                    lifted_wheel,
                    impact_step,
                    source,
                };
                let mut problem = MpcProblem::new(
                    model,
                    config,
                    ProblemKind::TiltRecovery {
                        lifted_wheel,
                        impact_step,
                    },
                    gravity_m_s2,
                )
                .map_err(formulation)?;
                problem
                    .update(&primer, &Reference::default())
                    .map_err(formulation)?;
                let mut solver = make_solver().map_err(solver_error)?;
                solver.prepare(problem.qp()).map_err(solver_error)?;
                let plan = problem.new_plan();
                candidates.push(Mutex::new(Candidate {
                    problem,
                    solver,
                    plan,
                    outcome: CandidateOutcome::default(),
                }));
            }
        }
        let shared = Arc::new(Shared {
            candidates,
            steps,
            threads,
            state: Mutex::new(rest.clone()),
            job: Mutex::new(Job {
                generation: 0,
                edge: 0,
                busy_workers: 0,
                tolerance_rad,
                quit: false,
            }),
            start: Condvar::new(),
            done: Condvar::new(),
        });
        let mut search = Self {
            shared,
            workers: Vec::with_capacity(threads.saturating_sub(1)),
            strategy,
            steps,
            period_s: config.horizon.sampling_period_s,
            control_period_s: config.horizon.control_period_s,
            tolerance_rad,
            supervisor_recovery_time_s,
            switch_margin,
            evaluated: vec![false; steps],
            episode: None,
        };
        for index in 1..threads {
            let shared = Arc::clone(&search.shared);
            let state = rest.clone();
            let handle = std::thread::Builder::new()
                .name(format!("omnimpc-impact-{index}"))
                .spawn(move || worker(shared, index, state))
                .map_err(|e| SupervisorError::Thread {
                    index,
                    reason: e.to_string(),
                })?;
            search.workers.push(handle);
        }
        // One solve of every candidate now, so that the workers' first
        // wake-up (thread-local set-up) and every solver's first solve happen
        // at construction, not in the control loop. Done whatever the thread
        // count, so the plans stay independent of it.
        for edge in 0..3 {
            let mut primer = rest.clone();
            primer.tilt = Some(TiltState {
                lifted_wheel: edge,
                angle_rad: 0.02,
                rate_rad_s: 0.1,
            });
            search.solve_all(edge, &primer);
        }
        Ok(search)
    }

    /// The strategy in use.
    pub fn strategy(&self) -> RecoveryStrategy {
        self.strategy
    }

    /// Candidates per edge (`N`).
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Threads of the exhaustive search, the caller's included.
    pub fn threads(&self) -> usize {
        self.shared.threads
    }

    /// Start a new tilt episode about the edge lifting `lifted_wheel` (the
    /// strategies forget their previous choice).
    pub fn start_episode(&mut self, lifted_wheel: usize) {
        self.episode = Some(Episode {
            lifted_wheel,
            previous_index: None,
            scheduled_impact_s: self.supervisor_recovery_time_s,
        });
    }

    /// The outcome of candidate `index` of the edge lifting `lifted_wheel` in
    /// its last solve (`None` out of range).
    pub fn outcome(&self, lifted_wheel: usize, index: usize) -> Option<CandidateOutcome> {
        (lifted_wheel < 3 && index < self.steps)
            .then(|| lock(&self.shared.candidates[lifted_wheel * self.steps + index]).outcome)
    }

    /// Copy the plan of a candidate into `plan` (allocation-free when `plan`
    /// came from a problem of the same configuration).
    pub fn copy_plan(&self, lifted_wheel: usize, index: usize, plan: &mut Plan) -> bool {
        if lifted_wheel >= 3 || index >= self.steps {
            return false;
        }
        plan.copy_from(&lock(&self.shared.candidates[lifted_wheel * self.steps + index]).plan);
        true
    }

    /// The solution vector of a candidate's last solve, copied into `out`
    /// (`false` if out of range or of another length).
    pub fn copy_solution(&self, lifted_wheel: usize, index: usize, out: &mut [f64]) -> bool {
        if lifted_wheel >= 3 || index >= self.steps {
            return false;
        }
        let c = lock(&self.shared.candidates[lifted_wheel * self.steps + index]);
        let s = c.solver.solution();
        if s.len() != out.len() {
            return false;
        }
        out.copy_from_slice(s);
        true
    }

    fn evaluate(&mut self, edge: usize, index: usize, state: &MpcState, count: &mut u32) {
        if !self.evaluated[index] {
            solve_guarded(
                &self.shared.candidates[edge * self.steps + index],
                state,
                self.tolerance_rad,
            );
            self.evaluated[index] = true;
            *count += 1;
        }
    }

    fn outcome_of(&self, edge: usize, index: usize) -> CandidateOutcome {
        lock(&self.shared.candidates[edge * self.steps + index]).outcome
    }

    /// Hysteresis: the previous choice stays if it is feasible and `best`
    /// is not cheaper by the switch margin.
    fn keep_previous(&self, edge: usize, previous: Option<usize>, best: usize) -> usize {
        let Some(p) = previous.filter(|&p| p < self.steps && self.evaluated[p]) else {
            return best;
        };
        let (op, ob) = (self.outcome_of(edge, p), self.outcome_of(edge, best));
        if op.feasible
            && ob.feasible
            && ob.objective >= op.objective - self.switch_margin * op.objective.abs()
        {
            p
        } else {
            best
        }
    }

    /// Solve every candidate of `edge` (on the pool when it has workers).
    fn solve_all(&mut self, edge: usize, state: &MpcState) {
        let threads = self.shared.threads;
        if threads > 1 {
            lock(&self.shared.state).copy_from(state);
            let mut job = lock(&self.shared.job);
            job.generation += 1;
            job.edge = edge;
            job.busy_workers = threads - 1;
            job.tolerance_rad = self.tolerance_rad;
            drop(job);
            self.shared.start.notify_all();
        }
        for i in (0..self.steps).step_by(threads) {
            solve_guarded(
                &self.shared.candidates[edge * self.steps + i],
                state,
                self.tolerance_rad,
            );
        }
        if threads > 1 {
            let mut job = lock(&self.shared.job);
            while job.busy_workers > 0 {
                job = self
                    .shared
                    .done
                    .wait(job)
                    .unwrap_or_else(|poisoned| poisoned.into_inner());
            }
        }
        self.evaluated.iter_mut().for_each(|e| *e = true);
    }

    /// One cycle of the strategy for `state` (whose `tilt` names the edge;
    /// a state without a tilt is treated as `psi = 0` about the episode's
    /// edge). Starts an episode if none is running or the edge changed.
    pub fn solve(&mut self, state: &MpcState) -> SearchResult {
        let edge = match (state.tilt, self.episode) {
            (Some(t), _) => t.lifted_wheel.min(2),
            (None, Some(e)) => e.lifted_wheel,
            (None, None) => 0,
        };
        if self.episode.is_none_or(|e| e.lifted_wheel != edge) {
            self.start_episode(edge);
        }
        let mut episode = self.episode.unwrap_or_default();
        self.evaluated.iter_mut().for_each(|e| *e = false);
        let mut count = 0u32;
        let n = self.steps;
        let chosen = match self.strategy {
            RecoveryStrategy::Unified | RecoveryStrategy::BalancedOnly => {
                self.solve_all(edge, state);
                count = n as u32;
                let best = (0..n).fold(0, |best, i| {
                    if self
                        .outcome_of(edge, i)
                        .better_than(&self.outcome_of(edge, best))
                    {
                        i
                    } else {
                        best
                    }
                });
                self.keep_previous(edge, episode.previous_index, best)
            }
            RecoveryStrategy::UnifiedSearch => {
                // a coarse scan of four evenly spread samples, every cycle
                // (the cost is not exactly unimodal: a descent from the
                // previous choice alone got stuck), then a local descent from
                // the best of the scan and of the previous choice
                let probes = 4.min(n);
                let mut center = episode.previous_index.map_or(0, |i| i.min(n - 1));
                if episode.previous_index.is_some() {
                    self.evaluate(edge, center, state, &mut count);
                }
                for j in 0..probes {
                    let i = ((2 * j + 1) * n) / (2 * probes);
                    self.evaluate(edge, i, state, &mut count);
                    if (episode.previous_index.is_none() && j == 0)
                        || self
                            .outcome_of(edge, i)
                            .better_than(&self.outcome_of(edge, center))
                    {
                        center = i;
                    }
                }
                for _ in 0..n {
                    let lo = center.saturating_sub(1);
                    let hi = (center + 1).min(n - 1);
                    let mut best = center;
                    for i in lo..=hi {
                        self.evaluate(edge, i, state, &mut count);
                    }
                    for i in lo..=hi {
                        if self
                            .outcome_of(edge, i)
                            .better_than(&self.outcome_of(edge, best))
                        {
                            best = i;
                        }
                    }
                    if best == center {
                        break;
                    }
                    center = best;
                }
                self.keep_previous(edge, episode.previous_index, center)
            }
            RecoveryStrategy::Supervisor => {
                let t = episode.scheduled_impact_s.max(0.0);
                let index = ((t / self.period_s).ceil() as usize).clamp(1, n) - 1;
                self.evaluate(edge, index, state, &mut count);
                if !self.outcome_of(edge, index).feasible {
                    // behind schedule: postpone the impact by one sample
                    episode.scheduled_impact_s = (t + self.period_s).min(n as f64 * self.period_s);
                }
                index
            }
        };
        episode.scheduled_impact_s -= self.control_period_s;
        episode.previous_index = Some(chosen);
        self.episode = Some(episode);
        let c = lock(&self.shared.candidates[edge * self.steps + chosen]);
        let impact_step = chosen + 1;
        let impact_rate_rad_s = c
            .plan
            .samples
            .get(chosen)
            .map_or(f64::NAN, |s| s.tilt_rate_rad_s);
        drop(c);
        let iterations = (0..n)
            .filter(|&i| self.evaluated[i])
            .map(|i| self.outcome_of(edge, i).iterations)
            .sum();
        let c = lock(&self.shared.candidates[edge * self.steps + chosen]);
        let result = SearchResult {
            lifted_wheel: edge,
            index: chosen,
            impact_step,
            feasible: c.outcome.feasible,
            objective: c.outcome.objective,
            impact_time_s: impact_step as f64 * self.period_s,
            impact_rate_rad_s,
            qp_count: count,
            iterations,
        };
        drop(c);
        result
    }
}
