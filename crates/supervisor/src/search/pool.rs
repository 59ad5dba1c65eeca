//! The thread pool of the exhaustive search: `threads - 1` workers and the
//! caller, woken per cycle, each taking the next candidate of the cycle's
//! order until the order is done or the time budget would be overrun (the
//! anytime search: the best candidates come first).

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};

use omnimpc_qp_formulation::MpcState;

use super::ImpactSearch;
use super::candidate::{Candidate, lock, solve_guarded};
use crate::clock::Deadline;
use crate::error::SupervisorError;

pub(super) struct Job {
    pub(super) generation: u64,
    pub(super) edge: usize,
    pub(super) busy_workers: usize,
    pub(super) tolerance_rad: f64,
    pub(super) quit: bool,
    /// The cycle's deadline (none: solve the whole order).
    pub(super) deadline: Option<Deadline>,
    /// The candidates of the edge in the order they are taken.
    pub(super) order: Vec<usize>,
}

pub(super) struct Shared {
    /// Edge-major: `edge * steps + index`.
    pub(super) candidates: Vec<Mutex<Candidate>>,
    pub(super) steps: usize,
    pub(super) threads: usize,
    pub(super) state: Mutex<MpcState>,
    pub(super) job: Mutex<Job>,
    pub(super) start: Condvar,
    pub(super) done: Condvar,
    /// Next position of the order to take.
    pub(super) cursor: AtomicUsize,
    /// Some candidate was skipped this cycle for the budget.
    pub(super) cut: AtomicBool,
    /// Duration of the latest solve, ns (0 before any timed solve).
    pub(super) recent_solve_ns: AtomicU64,
    /// Largest time per solver iteration of the timed solves so far (the
    /// whole solve's time over its iterations, so with its set-up), ns (0
    /// before any).
    pub(super) ns_per_iteration: AtomicU64,
}

/// Solve `cell` for `state`; with a deadline and `capped`, the solver's
/// iterations capped at what the time left allows at the largest cost per
/// iteration seen (`shared.ns_per_iteration`), so that a solve longer than
/// expected fails at the deadline instead of running past it (the first
/// solve of a cycle is never capped: every cycle has a plan). Returns the
/// solve's duration, ns (0 without a deadline).
pub(super) fn solve_timed(
    shared: &Shared,
    cell: &Mutex<Candidate>,
    state: &MpcState,
    tolerance_rad: f64,
    deadline: Option<&Deadline>,
    started_ns: Option<u64>,
    capped: bool,
) -> u64 {
    let per = shared.ns_per_iteration.load(Ordering::Relaxed);
    let cap = match (deadline, started_ns) {
        (Some(d), Some(now)) if capped && per > 0 => {
            Some((d.at_ns().saturating_sub(now) / per).max(1) as usize)
        }
        _ => None,
    };
    if cap.is_some() {
        lock(cell).solver.set_iteration_cap(cap);
    }
    solve_guarded(cell, state, tolerance_rad);
    let (Some(d), Some(start)) = (deadline, started_ns) else {
        return 0;
    };
    let took = d.now_ns().saturating_sub(start);
    let mut c = lock(cell);
    if cap.is_some() {
        c.solver.set_iteration_cap(None);
    }
    let iterations = c.outcome.iterations as u64;
    drop(c);
    if let Some(per) = took.checked_div(iterations) {
        shared.ns_per_iteration.fetch_max(per, Ordering::Relaxed);
    }
    took
}

/// Take candidates of `order` (positions from the shared cursor) and solve
/// them for `state`, until the order is done; with a `deadline`, a candidate
/// expected to end after it (the longest solve of this thread so far, or the
/// latest solve of any, from now) is skipped, except the first of the order.
pub(super) fn take_candidates(
    shared: &Shared,
    edge: usize,
    state: &MpcState,
    tolerance_rad: f64,
    order: &[usize],
    deadline: Option<&Deadline>,
) {
    let mut expected_ns = shared.recent_solve_ns.load(Ordering::Relaxed);
    loop {
        let position = shared.cursor.fetch_add(1, Ordering::SeqCst);
        let Some(&index) = order.get(position) else {
            break;
        };
        let cell = &shared.candidates[edge * shared.steps + index];
        let started_ns = deadline.map(Deadline::now_ns);
        if let (Some(d), Some(now)) = (deadline, started_ns)
            && position > 0
            && d.would_overrun(now, expected_ns)
        {
            shared.cut.store(true, Ordering::Relaxed);
            lock(cell).skip();
            continue;
        }
        let took = solve_timed(
            shared,
            cell,
            state,
            tolerance_rad,
            deadline,
            started_ns,
            position > 0,
        );
        if deadline.is_some() {
            expected_ns = expected_ns.max(took);
            shared.recent_solve_ns.store(took, Ordering::Relaxed);
        }
    }
}

fn worker(shared: Arc<Shared>, mut state: MpcState) {
    let mut seen = 0;
    let mut order = Vec::with_capacity(shared.steps);
    loop {
        let (edge, tolerance, deadline) = {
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
            order.clear();
            order.extend_from_slice(&job.order);
            (job.edge, job.tolerance_rad, job.deadline.clone())
        };
        state.copy_from(&lock(&shared.state));
        take_candidates(&shared, edge, &state, tolerance, &order, deadline.as_ref());
        let mut job = lock(&shared.job);
        job.busy_workers -= 1;
        if job.busy_workers == 0 {
            shared.done.notify_all();
        }
    }
}

impl Shared {
    /// The shared state of `candidates` (edge-major, `steps` per edge) for
    /// `threads` threads, no job posted yet.
    pub(super) fn new(
        candidates: Vec<Mutex<Candidate>>,
        steps: usize,
        threads: usize,
        rest: &MpcState,
        tolerance_rad: f64,
    ) -> Self {
        Self {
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
                deadline: None,
                order: Vec::with_capacity(steps),
            }),
            start: Condvar::new(),
            done: Condvar::new(),
            cursor: AtomicUsize::new(0),
            cut: AtomicBool::new(false),
            recent_solve_ns: AtomicU64::new(0),
            ns_per_iteration: AtomicU64::new(0),
        }
    }
}

impl ImpactSearch {
    /// Start the `threads - 1` workers, each with its own copy of `rest`.
    pub(super) fn spawn_workers(
        &mut self,
        threads: usize,
        rest: &MpcState,
    ) -> Result<(), SupervisorError> {
        for index in 1..threads {
            let shared = Arc::clone(&self.shared);
            let state = rest.clone();
            let handle = std::thread::Builder::new()
                .name(format!("omnimpc-impact-{index}"))
                .spawn(move || worker(shared, state))
                .map_err(|e| SupervisorError::Thread {
                    index,
                    reason: e.to_string(),
                })?;
            self.workers.push(handle);
        }
        Ok(())
    }

    /// Solve the candidates of `edge` in the order of `self.order` (on the
    /// pool when it has workers) until done or, with a `deadline`, until the
    /// budget would be overrun; `self.evaluated` marks those solved.
    pub(super) fn solve_ordered(
        &mut self,
        edge: usize,
        state: &MpcState,
        deadline: Option<&Deadline>,
    ) {
        let threads = self.shared.threads;
        for i in 0..self.steps {
            lock(&self.shared.candidates[edge * self.steps + i]).fresh = false;
        }
        self.shared.cursor.store(0, Ordering::SeqCst);
        self.shared.cut.store(false, Ordering::Relaxed);
        if threads > 1 {
            lock(&self.shared.state).copy_from(state);
            let mut job = lock(&self.shared.job);
            job.generation += 1;
            job.edge = edge;
            job.busy_workers = threads - 1;
            job.tolerance_rad = self.tolerance_rad;
            job.deadline = deadline.cloned();
            job.order.clear();
            job.order.extend_from_slice(&self.order);
            drop(job);
            self.shared.start.notify_all();
        }
        take_candidates(
            &self.shared,
            edge,
            state,
            self.tolerance_rad,
            &self.order,
            deadline,
        );
        if threads > 1 {
            let mut job = lock(&self.shared.job);
            while job.busy_workers > 0 {
                job = self
                    .shared
                    .done
                    .wait(job)
                    .unwrap_or_else(|poisoned| poisoned.into_inner());
            }
            job.deadline = None;
        }
        for i in 0..self.steps {
            self.evaluated[i] = lock(&self.shared.candidates[edge * self.steps + i]).fresh;
        }
    }

    /// Solve every candidate of `edge` in index order, without a deadline.
    pub(super) fn solve_all(&mut self, edge: usize, state: &MpcState) {
        self.order.clear();
        self.order.extend(0..self.steps);
        self.solve_ordered(edge, state, None);
    }
}
