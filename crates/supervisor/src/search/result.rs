//! What the search chose in one cycle.

use super::ImpactSearch;
use super::candidate::lock;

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
    /// The time budget cut the search: some candidate the strategy would
    /// have solved was skipped.
    pub budget_spent: bool,
}

impl ImpactSearch {
    /// The result of a cycle that solved `count` QPs and chose candidate
    /// `chosen` of `edge`.
    pub(super) fn result(&self, edge: usize, chosen: usize, count: u32) -> SearchResult {
        let n = self.steps;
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
            budget_spent: false,
        };
        drop(c);
        result
    }
}
