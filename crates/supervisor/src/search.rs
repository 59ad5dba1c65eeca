//! The unified impact search of MATH.md section 8, and the supervisor's
//! state-scheduled alternative, over the tilt-recovery QPs of all three edges.
//!
//! For a tilt about one edge and an impact at sample `k` the problem is one QP
//! ([`ProblemKind::TiltRecovery`]). [`ImpactSearch`] holds one problem and one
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

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

use omnimpc_model::RobotModel;
use omnimpc_qp_formulation::{
    MpcProblem, MpcSettings, MpcState, Plan, ProblemKind, QpSolver, Reference, TiltState,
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
    /// Supervisor strategy: the impact time scheduled last cycle, s from then.
    scheduled_impact_s: Option<f64>,
}

/// The linear tilt model of one edge (MATH.md 5) as the supervisor strategy
/// uses it: `psi'' = omega^2 psi + c + sum_j g_j n.a_j`, with the masses'
/// offsets from the base held and the whole robot accelerating together.
#[derive(Clone, Debug)]
struct EdgeDynamics {
    /// Outward normal of the edge, base yaw frame.
    normal: [f64; 2],
    omega_sq: f64,
    /// The constant on flat ground, rad/s².
    constant: f64,
    /// `S / I_e`, rad/s² per m/s² (the sum of the acceleration gains).
    gain_s_over_i: f64,
    /// `S / I_e` per m/s² of `g_n`.
    slope_gain: f64,
    position_gain: Vec<f64>,
    acceleration_gain: Vec<f64>,
    /// Largest base speed along the normal (wheel speed limit, base velocity
    /// limit), m/s.
    speed_limit_m_s: f64,
    /// Recovery base acceleration and jerk limits.
    acceleration_limit_m_s2: f64,
    jerk_limit_m_s3: f64,
}

impl EdgeDynamics {
    fn new(model: &RobotModel, config: &MpcSettings, lifted_wheel: usize) -> Option<Self> {
        let tilt = model.tilt_model(lifted_wheel, model.flat_gravity())?;
        let normal = tilt.edge.normal;
        let k = &model.omniwheel.twist_to_wheels;
        let wheel_per_speed = k
            .iter()
            .map(|row| (row[0] * normal[0] + row[1] * normal[1]).abs())
            .fold(0.0, f64::max);
        let wheel_speed = if wheel_per_speed > 0.0 {
            config.limits.wheel_speed_rad_s / wheel_per_speed
        } else {
            f64::INFINITY
        };
        let gain_s_over_i = -tilt.acceleration_gain.iter().sum::<f64>();
        Some(Self {
            normal,
            omega_sq: tilt.omega_sq,
            constant: tilt.constant,
            gain_s_over_i,
            slope_gain: model.reduced.sum_mass_height() / tilt.inertia_kg_m2,
            position_gain: tilt.position_gain,
            acceleration_gain: tilt.acceleration_gain,
            speed_limit_m_s: wheel_speed.min(config.limits.base_velocity_m_s),
            acceleration_limit_m_s2: config.limits.base_acceleration_m_s2,
            jerk_limit_m_s3: config.limits.base_jerk_m_s3,
        })
    }

    /// The impact time, s, the supervisor derives from the tilt of `state`
    /// under the recovery limits: the robot's acceleration along the edge's
    /// normal ramps up at the jerk limit to the acceleration limit and is
    /// held until the base reaches its speed limit along the normal, then
    /// is 0 (closed form of the linear tilt model in each phase). The
    /// earliest soft landing ([`soft_landing_s`]: recover, then brake at the
    /// acceleration limit to reach `psi = 0` at rest) when braking can hold
    /// the tilt, otherwise the earliest return to `psi = 0`. Infinite when
    /// the tilt does not come back within `MAX_S` (or the input is not
    /// finite); 0 when the tilt is 0.
    fn earliest_return_s(&self, state: &MpcState) -> f64 {
        const MAX_S: f64 = 10.0;
        let Some(tilt) = state.tilt else {
            return 0.0;
        };
        let (psi, rate) = (tilt.angle_rad, tilt.rate_rad_s);
        if !(psi.is_finite() && rate.is_finite()) {
            return f64::INFINITY;
        }
        if psi <= 0.0 {
            return 0.0;
        }
        let (sy, cy) = state.yaw_rad.sin_cos();
        let n = [
            cy * self.normal[0] - sy * self.normal[1],
            sy * self.normal[0] + cy * self.normal[1],
        ];
        let dot = |v: [f64; 2]| n[0] * v[0] + n[1] * v[1];
        let Some(base) = state.masses.first() else {
            return f64::INFINITY;
        };
        // the constant input with the posture held: slope, mass offsets
        let mut c =
            self.constant + self.slope_gain * dot([state.gravity_m_s2[0], state.gravity_m_s2[1]]);
        let mut a0 = 0.0;
        for (j, m) in state.masses.iter().enumerate() {
            let offset = [
                m.position_m[0] - base.position_m[0],
                m.position_m[1] - base.position_m[1],
            ];
            c += self.position_gain.get(j).copied().unwrap_or(0.0) * dot(offset);
            a0 += self.acceleration_gain.get(j).copied().unwrap_or(0.0) * dot(m.acceleration_m_s2)
                / -self.gain_s_over_i;
        }
        let v0 = dot(base.velocity_m_s);
        let a_max = self.acceleration_limit_m_s2;
        // phase 1: ramp from the current acceleration (mass-weighted as the
        // tilt sees it) to a_max at the jerk limit, taken at its mean
        let a_start = a0.max(-a_max).min(a_max);
        let ramp_s = if self.jerk_limit_m_s3 > 0.0 {
            ((a_max - a_start) / self.jerk_limit_m_s3).max(0.0)
        } else {
            0.0
        };
        let a_ramp = 0.5 * (a_start + a_max);
        let ramp_s = if v0 + a_ramp * ramp_s > self.speed_limit_m_s {
            ((self.speed_limit_m_s - v0) / a_ramp.max(1e-9)).max(0.0)
        } else {
            ramp_s
        };
        // phase 2: a_max until the speed limit along the normal
        let v1 = v0 + a_ramp * ramp_s;
        let hold_s = ((self.speed_limit_m_s - v1) / a_max).max(0.0);
        let phases = [
            (ramp_s, c - self.gain_s_over_i * a_ramp),
            (hold_s, c - self.gain_s_over_i * a_max),
            (MAX_S, c),
        ];
        let braking = c + self.gain_s_over_i * a_max;
        if let Some(t) = soft_landing_s(self.omega_sq, braking, &phases, psi, rate) {
            return t;
        }
        let (mut t, mut x, mut v) = (0.0, psi, rate);
        for (duration, input) in phases {
            if let Some(dt) = first_zero(self.omega_sq, input, x, v, duration) {
                return t + dt;
            }
            (x, v) = propagate(self.omega_sq, input, x, v, duration);
            t += duration;
            if !(x.is_finite() && v.is_finite()) || t >= MAX_S {
                break;
            }
        }
        f64::INFINITY
    }
}

/// The earliest soft landing (`psi = 0` reached with `psi' = 0`): the
/// recovering `phases` until the state meets the braking switch curve, then
/// the braking input (`psi'' = w2 psi + braking`, the base decelerating at
/// its limit) up to rest at 0. From `(psi_s, v_s)` braking ends at rest at 0
/// exactly when `v_s = -w sqrt(psi_s (psi_s - 2 e))`, `e = -braking / w2`
/// (the invariant `v^2 - w2 (psi - e)^2`), after `atanh(-v_s / (w (psi_s - e))) / w`.
/// `None` when braking cannot hold the tilt at 0 (`braking <= 0`: the
/// landing is never soft) or the state is already past the curve.
fn soft_landing_s(
    w2: f64,
    braking: f64,
    phases: &[(f64, f64)],
    psi: f64,
    rate: f64,
) -> Option<f64> {
    const STEP_S: f64 = 0.005;
    const MAX_S: f64 = 3.0;
    if !(braking > 0.0 && w2 > 0.0 && psi > 0.0) {
        return None;
    }
    let w = w2.sqrt();
    let e = -braking / w2;
    let curve = |x: f64, v: f64| v + w * (x * (x - 2.0 * e)).max(0.0).sqrt();
    if curve(psi, rate) <= 0.0 {
        return None;
    }
    let (mut t, mut x, mut v) = (0.0, psi, rate);
    let mut phase = 0;
    let mut left = phases.first().map_or(0.0, |p| p.0);
    while t < MAX_S {
        while left <= 0.0 {
            phase += 1;
            left = phases.get(phase)?.0;
        }
        let dt = STEP_S.min(left);
        let (nx, nv) = propagate(w2, phases[phase].1, x, v, dt);
        if !(nx.is_finite() && nv.is_finite()) || nx <= 0.0 {
            return None;
        }
        let (f0, f1) = (curve(x, v), curve(nx, nv));
        if f1 <= 0.0 {
            // interpolate the crossing within the step
            let s = if f0 > f1 { f0 / (f0 - f1) } else { 1.0 };
            let (xs, vs) = propagate(w2, phases[phase].1, x, v, s * dt);
            let ratio = (-vs / (w * (xs - e))).clamp(0.0, 1.0 - 1e-12);
            return Some(t + s * dt + ratio.atanh() / w);
        }
        (t, x, v) = (t + dt, nx, nv);
        left -= dt;
    }
    None
}

/// `psi(t), psi'(t)` of `psi'' = w2 psi + b` from `(x, v)`.
fn propagate(w2: f64, b: f64, x: f64, v: f64, t: f64) -> (f64, f64) {
    let w = w2.sqrt();
    let e = -b / w2; // equilibrium
    let (ch, sh) = ((w * t).cosh(), (w * t).sinh());
    let d = x - e;
    (e + d * ch + v / w * sh, d * w * sh + v * ch)
}

/// The first `t` in `[0, duration]` with `psi(t) = 0` for
/// `psi'' = w2 psi + b` from `psi(0) = x > 0`, `psi'(0) = v` (closed form:
/// with `z = e^(w t)`, `A z^2 + e z + B = 0`).
fn first_zero(w2: f64, b: f64, x: f64, v: f64, duration: f64) -> Option<f64> {
    if x <= 0.0 {
        return Some(0.0);
    }
    if w2.is_nan() || w2 <= 0.0 || duration <= 0.0 {
        return None;
    }
    let w = w2.sqrt();
    let e = -b / w2;
    let d = x - e;
    let (a, bb) = (0.5 * (d + v / w), 0.5 * (d - v / w));
    // A z^2 + e z + B = 0, z >= 1
    let mut best: Option<f64> = None;
    let mut consider = |z: f64| {
        if z.is_finite() && z >= 1.0 {
            let t = z.ln() / w;
            if t <= duration && best.is_none_or(|b| t < b) {
                best = Some(t);
            }
        }
    };
    if a.abs() < 1e-12 {
        if e.abs() > 0.0 {
            consider(-bb / e);
        }
    } else {
        let disc = e * e - 4.0 * a * bb;
        if disc >= 0.0 {
            let r = disc.sqrt();
            consider((-e - r) / (2.0 * a));
            consider((-e + r) / (2.0 * a));
        }
    }
    best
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
    edges: Vec<EdgeDynamics>,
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
            supervisor_margin_s,
            switch_margin,
            edges,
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
            scheduled_impact_s: None,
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
                // the impact time from the state: the earliest soft landing
                // (or return) of the tilt under the recovery limits (closed
                // form), plus the margin, but never later than last cycle's
                // schedule counted down (the plan need not follow the
                // closed form's extreme profile: re-deriving the time from
                // the state alone kept the impact ahead forever); one sample
                // later, a second QP, when that QP is infeasible
                let horizon_s = n as f64 * self.period_s;
                let mut t = self.edges[edge].earliest_return_s(state) + self.supervisor_margin_s;
                if let Some(previous) = episode.scheduled_impact_s {
                    t = t.min(previous - self.control_period_s);
                }
                let t = if t.is_finite() {
                    t.clamp(0.0, horizon_s)
                } else {
                    horizon_s
                };
                let index = ((t / self.period_s).ceil() as usize).clamp(1, n) - 1;
                self.evaluate(edge, index, state, &mut count);
                let mut chosen = index;
                let mut scheduled = t;
                if !self.outcome_of(edge, index).feasible && index + 1 < n {
                    self.evaluate(edge, index + 1, state, &mut count);
                    if self
                        .outcome_of(edge, index + 1)
                        .better_than(&self.outcome_of(edge, index))
                    {
                        chosen = index + 1;
                        scheduled = (t + self.period_s).min(horizon_s);
                    }
                }
                episode.scheduled_impact_s = Some(scheduled);
                chosen
            }
        };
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

#[cfg(test)]
mod tests {
    use super::*;

    /// RK4 of `psi'' = w2 psi + b(t)` over `t_end` with `steps` substeps.
    fn integrate(w2: f64, b: impl Fn(f64) -> f64, x: f64, v: f64, t_end: f64) -> (f64, f64) {
        let steps = 20_000;
        let h = t_end / steps as f64;
        let (mut x, mut v, mut t) = (x, v, 0.0);
        for _ in 0..steps {
            let f = |t: f64, x: f64| w2 * x + b(t);
            let (k1x, k1v) = (v, f(t, x));
            let (k2x, k2v) = (v + 0.5 * h * k1v, f(t + 0.5 * h, x + 0.5 * h * k1x));
            let (k3x, k3v) = (v + 0.5 * h * k2v, f(t + 0.5 * h, x + 0.5 * h * k2x));
            let (k4x, k4v) = (v + h * k3v, f(t + h, x + h * k3x));
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            t += h;
        }
        (x, v)
    }

    #[test]
    fn closed_form_return_matches_integration() {
        let w2 = 14.4;
        for (x0, v0, b) in [(0.05, 0.5, -4.0), (0.1, -0.2, -1.5), (0.02, 0.0, -3.0)] {
            let t = first_zero(w2, b, x0, v0, 5.0).unwrap();
            let (x, _) = integrate(w2, |_| b, x0, v0, t);
            assert!(x.abs() < 1e-9, "x0 {x0} v0 {v0} b {b}: psi({t}) = {x}");
            let (px, pv) = propagate(w2, b, x0, v0, 0.3);
            let (ix, iv) = integrate(w2, |_| b, x0, v0, 0.3);
            assert!((px - ix).abs() < 1e-9 && (pv - iv).abs() < 1e-9);
        }
        // no return: the input cannot overcome the tilt
        assert_eq!(first_zero(w2, -0.5, 0.1, 0.5, 5.0), None);
        // too short a phase
        assert_eq!(first_zero(w2, -4.0, 0.05, 0.5, 0.01), None);
    }

    #[test]
    fn soft_landing_reaches_zero_at_rest() {
        let w2 = 14.4;
        // recover at b = -4 until the switch, then brake at +0.3
        let recover = -4.0;
        let braking = 0.3;
        let phases = [(10.0, recover)];
        let (x0, v0) = (0.08, 0.4);
        let t = soft_landing_s(w2, braking, &phases, x0, v0).unwrap();
        // find the switch time by the same curve, then integrate both phases
        let w = w2.sqrt();
        let e = -braking / w2;
        let mut switch = 0.0;
        let (mut x, mut v) = (x0, v0);
        while v + w * (x * (x - 2.0 * e)).max(0.0).sqrt() > 0.0 {
            (x, v) = propagate(w2, recover, x, v, 1e-5);
            switch += 1e-5;
        }
        let (x, v) = integrate(
            w2,
            |s| if s < switch { recover } else { braking },
            x0,
            v0,
            t,
        );
        assert!(x.abs() < 2e-4 && v.abs() < 2e-3, "t {t}: psi {x}, psi' {v}");
        // braking that cannot hold the tilt at 0: never soft
        assert_eq!(soft_landing_s(w2, -0.1, &phases, x0, v0), None);
    }

    #[test]
    fn earliest_return_is_finite_and_ordered() {
        let model = RobotModel::pepper().unwrap();
        let config = crate::SupervisorSettings::default().recovery_config(&MpcSettings::default());
        let mut state = MpcState::at_rest(&model, model.base_mass_position_m(), 0.0);
        for lifted_wheel in 0..3 {
            let edge = EdgeDynamics::new(&model, &config, lifted_wheel).unwrap();
            let mut previous = 0.0;
            for (angle, rate) in [(0.01, 0.1), (0.03, 0.3), (0.06, 0.5)] {
                state.tilt = Some(TiltState {
                    lifted_wheel,
                    angle_rad: angle,
                    rate_rad_s: rate,
                });
                let t = edge.earliest_return_s(&state);
                assert!(t.is_finite() && t > previous, "edge {lifted_wheel}: {t}");
                previous = t;
            }
            // far beyond what the limits can stop: no return
            state.tilt = Some(TiltState {
                lifted_wheel,
                angle_rad: 0.3,
                rate_rad_s: 3.0,
            });
            assert!(edge.earliest_return_s(&state).is_infinite());
            state.tilt = Some(TiltState {
                lifted_wheel,
                angle_rad: f64::NAN,
                rate_rad_s: 0.0,
            });
            assert!(edge.earliest_return_s(&state).is_infinite());
        }
    }
}
