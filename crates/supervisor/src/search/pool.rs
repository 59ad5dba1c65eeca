//! The thread pool of the exhaustive search: `threads - 1` workers, each
//! solving every `threads`-th candidate of the tilting edge, woken per cycle.

use std::sync::{Arc, Condvar, Mutex};

use omnimpc_qp_formulation::MpcState;

use super::ImpactSearch;
use super::candidate::{Candidate, lock, solve_guarded};
use crate::error::SupervisorError;

pub(super) struct Job {
    pub(super) generation: u64,
    pub(super) edge: usize,
    pub(super) busy_workers: usize,
    pub(super) tolerance_rad: f64,
    pub(super) quit: bool,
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
            }),
            start: Condvar::new(),
            done: Condvar::new(),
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
                .spawn(move || worker(shared, index, state))
                .map_err(|e| SupervisorError::Thread {
                    index,
                    reason: e.to_string(),
                })?;
            self.workers.push(handle);
        }
        Ok(())
    }

    /// Solve every candidate of `edge` (on the pool when it has workers).
    pub(super) fn solve_all(&mut self, edge: usize, state: &MpcState) {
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
}
