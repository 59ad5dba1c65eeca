//! The strategies over the candidates of the tilting edge: which ones are
//! solved in a cycle, and which one is chosen.

use std::sync::atomic::Ordering;

use omnimpc_qp_formulation::MpcState;

use super::candidate::{CandidateOutcome, lock};
use super::pool::solve_timed;
use super::{Episode, ImpactSearch};
use crate::clock::Deadline;

impl ImpactSearch {
    /// Exhaustive (the unified treatment): every candidate of `edge` (best
    /// first: outward from the previous choice, or from the impact sample
    /// the state schedules, until the `deadline`), the best one (with
    /// hysteresis on the `previous` choice).
    pub(super) fn choose_exhaustive(
        &mut self,
        edge: usize,
        state: &MpcState,
        previous: Option<usize>,
        deadline: Option<&Deadline>,
    ) -> usize {
        let n = self.steps;
        let centre = previous.map_or_else(|| self.scheduled_index(edge, state), |p| p.min(n - 1));
        self.order.clear();
        self.order.push(centre);
        for d in 1..n {
            if centre + d < n {
                self.order.push(centre + d);
            }
            if d <= centre {
                self.order.push(centre - d);
            }
        }
        self.solve_ordered(edge, state, deadline);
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
        let best = self.latest_if_none_feasible(edge, best);
        self.keep_previous(edge, previous, best)
    }

    /// When no candidate is feasible, the last impact sample (if solved):
    /// its plan brings the tilt down as far as it can at the horizon's end,
    /// the motion of a late landing, where an early impact sample's plan
    /// only pulls the tilt down for one sample (leaning the body into it).
    fn latest_if_none_feasible(&self, edge: usize, best: usize) -> usize {
        let last = self.steps - 1;
        let (ob, ol) = (self.outcome_of(edge, best), self.outcome_of(edge, last));
        if self.infeasible_latest && !ob.feasible && ol.solved {
            last
        } else {
            best
        }
    }

    /// Searched: a coarse scan, then a local descent over the impact sample.
    pub(super) fn choose_by_descent(
        &mut self,
        edge: usize,
        state: &MpcState,
        episode: &Episode,
        count: &mut u32,
        deadline: Option<&Deadline>,
    ) -> usize {
        let n = self.steps;
        // a coarse scan of four evenly spread samples, every cycle
        // (the cost is not exactly unimodal: a descent from the
        // previous choice alone got stuck), then a local descent from
        // the best of the scan and of the previous choice
        let probes = 4.min(n);
        let mut center = episode.previous_index.map_or(0, |i| i.min(n - 1));
        if episode.previous_index.is_some() {
            self.evaluate(edge, center, state, count, deadline);
        }
        for j in 0..probes {
            let i = ((2 * j + 1) * n) / (2 * probes);
            self.evaluate(edge, i, state, count, deadline);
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
                self.evaluate(edge, i, state, count, deadline);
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

    /// The supervisor's schedule: the impact time from the state's tilt,
    /// remembered in `episode`.
    pub(super) fn choose_scheduled(
        &mut self,
        edge: usize,
        state: &MpcState,
        episode: &mut Episode,
        count: &mut u32,
        deadline: Option<&Deadline>,
    ) -> usize {
        let n = self.steps;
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
        self.evaluate(edge, index, state, count, deadline);
        let mut chosen = index;
        let mut scheduled = t;
        if !self.outcome_of(edge, index).feasible && index + 1 < n {
            self.evaluate(edge, index + 1, state, count, deadline);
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

    /// Solve candidate `index` unless it was this cycle; with a `deadline`,
    /// skip it (outcome unsolved) when a solve as long as the latest one
    /// would end after it, except for the cycle's first solve.
    fn evaluate(
        &mut self,
        edge: usize,
        index: usize,
        state: &MpcState,
        count: &mut u32,
        deadline: Option<&Deadline>,
    ) {
        if self.evaluated[index] {
            return;
        }
        let cell = &self.shared.candidates[edge * self.steps + index];
        let started_ns = deadline.map(Deadline::now_ns);
        let recent = &self.shared.recent_solve_ns;
        if let (Some(d), Some(now)) = (deadline, started_ns)
            && *count > 0
            && d.would_overrun(now, recent.load(Ordering::Relaxed))
        {
            self.shared.cut.store(true, Ordering::Relaxed);
            lock(cell).skip();
            return;
        }
        let took = solve_timed(
            &self.shared,
            cell,
            state,
            self.tolerance_rad,
            deadline,
            started_ns,
            *count > 0,
        );
        if deadline.is_some() {
            recent.store(took, Ordering::Relaxed);
        }
        self.evaluated[index] = true;
        *count += 1;
    }

    /// The impact sample (0-based) the supervisor strategy schedules from
    /// the state alone: the closed-form earliest return plus the margin.
    fn scheduled_index(&self, edge: usize, state: &MpcState) -> usize {
        let n = self.steps;
        let horizon_s = n as f64 * self.period_s;
        let t = self.edges[edge].earliest_return_s(state) + self.supervisor_margin_s;
        let t = if t.is_finite() {
            t.clamp(0.0, horizon_s)
        } else {
            horizon_s
        };
        ((t / self.period_s).ceil() as usize).clamp(1, n) - 1
    }

    pub(super) fn outcome_of(&self, edge: usize, index: usize) -> CandidateOutcome {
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
}
