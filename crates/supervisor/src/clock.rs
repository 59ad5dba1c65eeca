//! Time for the impact search's budget, injected (no hidden clock): a
//! monotonic clock trait, a deadline on it, and a fake clock for tests. The
//! runtime gives the real one (`omnimpc_controller::StdClock`).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A monotonic clock in nanoseconds from an arbitrary origin, readable from
/// any thread.
pub trait MonotonicClock: Send + Sync {
    /// Nanoseconds since the clock's origin; never decreases.
    fn now_ns(&self) -> u64;
}

/// A clock for tests: it reads `start_ns` plus `step_ns` per read made so
/// far (each read advances it), plus whatever [`advance`](Self::advance) added.
#[derive(Debug, Default)]
pub struct FakeClock {
    now_ns: AtomicU64,
    step_ns: u64,
}

impl FakeClock {
    /// A clock at `start_ns` advancing by `step_ns` at every read.
    pub fn new(start_ns: u64, step_ns: u64) -> Self {
        Self {
            now_ns: AtomicU64::new(start_ns),
            step_ns,
        }
    }

    /// Move the clock forward by `ns`.
    pub fn advance(&self, ns: u64) {
        self.now_ns.fetch_add(ns, Ordering::SeqCst);
    }

    /// The current reading, without advancing.
    pub fn peek_ns(&self) -> u64 {
        self.now_ns.load(Ordering::SeqCst)
    }
}

impl MonotonicClock for FakeClock {
    fn now_ns(&self) -> u64 {
        self.now_ns.fetch_add(self.step_ns, Ordering::SeqCst)
    }
}

/// A point in time on a clock by which the search must be done.
#[derive(Clone)]
pub struct Deadline {
    clock: Arc<dyn MonotonicClock>,
    at_ns: u64,
}

impl std::fmt::Debug for Deadline {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Deadline")
            .field("at_ns", &self.at_ns)
            .finish_non_exhaustive()
    }
}

impl Deadline {
    /// `at_ns` on `clock`.
    pub fn new(clock: Arc<dyn MonotonicClock>, at_ns: u64) -> Self {
        Self { clock, at_ns }
    }

    /// The clock's reading now, ns.
    pub fn now_ns(&self) -> u64 {
        self.clock.now_ns()
    }

    /// The deadline, ns on the clock.
    pub fn at_ns(&self) -> u64 {
        self.at_ns
    }

    /// Whether work expected to take `expected_ns` from `now_ns` would end
    /// after the deadline.
    pub fn would_overrun(&self, now_ns: u64, expected_ns: u64) -> bool {
        now_ns.saturating_add(expected_ns) > self.at_ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fake_clock_advances_per_read_and_on_demand() {
        let clock = FakeClock::new(100, 10);
        assert_eq!(clock.now_ns(), 100);
        assert_eq!(clock.now_ns(), 110);
        clock.advance(1000);
        assert_eq!(clock.peek_ns(), 1120);
        let deadline = Deadline::new(Arc::new(FakeClock::new(0, 0)), 500);
        assert!(!deadline.would_overrun(400, 100) && deadline.would_overrun(401, 100));
        assert!(deadline.would_overrun(u64::MAX, 1));
    }
}
