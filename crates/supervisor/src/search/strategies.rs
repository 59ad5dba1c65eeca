//! The strategies over the candidates of the tilting edge: which ones are
//! solved in a cycle, and which one is chosen.

use omnimpc_qp_formulation::MpcState;

use super::candidate::{CandidateOutcome, lock, solve_guarded};
use super::{Episode, ImpactSearch};

impl ImpactSearch {
    /// Exhaustive (the unified treatment): every candidate of `edge`, the
    /// best one (with hysteresis on the `previous` choice).
    pub(super) fn choose_exhaustive(
        &mut self,
        edge: usize,
        state: &MpcState,
        previous: Option<usize>,
    ) -> usize {
        let n = self.steps;
        self.solve_all(edge, state);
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
        self.keep_previous(edge, previous, best)
    }

    /// Searched: a coarse scan, then a local descent over the impact sample.
    pub(super) fn choose_by_descent(
        &mut self,
        edge: usize,
        state: &MpcState,
        episode: &Episode,
        count: &mut u32,
    ) -> usize {
        let n = self.steps;
        // a coarse scan of four evenly spread samples, every cycle
        // (the cost is not exactly unimodal: a descent from the
        // previous choice alone got stuck), then a local descent from
        // the best of the scan and of the previous choice
        let probes = 4.min(n);
        let mut center = episode.previous_index.map_or(0, |i| i.min(n - 1));
        if episode.previous_index.is_some() {
            self.evaluate(edge, center, state, count);
        }
        for j in 0..probes {
            let i = ((2 * j + 1) * n) / (2 * probes);
            self.evaluate(edge, i, state, count);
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
                self.evaluate(edge, i, state, count);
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
        self.evaluate(edge, index, state, count);
        let mut chosen = index;
        let mut scheduled = t;
        if !self.outcome_of(edge, index).feasible && index + 1 < n {
            self.evaluate(edge, index + 1, state, count);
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
