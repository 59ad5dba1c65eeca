//! The tilting cycle's time budget on the injected clock (issue 19,
//! bounded time), not timed: the frames of the tilting pushes
//! (`tilting_bench::record_pushes`) are replayed into a controller of each
//! strategy and thread count whose clock is a `FakeClock` advancing 200 µs
//! at every read, so that every solve of the search "takes" 200 µs. In
//! every tilting cycle the time of the plan stage (`qp_time_us`, the search
//! included) stays within the budget plus one solve in flight per thread,
//! plus the one read of each candidate the budget skipped (that read is
//! all a skip costs, and the fake clock charges it too); and the budget is
//! really binding (some cycles are cut), which an unbounded search of 16
//! candidates at two reads each would exceed.

use std::sync::Arc;

use omnimpc_controller::{Config, Controller, FakeClock};
use omnimpc_supervisor::{Mode, RecoveryStrategy};
use omnimpc_testbench::tilting_bench::record_pushes;

const READ_NS: u64 = 200_000;

#[test]
fn a_tilting_cycle_stays_within_its_budget_plus_one_solve() {
    let pushes = record_pushes().expect("recording the pushes");
    let config = Config::default();
    let budget_us = config.supervisor.tilting_budget_us;
    let steps = config.mpc.horizon.steps as f64;
    let read_us = READ_NS as f64 * 1e-3;
    for strategy in [
        RecoveryStrategy::Unified,
        RecoveryStrategy::UnifiedSearch,
        RecoveryStrategy::Supervisor,
    ] {
        for threads in [1usize, 2] {
            let mut config = config.clone();
            config.supervisor.strategy = strategy;
            config.supervisor.threads = threads;
            let (mut tilting, mut cut, mut largest) = (0, 0, 0.0f64);
            for push in &pushes {
                let mut controller = Controller::new(config.clone()).expect("controller");
                controller.set_clock(Arc::new(FakeClock::new(0, READ_NS)));
                for frame in &push.frames {
                    controller.step(frame);
                    let d = controller.diagnostics();
                    if !matches!(d.mode, Some(Mode::Tilting { .. })) {
                        continue;
                    }
                    tilting += 1;
                    cut += usize::from(d.search_budget_spent);
                    largest = largest.max(d.qp_time_us);
                    // one solve in flight per thread, and one read per
                    // candidate skipped (at most all but the first)
                    let bound = budget_us + (threads as f64 + steps) * read_us;
                    assert!(
                        d.qp_time_us <= bound,
                        "{strategy:?}, {threads} threads, push {}°: qp_time_us {} > {bound}",
                        push.direction_deg,
                        d.qp_time_us
                    );
                }
            }
            assert!(tilting > 50, "{strategy:?}: {tilting} tilting cycles");
            if strategy != RecoveryStrategy::Supervisor {
                // the searches are cut by the budget in some cycles
                assert!(cut > 0, "{strategy:?}, {threads} threads: never cut");
            }
            println!(
                "{strategy:?} {threads} threads: {tilting} tilting cycles, {cut} cut, \
                 largest qp_time_us {largest}"
            );
        }
    }
}
