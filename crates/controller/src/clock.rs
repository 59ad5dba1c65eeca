//! The runtime's clock: `std::time::Instant` behind the injected
//! [`MonotonicClock`] (the controller itself reads no clock of its own).

use std::time::Instant;

use omnimpc_supervisor::MonotonicClock;

/// Nanoseconds since the clock was made, from `std::time::Instant`: what the
/// runtime wrappers (the C ABI, the testbench's timed runs) inject with
/// [`Controller::set_clock`](crate::Controller::set_clock).
#[derive(Clone, Copy, Debug)]
pub struct StdClock {
    origin: Instant,
}

impl StdClock {
    /// A clock whose origin is now.
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Default for StdClock {
    fn default() -> Self {
        Self::new()
    }
}

impl MonotonicClock for StdClock {
    fn now_ns(&self) -> u64 {
        u64::try_from(self.origin.elapsed().as_nanos()).unwrap_or(u64::MAX)
    }
}
