//! The unified impact search of docs/math.md §8, and the supervisor's
//! state-scheduled alternative, over the tilt-recovery QPs of all three edges.
//!
//! For a tilt about one edge and an impact at sample `k` the problem is one QP
//! ([`ProblemKind::TiltRecovery`](omnimpc_qp_formulation::ProblemKind::TiltRecovery)). [`ImpactSearch`] holds one problem and one
//! solver per edge and per `k = 1..N` (each keeps its factorization and warm
//! start) and, each cycle, solves
//! - all `N` of the tilting edge on a fixed pool of threads (exhaustive), or
//! - a few, by local descent over `k` from the previous choice (search), or
//! - the one (or two) the supervisor schedules from the state: the impact
//!   time of the linear tilt model's closed-form earliest soft landing (or
//!   earliest return) under the recovery limits, plus a margin; one sample
//!   later when that QP is infeasible (the supervisor strategy),
//!
//! and keeps the feasible plan of least objective (the least violating one
//! when none is feasible). Construction allocates everything (threads too);
//! a cycle allocates nothing. The plans do not depend on the number of
//! threads: each candidate's solve depends only on its own history.

mod candidate;
mod pool;
mod result;
mod schedule;
mod strategies;

use std::sync::Arc;
use std::thread::JoinHandle;

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::MpcSettings;
use omnimpc_qp_formulation::{MpcState, Plan, QpSolver};

pub use candidate::CandidateOutcome;
pub use result::SearchResult;

use crate::clock::Deadline;
use crate::error::SupervisorError;
use crate::settings::RecoveryStrategy;
use candidate::lock;
use pool::Shared;
use schedule::EdgeDynamics;

/// A boxed solver the search can move to its worker threads.
pub type SendSolver = Box<dyn QpSolver + Send>;

/// Per-episode memory of the strategies.
#[derive(Clone, Copy, Debug, Default)]
struct Episode {
    lifted_wheel: usize,
    previous_index: Option<usize>,
    /// Supervisor strategy: the impact time scheduled last cycle, s from then.
    scheduled_impact_s: Option<f64>,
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
    supervisor_margin_s: f64,
    switch_margin: f64,
    /// `SupervisorSettings::infeasible_latest_impact`.
    infeasible_latest: bool,
    edges: Vec<EdgeDynamics>,
    evaluated: Vec<bool>,
    /// The cycle's order of the candidates (exhaustive strategy).
    order: Vec<usize>,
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
        config: &MpcSettings,
        gravity_m_s2: [f64; 3],
        strategy: RecoveryStrategy,
        threads: usize,
        tolerance_rad: f64,
        supervisor_margin_s: f64,
        switch_margin: f64,
        make_solver: &mut dyn FnMut() -> Result<SendSolver, omnimpc_qp_formulation::QpError>,
    ) -> Result<Self, SupervisorError> {
        let steps = config.horizon.steps;
        let threads = if strategy == RecoveryStrategy::Unified {
            threads.clamp(1, steps.max(1))
        } else {
            1
        };
        let edges = (0..3)
            .map(|lifted_wheel| EdgeDynamics::new(model, config, lifted_wheel))
            .collect::<Option<Vec<_>>>()
            .ok_or(SupervisorError::Formulation {
                lifted_wheel: 3,
                impact_step: 0,
                source: omnimpc_qp_formulation::FormulationError::UnknownEdge(3),
            })?;
        let rest = MpcState::at_rest(model, model.base_mass_position_m(), 0.0);
        let candidates =
            candidate::build_candidates(model, config, gravity_m_s2, steps, &rest, make_solver)?;
        let shared = Arc::new(Shared::new(
            candidates,
            steps,
            threads,
            &rest,
            tolerance_rad,
        ));
        let mut search = Self {
            shared,
            workers: Vec::with_capacity(threads.saturating_sub(1)),
            strategy,
            steps,
            period_s: config.horizon.sampling_period_s,
            control_period_s: config.horizon.control_period_s,
            tolerance_rad,
            supervisor_margin_s,
            switch_margin,
            infeasible_latest: false,
            edges,
            evaluated: vec![false; steps],
            order: Vec::with_capacity(steps),
            episode: None,
        };
        search.spawn_workers(threads, &rest)?;
        // One solve of every candidate now, so that the workers' first
        // wake-up (thread-local set-up) and every solver's first solve happen
        // at construction, not in the control loop. Done whatever the thread
        // count, so the plans stay independent of it.
        for edge in 0..3 {
            search.solve_all(edge, &candidate::primer(&rest, edge));
        }
        Ok(search)
    }

    /// With `true`, the exhaustive search takes the last impact sample when
    /// none is feasible (`SupervisorSettings::infeasible_latest_impact`).
    pub fn set_infeasible_latest_impact(&mut self, latest: bool) {
        self.infeasible_latest = latest;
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
            scheduled_impact_s: None,
        });
    }

    /// The outcome of candidate `index` of the edge lifting `lifted_wheel` in
    /// its last solve (`None` out of range).
    pub fn outcome(&self, lifted_wheel: usize, index: usize) -> Option<CandidateOutcome> {
        (lifted_wheel < 3 && index < self.steps)
            .then(|| lock(&self.shared.candidates[lifted_wheel * self.steps + index]).outcome)
    }

    /// The impact closer than one sampling period: when the tilt of `state`
    /// (about its edge) returns to 0 within the first sample with the
    /// present accelerations held (the linear tilt model), s from now.
    /// Then no sampled impact time fits (the earliest the QPs place the
    /// impact is one sample away): the caller hands over to the landing
    /// plan instead of asking a tilt-recovery plan to absorb the difference
    /// in its slacks. `None` when the impact is further away or the state
    /// has no tilt.
    pub fn sub_sample_impact_s(&self, state: &MpcState) -> Option<f64> {
        let edge = state.tilt?.lifted_wheel;
        self.edges
            .get(edge)?
            .free_impact_within_s(state, self.period_s)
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
    /// One cycle of the strategy for `state` (whose `tilt` names the edge;
    /// a state without a tilt is treated as `psi = 0` about the episode's
    /// edge). Starts an episode if none is running or the edge changed.
    /// Without a deadline: every candidate the strategy asks for is solved.
    pub fn solve(&mut self, state: &MpcState) -> SearchResult {
        self.solve_within(state, None)
    }

    /// [`solve`](Self::solve) within a time budget (the anytime search):
    /// the candidates are taken best first (the previous choice, or the
    /// impact sample the state schedules, then outward from it), none is
    /// started that is expected to end after `deadline` (the first always
    /// is), and the best plan among those solved is chosen
    /// ([`SearchResult::budget_spent`] says when some were skipped). With
    /// `None`, or a deadline not reached, the result is that of
    /// [`solve`](Self::solve).
    pub fn solve_within(&mut self, state: &MpcState, deadline: Option<&Deadline>) -> SearchResult {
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
        self.shared
            .cut
            .store(false, std::sync::atomic::Ordering::Relaxed);
        let mut count = 0u32;
        let chosen = match self.strategy {
            RecoveryStrategy::Unified | RecoveryStrategy::BalancedOnly => {
                let chosen = self.choose_exhaustive(edge, state, episode.previous_index, deadline);
                count = self.evaluated.iter().filter(|&&e| e).count() as u32;
                chosen
            }
            RecoveryStrategy::UnifiedSearch => {
                self.choose_by_descent(edge, state, &episode, &mut count, deadline)
            }
            RecoveryStrategy::Supervisor => {
                self.choose_scheduled(edge, state, &mut episode, &mut count, deadline)
            }
        };
        episode.previous_index = Some(chosen);
        self.episode = Some(episode);
        let mut result = self.result(edge, chosen, count);
        result.budget_spent = self.shared.cut.load(std::sync::atomic::Ordering::Relaxed);
        result
    }
}
