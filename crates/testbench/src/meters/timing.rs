//! The timing meter: the controller's planning time per cycle.

use crate::TestbenchError;
use crate::run_loop::{Cycle, Meter};
use crate::stats;

/// Collects the diagnostics' `qp_time_us` (the planning time, wall clock when
/// the controller has a clock, else 0) of every cycle, or of the cycles in
/// one mode; its median and p99 are [`stats::percentile`]s.
#[derive(Clone, Debug, Default)]
pub struct TimingMeter {
    mode: Option<&'static str>,
    times_us: Vec<f64>,
    sorted: bool,
}

impl TimingMeter {
    /// Every cycle with a controller.
    pub fn all() -> Self {
        Self::default()
    }

    /// The cycles in `mode` (e.g. `"tilting"`).
    pub fn in_mode(mode: &'static str) -> Self {
        Self {
            mode: Some(mode),
            ..Self::default()
        }
    }

    /// Room for `cycles` cycles.
    pub fn with_capacity(mut self, cycles: usize) -> Self {
        self.times_us.reserve(cycles);
        self
    }

    fn sorted_times(&mut self) -> &[f64] {
        if !self.sorted {
            self.times_us.sort_by(f64::total_cmp);
            self.sorted = true;
        }
        &self.times_us
    }

    /// Cycles timed.
    pub fn count(&self) -> usize {
        self.times_us.len()
    }

    /// Median planning time, µs (0 without cycles).
    pub fn median_us(&mut self) -> f64 {
        stats::median(self.sorted_times())
    }

    /// 99th percentile of the planning time, µs (0 without cycles).
    pub fn p99_us(&mut self) -> f64 {
        stats::percentile(self.sorted_times(), 99.0)
    }
}

impl Meter for TimingMeter {
    fn cycle(&mut self, cycle: &Cycle<'_>) -> Result<(), TestbenchError> {
        if let Some(c) = cycle.controller {
            let d = c.diagnostics();
            if self.mode.is_none_or(|m| m == d.mode) {
                self.times_us.push(d.qp_time_us);
                self.sorted = false;
            }
        }
        Ok(())
    }
}
